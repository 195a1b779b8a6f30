"""The confirmatory statistics pinned where mutation testing found them loose (docs/mutation.md):
every column of the tests table recomputed from scipy on the same pairs, the defaults the plans
state (10,000 resamples, seed 0, 2,000 simulations, 20 other streams), and each decision's boundary
on the side its rule says."""

import inspect
import json
import os
import subprocess
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from replication.analysis.confirmatory import (
    STABILITY_STREAMS,
    Equivalence,
    benjamini_hochberg,
    confirmatory_tests,
    control_outcomes,
    endpoint_label,
    endpoint_value,
    equivalence,
    first_committed,
    greedy_value,
    holm,
    holm_rejections,
    load_confirmatory_runs,
    paired_by_position,
    paired_differences,
    paired_interval,
    paired_test,
    per_seed_endpoints,
    power,
    power_erratum,
    primaries_power,
    seeds_for_power,
    seeds_for_primaries_power,
    verdict_words,
)
from replication.experiments.preregistration import ENDPOINTS, confirmatory_specs, load_preregistration
from replication.experiments.runs import LOG_COLUMNS

DATA = Path(__file__).resolve().parents[2] / "data"
FIRST = DATA / "confirmatory" / "preregistration.yaml"
SECOND = DATA / "confirmatory_second" / "preregistration.yaml"

LATE = np.array([-27, 45, 37, 3, 63, 1, -18, 6, 37, -13, 59, -12, 34, 24])
"""ATRTD3 − TD3 in late-window Case-1 episodes (of 500) on 14 seeds: a one-sided signed-rank p of
0.032 with the tie of the two 37s, two-sided 0.064; so "better" can come from the one-sided test alone.
(With ties, scipy's default method is the normal approximation above 13 seeds: fast and exact to repeat.)"""


SPEED = np.array([382, -179, -365, -705, -498, -350, 298, -494, 468, -621, -393, 87, -346, -582])
"""ATRTD3 − TD3 in episodes to a rolling 50% share: two-sided p 0.042, between the late share's 0.064 and
half of it, where Holm (0.084, 0.084) and Benjamini–Hochberg (0.064, 0.064) part; one-sided 0.021."""


def _second_values(plan) -> pd.DataFrame:
    """Per-seed values of every arm of ``plan`` on every endpoint, as counts would give them: shares of
    500 training or 100 evaluation episodes, integer times, collapses 0 or 1."""
    rng = np.random.default_rng(0)
    n = len(plan.seeds)
    td3 = {
        "late_success": rng.integers(150, 350, n),
        "restricted_episodes_to_50": rng.integers(1500, 3500, n),
        "greedy_success": rng.integers(30, 80, n),
        "collapsed": np.r_[np.ones(7), np.zeros(n - 7)],
    }
    arms = {
        ("comparison", "td3"): td3,
        ("comparison", "atrtd3"): {
            "late_success": td3["late_success"] + LATE,
            "restricted_episodes_to_50": td3["restricted_episodes_to_50"] + SPEED,
            "greedy_success": td3["greedy_success"] + np.array([5, 12, 8, -1, 10, 7, 15, 4, 9, -6, 6, 11, 3, -2]),
            "collapsed": np.zeros(n),  # 7 fewer: p 0.0082, between the greedy share's (0.0069) and twice it
        },
        ("positive_control", "td3"): {
            "late_success": td3["late_success"] - rng.integers(20, 120, n),
            "restricted_episodes_to_50": td3["restricted_episodes_to_50"] + rng.integers(200, 900, n),
        },
        ("negative_control", "td3"): {  # the late share as TD3's, seed by seed: every difference 0
            "late_success": td3["late_success"],
            "restricted_episodes_to_50": td3["restricted_episodes_to_50"] + rng.integers(-300, 300, n),
        },
    }
    scale = {"late_success": 500, "greedy_success": 100}
    rows = []
    for (arm, algorithm), columns in arms.items():
        first = plan.seeds[0] + (plan.controls[arm].seed_offset if arm in plan.controls else 0)
        for i in range(n):
            row = {"arm": arm, "algorithm": algorithm, "group": first + i}
            rows.append(row | {k: v[i] / scale.get(k, 1) for k, v in columns.items()})
    return pd.DataFrame(rows).set_index(["arm", "algorithm", "group"]).sort_index()


def _plan():
    """The second plan on 14 seeds, its intervals on 300 resamples (a check, not a study)."""
    return replace(load_preregistration(SECOND), seeds=tuple(range(353, 367)), resamples=300)


def _interval(d: np.ndarray, n_resamples: int, seed: int) -> tuple[float, float]:
    if np.all(d == d[0]):
        return float(d[0]), float(d[0])
    ci = stats.bootstrap((d,), np.mean, n_resamples=n_resamples, method="BCa", random_state=seed).confidence_interval
    return float(ci.low), float(ci.high)


def _tost(d: np.ndarray, margin: float) -> float:
    if np.all(d == d[0]):
        return 0.0 if -margin < d[0] < margin else 1.0
    lower = stats.ttest_1samp(d, -margin, alternative="greater").pvalue
    return float(max(lower, stats.ttest_1samp(d, margin, alternative="less").pvalue))


def _signed_rank(d: np.ndarray, alternative: str = "two-sided") -> float:
    d = np.round(d, 9)
    return 1.0 if not d.any() else float(stats.wilcoxon(d, alternative=alternative).pvalue)


def test_every_column_of_the_tests_table_is_scipys_on_the_same_pairs():
    plan, streams = _plan(), 2
    values = _second_values(plan)
    table = confirmatory_tests(plan, values, streams=streams)
    assert list(table.columns) == [
        "family", "endpoint", "x", "y", "seeds", "mean_difference", "low", "high", "interval_end_shift",
        "streams_agreeing", "p", "p_superiority", "tost_p", "margin", "p_x_better", "iqm_x", "iqm_y",
        "p_adjusted", "p_superiority_adjusted", "verdict",
    ]  # fmt: skip
    endpoints = {e.name: e for e in (*plan.endpoints, *plan.secondary_endpoints)}
    for row in table.itertuples():
        x, y = (values[row.endpoint].loc[tuple(side.split("/"))].sort_index().to_numpy() for side in (row.x, row.y))
        d = x - y
        low, high = _interval(d, plan.resamples, 0)
        others = [_interval(d, plan.resamples, s) for s in range(1, streams + 1)]
        endpoint = endpoints[row.endpoint]
        better = (x[:, None] > y[None, :]) if endpoint.higher_is_better else (x[:, None] < y[None, :])
        assert row.seeds == 14 and row.mean_difference == pytest.approx(d.mean(), abs=1e-15)
        assert (row.low, row.high) == (low, high)
        shift = max(max(abs(lo - low), abs(hi - high)) for lo, hi in others)
        assert row.interval_end_shift == shift
        assert row.streams_agreeing == np.mean([(lo <= 0 <= hi) == (low <= 0 <= high) for lo, hi in others])
        assert row.p == _signed_rank(d) and row.tost_p == _tost(d, endpoint.margin) and row.margin == endpoint.margin
        assert row.p_x_better == (better + 0.5 * (x[:, None] == y[None, :])).mean()
        assert (row.iqm_x, row.iqm_y) == (stats.trim_mean(x, 0.25), stats.trim_mean(y, 0.25))
        if row.family == "primary":
            assert row.p_superiority == _signed_rank(d, "greater" if endpoint.higher_is_better else "less")
        else:
            assert np.isnan(row.p_superiority) and np.isnan(row.p_superiority_adjusted)
    by = table.set_index(["family", "endpoint"])
    primary, secondary = by.loc["primary"], by.loc["secondary"]
    small, large = sorted(primary["p"])
    assert small < large < 2 * small  # where Holm (2 small, 2 small) and BH (large, large) part
    for column, adjusted in (("p", "p_adjusted"), ("p_superiority", "p_superiority_adjusted")):  # Holm, by hand
        small, large = sorted(primary[column])
        holm_by_hand = {small: min(1.0, 2 * small), large: min(1.0, max(2 * small, large))}
        assert primary[adjusted].tolist() == [holm_by_hand[v] for v in primary[column]]
    small, large = sorted(secondary["p"])  # Benjamini–Hochberg over the two secondaries, by hand
    assert small < large < 2 * small  # where BH (large, large) and Holm (2 small, 2 small) part
    assert secondary["p_adjusted"].tolist() == pytest.approx([large, large], abs=1e-15)
    controls = table[~table["family"].isin(["primary", "secondary"])]
    assert (controls["p_adjusted"] == controls["p"]).all() and len(controls) == 4  # a control is not corrected
    assert table["p_superiority_adjusted"].dtype == np.float64
    late = by.loc[("primary", "late_success")]
    assert late["p_superiority_adjusted"] < 0.05 <= late["p_adjusted"]  # "better" from the one-sided test alone
    assert late["tost_p"] < 0.05  # without it, TOST would say "equivalent"
    assert by["verdict"].to_dict() == {
        ("primary", "restricted_episodes_to_50"): "better",
        ("primary", "late_success"): "better",
        ("secondary", "greedy_success"): "better",
        ("secondary", "collapsed"): "better",
        ("positive_control", "restricted_episodes_to_50"): "worse",
        ("positive_control", "late_success"): "worse",
        ("negative_control", "restricted_episodes_to_50"): "equivalent within ±750",
        ("negative_control", "late_success"): "equivalent within ±0.15",
    }  # fmt: skip
    same = by.loc[("negative_control", "late_success")]  # every difference 0: its interval is the point 0
    assert (same["low"], same["high"], same["p"], same["streams_agreeing"]) == (0.0, 0.0, 1.0, 1.0)
    x, y = paired_by_position(values["late_success"], ("comparison", "atrtd3"), ("comparison", "td3"))
    assert paired_test(x, y) != paired_test(x, y, ties="rounded")  # the plan's tie method is what the table used


def test_without_other_streams_the_interval_moves_by_nothing_and_no_stream_agrees_or_not():
    plan = _plan()
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no mean of an empty list of streams
        table = confirmatory_tests(plan, _second_values(plan), streams=0)
    assert (table["interval_end_shift"] == 0.0).all() and table["streams_agreeing"].isna().all()
    for path in (FIRST, SECOND):  # the default is the plans' decision
        stability = load_preregistration(path).decisions["stability"]
        assert f"recomputed over {STABILITY_STREAMS} other bootstrap streams" in stability
    assert inspect.signature(confirmatory_tests).parameters["streams"].default == STABILITY_STREAMS


def test_the_paired_interval_is_scipys_bca_bootstrap_at_its_stated_defaults():
    rng = np.random.default_rng(2)
    x, y = rng.normal(0.5, 0.2, 15), rng.normal(0.4, 0.2, 15)
    default = stats.bootstrap((x - y,), np.mean, n_resamples=10_000, method="BCa", random_state=0).confidence_interval
    assert paired_interval(x, y) == ((x - y).mean(), default.low, default.high)
    narrow = stats.bootstrap(
        (x - y,), np.mean, confidence_level=0.9, n_resamples=500, method="BCa", random_state=3
    ).confidence_interval
    assert paired_interval(x, y, confidence=0.9, n_resamples=500, seed=3)[1:] == (narrow.low, narrow.high)


def test_tost_without_spread_is_decided_by_the_value_itself_strictly_inside_the_margin():
    three = np.zeros(3)
    assert equivalence(three + 0.05, three, 0.1) == Equivalence(0.1, 0.0, 0.0)
    assert equivalence(three - 0.05, three, 0.1) == Equivalence(0.1, 0.0, 0.0)
    for outside in (0.1, -0.1, 0.2):  # at the margin is not inside it
        assert equivalence(three + outside, three, 0.1) == Equivalence(0.1, 1.0, 1.0)
    d = np.array([0.02, -0.01, 0.05, 0.0, 0.03])
    got = equivalence(d, np.zeros(5), 0.1)
    assert got.margin == 0.1
    assert got.p_lower == stats.ttest_1samp(d, -0.1, alternative="greater").pvalue
    assert got.p_upper == stats.ttest_1samp(d, 0.1, alternative="less").pvalue
    assert not Equivalence(0.1, 0.05, 0.01).equivalent(0.05) and Equivalence(0.1, 0.0499, 0.01).equivalent(0.05)


def _hand_power(d, effect, n_seeds, n_simulations, seed, method, alpha=0.05):
    draws = (d - d.mean() + effect)[np.random.default_rng(seed).integers(0, len(d), size=(n_simulations, n_seeds))]
    with np.errstate(invalid="ignore", divide="ignore"):
        p = stats.wilcoxon(draws, axis=1, method=method).pvalue
    return float(np.mean(np.nan_to_num(p, nan=1.0) < alpha))


def test_power_is_the_share_of_rejecting_studies_at_its_stated_defaults_and_methods():
    d = np.random.default_rng(7).normal(0.0, 0.3, 26)
    assert power(d, 0.15, 20) == _hand_power(d, 0.15, 20, 2000, 0, "exact")  # 2,000 studies, seed 0
    assert power(d.astype(np.float32), 0.15, 20) == power(d, 0.15, 20)  # float64 whatever the input
    edge = np.array([1.0, 1.0, 1.0, 1.0 + 2**-23], dtype=np.float32)  # its mean, 1 + 2⁻²⁵, is no float32
    assert power(edge, 0.0, 3, 0.3, 100) == _hand_power(edge.astype(np.float64), 0.0, 3, 100, 0, "exact", 0.3) > 0.3
    for n, method in ((50, "exact"), (51, "asymptotic")):  # at α 0.001, where the two methods part
        assert power(d, 0.1, n, 0.001, 300) == _hand_power(d, 0.1, n, 300, 0, method, 0.001)
        assert _hand_power(d, 0.1, n, 300, 0, "exact", 0.001) != _hand_power(d, 0.1, n, 300, 0, "asymptotic", 0.001)
    assert power(d[:2], 0.15, 2, n_simulations=50) == 0.0  # two seeds and two differences are a study
    for bad in (np.ones((2, 13)), np.array([0.1, np.nan, 0.2]), np.array([0.3])):
        with pytest.raises(ValueError, match="at least 2 finite"):
            power(bad, 0.15, 10)
    with pytest.raises(ValueError, match="at least 2 seeds"):
        power(d, 0.15, 1)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a study of zeros has no p-value (0/0): not a rejection, and no warning
        assert power(np.ones(5), 0.0, 51, n_simulations=20) == 0.0  # the normal approximation's 0/0
        assert power(np.array([0.0, 0.0, 0.0, 4.0]), 1.0, 3, n_simulations=200) == 0.0  # the exact one's p = 1


def test_the_seed_count_search_passes_its_defaults_and_reaches_a_target_met_exactly():
    d = np.random.default_rng(8).normal(0.0, 0.3, 26)
    assert seeds_for_power(d, 0.15, candidates=(10,), target=1.0) == (None, {10: power(d, 0.15, 10)})
    assert seeds_for_power(d, 0.15, candidates=(10,), target=1.0, seed=3)[1] == {10: power(d, 0.15, 10, seed=3)}
    exactly = power(d, 0.15, 20, n_simulations=400)
    assert seeds_for_power(d, 0.15, exactly, candidates=(20, 30), n_simulations=400) == (20, {20: exactly})


def test_the_power_erratum_labels_its_rows_and_uses_the_plans_seed_and_float64():
    plan = load_preregistration(FIRST)
    seeded = replace(plan, power={**plan.power, "seed": 5})
    rng = np.random.default_rng(3)
    basis, own = rng.normal(0.0, 0.25, 20).astype(np.float32), rng.normal(0.0, 0.5, 26)
    erratum = power_erratum(seeded, basis, own, n_simulations=300)
    assert list(erratum.columns) == ["basis", "sd", "simulations", "seeds", "effect", "power", "mc_error"]
    assert erratum["basis"].tolist() == [
        "stated in the plan (its basis)",
        "its basis",
        "the study's own per-seed differences",
    ]
    assert erratum["power"].iloc[1] == power(basis, 0.15, 26, 0.05, 300, 5)  # the plan's seed, not 0
    assert erratum["sd"].iloc[0] == np.std(basis.astype(np.float64), ddof=1)
    assert erratum["effect"].tolist() == [0.15] * 3


def test_pairs_by_position_are_float64_whatever_the_values():
    values = pd.Series(
        [1, 2, 3, 4], index=pd.MultiIndex.from_tuples([("a", 1), ("a", 2), ("b", 7), ("b", 8)], names=["arm", "group"])
    )
    x, y = paired_by_position(values, ("a",), ("b",))
    assert x.dtype == y.dtype == np.float64 and (x.tolist(), y.tolist()) == ([1.0, 2.0], [3.0, 4.0])


def test_each_decision_boundary_lies_on_the_side_its_rule_says():
    late, speed = load_preregistration(SECOND).endpoints[1], load_preregistration(SECOND).endpoints[0]
    alpha = 0.05
    assert verdict_words(late, 0.1, alpha, 0.5, alpha) == "inconclusive"  # p = α does not reject
    assert verdict_words(late, 0.1, 0.5, alpha, alpha) == "inconclusive"  # nor does TOST's p = α
    assert verdict_words(late, 0.1, 0.5, 0.5, alpha, superiority_p=alpha) == "inconclusive"
    assert verdict_words(late, -0.1, alpha, 0.5, alpha, superiority_p=0.9) == "inconclusive"
    for endpoint in (late, speed):  # a mean of exactly 0 points neither way, whatever the test says
        assert verdict_words(endpoint, 0.0, 0.01, 0.5, alpha) == "inconclusive"
        assert verdict_words(endpoint, 0.0, 0.01, 0.5, alpha, superiority_p=0.9) == "inconclusive"
        assert verdict_words(endpoint, 0.0, 0.01, 0.01, alpha) == f"equivalent within ±{endpoint.margin:g}"
    plan = load_preregistration(SECOND)
    rows = [
        {"family": arm, "endpoint": e.name, "p_adjusted": alpha, "mean_difference": 1.0 if e.higher_is_better else -1.0}
        for arm in ("positive_control", "negative_control")
        for e in plan.endpoints
    ]
    rows = [r | {"mean_difference": -r["mean_difference"]} if r["family"] == "positive_control" else r for r in rows]
    # p = α: the positive control, pointing the worse way on both, is not detected; the negative passes
    assert control_outcomes(plan, pd.DataFrame(rows)) == {"positive_control": False, "negative_control": True}


def test_every_endpoint_has_a_label_of_its_own_and_the_greedy_ones_window_follows_its_fraction():
    labels = {name: endpoint_label(name) for name in ENDPOINTS}
    assert len(set(labels.values())) == len(labels)
    assert labels["greedy_success"] == "late greedy-evaluation Case-1 share (held-out targets, no noise)"
    evaluation = pd.DataFrame({"episodes": [3900, 4000, 4500, 5000], "success": [0.0, 0.2, 0.4, 0.6]})
    assert greedy_value(evaluation, 5000) == pytest.approx(0.5)  # from 4,500: the last tenth
    assert greedy_value(evaluation, 5000, fraction=0.2) == pytest.approx(0.4)  # from 4,000


def test_paired_values_need_two_seeds_and_finite_values_and_holm_and_bh_compute_in_float64():
    with pytest.raises(ValueError, match="at least 2 seeds"):
        paired_test([1.0], [0.0])
    with pytest.raises(ValueError, match=r"^paired values must be finite \(a censored time"):
        paired_test([1.0, np.inf], [0.0, 0.0])
    p = np.array([0.013, 0.021, 0.033, 0.0071], dtype=np.float32)
    wide = p.astype(np.float64).tolist()  # the same values, as float64
    assert holm(p) == holm(wide) and benjamini_hochberg(p) == benjamini_hochberg(wide)


def test_power_counts_a_p_value_equal_to_alpha_as_no_rejection():
    d = np.array([0.2, 0.3, 0.25, 0.35, 0.4, 0.3])
    # five seeds all positive: the exact two-sided p is 2/32 = 0.0625, the smallest there is
    assert power(d, 0.3, 5, alpha=0.0625, n_simulations=200) == 0.0
    assert power(d, 0.3, 5, alpha=0.0626, n_simulations=200) == 1.0


def test_the_primaries_power_runs_its_stated_defaults_in_float64_and_checks_its_inputs():
    rng = np.random.default_rng(9)
    late = rng.normal(0.0, 0.3, 26)
    differences = {"late": late, "speed": -2000 * late + rng.normal(0, 500, 26)}
    effects = {"late": 0.4, "speed": -1200.0}
    stated = primaries_power(differences, effects, 10, 0.05, 20_000, 0)
    assert primaries_power(differences, effects, 10) == stated  # 20,000 studies, seed 0, as the plan says
    wide = {k: v.astype(np.float32) for k, v in differences.items()}
    assert primaries_power(wide, effects, 10, n_simulations=500) == primaries_power(
        {k: v.astype(np.float64) for k, v in wide.items()}, effects, 10, n_simulations=500
    )
    assert set(primaries_power({"late": late[:2], "speed": late[:2]}, effects, 2, n_simulations=20).values()) == {0.0}
    edge = np.array([1.0, 1.0, 1.0, 1.0 + 2**-23], dtype=np.float32)  # in float32 its mean would be 1.0
    one = primaries_power({"late": edge}, {"late": 1e-30}, 3, 0.2, 100)
    assert (
        one
        == primaries_power({"late": edge.astype(np.float64)}, {"late": 1e-30}, 3, 0.2, 100)
        == {"late": 0.01, "all": 0.01}
    )
    bad = [
        {"late": late, "speed": late[:20]},
        {"late": np.r_[late[:2], np.nan], "speed": late[:3]},
        {"late": late[:1], "speed": late[:1]},
        {"late": np.ones((2, 13)), "speed": late},
    ]
    for each in bad:
        with pytest.raises(ValueError, match="same ≥ 2 finite"):
            primaries_power(each, effects, 10)
    with pytest.raises(ValueError, match="at least 2 seeds"):
        primaries_power(differences, effects, 1)
    assert stated["late"] >= 0.8 and stated["speed"] >= 0.8  # so that the default target of 0.8 stops at 10
    assert seeds_for_primaries_power(differences, effects, candidates=(10,)) == (10, {10: stated})
    assert seeds_for_primaries_power(differences, effects, candidates=(10,), seed=2) == seeds_for_primaries_power(
        differences, effects, 0.8, 0.05, (10,), 20_000, 2
    )
    for n, method, other in ((50, "exact", "asymptotic"), (51, "asymptotic", "exact")):  # at α 0.001 they part
        draws = (late - late.mean() + 0.1)[np.random.default_rng(0).integers(0, 26, size=(300, n))]
        share = {
            m: np.mean(stats.wilcoxon(draws, alternative="greater", axis=1, method=m).pvalue < 0.001)
            for m in (method, other)
        }
        assert primaries_power({"late": late}, {"late": 0.1}, n, 0.001, 300)["late"] == share[method] != share[other]
    zeros = {"late": np.array([0.0, 0.0, 0.0, 0.0, 4.0]), "speed": np.array([0.0, 0.0, 0.0, 0.0, -4.0])}
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # rounded ties: scipy's default method, whose study of zeros is 0/0
        tied = primaries_power(zeros, {"late": 0.8, "speed": -0.8}, 14, 0.05, 400, 0, "rounded")
    rows = zeros["late"][np.random.default_rng(0).integers(0, 5, size=(400, 14))]
    assert not rows.any(axis=1).all()  # some simulated studies are all zeros: none of them rejects
    # the two endpoints mirror each other: equal p-values, so Holm rejects both where p < α / 2
    hand = np.mean([row.any() and stats.wilcoxon(row, alternative="greater").pvalue < 0.025 for row in rows])
    assert tied == {"late": hand, "speed": hand, "all": hand}
    exactly = min(stated["late"], stated["speed"])  # a target met exactly is reached
    assert seeds_for_primaries_power(differences, effects, exactly, candidates=(10,))[0] == 10
    assert seeds_for_primaries_power(differences, effects, 0.8, 1.0, (10,), 200)[1][10]["all"] == 1.0  # α 1 rejects all


def _git(repo: Path, *args: str, date: str = "2026-01-01T10:00:00+00:00") -> None:
    who = {"GIT_AUTHOR_NAME": "a", "GIT_AUTHOR_EMAIL": "a@a", "GIT_COMMITTER_NAME": "a", "GIT_COMMITTER_EMAIL": "a@a"}
    env = {**os.environ, **who, "GIT_AUTHOR_DATE": date, "GIT_COMMITTER_DATE": date}
    subprocess.run(["git", "-c", "commit.gpgsign=false", *args], cwd=repo, env=env, check=True, capture_output=True)


@pytest.fixture
def registered(tmp_path) -> Path:
    """The first plan in a repository of its own: added on 1 January, removed on 1 February, added
    on 1 March, removed on 1 April, added on 1 May and changed on 1 June; first committed, then, on
    1 January."""
    repo = tmp_path / "repo"
    repo.mkdir()
    _git(repo, "init", "-q")
    plan = repo / "preregistration.yaml"
    for date, step in (("01", "add"), ("02", "rm"), ("03", "add"), ("04", "rm"), ("05", "add"), ("06", "change")):
        if step == "rm":
            _git(repo, "rm", "-q", plan.name)
        else:
            plan.write_text(FIRST.read_text() + ("# changed\n" if step == "change" else ""))
            _git(repo, "add", plan.name)
        _git(repo, "commit", "-qm", step, date=f"2026-{date}-01T10:00:00+00:00")
    return plan


def test_a_plan_was_registered_when_git_first_added_it(registered, tmp_path):
    assert first_committed(registered) == "2026-01-01T10:00:00+00:00"
    (tmp_path / "plain").mkdir()
    assert first_committed(tmp_path / "plain" / "preregistration.yaml") is None  # no repository
    assert first_committed(tmp_path / "missing" / "preregistration.yaml") is None  # no folder


def test_the_runs_loader_reads_the_complete_runs_under_its_root_and_names_every_deviation(registered, tmp_path):
    plan, root = load_preregistration(registered), tmp_path / "runs"
    specs = confirmatory_specs(replace(plan, runs_dir=root))
    clean = {"status": "complete", "git_dirty": False, "sessions": [{"git_dirty": False}]}
    manifests = {  # by spec; spec 1 has none, and the runs after it and after the partial one still count
        0: clean | {"git_dirty": True, "started": "2026-02-01T00:00:00+00:00"},
        2: clean | {"status": "partial", "started": "2025-01-01T00:00:00+00:00", "git_dirty": True},
        3: clean | {"sessions": [{"git_dirty": False}, {"git_dirty": True}], "started": "2026-02-01T00:00:00+00:00"},
        4: clean | {"started": "2026-01-01T10:00:00+00:00"},  # the moment it was registered: not before it
        5: {"status": "complete", "started": "2025-12-31T23:59:59+00:00"},  # a manifest without sessions
    }
    for i, spec in enumerate(specs[:6]):
        spec.directory.mkdir(parents=True, exist_ok=True)
        pd.DataFrame({c: [1, 2] for c in LOG_COLUMNS}).assign(success=[False, i % 2 == 0]).to_csv(
            spec.path(".csv"), index=False
        )
        if i in (3, 4):
            pd.DataFrame({"episodes": [4500, 5000], "success": [0.5, 0.25 * i]}).to_csv(
                spec.path(".eval.csv"), index=False
            )
        if i in manifests:
            spec.path(".manifest.json").write_text(json.dumps(manifests[i]))
    runs = load_confirmatory_runs(plan, registered, root)
    assert (runs.planned, runs.complete, runs.done, runs.waiting) == (156, 4, False, "")
    assert runs.deviations == (
        f"{specs[0].name} was trained from an uncommitted tree (--allow-dirty)",
        f"{specs[3].name} was trained from an uncommitted tree (--allow-dirty)",
        f"{specs[5].name} started (2025-12-31T23:59:59+00:00) before the pre-registration was committed "
        "(2026-01-01T10:00:00+00:00)",
    )
    assert runs.logs.index.equals(pd.RangeIndex(8)) and runs.logs["success"].tolist() == [False, True] + [False] * 2 + [
        False, True, False, False
    ]  # fmt: skip
    keys = [(s.directory.parts[-3], s.algorithm, s.group) for s in (specs[0], specs[3], specs[4], specs[5])]
    assert list(runs.logs[["arm", "algorithm", "group"]].itertuples(index=False, name=None))[::2] == keys
    assert runs.evaluations is not None and runs.evaluations.index.equals(pd.RangeIndex(4))
    assert runs.evaluations["success"].tolist() == [0.5, 0.75, 0.5, 1.0]
    assert list(runs.evaluations[["arm", "algorithm", "group"]].itertuples(index=False, name=None))[::2] == keys[1:3]
    untuned = load_confirmatory_runs(replace(plan, constants="second_round"), registered, root)  # RTD3 has none
    assert untuned.waiting.startswith("no second_round constants for 'rtd3' yet")
    assert (untuned.planned, untuned.complete, untuned.deviations, untuned.evaluations) == (156, 0, (), None)
    assert list(untuned.logs.columns) == ["arm", "algorithm", "group", "success"] and untuned.logs.empty
    empty = load_confirmatory_runs(plan, registered, tmp_path / "none")
    assert (empty.complete, empty.deviations, empty.evaluations) == (0, (), None)
    assert list(empty.logs.columns) == ["arm", "algorithm", "group", "success"] and empty.logs.empty


def test_the_endpoints_read_any_dtype_as_float64_and_the_late_window_follows_its_fraction():
    third = np.r_[np.zeros(4000), np.tile([1.0, 0.0, 0.0], 334)[:1000]].astype(np.float32)
    assert endpoint_value("late_success", third) == 167 / 500  # float64 arithmetic, not float32's
    late = np.r_[np.zeros(4000), np.ones(500), np.zeros(500)]
    assert (endpoint_value("late_success", late), endpoint_value("late_success", late, fraction=0.2)) == (0.0, 0.5)
    with pytest.raises(ValueError, match=r"^greedy_success reads a run's evaluation log"):
        endpoint_value("greedy_success", third)
    logs = pd.DataFrame({"algorithm": ["b", "b", "a", "a"], "group": [2, 1, 2, 1], "success": [1, 0, 1, 1]})
    table = per_seed_endpoints(logs, ["late_success"], ["algorithm", "group"])
    assert table.index.names == ["algorithm", "group"]
    assert table.index.tolist() == [("a", 1), ("a", 2), ("b", 1), ("b", 2)]  # sorted, whatever the logs' order
    with pytest.raises(ValueError, match=r"^greedy_success needs the runs' evaluation logs"):
        per_seed_endpoints(logs, ["greedy_success"], ["algorithm", "group"])
    ints = pd.Series([3, 1, 2, 2], index=pd.MultiIndex.from_tuples([("a", 1), ("a", 2), ("b", 1), ("b", 2)]))
    assert paired_differences(ints, ("a",), ("b",)).dtype == np.float64


def test_holm_rejects_strictly_below_each_step():
    assert holm_rejections([[0.025, 0.05]]).tolist() == [[False, False]]  # 0.025 is not below 0.05 / 2
    assert holm_rejections([[0.0249, 0.05]]).tolist() == [[True, False]]  # nor 0.05 below 0.05 / 1
