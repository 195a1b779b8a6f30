"""The deciding study's design (issue 42 item 3): margins from the paper's claim and the pilot's
means, the less noisy speed endpoint, looks that can decide, and the size that reaches the power
target both ways."""

import math

import numpy as np
import pandas as pd
import pytest

from replication.analysis import deciding
from replication.analysis.sequential import nominal_alphas


def _pilot(n=16, early_sd=0.05, time_log_sd=0.5, seed=0):
    rng = np.random.default_rng(seed)
    return pd.DataFrame(
        {
            "late_success": np.clip(rng.normal(0.8, 0.1, n), 0, 1),
            "early_success": np.clip(rng.normal(0.4, early_sd, n), 0, 1),
            "episodes_to_50": np.exp(rng.normal(math.log(1400), time_log_sd, n)),
        }
    )


def test_the_margins_are_the_papers_late_claim_and_a_quarter_of_the_early_share_of_td3s_means():
    pilot = _pilot()
    m = deciding.margins(pilot)
    assert m == {
        "late_success": pytest.approx(0.1590 * pilot["late_success"].mean()),
        "early_success": pytest.approx(0.25 * pilot["early_success"].mean()),
    }
    with pytest.raises(ValueError, match="log-time endpoint"):
        deciding.margins(pilot, "restricted_episodes_to_50")


def test_the_secondaries_margins_are_the_papers_claims_of_td3s_means_and_a_fifth_of_the_seeds_for_collapse():
    pilot = pd.DataFrame(
        {
            "greedy_success": [0.8, 0.9],
            "late_final_distance": [0.01, 0.02],
            "late_score": [-0.002, -0.004],  # a negative mean: the margin is of its magnitude
            "late_distance_variance": [1e-5, 3e-5],
        }
    )
    assert deciding.secondary_margins(pilot) == {
        "greedy_success": pytest.approx(0.1590 * 0.85),  # the smaller late-stage claim, as the late share's
        "late_final_distance": pytest.approx(0.1590 * 0.015),
        "late_score": pytest.approx(0.4989 * 0.003),  # Fig. 9: average score +49.89%
        "late_distance_variance": pytest.approx(0.8927 * 2e-5),  # Fig. 9: stability +89.27%
        "collapsed": 0.2,
    }
    assert set(deciding.FIG9_CLAIMS) <= set(deciding.SECONDARY_CLAIMS)


def test_the_speed_endpoint_is_the_candidate_less_noisy_against_a_25_percent_improvement():
    quiet_share = _pilot(early_sd=0.02, time_log_sd=0.6)
    noise = deciding.speed_noise(quiet_share)
    early = quiet_share["early_success"]
    assert noise["early_success"] == pytest.approx(early.std(ddof=1) / (0.25 * early.mean()))
    assert noise["restricted_episodes_to_50"] == pytest.approx(
        np.log(quiet_share["episodes_to_50"]).std(ddof=1) / math.log(4 / 3)
    )
    assert deciding.speed_endpoint(quiet_share) == "early_success"
    assert deciding.speed_endpoint(_pilot(early_sd=0.2, time_log_sd=0.05)) == "restricted_episodes_to_50"


def test_the_looks_are_whole_fractions_and_a_look_too_small_to_reach_its_alpha_is_refused():
    assert deciding.looks_for(28) == (14, 21, 28)
    with pytest.raises(ValueError, match="must increase"):
        deciding.looks_for(2)  # 1, 2, 2
    first = nominal_alphas([0.5, 0.75, 1.0], 0.0125)[0]
    assert 2.0**-10 > first > 2.0**-12  # so 20 seeds (a first look of 10) cannot decide, 24 (12) can
    with pytest.raises(ValueError, match="the look at 10 seeds can never decide"):
        deciding.check_looks(deciding.looks_for(20), 0.0125)
    deciding.check_looks(deciding.looks_for(24), 0.0125)
    assert deciding.looks_for(deciding.CANDIDATE_SEEDS[0]) == (12, 18, 24)


def test_the_design_grows_its_power_with_its_seeds_and_plans_the_smallest_size_that_reaches_the_target():
    pilot = _pilot(n=16)
    table = deciding.design_table(pilot, deciding.margins(pilot), seeds=(24, 40), simulations=1500)
    assert list(table.index) == [24, 40] and table.loc[40, "looks"] == (20, 30, 40)
    for column in ("late_success_superiority", "early_success_equivalence", "all_superiority"):
        assert table.loc[40, column] > table.loc[24, column]
    assert (
        table["all_equivalence"] <= table[["late_success_equivalence", "early_success_equivalence"]].min(axis=1)
    ).all()
    assert (table["expected_seeds_at_margin"] <= 40).all() and (table["expected_seeds_at_none"] >= 12).all()
    # the control, planted at the late share's margin, is detected about as often as that primary's effect
    assert table.loc[40, "control_at_margin"] == pytest.approx(table.loc[40, "late_success_superiority"], abs=0.05)
    assert table.loc[40, "control_at_none"] > table.loc[24, "control_at_none"]
    rows = deciding.power_rows(table, [40])  # as a plan states them
    assert list(rows) == [40] and set(rows[40]) == {"late_success", "early_success", "all", "positive_control"}
    assert rows[40]["all"] == {
        "superiority": table.loc[40, "all_superiority"],
        "equivalence": table.loc[40, "all_equivalence"],
    }
    assert rows[40]["positive_control"]["at_none"] == table.loc[40, "control_at_none"]


def test_the_planned_size_is_the_smallest_where_every_primary_reaches_the_target_both_ways():
    table = pd.DataFrame(
        {
            "late_success_superiority": [0.85, 0.91, 0.95],
            "late_success_equivalence": [0.72, 0.83, 0.90],  # reaches 0.8 at 28
            "early_success_superiority": [0.88, 0.93, 0.96],
            "early_success_equivalence": [0.75, 0.85, 0.92],
            "all_superiority": [0.79, 0.87, 0.92],
            "all_equivalence": [0.58, 0.74, 0.85],  # together: not the criterion
        },
        index=pd.Index([24, 28, 32], name="seeds"),
    )
    assert deciding.planned_seeds(table) == 28
    assert deciding.planned_seeds(table, 0.9) == 32
    with pytest.raises(ValueError, match=r"no seed count of \[24, 28, 32\] reaches power 0.99"):
        deciding.planned_seeds(table, 0.99)
    # the positive control's detection is a criterion too, under both true effects
    controlled = table.assign(control_at_margin=[0.9, 0.78, 0.9], control_at_none=[0.9, 0.9, 0.9])
    assert deciding.planned_seeds(controlled) == 32


def _study(seeds, effect, control_effect, rng, noise=0.05):
    """Per-seed primaries of a sequential study's arms on its first ``seeds`` seeds (437 on): TD3
    drawn, ATRTD3 TD3 plus ``effect``, the positive control TD3 less ``control_effect``."""
    rows = []
    for i in range(seeds):
        late, early = rng.uniform(0.6, 0.9), rng.uniform(0.3, 0.45)
        arms = {
            ("comparison", "td3"): 0.0,
            ("comparison", "atrtd3"): effect,
            ("positive_control", "td3"): -control_effect,
        }
        for (arm, algorithm), shift in arms.items():
            jitter = 0.0 if arm == "comparison" and algorithm == "td3" else rng.normal(0, noise)
            values = {"late_success": late + shift + jitter, "early_success": early + shift / 2 + jitter}
            rows.append({"arm": arm, "algorithm": algorithm, "group": 437 + i, **values})
    return pd.DataFrame(rows).set_index(["arm", "algorithm", "group"]).sort_index()


def test_the_study_is_read_at_its_complete_looks_by_the_plans_thresholds(sequential_plan):
    from replication.analysis.sequential import sequential_decisions
    from replication.experiments.preregistration import load_preregistration

    plan = load_preregistration(sequential_plan())
    rng = np.random.default_rng(0)
    clear = _study(14, 0.3, 0.3, rng)
    reading = deciding.sequential_reading(plan, clear)
    assert (reading.looks_read, reading.seeds, reading.stopped) == (1, 14, True)
    assert reading.decisions == {"late_success": "superior", "early_success": "superior"}
    assert reading.decided_at == {"late_success": 1, "early_success": 1}
    assert reading.control == {"late_success": "superior", "early_success": "superior"}  # detected
    assert reading.stopped_at == 1 and reading.beyond_stop == 0
    trained_on = _study(21, 0.3, 0.3, np.random.default_rng(0))  # a look past the stop: a deviation
    late = deciding.sequential_reading(plan, trained_on)
    assert (late.looks_read, late.stopped_at, late.beyond_stop) == (2, 1, 1) and late.decided_at["late_success"] == 1
    # a comparison decided at look 1 waits for its control: half its seeds 0.15 above TD3, half below
    unread = clear.copy()
    swing = np.where(np.arange(14) % 2 == 0, 0.15, -0.15)
    unread.loc["positive_control", "late_success"] = (
        unread.loc[("comparison", "td3"), "late_success"].to_numpy() - swing
    )
    waiting = deciding.sequential_reading(plan, unread)
    assert waiting.decided_at == {"late_success": 1, "early_success": 1} and waiting.control["late_success"] == "open"
    assert not waiting.stopped and waiting.stopped_at is None
    # ... and stops at the look that decides its control: open at 14 seeds, superior by 21; 3 looks read
    late_control = _study(28, 0.3, 0.3, np.random.default_rng(2))
    td3 = late_control.loc[("comparison", "td3"), "late_success"].to_numpy()
    lowered = np.r_[np.tile([0.15, 0.15, -0.15], 5)[:14], np.full(14, 0.5)]  # TD3 − control, seed by seed
    late_control.loc["positive_control", "late_success"] = td3 - lowered
    later = deciding.sequential_reading(plan, late_control)
    assert later.decided_at == {"late_success": 1, "early_success": 1} and later.control["late_success"] == "superior"
    assert (later.looks_read, later.stopped_at, later.beyond_stop) == (3, 2, 1)
    two = deciding.sequential_reading(plan, late_control.drop(index=range(458, 465), level="group"))
    assert (two.looks_read, two.stopped_at, two.beyond_stop) == (2, 2, 0)
    # nothing to tell at 21 seeds: open, the study goes on; the thresholds are the plan's three looks'
    noisy = _study(21, 0.0, 0.0, rng, noise=0.4)
    reading = deciding.sequential_reading(plan, noisy)
    assert reading.looks_read == 2 and not reading.stopped and reading.stopped_at is None
    assert set(reading.decided_at.values()) == {None}
    d = np.stack([noisy.loc[("comparison", "atrtd3"), c] - noisy.loc[("comparison", "td3"), c] for c in
                  ("late_success", "early_success")], axis=1)  # fmt: skip
    alone = sequential_decisions(d[None], [0.1255, 0.0914], (14, 21, 28), 0.0125, 9, read=2)
    assert [reading.decisions[n] for n in ("late_success", "early_success")] == [
        {0: "open", 1: "superior", 2: "equivalent", 3: "inferior"}[int(c)] for c in alone.decisions[0]
    ]
    # a look is read only when every arm has all its seeds
    with pytest.raises(ValueError, match="no look is complete yet: the first needs 14 seeds"):
        deciding.sequential_reading(plan, clear.drop(index=("positive_control", "td3", 450)))
    assert deciding.complete_looks(plan, _study(20, 0.0, 0.0, rng)) == 1
    gap = clear.copy()
    gap.loc[("comparison", "atrtd3", 440), "early_success"] = np.nan  # a run without a value: not in
    assert deciding.complete_looks(plan, gap) == 0


def test_a_sequential_studys_runs_are_loaded_over_every_look(sequential_plan, tmp_path):
    from replication.analysis.confirmatory import load_confirmatory_runs
    from replication.experiments.preregistration import last_look, load_preregistration

    path = sequential_plan()
    plan = load_preregistration(path)
    assert last_look(plan) == 3
    runs = load_confirmatory_runs(plan, path, tmp_path / "runs")
    assert (runs.planned, runs.complete, runs.waiting) == (3 * 28, 0, "")


def test_a_fig9_claim_is_read_on_paired_seeds_against_the_papers_number():
    from replication.analysis.claims import claimed

    rng = np.random.default_rng(4)
    td3 = rng.uniform(0.01, 0.02, 28)
    reading = deciding.claim_reading(td3 * 2.0, td3, "score_improvement", higher_is_better=True, n_resamples=2000)
    assert reading.value == pytest.approx(100.0) and reading.claimed == claimed("score_improvement") == 49.89
    assert reading.low <= 100.0 <= reading.high and reading.verdict == "reproduced"  # +100% everywhere
    same = deciding.claim_reading(td3 * rng.uniform(0.9, 1.1, 28), td3, "score_improvement", True, 2000)
    assert same.verdict == "not reproduced" and same.high < 49.89  # about 0%: below the claim
    variance = deciding.claim_reading(td3 * 0.5, td3, "stability_improvement", higher_is_better=False, n_resamples=500)
    assert variance.value == pytest.approx(50.0) and variance.verdict == "not reproduced"  # 50% < 89.27%
    crossing = deciding.claim_reading(td3, td3 - 0.015, "score_improvement", True, 500)
    assert crossing.ill_conditioned and crossing.verdict == "inconclusive"
    assert deciding.FIG9_CLAIMS == {
        "late_score": "score_improvement",
        "late_distance_variance": "stability_improvement",
    }


def test_the_looks_table_holds_each_looks_p_values_to_its_threshold_and_ends_at_the_readings_decisions(
    sequential_plan,
):
    from scipy import stats

    from replication.experiments.preregistration import load_preregistration

    plan = load_preregistration(sequential_plan())
    # the control is open at 14 seeds and decided by 21; the comparison is superior at the first look
    study = _study(21, 0.3, 0.3, np.random.default_rng(2))
    td3 = study.loc[("comparison", "td3"), "late_success"].to_numpy()
    lowered = np.r_[np.tile([0.15, 0.15, -0.15], 5)[:14], np.full(7, 0.5)]
    study.loc["positive_control", "late_success"] = td3 - lowered
    table = deciding.look_table(plan, study)
    reading = deciding.sequential_reading(plan, study)
    assert len(table) == 2 * 2 * 2  # looks × pairs × primaries
    assert list(table["seeds"].unique()) == [14, 21]
    assert np.allclose(table["threshold"].unique(), [0.000412, 0.003790], atol=5e-7)  # Lan–DeMets OBF at 0.0125
    last = table[table["look"] == reading.looks_read].set_index(["pair", "endpoint"])["decision"]
    assert {e: last["comparison", e] for e in reading.decisions} == reading.decisions
    assert {e: last["positive_control", e] for e in reading.control} == reading.control
    control_late = table[(table["pair"] == "positive_control") & (table["endpoint"] == "late_success")]
    assert list(control_late["decision"]) == ["open", "superior"]
    assert (control_late["p_superiority"] > control_late["threshold"]).tolist() == [True, False]
    # the p-values are scipy's exact signed-rank tests on the rounded differences, zeros dropped
    d = np.round(td3[:14] - study.loc[("positive_control", "td3"), "late_success"].to_numpy()[:14], 9)
    first = control_late.iloc[0]
    assert first["mean_difference"] == pytest.approx(d.mean())
    assert first["p_superiority"] == pytest.approx(stats.wilcoxon(d, alternative="greater", method="exact").pvalue)
    assert first["p_inferiority"] == pytest.approx(stats.wilcoxon(d, alternative="less", method="exact").pvalue)
    margin = plan.endpoints[0].margin
    tost = max(
        stats.wilcoxon(np.round(d + margin, 9), alternative="greater", method="exact").pvalue,
        stats.wilcoxon(np.round(d - margin, 9), alternative="less", method="exact").pvalue,
    )
    assert first["p_equivalence"] == pytest.approx(tost)
    # a decision stands once made: the comparison's, superior at look 1, whatever look 2's p-values
    comparison = table[table["pair"] == "comparison"]
    assert set(comparison["decision"]) == {"superior"}
    assert (comparison[comparison["look"] == 1]["p_superiority"] <= comparison["threshold"].min()).all()
    with pytest.raises(ValueError, match="no look is complete yet"):
        deciding.look_table(plan, study.drop(index=("positive_control", "td3", 440)))


def test_a_look_trained_past_the_stop_shows_its_p_values_and_keeps_the_stopping_looks_decisions(sequential_plan):
    from replication.experiments.preregistration import load_preregistration

    plan = load_preregistration(sequential_plan())
    study = _study(21, 0.3, 0.3, np.random.default_rng(2))  # stops at look 1; look 2 trained past it
    td3 = study.loc[("comparison", "td3"), "early_success"].to_numpy()
    lowered = np.r_[np.tile([0.15, 0.15, -0.15], 5)[:14], np.full(7, 0.5)]  # open at 14 seeds, not at 21
    study.loc["positive_control", "early_success"] = td3 - lowered
    reading = deciding.sequential_reading(plan, study)
    assert (reading.stopped_at, reading.looks_read) == (1, 2) and reading.control["early_success"] == "open"
    table = deciding.look_table(plan, study).set_index(["look", "pair", "endpoint"])
    past = table.loc[(2, "positive_control", "early_success")]
    assert past["p_superiority"] <= past["threshold"] and past["decision"] == "open"


def test_an_arm_ahead_of_the_others_is_read_at_the_look_they_all_have(sequential_plan):
    from replication.experiments.preregistration import load_preregistration

    plan = load_preregistration(sequential_plan())
    ahead = _study(21, 0.3, 0.3, np.random.default_rng(2))
    behind = ahead.drop(index=[("positive_control", "td3", g) for g in range(451, 458)])  # the control at 14
    reading = deciding.sequential_reading(plan, behind)
    assert (reading.looks_read, reading.seeds) == (1, 14)
    a, b = deciding.look_pairs(plan, behind["late_success"], ("comparison", "atrtd3"), ("comparison", "td3"), 14)
    assert len(a) == len(b) == 14
    with pytest.raises(ValueError, match=r"positive_control/td3 has no value of late_success for seeds \[451, 452"):
        deciding.look_pairs(plan, behind["late_success"], ("comparison", "td3"), ("positive_control", "td3"), 21)


def test_a_reading_refuses_looks_that_cannot_decide_and_a_control_planted_the_other_way(sequential_plan):
    from dataclasses import replace

    from replication.experiments.preregistration import load_preregistration

    plan = load_preregistration(sequential_plan())
    clear = _study(14, 0.3, 0.3, np.random.default_rng(0))
    too_early = replace(plan, looks=replace(plan.looks, seeds=(8, 21, 28)))
    with pytest.raises(ValueError, match="the look at 8 seeds can never decide"):
        deciding.sequential_reading(too_early, clear)
    raising = replace(plan.controls["positive_control"], expected_sign=1)
    with pytest.raises(ValueError, match="expected_sign -1"):
        deciding.sequential_reading(replace(plan, controls={"positive_control": raising}), clear)


SECONDARIES = {
    "greedy_success": {"smallest_effect": 0.13, "margin": 0.13},
    "collapsed": {"smallest_effect": 0.2, "margin": 0.2},
    "late_final_distance": {"smallest_effect": 0.0018, "margin": 0.0018},
    "late_score": {"smallest_effect": 0.0018, "margin": 0.0018},
    "late_distance_variance": {"smallest_effect": 3.4e-5, "margin": 3.4e-5},
}


def test_the_secondaries_are_read_once_at_the_stop_collapse_by_mcnemars_exact_test(sequential_plan):
    from replication.analysis.confirmatory import benjamini_hochberg
    from replication.analysis.stats import mcnemar_exact
    from replication.experiments.preregistration import load_preregistration

    plan = load_preregistration(sequential_plan(lambda plan: {"secondary_endpoints": SECONDARIES}))
    rng = np.random.default_rng(7)
    values = _study(21, 0.3, 0.3, rng)
    n = 14  # the stopping look's seeds: the 7 after them must not count
    values["greedy_success"] = values["late_success"]  # ATRTD3 better by about 0.3
    values["late_score"] = rng.normal(0.004, 1e-4, len(values))  # the same everywhere: equivalent
    values["late_final_distance"] = rng.normal(0.011, 3e-3, len(values))  # noisy: inconclusive
    values["late_distance_variance"] = 4e-5
    collapsed = pd.Series(0.0, index=values.index)
    for g in range(437, 445):  # eight seeds where only TD3 collapses, one (past the stop) where only ATRTD3
        collapsed[("comparison", "td3", g)] = 1.0
    collapsed[("comparison", "atrtd3", 455)] = 1.0
    values["collapsed"] = collapsed
    table = deciding.secondary_tests(plan, values, n)
    assert list(table.index) == list(SECONDARIES) and set(table["seeds"]) == {n}
    row = table.loc["collapsed"]
    assert (row["only_atrtd3"], row["only_td3"]) == (0, 8) and row["p"] == pytest.approx(mcnemar_exact(0, 8)) == 2 / 256
    assert row["mean_difference"] == pytest.approx(-8 / 14)
    assert table["p_adjusted"].tolist() == pytest.approx(benjamini_hochberg(table["p"].tolist()))
    assert table.loc["greedy_success", "verdict"] == "better"
    assert table.loc["collapsed", "verdict"] == "better"  # fewer collapses (lower is better), BH at the plan's 0.025
    assert table.loc["late_score", "verdict"] == "equivalent within ±0.0018"
    assert table.loc["late_distance_variance", "verdict"].startswith("equivalent")  # no difference at all
    assert table.loc["late_final_distance", "verdict"] == "inconclusive"
    # no discordant seed at all on 14 seeds is not yet equivalence within ±0.2 (0.8^14 = 0.044)
    calm = values.assign(collapsed=0.0)
    row = deciding.secondary_tests(plan, calm, n).loc["collapsed"]
    assert row["tost_p"] == pytest.approx(0.8**14) and row["verdict"] == "inconclusive"
    with pytest.raises(ValueError, match=r"no column for the plan's secondaries \['late_score'\]"):
        deciding.secondary_tests(plan, values.drop(columns="late_score"), n)
    claims = deciding.fig9_readings(plan, values, n)
    assert [c.claim for c in claims] == ["score_improvement", "stability_improvement"]
    assert claims[0].verdict == "not reproduced" and claims[1].value == 0.0  # no improvement, against +49.89%, +89.27%


def test_a_gain_is_reachable_only_while_the_level_plus_the_margin_stays_below_the_ceiling():
    from replication.analysis.deciding import gain_reachable

    assert gain_reachable(0.79, 0.1255) and not gain_reachable(0.896, 0.1255)
    assert not gain_reachable(0.875, 0.125)  # exactly at the ceiling (both exact in binary): no room left
    assert gain_reachable(0.5, 0.2, ceiling=0.8) is True and gain_reachable(0.7, 0.2, ceiling=0.8) is False
