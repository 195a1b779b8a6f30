"""The base pilot's rules (issue 42), declared before its runs: acceptance, horizon, endpoints."""

import numpy as np
import pandas as pd
import pytest

from replication.analysis.base_pilot import (
    base_pilot_endpoints,
    base_verdict,
    endpoint_spread,
    levelling_horizon,
    window_medians,
)
from replication.experiments.readings import BASE_PILOT_SEEDS, HELD_OUT_SEEDS, PILOT_SEEDS
from replication.experiments.seeds import SEED_BLOCKS


def _logs(successes: dict[int, np.ndarray]) -> tuple[pd.DataFrame, pd.DataFrame]:
    logs = pd.concat(
        pd.DataFrame(
            {
                "group": g,
                "episode": np.arange(1, len(s) + 1),
                "success": s,
                "average_score": s - 0.5,
                "final_distance": 0.01 * (1 - s) + 0.001 * (np.arange(len(s)) % 2),  # alternating 0, 1 mm
            }
        )
        for g, s in successes.items()
    )
    evaluations = pd.concat(
        pd.DataFrame({"group": g, "episodes": np.arange(50, len(s) + 1, 50), "success": s[49::50]})
        for g, s in successes.items()
    )
    return logs, evaluations


def test_the_seeds_are_sixteen_of_the_pilots_block_and_none_a_held_out_or_calibration_seed():
    assert len(BASE_PILOT_SEEDS) == len(set(BASE_PILOT_SEEDS)) == 16
    assert set(PILOT_SEEDS) < set(BASE_PILOT_SEEDS) <= set(SEED_BLOCKS["pilot"])
    assert not set(BASE_PILOT_SEEDS) & set(HELD_OUT_SEEDS) and not set(BASE_PILOT_SEEDS) & set(range(131, 139))


def test_each_seeds_endpoints_follow_their_definitions():
    rise = np.r_[np.zeros(1000), np.ones(4000)]  # learns at episode 1,000 and keeps it
    fall = np.r_[np.ones(3000), np.zeros(2000)]  # learns at once, then collapses
    logs, evaluations = _logs({1: rise, 2: fall})
    table = base_pilot_endpoints(logs, evaluations)
    assert table.loc[1, "late_success"] == 1.0 and table.loc[2, "late_success"] == 0.0
    assert table.loc[1, "episodes_to_50"] == 1050  # the first 100-episode window with 50 successes ends there
    assert table.loc[2, "episodes_to_50"] == 100 and table.loc[2, "log_episodes_to_50"] == pytest.approx(np.log(100))
    assert table.loc[1, "early_success"] == pytest.approx(1500 / 2500) and table.loc[2, "early_success"] == 1.0
    assert list(table["collapsed"]) == [False, True] and list(table["learned"]) == [True, False]
    assert table.loc[1, "greedy_success"] == 1.0
    # the late window (last 500 episodes): seed 1 all reached (score 0.5, distance 0), seed 2 none
    assert table.loc[1, "late_score"] == 0.5 and table.loc[2, "late_score"] == -0.5
    assert table.loc[2, "late_final_distance"] == pytest.approx(0.0105)
    assert table["late_distance_variance"].to_numpy() == pytest.approx([0.0005**2] * 2)  # ±0.5 mm about the mean
    spread = endpoint_spread(table)
    assert spread["late_success"] == pytest.approx(np.std([1.0, 0.0], ddof=1))


def test_the_window_medians_and_the_horizon_where_they_level_off():
    shares = np.repeat([0.1, 0.3, 0.5, 0.6, 0.7, 0.75, 0.76, 0.77, 0.775, 0.78], 500)
    rng = np.random.default_rng(0)
    successes = {g: (rng.uniform(size=5000) < shares).astype(float) for g in range(3)}
    medians = window_medians(_logs(successes)[0])
    assert list(medians.index) == list(range(500, 5001, 500))
    assert medians[5000] == pytest.approx(0.78, abs=0.05)
    exact = pd.Series([0.1, 0.3, 0.5, 0.6, 0.7, 0.75, 0.76, 0.77, 0.775, 0.78], index=range(500, 5001, 500))
    assert levelling_horizon(exact) == (4500, True)  # 4,000: 0.77 − 0.75 = 0.02, not less; 4,500: 0.775 − 0.76
    assert levelling_horizon(exact, rise=0.001) == (5000, False)  # still rising at the longest horizon


def test_a_base_is_accepted_with_at_most_one_collapse_and_a_median_greedy_share_of_0_8():
    seeds = list(range(16))
    good = pd.DataFrame({"collapsed": [False] * 15 + [True], "learned": True, "greedy_success": 0.85}, index=seeds)
    assert base_verdict(good, seeds).accepted
    two = good.assign(collapsed=[False] * 14 + [True, True])
    assert not base_verdict(two, seeds).accepted
    assert base_verdict(two, seeds).failed_on == ("2 of 16 seeds collapsed (at most 1)",)
    low = good.assign(greedy_success=0.79)
    assert base_verdict(low, seeds).failed_on == ("median greedy late success 0.79 (at least 0.8)",)
    with pytest.raises(ValueError, match=r"not complete: seeds \[15\] missing of 16"):
        base_verdict(good.iloc[:15], seeds)


def test_a_candidate_is_read_only_whole_and_the_first_accepted_in_the_declared_order_is_the_base(tmp_path):
    import json

    from replication.analysis.base_pilot import CANDIDATES, BaseVerdict, accepted_base, complete_candidates
    from replication.experiments.readings import BASES, reading_specs

    assert CANDIDATES == ("td3_256", "td3_256_scaled", "td3_128")  # the order issue 42 declares
    for setting, seeds in (("td3_128", BASE_PILOT_SEEDS), ("td3_256", BASE_PILOT_SEEDS[:-1])):
        for spec in reading_specs(BASES, [setting], list(seeds), tmp_path, "base"):
            spec.path(".manifest.json").parent.mkdir(parents=True, exist_ok=True)
            spec.path(".manifest.json").write_text(json.dumps({"status": "complete"}))
    assert complete_candidates(tmp_path) == ["td3_128"]  # td3_256 lacks its last seed
    good, bad = BaseVerdict(16, 1, 10, 0.8), BaseVerdict(16, 2, 10, 0.9)
    assert accepted_base({"td3_128": good, "td3_256": bad}) == "td3_128"
    assert accepted_base({"td3_128": good, "td3_256_scaled": good}) == "td3_256_scaled"  # tried before td3_128
    assert accepted_base({"td3_256": bad}) is None
