"""The confirmatory study's statistics (issue 22) against hand computations: the paired test, the
paired interval, TOST, the corrections, the power simulation's two ends, the endpoints, and the
pre-registration's power table recomputed from the committed data."""

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from replication.analysis.confirmatory import (
    benjamini_hochberg,
    endpoint_value,
    equivalence,
    holm,
    paired_differences,
    paired_interval,
    paired_test,
    per_seed_endpoints,
    power,
    seeds_for_power,
)
from replication.analysis.pilot import load_held_out_runs
from replication.experiments.preregistration import load_preregistration

PREREGISTRATION = Path(__file__).resolve().parents[2] / "data" / "confirmatory" / "preregistration.yaml"


def test_the_paired_test_is_the_exact_signed_rank_test():
    y = np.zeros(5)
    assert paired_test([1, 2, 3, 4, 5], y) == pytest.approx(2 / 32)  # all 5 ranks positive: 1 of 32 signs, ×2
    assert paired_test([1, -2, 3, 4, 5], y) == pytest.approx(2 * 3 / 32)  # W− = 2: rank sets {}, {1}, {2}
    assert paired_test(np.ones(6), np.ones(6)) == 1.0
    with pytest.raises(ValueError, match="equally long"):
        paired_test([1, 2], [1, 2, 3])
    with pytest.raises(ValueError, match="finite"):
        paired_test([1, np.inf], [0, 0])


def test_the_paired_interval_brackets_the_mean_difference_and_narrows_with_seeds():
    rng = np.random.default_rng(3)
    few, many = (rng.normal(0.2, 0.3, size=n) for n in (10, 200))
    mean, low, high = paired_interval(few + 1, np.ones(10), n_resamples=2000)
    assert mean == pytest.approx(few.mean()) and low < mean < high
    _, low_many, high_many = paired_interval(many, np.zeros(200), n_resamples=2000)
    assert high_many - low_many < high - low and low_many < 0.2 < high_many
    assert paired_interval([0.5, 0.5, 0.5], [0.25] * 3) == (0.25, 0.25, 0.25)


def test_tost_says_equivalent_only_inside_a_margin_the_data_can_bound():
    rng = np.random.default_rng(0)
    d = rng.normal(0.0, 0.05, size=40)
    wide, narrow = equivalence(d, np.zeros(40), 0.1), equivalence(d, np.zeros(40), 0.005)
    assert wide.equivalent() and not narrow.equivalent()
    t_upper = (d.mean() - 0.1) / (d.std(ddof=1) / np.sqrt(40))
    assert wide.p_upper == pytest.approx(stats.t.cdf(t_upper, df=39))  # the hand formula
    assert wide.p == max(wide.p_lower, wide.p_upper)
    assert not equivalence(d + 0.2, np.zeros(40), 0.1).equivalent()  # a real effect is not "no effect"
    with pytest.raises(ValueError, match="positive"):
        equivalence(d, np.zeros(40), 0)


def test_holm_and_benjamini_hochberg_by_hand():
    assert holm([0.01, 0.04, 0.03]) == pytest.approx([0.03, 0.06, 0.06])
    assert benjamini_hochberg([0.01, 0.04, 0.03]) == pytest.approx([0.03, 0.04, 0.04])
    assert holm([0.6, 0.9]) == pytest.approx([1.0, 1.0])


def test_power_is_near_alpha_without_an_effect_and_grows_with_effect_and_seeds():
    pilot = np.random.default_rng(1).normal(0.0, 0.2, size=20)
    assert power(pilot, 0.0, 20, n_simulations=1000) <= 0.08
    assert power(pilot, 0.1, 20, n_simulations=1000) < power(pilot, 0.1, 60, n_simulations=1000)
    assert power(pilot, 0.4, 20, n_simulations=500) > 0.95
    n, tried = seeds_for_power(pilot, 0.1, candidates=(10, 20, 40, 80), n_simulations=500)
    assert n is not None and tried[n] >= 0.8 and all(p < 0.8 for k, p in tried.items() if k < n)
    assert seeds_for_power(pilot, 0.001, candidates=(10, 20), n_simulations=200)[0] is None


def test_the_endpoints_are_the_late_share_and_the_restricted_times_to_a_rolling_share():
    success = np.r_[np.zeros(500), np.ones(500)]
    assert endpoint_value("late_success", success) == 1.0
    assert endpoint_value("late_success", np.r_[np.zeros(950), np.ones(50)]) == 0.5
    assert endpoint_value("restricted_episodes_to_90", success) == 590  # 90 of the last 100 at episode 590
    assert endpoint_value("restricted_episodes_to_50", success) == 550
    assert endpoint_value("restricted_episodes_to_90", np.zeros(1000)) == 1000  # never: the horizon
    with pytest.raises(ValueError, match="unknown endpoint"):
        endpoint_value("auc", success)
    with pytest.raises(ValueError, match="unknown endpoint"):
        endpoint_value("restricted_episodes_to_70", success)  # not a pre-registrable endpoint


def test_per_seed_endpoints_pair_runs_by_seed():
    logs = pd.DataFrame(
        {
            "algorithm": ["a"] * 4 + ["b"] * 4,
            "group": [1, 1, 2, 2] * 2,
            "success": [True, True, False, True, False, False, True, True],
        }
    )
    table = per_seed_endpoints(logs, ["late_success"], ["algorithm", "group"])
    assert table["late_success"].tolist() == [1.0, 1.0, 0.0, 1.0]  # the last of two episodes
    assert paired_differences(table["late_success"], ("a",), ("b",)).tolist() == [1.0, 0.0]
    with pytest.raises(ValueError, match="do not share their seeds"):
        paired_differences(table["late_success"].drop(("b", 2)), ("a",), ("b",))


@pytest.mark.slow
def test_the_committed_power_table_is_what_the_held_out_data_give():
    """The pre-registration's seed count comes from committed data: recomputed, the table is the same."""
    plan = load_preregistration(PREREGISTRATION)
    basis = plan.power["basis"]
    logs, _ = load_held_out_runs()
    table = per_seed_endpoints(logs, [basis["endpoint"]], ["setting", "algorithm", "group"])
    a, b = basis["pair"]
    d = paired_differences(table[basis["endpoint"]], (basis["setting"], a), (basis["setting"], b))
    effect = next(e.smallest_effect for e in plan.endpoints if e.name == basis["endpoint"])
    n, tried = seeds_for_power(
        d,
        effect,
        plan.power["target"],
        plan.alpha,
        range(min(plan.power["table"]), 61),
        plan.power["simulations"],
        plan.power["seed"],
    )
    assert n == len(plan.seeds) and tried == plan.power["table"]
