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
    confirmatory_tests,
    control_detections,
    control_outcomes,
    endpoint_label,
    endpoint_value,
    equivalence,
    greedy_value,
    holm,
    holm_rejections,
    paired_by_position,
    paired_differences,
    paired_interval,
    paired_test,
    per_seed_endpoints,
    planned_tests,
    power,
    primaries_power,
    seeds_for_power,
    verdict_words,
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
    # the first half's share: 500 of 1,000 episodes, a fifth of them reached and stopped
    assert endpoint_value("early_success", np.r_[np.tile([1, 0, 0, 0, 0], 100), np.ones(500)]) == 0.2
    assert endpoint_value("early_success", success) == 0.0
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


def _values(plan, shifts, rng):
    """Per-seed endpoint values of every arm: TD3's drawn, the others TD3's plus ``shifts`` and noise."""
    n = len(plan.seeds)
    td3 = rng.uniform(0.4, 0.8, n)
    arms = {("comparison", a): td3 + shifts.get(a, 0.0) + rng.normal(0, 0.02, n) for a in plan.algorithms}
    arms["comparison", "td3"] = td3
    arms["positive_control", "td3"] = td3 - 0.3 + rng.normal(0, 0.02, n)
    arms["negative_control", "td3"] = td3 + rng.normal(0, 0.02, n)
    rows = []
    for (arm, algorithm), late in arms.items():
        first = plan.seeds[0] + (plan.controls[arm].seed_offset if arm in plan.controls else 0)
        for i, value in enumerate(late):
            rows.append(
                {
                    "arm": arm,
                    "algorithm": algorithm,
                    "group": first + i,
                    "late_success": value,
                    "restricted_episodes_to_50": 3000 - 2000 * value,
                }
            )  # learns faster where it ends higher
    return pd.DataFrame(rows).set_index(["arm", "algorithm", "group"]).sort_index()


def test_the_planned_tests_decide_as_the_preregistration_says_on_planted_effects():
    plan = load_preregistration(PREREGISTRATION)
    tests = planned_tests(plan)
    assert [t.family for t in tests].count("primary") == 1 and [t.family for t in tests].count("secondary") == 5
    values = _values(plan, {"atrtd3": 0.3, "rtd3": 0.0, "ddpg": -0.5}, np.random.default_rng(0))
    table = confirmatory_tests(plan, values, streams=2).set_index(["family", "x", "y", "endpoint"])
    verdict = table["verdict"]
    assert verdict["primary", "comparison/atrtd3", "comparison/td3", "late_success"] == "better"
    assert verdict["secondary", "comparison/atrtd3", "comparison/td3", "restricted_episodes_to_50"] == "better"
    assert verdict["secondary", "comparison/atrtd3", "comparison/ddpg", "late_success"] == "better"
    assert verdict["secondary", "comparison/atrtd3", "comparison/rtd3", "late_success"] == "better"
    assert (
        verdict["negative_control", "negative_control/td3", "comparison/td3", "late_success"]
        == "equivalent within ±0.15"
    )
    row = table.loc["primary", "comparison/atrtd3", "comparison/td3", "late_success"]
    assert row["mean_difference"] == pytest.approx(0.3, abs=0.02) and row["p_x_better"] > 0.5
    assert row["low"] < row["mean_difference"] < row["high"]
    assert row["p_adjusted"] == row["p"]  # one primary test: Holm leaves it
    assert row["streams_agreeing"] == 1.0 and 0 < row["interval_end_shift"] < 0.05  # far from zero: no stream flips
    assert control_outcomes(plan, table.reset_index()) == {"positive_control": True, "negative_control": True}


def test_a_control_that_fails_is_said_to_fail_and_a_small_effect_is_inconclusive_not_absent():
    plan = load_preregistration(PREREGISTRATION)
    rng = np.random.default_rng(1)
    values = _values(plan, {"atrtd3": 0.0}, rng)
    values.loc["positive_control", "late_success"] = values.loc["comparison"].loc["td3", "late_success"].to_numpy()
    noisy = values.loc["comparison"].loc["td3", "late_success"].to_numpy() + rng.normal(0.05, 0.3, len(plan.seeds))
    values.loc[("comparison", "atrtd3"), "late_success"] = noisy
    table = confirmatory_tests(plan, values, streams=0)
    primary = table[table["family"] == "primary"].iloc[0]
    assert primary["verdict"] == "inconclusive"  # neither a difference nor an equivalence within ±0.15
    assert control_outcomes(plan, table)["positive_control"] is False
    assert verdict_words(plan.secondary_endpoints[0], -800.0, 0.001, 1.0, 0.05) == "better"  # fewer episodes


def test_the_runs_loader_counts_complete_runs_and_names_each_deviation(tmp_path):
    import json
    from dataclasses import replace

    from replication.analysis.confirmatory import load_confirmatory_runs
    from replication.experiments.preregistration import confirmatory_specs
    from replication.experiments.runs import LOG_COLUMNS

    plan = load_preregistration(PREREGISTRATION)
    spec = confirmatory_specs(replace(plan, runs_dir=tmp_path))[0]
    spec.directory.mkdir(parents=True)
    log = pd.DataFrame({c: [1, 2] for c in LOG_COLUMNS}).assign(success=[False, True])
    log.to_csv(spec.path(".csv"), index=False)
    manifest = {"status": "complete", "git_dirty": True, "started": "2020-01-01T00:00:00+00:00", "sessions": []}
    spec.path(".manifest.json").write_text(json.dumps(manifest))
    runs = load_confirmatory_runs(plan, PREREGISTRATION, tmp_path)
    assert (runs.planned, runs.complete, runs.done) == (156, 1, False)
    assert runs.logs[["arm", "algorithm", "group"]].iloc[0].tolist() == ["comparison", "atrtd3", 301]
    assert any("uncommitted tree" in d for d in runs.deviations)
    assert any("before the pre-registration was committed" in d for d in runs.deviations)


def test_the_answer_waits_for_every_run_then_says_the_verdicts_and_the_controls():
    from replication.publish.second_study import confirmatory_text

    plan = load_preregistration(PREREGISTRATION)
    waiting = confirmatory_text(156, 100, None, {}, ())
    assert "100 of its 156 runs" in waiting and "no interim look" in waiting
    table = confirmatory_tests(plan, _values(plan, {"atrtd3": 0.3}, np.random.default_rng(0)), streams=0)
    text = confirmatory_text(156, 156, table, control_outcomes(plan, table), ("one deviation",))
    assert text.startswith("- Primary: ATRTD3 − TD3, late-window Case-1 share: +0.3")
    assert "**better**" in text and "Positive control: detected, as it must be" in text
    assert "Negative control: not detected" in text and "Deviations from the pre-registration: one deviation." in text
    assert "Stability" not in text  # no other stream drawn (streams=0), none reported
    streamed = confirmatory_tests(plan, _values(plan, {"atrtd3": 0.3}, np.random.default_rng(0)), streams=2)
    text = confirmatory_text(156, 156, streamed, control_outcomes(plan, streamed), ())
    assert (
        "- Stability over other bootstrap streams: the intervals' ends move by at most (late-window Case-1 share "
        in text
    )
    assert "Every interval holds or excludes zero as here in every stream." in text


@pytest.mark.parametrize(
    ("shift", "headline"),
    [
        (0.3, "Confirmed: ATRTD3 beats TD3"),
        (-0.3, "Contradicted: ATRTD3 trails TD3"),
        (0.0, "Not confirmed: ATRTD3 and TD3 are equivalent within ±0.15"),
    ],
)
def test_the_confirmatory_page_leads_with_the_pre_registered_verdict_and_says_each_control(shift, headline):
    from replication.publish.study_words import confirmatory_answer
    from replication.publish.templates import signed

    plan = load_preregistration(PREREGISTRATION)
    table = confirmatory_tests(plan, _values(plan, {"atrtd3": shift}, np.random.default_rng(0)), streams=0)
    primary = table.iloc[0]
    first, second = confirmatory_answer(plan, table).splitlines()
    assert first.startswith(f"- **{headline}** (pre-registered, 26 seeds per arm, power 0.82 as planned, at an effect")
    assert (
        f"ATRTD3 − TD3 = {signed(primary['mean_difference'])} [{signed(primary['low'])}, {signed(primary['high'])}] "
        f"(95% BCa CI; Wilcoxon p {primary['p_adjusted']:.2g}, Holm-corrected; TOST p {primary['tost_p']:.2g} at ±0.15"
    ) in first
    assert first.endswith("), both on TD3's tuned learning rates and noise.")
    assert (
        second.startswith("- ATRTD3 ")
        and "(Benjamini–Hochberg-corrected). The positive control (TD3 with exploration" in second
    )
    assert (
        "; the negative control (TD3 exactly as in the comparison, on the next 26 seeds) was not detected: " in second
    )


def test_the_confirmatory_page_gives_the_power_as_planned_and_as_recomputed():
    from replication.analysis.confirmatory import ERRATUM_MORE, ERRATUM_OWN, ERRATUM_STATED
    from replication.publish.study_words import confirmatory_answer

    plan = load_preregistration(PREREGISTRATION)
    table = confirmatory_tests(plan, _values(plan, {"atrtd3": 0.0}, np.random.default_rng(0)), streams=0)
    erratum = pd.DataFrame(
        {
            "basis": [ERRATUM_STATED, ERRATUM_OWN, ERRATUM_MORE],  # by name, in any order
            "power": [0.8155, 0.49, 0.797],
            "simulations": [2000, 200_000, 200_000],
        }
    )
    page = confirmatory_answer(plan, table, erratum)
    assert "power 0.82 as planned; erratum: 0.80 with 200,000 simulated studies, 0.49 on the study's own spread" in page


def test_every_named_set_of_constants_has_words_for_the_answer():
    from replication.experiments.constants import CONSTANTS
    from replication.publish.study_words import CONSTANTS_SAID

    assert set(CONSTANTS_SAID) == set(CONSTANTS)


def test_the_confirmatory_pages_result_says_the_verdicts_then_every_test_by_endpoint(tmp_path):
    from replication.publish.readme import TABLES

    plan = load_preregistration(PREREGISTRATION)
    table = confirmatory_tests(plan, _values(plan, {"atrtd3": -0.3}, np.random.default_rng(0)), streams=0)
    (tmp_path / "confirmatory").mkdir()
    (tmp_path / "confirmatory" / "preregistration.yaml").write_bytes(PREREGISTRATION.read_bytes())
    (tmp_path / "tables").mkdir()
    table.to_csv(tmp_path / "tables" / "confirmatory_tests.csv", index=False)
    text = TABLES["confirmatory"][1](tmp_path / "tables" / "confirmatory_tests.csv")
    assert text.startswith("- **Contradicted: ATRTD3 trails TD3** (pre-registered, 26 seeds per arm")
    assert "On the late-window Case-1 share:" in text
    assert "On the episodes to a rolling Case-1 share of 50% (the horizon where never):" in text
    rows = [line for line in text.splitlines() if line.startswith("| ") and not line.startswith("| test")]
    assert len(rows) == len(table) == 8
    assert any(r.startswith("| secondary: ATRTD3 − TD3 | 26 | ") and "| worse |" in r for r in rows)


def test_a_failed_positive_control_is_said_with_its_difference_and_what_it_costs_the_verdict():
    from replication.publish.study_words import confirmatory_answer
    from replication.publish.templates import signed

    plan = load_preregistration(PREREGISTRATION)
    values = _values(plan, {"atrtd3": 0.0}, np.random.default_rng(1))
    values.loc["positive_control", "late_success"] = values.loc["comparison"].loc["td3", "late_success"].to_numpy()
    table = confirmatory_tests(plan, values, streams=0)
    first, second = confirmatory_answer(plan, table).splitlines()
    assert first.startswith("- **Not confirmed: ATRTD3 and TD3 are equivalent within ±0.15**")
    assert "; the interval excludes a gain as large as the smallest effect of interest)" in first
    assert "The positive control failed: TD3 with exploration noise 0.1 instead of its tuned 0.022 differed" in second
    assert "rather than worse, so no planted effect vouches for the test's sensitivity" in second
    assert (signed(0.00478), signed(-0.126), signed(0.0), signed(-0.004)) == ("+0.005", "-0.13", "+0.00", "-0.004")


def test_a_collapse_is_the_drop_from_the_best_sliding_window_to_the_last():
    from replication.domain.metrics import collapse

    # 4-episode windows over 1 1 1 1 0 0 0 1: best 1.0 (episodes 1-4), last 0.25 (episodes 5-8)
    c = collapse([1, 1, 1, 1, 0, 0, 0, 1], window=4)
    assert (c.best, c.last, c.best_end) == (1.0, 0.25, 4) and c.drop == 0.75 and c.collapsed
    steady = collapse([0, 1] * 8, window=4)
    assert steady.drop == 0.0 and not steady.collapsed
    late_peak = collapse([0, 0, 0, 0, 1, 1, 1, 1], window=4)
    assert (late_peak.best, late_peak.last, late_peak.best_end, late_peak.collapsed) == (1.0, 1.0, 8, False)
    with pytest.raises(ValueError, match="a run of 3 episodes has no window of 4"):
        collapse([1, 0, 1], window=4)
    # a drop of exactly 0.2 is not more than 0.2 (0.7 - 0.5 is 0.19999999999999996 in floats: counted instead)
    exactly = collapse([1] * 7 + [0] * 3 + [1] * 5 + [0] * 5, window=10)
    assert (exactly.best, exactly.last, exactly.collapsed) == (0.7, 0.5, False)
    assert collapse([1] * 7 + [0] * 3 + [1] * 4 + [0] * 6, window=10).collapsed


def test_the_committed_confirmatory_atrtd3_runs_collapse_as_the_issue_counts():
    """8 of 26 ATRTD3 seeds of the confirmatory comparison end more than 0.2 below their best
    500-episode window, 2 of 26 TD3 seeds (counted from the committed logs; TD3's seed 302 drops by
    exactly 0.2, from 0.70 to 0.50, which is not more)."""
    from replication.domain.metrics import collapse
    from replication.experiments.runs import read_log

    root = Path(__file__).resolve().parents[2] / "data/confirmatory/comparison/study"
    counts = {
        algorithm: sum(
            collapse(read_log(root / f"group{g}" / f"{algorithm}.csv.xz")["success"]).collapsed for g in range(301, 327)
        )
        for algorithm in ("atrtd3", "td3")
    }
    assert counts == {"atrtd3": 8, "td3": 2}


def test_the_power_erratum_recomputes_the_plans_power_on_its_basis_and_on_the_studys_own_spread():
    from replication.analysis.confirmatory import power, power_erratum

    plan = load_preregistration(PREREGISTRATION)
    rng = np.random.default_rng(3)
    basis, wide = rng.normal(0.0, 0.25, 20), rng.normal(0.0, 0.5, 26)
    erratum = power_erratum(plan, basis, wide, n_simulations=4000)
    assert erratum["simulations"].tolist() == [2000, 4000, 4000] and set(erratum["seeds"]) == {26}
    assert erratum["power"].iloc[0] == plan.power["table"][26]  # as the plan stated it
    assert erratum["power"].iloc[1] == power(basis, 0.15, 26, 0.05, 4000, 0)
    assert erratum["power"].iloc[2] < erratum["power"].iloc[1] - 0.2  # twice the spread, far less power
    p = erratum["power"].iloc[1]
    assert erratum["mc_error"].iloc[1] == pytest.approx((p * (1 - p) / 4000) ** 0.5)
    assert erratum["sd"].tolist() == pytest.approx([np.std(basis, ddof=1)] * 2 + [np.std(wide, ddof=1)])


@pytest.mark.slow
def test_the_committed_power_erratum_is_what_the_committed_runs_give():
    """2,000 simulations gave the plan 0.82; 200,000 give 0.80; the study's own spread gives about 0.49."""
    from replication.analysis.confirmatory import load_confirmatory_runs, power_differences, power_erratum

    plan = load_preregistration(PREREGISTRATION)
    committed = pd.read_csv(PREREGISTRATION.parents[1] / "tables" / "confirmatory_power_erratum.csv")
    logs, _ = load_held_out_runs()
    basis = per_seed_endpoints(logs, ["late_success"], ["setting", "algorithm", "group"])
    runs = load_confirmatory_runs(plan, PREREGISTRATION, PREREGISTRATION.parent)
    own = per_seed_endpoints(runs.logs, ["late_success"], ["arm", "algorithm", "group"])
    erratum = power_erratum(
        plan, power_differences(plan, basis, plan.power["basis"]["setting"]), power_differences(plan, own, "comparison")
    )
    assert erratum["power"].round(3).tolist() == committed["power"].round(3).tolist() == [0.816, 0.797, 0.492]


def test_holm_rejections_are_holms_adjusted_p_values_below_alpha_row_by_row():
    from replication.analysis.confirmatory import holm, holm_rejections

    rng = np.random.default_rng(5)
    p = rng.uniform(0, 0.08, size=(500, 3))
    expected = np.array([[q < 0.05 for q in holm(row)] for row in p])
    assert (holm_rejections(p, 0.05) == expected).all() and expected.any() and not expected.all()
    assert holm_rejections([[0.01, 0.04]]).tolist() == [[True, True]]  # 0.01 < 0.025, then 0.04 < 0.05
    assert holm_rejections([[0.03, 0.04]]).tolist() == [[False, False]]  # 0.03 > 0.025 stops the steps


def test_primaries_power_is_a_loop_of_one_sided_wilcoxon_tests_under_holm_on_jointly_drawn_seeds():
    from replication.analysis.confirmatory import holm, primaries_power, seeds_for_primaries_power

    rng = np.random.default_rng(6)
    late = rng.normal(0.0, 0.3, 26)
    speed = -2000 * late + rng.normal(0, 500, 26)  # correlated, lower is better
    differences, effects = {"late": late, "speed": speed}, {"late": 0.15, "speed": -400.0}
    got = primaries_power(differences, effects, 12, n_simulations=300, seed=4)
    draws = np.random.default_rng(4).integers(0, 26, size=(300, 12))  # the same draws, one study at a time
    hits = {"late": 0, "speed": 0, "all": 0}
    for row in draws:
        a = (late - late.mean() + 0.15)[row]
        b = (speed - speed.mean() - 400.0)[row]
        p = [stats.wilcoxon(a, alternative="greater", method="exact").pvalue,
             stats.wilcoxon(b, alternative="less", method="exact").pvalue]  # fmt: skip
        rejected = [q < 0.05 for q in holm(p)]
        hits["late"] += rejected[0]
        hits["speed"] += rejected[1]
        hits["all"] += all(rejected)
    assert got == {name: count / 300 for name, count in hits.items()}
    symmetric = np.concatenate([late, -late])  # about zero by construction: no effect
    null = primaries_power({"late": symmetric}, {"late": 1e-12}, 26, n_simulations=4000, seed=1)["late"]
    assert 0.03 < null < 0.07  # a one-sided test at 0.05 rejects about 5% of the time
    n, tried = seeds_for_primaries_power(differences, effects, 0.8, candidates=range(10, 80, 10), n_simulations=2000)
    assert n is not None and all(tried[n][k] >= 0.8 for k in differences)
    assert all(min(tried[m]["late"], tried[m]["speed"]) < 0.8 for m in tried if m < n)
    with pytest.raises(ValueError, match="must name the endpoints"):
        primaries_power(differences, {"late": 0.15}, 10)
    with pytest.raises(ValueError, match="nonzero effect"):
        primaries_power(differences, {"late": 0.15, "speed": 0.0}, 10)


def test_rounded_ties_tie_differences_equal_in_exact_arithmetic_and_one_sided_tests_are_scipys():
    """Shares are k/500: 0.3 − 0.1 and 0.5 − 0.3 differ in floating point (0.19999999999999998 and
    0.2), so the signed-rank test sees no tie; rounded, it ranks them as the integer counts would."""
    counts_x = np.array([150, 250, 310, 420, 200, 330, 180, 400, 300, 350])
    counts_y = np.array([50, 150, 300, 300, 300, 200, 100, 310, 250, 240])  # ±100 three times
    x, y = counts_x / 500, counts_y / 500
    exact = stats.wilcoxon((counts_x - counts_y) / 500).pvalue  # one division each: equal values, equal floats
    assert paired_test(x, y, ties="rounded") == pytest.approx(exact, abs=0, rel=1e-12)
    assert paired_test(x, y) == pytest.approx(0.0195, abs=1e-4)  # floating point: no tie, the exact path
    assert paired_test(x, y, ties="rounded") == pytest.approx(0.0273, abs=1e-4)  # three tied at rank 6-8
    for alternative in ("greater", "less"):
        expected = stats.wilcoxon(np.round(x - y, 9), alternative=alternative).pvalue
        assert paired_test(x, y, alternative, "rounded") == pytest.approx(expected, rel=1e-12)
    assert paired_test(x, y, "greater", "rounded") < 0.05 < paired_test(x, y, "less", "rounded")
    with pytest.raises(ValueError, match="unknown tie method 'exact'"):
        paired_test(x, y, ties="exact")


def test_with_a_superiority_test_better_is_its_rejection_alone_and_worse_the_two_sided_tests():
    plan = load_preregistration(PREREGISTRATION)
    late, speed = plan.endpoints[0], plan.secondary_endpoints[0]
    assert verdict_words(late, 0.1, 0.08, 0.5, 0.05, superiority_p=0.04) == "better"  # one-sided rejects alone
    assert verdict_words(late, 0.1, 0.01, 0.5, 0.05, superiority_p=0.06) == "inconclusive"  # not "better"
    assert verdict_words(late, -0.2, 0.01, 0.5, 0.05, superiority_p=0.99) == "worse"
    assert verdict_words(speed, 800.0, 0.01, 0.5, 0.05, superiority_p=0.99) == "worse"  # more episodes is worse
    assert verdict_words(late, 0.01, 0.6, 0.01, 0.05, superiority_p=0.3) == "equivalent within ±0.15"


def test_a_plan_with_two_primaries_and_a_superiority_test_adds_its_one_sided_columns_under_holm():
    from dataclasses import replace

    base = load_preregistration(PREREGISTRATION)
    plan = replace(
        base,
        endpoints=(*base.endpoints, *base.secondary_endpoints),
        secondary_endpoints=(),
        superiority=True,
        ties="rounded",
    )
    values = _values(plan, {"atrtd3": 0.12, "rtd3": 0.0, "ddpg": -0.5}, np.random.default_rng(3))
    table = confirmatory_tests(plan, values, streams=0)
    primary = table[table["family"] == "primary"]
    assert list(primary["endpoint"]) == ["late_success", "restricted_episodes_to_50"]
    for row in primary.itertuples():
        x, y = paired_by_position(values[row.endpoint], ("comparison", "atrtd3"), ("comparison", "td3"))
        better = "greater" if row.endpoint == "late_success" else "less"
        assert row.p_superiority == stats.wilcoxon(np.round(x - y, 9), alternative=better).pvalue
    assert list(primary["p_superiority_adjusted"]) == holm(list(primary["p_superiority"]))
    assert table.loc[table["family"] != "primary", "p_superiority"].isna().all()
    assert set(primary["verdict"]) == {"better"}
    first = confirmatory_tests(base, _values(base, {"atrtd3": 0.12}, np.random.default_rng(3)), streams=0)
    assert "p_superiority" not in first.columns  # the first plan's table keeps its columns


def test_the_collapse_endpoint_is_the_diagnosis_collapse_of_the_run():
    held = np.r_[np.zeros(1000), np.ones(4000)]
    fallen = np.r_[np.ones(3500), np.zeros(1500)]
    edge = np.r_[np.ones(500), np.zeros(4000), np.r_[np.ones(400), np.zeros(100)]]  # best 500, last 400: drop 0.2
    assert [endpoint_value("collapsed", s) for s in (held, fallen, edge)] == [0.0, 1.0, 0.0]
    assert endpoint_label("collapsed").startswith("collapse rate")


def test_the_greedy_endpoint_is_the_late_evaluations_case1_share_of_each_run():
    evaluation = pd.DataFrame(
        {"episodes": np.repeat([4400, 4450, 4500, 4950], 10), "success": np.r_[np.ones(20), np.zeros(15), np.ones(5)]}
    )
    assert greedy_value(evaluation, 5000) == 0.25  # the evaluations from episode 4,500: 5 of 20
    with pytest.raises(ValueError, match="no evaluation in the late window"):
        greedy_value(evaluation[evaluation["episodes"] < 4500], 5000)
    logs = pd.DataFrame({"group": np.repeat([1, 2], 5000), "success": np.r_[np.zeros(5000), np.ones(5000)]})
    evaluations = pd.concat([evaluation.assign(group=1), evaluation.assign(group=2, success=1.0)])
    values = per_seed_endpoints(logs, ["greedy_success", "late_success"], ["group"], evaluations)
    assert values.to_dict("index") == {
        (1,): {"greedy_success": 0.25, "late_success": 0.0},
        (2,): {"greedy_success": 1.0, "late_success": 1.0},
    }
    with pytest.raises(ValueError, match="needs the runs' evaluation logs"):
        per_seed_endpoints(logs, ["greedy_success"], ["group"])
    with pytest.raises(ValueError, match="reads a run's evaluation log"):
        endpoint_value("greedy_success", logs["success"])


def test_a_positive_control_is_detected_when_each_primary_says_worse_in_its_own_direction():
    from dataclasses import replace

    base = load_preregistration(PREREGISTRATION)
    plan = replace(base, endpoints=(*base.endpoints, *base.secondary_endpoints), secondary_endpoints=())
    worse = pd.DataFrame(
        {
            "family": ["positive_control", "positive_control", "negative_control", "negative_control"],
            "endpoint": ["late_success", "restricted_episodes_to_50"] * 2,
            "mean_difference": [-0.2, 900.0, 0.01, -40.0],  # fewer late successes, more episodes: both worse
            "p_adjusted": [0.001, 0.002, 0.7, 0.8],
        }
    )
    assert control_outcomes(plan, worse) == {"positive_control": True, "negative_control": True}
    faster = worse.assign(mean_difference=[-0.2, -900.0, 0.01, -40.0])  # fewer episodes: better, not worse
    assert control_outcomes(plan, faster)["positive_control"] is False
    assert control_detections(plan, faster) == {
        "positive_control": {"late_success": True, "restricted_episodes_to_50": False},
        "negative_control": {"late_success": False, "restricted_episodes_to_50": False},
    }
    alarm = worse.assign(p_adjusted=[0.001, 0.002, 0.7, 0.01])  # the negative control rejects on one endpoint
    assert control_detections(plan, alarm)["negative_control"] == {
        "late_success": False,
        "restricted_episodes_to_50": True,
    }
    assert control_outcomes(plan, alarm) == {"positive_control": True, "negative_control": False}


def test_the_power_of_a_plan_with_rounded_ties_tests_each_simulated_study_as_the_plan_does():
    rng = np.random.default_rng(0)
    d = {"late_success": rng.integers(-150, 150, 26) / 500, "restricted_episodes_to_50": rng.normal(0, 1400, 26)}
    effects = {"late_success": 0.15, "restricted_episodes_to_50": -750.0}
    power = primaries_power(d, effects, 30, n_simulations=400, seed=1, ties="rounded")
    draws = np.random.default_rng(1).integers(0, 26, size=(400, 30))
    p = np.empty((400, 2))
    for j, (name, alternative) in enumerate((("late_success", "greater"), ("restricted_episodes_to_50", "less"))):
        shifted = d[name] - d[name].mean() + effects[name]
        p[:, j] = [paired_test(shifted[row], np.zeros(30), alternative, "rounded") for row in draws]
    rejected = holm_rejections(p)
    assert power == {"late_success": rejected[:, 0].mean(), "restricted_episodes_to_50": rejected[:, 1].mean(),
                     "all": rejected.all(axis=1).mean()}  # fmt: skip
    with pytest.raises(ValueError, match="unknown tie method 'exact'"):
        primaries_power(d, effects, 30, n_simulations=10, ties="exact")


SECOND = PREREGISTRATION.parents[1] / "confirmatory_second" / "preregistration.yaml"


def test_the_second_plans_power_table_is_what_the_first_studys_own_runs_give():
    """Its seed count comes from committed data: the first study's per-seed differences, both primaries
    drawn jointly, each simulated study tested as the plan tests; recomputed, the table is the same."""
    from replication.analysis.confirmatory import basis_differences, load_confirmatory_runs, plan_power

    second, first = load_preregistration(SECOND), load_preregistration(PREREGISTRATION)
    assert second.power["basis"]["study"] == "confirmatory" and second.superiority and second.ties == "rounded"
    runs = load_confirmatory_runs(first, PREREGISTRATION)
    values = per_seed_endpoints(runs.logs, second.power["basis"]["endpoints"], ["arm", "algorithm", "group"])
    differences = basis_differences(second, values)
    assert np.std(differences["late_success"], ddof=1) == pytest.approx(0.337, abs=5e-4)  # the first study's own
    n, tried = plan_power(second, differences)
    assert n == len(second.seeds) == 42 and tried == second.power["table"]
    assert not set(second.all_seeds) & set(first.all_seeds)  # new seeds, the TD3 arm too
    td3 = runs.logs[(runs.logs["arm"] == "comparison") & (runs.logs["algorithm"] == "td3")]
    windows = np.stack([g.to_numpy().reshape(10, 500).mean(axis=1) for _, g in td3.groupby("group")["success"]])
    assert np.median(windows, axis=0)[-3:] == pytest.approx([0.582, 0.605, 0.632], abs=5e-4)  # the plan's horizon


def test_the_second_plans_positive_control_is_the_calibrated_handicap_nearest_the_smallest_effect():
    from replication.analysis.calibration import calibration_table, chosen_handicap, load_calibration
    from replication.experiments.calibration import handicapped_rates
    from replication.experiments.constants import SECOND_ROUND

    plan = load_preregistration(SECOND)
    late = next(e for e in plan.endpoints if e.name == "late_success")
    table = calibration_table(load_calibration(PREREGISTRATION.parents[1] / "calibration"), len(plan.seeds), seed=0)
    fraction = chosen_handicap(table, late.smallest_effect)
    assert fraction == 0.75
    assert plan.controls["positive_control"].overrides == handicapped_rates(SECOND_ROUND["td3"], fraction)
    row = table[(table["fraction"] == fraction) & (table["endpoint"] == "late_success")].iloc[0]
    assert row["mean_difference"] == pytest.approx(-0.096, abs=5e-4) and row["power"] == pytest.approx(0.64, abs=0.01)


def test_the_fig9_endpoints_are_the_paper_modules_late_summary_of_each_run():
    """late_score, late_final_distance and late_distance_variance per run, as Fig. 9's reproduction
    (replication.analysis.paper.late_summary) computes them for the same log."""
    import pandas as pd

    from replication.analysis.confirmatory import log_endpoint_value
    from replication.analysis.paper import late_summary

    rng = np.random.default_rng(3)
    n = 1000
    log = pd.DataFrame(
        {
            "episode": np.arange(1, n + 1),
            "average_score": rng.normal(0.01, 0.02, n),
            "final_distance": rng.gamma(2.0, 0.01, n),
            "success": rng.random(n) < 0.6,
        }
    )
    summary = late_summary(log.assign(profile="study", group=1, algorithm="atrtd3")).iloc[0]
    assert log_endpoint_value("late_score", log) == pytest.approx(summary["average_score"], rel=1e-12)
    assert log_endpoint_value("late_final_distance", log) == pytest.approx(summary["final_distance"], rel=1e-12)
    assert log_endpoint_value("late_distance_variance", log) == pytest.approx(
        summary["final_distance_variance"], rel=1e-12
    )
    assert log_endpoint_value("late_success", log) == endpoint_value("late_success", log["success"].to_numpy())
    with pytest.raises(ValueError, match="late_score reads the run's average_score column"):
        endpoint_value("late_score", log["success"].to_numpy())


def test_a_sequential_plans_fixed_sample_tests_run_with_bonferroni_and_no_negative_control(sequential_plan):
    """At its stopping look the deciding study's fixed-sample tests describe the seeds read: its primaries
    Bonferroni-adjusted, the dropped negative control absent."""
    from dataclasses import replace

    from replication.analysis.confirmatory import bonferroni

    plan = load_preregistration(sequential_plan())
    assert bonferroni([0.01, 0.3, 0.6]) == pytest.approx([0.03, 0.9, 1.0])
    rng = np.random.default_rng(5)
    rows = []
    for arm, algorithm, shift in (
        ("comparison", "td3", 0.0),
        ("comparison", "atrtd3", 0.2),
        ("positive_control", "td3", -0.2),
    ):
        for i, group in enumerate(range(437, 465)):
            base = {name: 0.5 + 0.1 * np.sin(i) for name in ("late_success", "early_success", "greedy_success")}
            rows.append({"arm": arm, "algorithm": algorithm, "group": group, "collapsed": float(i % 7 == 0),
                         **{k: v + shift + rng.normal(0, 0.02) for k, v in base.items()}})  # fmt: skip
    values = pd.DataFrame(rows).set_index(["arm", "algorithm", "group"]).sort_index()
    plan = replace(plan, secondary_endpoints=tuple(e for e in plan.secondary_endpoints if e.name in values))
    table = confirmatory_tests(plan, values, streams=0)
    primary = table[table["family"] == "primary"]
    assert list(primary["p_adjusted"]) == pytest.approx(bonferroni(primary["p"].tolist()))
    assert not table["x"].str.startswith("negative_control").any()
