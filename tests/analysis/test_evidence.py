"""The study's statistics (issue 11): seeds as the unit, against hand computations and scipy."""

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from replication.analysis.evidence import compare, episodes_to_share, evidence_table, peer_table, seed_table
from replication.analysis.stats import iqm, probability_of_improvement
from replication.publish.study_words import claims_text, peer_text, summary_text


def test_episodes_to_share_reads_the_first_full_rolling_window_at_the_share():
    success = np.r_[np.zeros(100), np.ones(100)]
    assert episodes_to_share(success, 0.5) == 150  # episodes 51…150: 50 successes of 100
    assert episodes_to_share(success, 0.9) == 190
    assert episodes_to_share(success, 1.0) == 200
    assert episodes_to_share(np.ones(99), 0.5) == np.inf  # no full window
    assert episodes_to_share(np.ones(100), 0.5) == 100  # the earliest possible
    assert episodes_to_share(np.r_[np.ones(100), np.zeros(50)] * 0.4, 0.5) == np.inf  # censored
    with pytest.raises(ValueError, match=r"share must be in \(0, 1\], got 0"):
        episodes_to_share(success, 0)


def test_iqm_and_probability_of_improvement_follow_agarwal_et_al():
    assert iqm(np.arange(1, 9)) == pytest.approx(4.5)  # the mean of the middle four of 1…8
    rng = np.random.default_rng(0)
    x, y = rng.integers(0, 5, 17).astype(float), rng.integers(0, 5, 13).astype(float)  # with ties
    u = stats.mannwhitneyu(x, y, alternative="greater").statistic  # U1 counts ties one half
    assert probability_of_improvement(x, y) == pytest.approx(u / (17 * 13))
    assert probability_of_improvement([1.0], [np.inf]) == 0 and probability_of_improvement([np.inf], [np.inf]) == 0.5


def test_compare_pairs_seeds_and_reports_every_form():
    other = np.linspace(1.0, 2.0, 20)
    row = compare(other * 1.5, other, higher_is_better=True, n_resamples=500)
    assert row["percent"] == pytest.approx(50.0) and row["median_percent"] == pytest.approx(50.0)
    assert row["percent_low"] == pytest.approx(50.0) and row["percent_high"] == pytest.approx(50.0)  # paired
    assert row["difference"] == pytest.approx((other * 0.5).mean())
    assert row["difference_low"] < row["difference"] < row["difference_high"]
    expected_poi = probability_of_improvement(other * 1.5, other)
    assert row["poi"] == pytest.approx(expected_poi) and 0.5 < row["poi"] < 1
    assert not row["near_zero"] and row["seeds"] == 20
    lower = compare(other * 0.5, other, higher_is_better=False, n_resamples=500)  # lower is better: 50% better
    assert lower["percent"] == pytest.approx(50.0)
    assert lower["poi"] == pytest.approx(probability_of_improvement(-0.5 * other, -other)) and lower["poi"] > 0.9
    around_zero = compare(np.ones(20), np.linspace(-1, 1, 20), True, n_resamples=500)
    assert around_zero["near_zero"]
    censored = compare(np.r_[np.full(10, 300.0), np.full(10, np.inf)], np.full(20, np.inf), False, n_resamples=200)
    assert censored["censored_other"] == 20 and censored["poi"] == pytest.approx(0.75) and np.isnan(censored["percent"])
    with pytest.raises(ValueError, match="equally long"):
        compare([1.0, 2.0], [1.0], True)


def _log(success, score, rebirths=0):
    n = len(success)
    return pd.DataFrame(
        {
            "episode": np.arange(1, n + 1),
            "success": success,
            "average_score": score,
            "final_distance": np.where(np.asarray(success) == 1, 0.01, 0.1),
            "rebirths": rebirths,
            **{f"omega_{j}": np.full(n, 0.01 * (k + 1)) for k, j in enumerate(("base", "shoulder", "elbow"))},
        }
    )


def test_seed_table_and_the_verdicts_on_a_made_up_study():
    n = 200
    frames = []
    for group in range(1, 7):
        fast = np.r_[np.zeros(20), np.ones(n - 20)]
        slow = np.r_[np.zeros(150), np.ones(n - 150)]
        frames.append(_log(fast, np.full(n, 2.0 + group)).assign(reading="base", algorithm="atrtd3", group=group))
        frames.append(_log(slow, np.full(n, 1.0 + group)).assign(reading="base", algorithm="td3", group=group))
    seeds = seed_table(pd.concat(frames, ignore_index=True))
    atrtd3 = seeds.loc[("base", "atrtd3", 1)]
    assert atrtd3["episodes_to_50"] == 100 and atrtd3["episodes_to_90"] == 110 and atrtd3["late_success"] == 1
    assert seeds.loc[("base", "td3", 1), "episodes_to_50"] == 200 and seeds.loc[("base", "td3", 1), "late_score"] == 2
    assert atrtd3["skill_level"] == pytest.approx(0.06) and atrtd3["joint_stability"] == pytest.approx(0, abs=1e-30)
    assert atrtd3["success_auc"] == pytest.approx(0.9)
    table = evidence_table(seeds, n_resamples=300).set_index(["claim", "versus"])
    assert table.loc[("convergence to 50%", "td3"), "verdict"] == "ATRTD3 better"
    assert table.loc[("learning over the run", "td3"), "verdict"] == "ATRTD3 better"
    assert table.loc[("late success", "td3"), "verdict"] == "no difference shown"  # both at 100%
    score = table.loc[("score_improvement", "td3")]
    assert score["percent"] == pytest.approx(100 * 1 / 4.5)  # seed means 5.5 vs 4.5
    assert score["verdict"] == "not reproduced"  # the whole interval is below 49.89%
    text = summary_text(table.reset_index().assign(reading="base"))
    paper_rows = table["paper (%)"].notna().sum()
    assert f"the paper's percentage claims {paper_rows} times" in text and "by chance alone" in text
    better = (table["verdict"] == "ATRTD3 better").sum()
    assert f"({better} ATRTD3 better," in text and "absence of evidence, not evidence of absence" in text
    one = evidence_table(seeds.loc[(slice(None), slice(None), [1]), :], n_resamples=100)
    assert all(v.endswith("(one seed)") for v in one["verdict"])


def test_claims_text_says_per_claim_where_it_holds_with_the_intervals():
    rows = [
        ("score_improvement", "base", "td3", "not reproduced", 0.40, 0.30, 0.50, 20),
        ("score_improvement", "base", "ddpg", "reproduced", 0.90, 0.80, 0.95, 20),
        ("score_improvement", "strict_stop", "td3", "reproduced", 0.70, 0.60, 0.80, 10),
        ("late success", "base", "td3", "no difference shown", 0.55, 0.45, 0.65, 20),
    ]
    evidence = pd.DataFrame(
        rows, columns=["claim", "reading", "versus", "verdict", "poi", "poi_low", "poi_high", "seeds"]
    )
    score, late = claims_text(evidence).splitlines()
    assert score.startswith("- **score_improvement** (paper: at least 49.89%): 2 reproduced, 1 not reproduced over 3")
    assert "(2 readings × their baselines); reproduced base vs DDPG; strict_stop vs TD3." in score
    assert score.endswith("P(ATRTD3 better than TD3): 0.40 [0.30, 0.50] in base (20 seeds).")
    assert "(ours: late-window Case-1 share): 1 no difference shown over 1" in late and "ATRTD3 better nowhere" in late


def test_bootstrap_of_censored_or_constant_measures_warns_nothing():
    """A warning in a checked notebook cell names the venv's path, which differs between checkouts."""
    import warnings

    from replication.analysis.stats import bootstrap_interval

    censored = np.array([100.0, np.inf, 300.0, np.inf, 250.0, 120.0])
    other = np.array([np.inf, 200.0, np.inf, 400.0, 150.0, 90.0])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        low, high = bootstrap_interval(
            [censored, other], lambda a, b, axis=-1: np.mean(a - b, axis=axis), vectorized=True
        )
        assert np.isnan(low) or low <= high  # a censored difference may have no finite interval
        assert (
            bootstrap_interval(
                [np.array([1.0, 2.0, 3.0, 4.0])],
                lambda a, axis=-1: np.mean(a, axis=axis),
                vectorized=True,
                n_resamples=500,
            )[0]
            < 2.5
        )  # a real interval around the mean
        constant = bootstrap_interval([np.full(6, np.inf)], lambda a, axis=-1: np.mean(a, axis=axis), vectorized=True)
        assert constant == (np.inf, np.inf)


def test_the_peer_table_compares_our_td3_with_sb3s_in_each_reading_the_peer_trained_in():
    n, frames = 200, []
    fast, slow = np.r_[np.zeros(20), np.ones(n - 20)], np.r_[np.zeros(150), np.ones(n - 150)]
    for group in range(1, 7):
        for reading, algorithm, success in [
            ("base", "td3", fast),
            ("no_rewrite", "td3", fast),
            ("base", "sb3_td3", slow),
            ("paper_like", "td3", slow),
            ("paper_like", "sb3_td3", fast),
            ("strict_stop", "td3", fast),  # no peer run in this reading: not compared
        ]:
            frames.append(_log(success, np.full(n, 1.0)).assign(reading=reading, algorithm=algorithm, group=group))
    peer = peer_table(seed_table(pd.concat(frames, ignore_index=True)), n_resamples=200)
    assert list(dict.fromkeys(zip(peer["reading"], peer["ours"], strict=True))) == [
        ("base", "ours, no rewrite"),
        ("base", "ours, with the rewrite"),
        ("paper_like", "ours, with the rewrite"),
    ]
    speed = peer[peer["measure"] == "episodes to a rolling Case-1 share of 50%"].set_index("reading")["verdict"]
    assert speed.loc["paper_like"] == "our TD3 worse" and (speed.loc["base"] == "our TD3 better").all()
    text = peer_text(peer).splitlines()
    assert len(text) == 3 and text[2].startswith("- paper_like, ours, with the rewrite: better than SB3's TD3 on 0,")
    assert "worse on " in text[2] and "episodes to a rolling Case-1 share of 50%" in text[2]


def test_the_tallies_leave_out_same_runs_comparisons_that_cannot_reject_and_floor_readings():
    from replication.analysis.evidence import comparison_status

    base = {"paper (%)": None, "seeds": 10, "difference": 0.1, "difference_low": -0.1, "difference_high": 0.3}
    rows = [
        {
            **base,
            "reading": "base",
            "versus": "td3",
            "poi": 0.6,
            "poi_low": 0.4,
            "poi_high": 0.8,
            "censored_ours": 0,
            "censored_other": 0,
            "verdict": "no difference shown",
            "measure": "late success",
        },
        {
            **base,
            "reading": "no_plasticity",
            "versus": "rtd3",
            "poi": 0.5,
            "poi_low": 0.5,
            "poi_high": 0.5,
            "difference": 0.0,
            "difference_low": 0.0,
            "difference_high": 0.0,
            "censored_ours": 0,
            "censored_other": 0,
            "verdict": "no difference shown",
            "measure": "late success",
        },
        {
            **base,
            "reading": "paper_like",
            "versus": "rtd3",
            "poi": 0.5,
            "poi_low": 0.5,
            "poi_high": 0.5,
            "censored_ours": 10,
            "censored_other": 10,
            "verdict": "no difference shown",
            "measure": "to 90%",
        },
        {
            **base,
            "reading": "strict_stop",
            "versus": "td3",
            "poi": 0.3,
            "poi_low": 0.1,
            "poi_high": 0.45,
            "censored_ours": 0,
            "censored_other": 0,
            "verdict": "ATRTD3 worse",
            "measure": "late success",
        },
        {
            **base,
            "reading": "paper_like",
            "versus": "rtd3",
            "poi": 0.2,
            "poi_low": 0.1,
            "poi_high": 0.4,
            "censored_ours": 0,
            "censored_other": 0,
            "verdict": "ATRTD3 worse",
            "measure": "joint stability",
        },
    ]
    evidence = pd.DataFrame(rows)
    medians = pd.DataFrame(
        {
            "reading": ["base", "strict_stop", "strict_stop", "paper_like"],
            "algorithm": ["td3", "td3", "atrtd3", "td3"],
            "late_success": [0.7, 0.0, 0.0, 0.2],
        }
    ).set_index(["reading", "algorithm"])
    status = comparison_status(evidence, medians)
    assert status.tolist() == ["counted", "same runs", "cannot reject", "floor", "counted"]
    text = summary_text(evidence, medians)
    assert (
        "our measures of speed and precision 2 times (0 ATRTD3 better, 1 ATRTD3 worse, 1 no difference shown)" in text
    )
    assert "1 that compare the same runs" in text and "(no_plasticity vs RTD3)" in text
    assert "1 that have both sides censored" in text and "1 that lie in a floor reading" in text
    assert "joint stability vs RTD3, P(ATRTD3 better) 0.20 [0.10, 0.40]" in text  # the evidence against, stated


def test_the_verdict_grid_writes_one_character_per_baseline_in_order_and_a_dot_where_none():
    from replication.analysis.evidence import verdict_grid

    rows = [
        ("late success", "base", "ddpg", "ATRTD3 better"),
        ("late success", "base", "td3", "no difference shown (one seed)"),
        ("late success", "base", "rtd3", "ATRTD3 worse"),
        ("late success", "frequent_rebirth", "rtd3", "no difference shown"),
        ("score_improvement", "base", "td3", "reproduced"),
        ("score_improvement", "frequent_rebirth", "rtd3", "inconclusive (baseline near 0)"),
    ]
    grid = verdict_grid(pd.DataFrame(rows, columns=["claim", "reading", "versus", "verdict"]))
    assert grid.loc["late success", "base"] == "+=-" and grid.loc["late success", "frequent_rebirth"] == "··="
    assert grid.loc["score_improvement", "base"] == "·R·" and grid.loc["score_improvement", "frequent_rebirth"] == "··0"
    assert list(grid.columns) == ["base", "frequent_rebirth"] and list(grid.index) == [
        "late success",
        "score_improvement",
    ]


def test_the_control_table_compares_the_full_atrtd3_with_each_control_by_seed():
    from replication.analysis.evidence import control_table

    n, frames = 200, []
    good, poor = np.r_[np.zeros(20), np.ones(n - 20)], np.r_[np.zeros(150), np.ones(n - 150) * (np.arange(50) % 2)]
    for group in range(1, 9):
        frames.append(_log(good, np.full(n, 2.0)).assign(reading="base", algorithm="atrtd3", group=group))
        frames.append(_log(poor, np.full(n, 1.0)).assign(reading="no_tetanic", algorithm="atrtd3", group=group))
        frames.append(_log(poor, np.full(n, 1.0)).assign(reading="base", algorithm="td3", group=group))  # not a control
    table = control_table(seed_table(pd.concat(frames, ignore_index=True)), n_resamples=300)
    assert set(table["control"]) == {"no_tetanic"}
    late = table.set_index("measure").loc["late-window Case-1 share"]
    assert late["poi"] == 1.0 and late["verdict"] == "full ATRTD3 better"


def test_the_rolling_share_is_pandas_rolling_sum_over_full_windows_and_both_endpoints_read_it():
    """One rolling Case-1 count (metrics.rolling_successes): convergence speed and the collapse read it."""
    import pandas as pd

    from replication.analysis.evidence import episodes_to_share
    from replication.domain.metrics import collapse, rolling_successes

    rng = np.random.default_rng(4)
    success = rng.uniform(size=300) < np.linspace(0.1, 0.9, 300)
    counts = rolling_successes(success, 20)
    expected = pd.Series(success.astype(int)).rolling(20).sum().dropna().astype(int).to_numpy()
    assert counts.dtype == np.int64 and np.array_equal(counts, expected) and len(counts) == 281
    first = int(np.flatnonzero(expected >= 10)[0])
    assert episodes_to_share(success, 0.5, 20) == first + 20  # the episode that closes the first such window
    c = collapse(success, 20)
    assert (c.best_successes, c.last_successes, c.best_end) == (
        expected.max(),
        expected[-1],
        int(expected.argmax()) + 20,
    )
    assert rolling_successes(success[:5], 20).size == 0 and episodes_to_share(success[:5], 0.5, 20) == float("inf")
    with pytest.raises(ValueError, match="at least one episode, got 0"):
        rolling_successes(success, 0)
