"""The second confirmatory study in words (replication.publish.second_study): its plain answer says
what its two primaries' pre-registered tests decided on planted effects, with the numbers of the
tests table, and the first study beside it from its committed tables."""

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from replication.analysis.confirmatory import confirmatory_tests
from replication.experiments.preregistration import load_preregistration
from replication.publish.second_study import claim_headline, controls_words, endpoint_value, two_studies_answer

DATA = Path(__file__).resolve().parents[2] / "data"
SECOND = load_preregistration(DATA / "confirmatory_second" / "preregistration.yaml")
FIRST = load_preregistration(DATA / "confirmatory" / "preregistration.yaml")
FIRST_TESTS = pd.read_csv(DATA / "tables" / "confirmatory_tests.csv")


def _values(speedup: float, gain: float, control_gain: float = -0.3, seed: int = 0) -> pd.DataFrame:
    """Per-seed endpoints of the second plan's arms: TD3's drawn; ATRTD3 ``speedup`` episodes sooner
    and ``gain`` higher in the late share; the positive control ``control_gain`` lower and 1,500
    episodes slower; the negative control TD3 again; each with a little noise."""
    rng = np.random.default_rng(seed)
    n = len(SECOND.seeds)
    late, episodes = rng.uniform(0.4, 0.8, n), rng.uniform(1000, 3000, n)
    arms = {
        ("comparison", "td3"): (late, episodes),
        ("comparison", "atrtd3"): (late + gain + rng.normal(0, 0.02, n), episodes - speedup + rng.normal(0, 50, n)),
        ("positive_control", "td3"): (late + control_gain + rng.normal(0, 0.02, n), episodes + 1500),
        ("negative_control", "td3"): (late + rng.normal(0, 0.02, n), episodes + rng.normal(0, 50, n)),
    }
    rows = []
    for (arm, algorithm), (shares, times) in arms.items():
        first = SECOND.seeds[0] + (SECOND.controls[arm].seed_offset if arm in SECOND.controls else 0)
        for i in range(n):
            rows.append(
                {
                    "arm": arm,
                    "algorithm": algorithm,
                    "group": first + i,
                    "restricted_episodes_to_50": float(np.round(times[i])),
                    "late_success": float(np.round(500 * np.clip(shares[i], 0, 1)) / 500),
                    "greedy_success": float(np.clip(shares[i] + 0.1, 0, 1)),
                    "collapsed": float(i % 5 == 0),
                }
            )
    return pd.DataFrame(rows).set_index(["arm", "algorithm", "group"]).sort_index()


def _answer(values: pd.DataFrame, first_power: float | None = 0.49) -> tuple[pd.DataFrame, str]:
    erratum = None if first_power is None else pd.DataFrame({"power": [0.82, 0.80, first_power]})
    tests = confirmatory_tests(SECOND, values, streams=0)
    return tests, two_studies_answer(SECOND, tests, FIRST, FIRST_TESTS, erratum)


def test_the_headline_says_the_claim_from_each_primarys_verdict():
    speed, late = "restricted_episodes_to_50", "late_success"
    assert claim_headline({speed: "better", late: "better"}) == "ATRTD3 beat TD3."
    assert claim_headline({speed: "better", late: "inconclusive"}) == "ATRTD3 beat TD3 on speed only."
    assert claim_headline({speed: "equivalent", late: "better"}) == "ATRTD3 beat TD3 on the late share only."
    assert (
        claim_headline({speed: "better", late: "worse"}) == "ATRTD3 beat TD3 on speed and did worse on the late share."
    )
    assert claim_headline({speed: "inconclusive", late: "worse"}) == "ATRTD3 did worse than TD3 on the late share."
    assert claim_headline({speed: "equivalent", late: "equivalent"}) == (
        "ATRTD3 was not shown to beat TD3, and any difference is smaller than the pre-registered margins."
    )
    assert claim_headline({speed: "equivalent", late: "inconclusive"}) == "ATRTD3 was not shown to beat TD3."
    with pytest.raises(ValueError, match="no plain words for the primary endpoint 'greedy_success'"):
        claim_headline({"greedy_success": "worse"})


def test_a_planted_gain_on_both_primaries_is_said_with_the_tests_numbers():
    tests, text = _answer(_values(speedup=1000, gain=0.2))
    primary = tests[tests["family"] == "primary"].set_index("endpoint")
    assert list(primary["verdict"]) == ["better", "better"]
    speed, late = primary.loc["restricted_episodes_to_50"], primary.loc["late_success"]
    first = text.splitlines()[0]
    assert first.startswith(
        "**ATRTD3 beat TD3.** In a second pre-registered study (42 seeds per algorithm, both on TD3's retuned "
        "learning rates and noise, ATRTD3's constants searched on them), decided on its two primaries: ATRTD3 reached "
        f"a rolling 50% Case-1 share {-speed['mean_difference']:,.0f} episodes sooner than TD3"
    )
    assert f"episodes sooner than TD3 on average over seeds (95% interval {speed['low']:+,.0f} to " in first
    assert f"beyond chance (one-sided p {speed['p_superiority_adjusted']:.2g}, Holm-corrected)" in first
    assert "; and over the last 10% of training ATRTD3 reached the target and stopped in " in first
    assert f"stopped in {100 * late['mean_difference']:.0f} percentage points more of its episodes" in first
    assert "ruled out" not in first
    assert "with power 0.98 on speed and 0.81 on the late share, on the first study's own per-seed spread" in first


def test_a_speedup_alone_is_said_as_such_and_the_late_gain_ruled_out():
    tests, text = _answer(_values(speedup=1000, gain=0.0))
    primary = tests[tests["family"] == "primary"].set_index("endpoint")
    assert primary.loc["late_success", "verdict"] != "better" and primary.loc["late_success", "high"] < 0.15
    first = text.splitlines()[0]
    assert first.startswith("**ATRTD3 beat TD3 on speed only.**")
    assert "A gain of 15 points or more is ruled out." in first
    assert "not beyond chance (one-sided p" in first or "within 15 points either way (TOST p" in first


def test_no_effect_is_not_shown_better_and_a_speedup_of_the_smallest_effect_is_ruled_out():
    _, text = _answer(_values(speedup=0, gain=0.0))
    first = text.splitlines()[0]
    assert first.startswith(("**ATRTD3 was not shown to beat TD3.**", "**ATRTD3 was not shown to beat TD3, and any"))
    assert "A speed-up of 750 episodes or more is ruled out." in first


def test_the_table_gives_atrtd3_against_td3_in_both_studies_and_the_first_is_beside_it():
    tests, text = _answer(_values(speedup=1000, gain=0.2), first_power=0.49)
    rows = [line for line in text.splitlines() if line.startswith("| ") and not line.startswith("| study")]
    assert [r.split(" | ")[0] for r in rows] == [
        "| second, primary",
        "| second, primary",
        "| second, secondary",
        "| second, secondary",
        "| first, primary",
        "| first, secondary",
    ]
    speed = tests[(tests["family"] == "primary") & (tests["endpoint"] == "restricted_episodes_to_50")].iloc[0]
    assert f"| {endpoint_value(speed['mean_difference'], speed['endpoint'], '+')} [" in rows[0]
    assert rows[4] == (
        "| first, primary | late-window Case-1 share | -0.13 [-0.25, +0.005] | inconclusive |"
    )  # the committed first study
    assert (
        rows[5].startswith("| first, secondary | episodes to a rolling Case-1 share of 50% (the horizon where never) |")
        and "| -447 [-1095, -9] |" in rows[5]
    )
    last = text.splitlines()[-1]
    assert last.startswith(
        "The first pre-registered study (26 seeds per algorithm, both on TD3's tuned learning rates and noise, "
        "ATRTD3's constants searched at the default learning rates and noise) was inconclusive on its one primary, "
        "the late-window Case-1 share,"
    )
    assert "at a power of 0.82 as planned (0.80 recomputed with more simulations, about 0.49 on its own spread" in last


def test_each_control_is_said_on_every_primary_and_a_failure_says_what_it_costs():
    tests, _ = _answer(_values(speedup=1000, gain=0.2))
    said = controls_words(SECOND, tests)
    assert said.startswith("the positive control (TD3 with its learning rates 75% of the way (log space) from tuned")
    assert "was detected on every primary: speed +1500 [" in said
    assert "the negative control (TD3 exactly as in the comparison, on the next 42 seeds) was not detected" in said
    weak = confirmatory_tests(SECOND, _values(speedup=1000, gain=0.2, control_gain=0.0), streams=0)
    said = controls_words(SECOND, weak)
    assert "failed, detected on speed but not on the late share (speed +1500 [" in said
    assert (
        "(equivalent within ±0.15)), so on the late share no planted effect vouches for the tests' sensitivity" in said
    )
    from replication.analysis.confirmatory import control_outcomes
    from replication.publish.study_words import confirmatory_text

    text = confirmatory_text(168, 168, weak, control_outcomes(SECOND, weak), ())
    line = next(s for s in text.splitlines() if s.startswith("- Positive control: NOT detected on every endpoint"))
    assert line.count("positive control (TD3) − TD3") == 2  # each primary it is judged on, with its verdict
    assert "**worse**" in line and "**equivalent within ±0.15**" in line


def test_the_readme_answers_from_both_studies_once_the_seconds_tests_are_exported(tmp_path, monkeypatch):
    """The README's answer: the first study's alone while the second's tests are not exported, both
    (the second deciding) once they are; the docs page's block waits for every run, then gives each
    test with its one-sided p."""
    import shutil

    import replication.analysis.confirmatory as confirmatory
    from replication.publish.readme import TABLES

    for name in ("confirmatory/preregistration.yaml", "confirmatory_second/preregistration.yaml"):
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(DATA / name, tmp_path / name)
    (tmp_path / "tables").mkdir()
    for name in ("held_out_summary", "held_out_contrasts", "confirmatory_tests", "confirmatory_power_erratum"):
        shutil.copy(DATA / "tables" / f"{name}.csv", tmp_path / "tables" / f"{name}.csv")
    source, answer = TABLES["answer"]
    table = tmp_path / Path(source).relative_to("data")
    assert answer(table).startswith("**ATRTD3 was not shown to beat TD3.** In a pre-registered study (26 seeds")
    result = TABLES["confirmatory-second"][1]
    second_table = tmp_path / "tables" / "confirmatory_second_tests.csv"
    assert "0 of its 168 runs complete" in result(second_table) and "no interim look" in result(second_table)
    tests = confirmatory_tests(SECOND, _values(speedup=1000, gain=0.2), streams=0)
    tests.to_csv(second_table, index=False)
    assert answer(table).startswith("**ATRTD3 beat TD3.** In a second pre-registered study (42 seeds per algorithm")
    assert "about 0.49 on its own spread, by its erratum)" in answer(table)
    done = confirmatory.StudyRuns(pd.DataFrame(), 168, 168, ())  # every run in (the tests exist only then)
    monkeypatch.setattr(confirmatory, "load_confirmatory_runs", lambda *args: done)
    page = result(second_table)
    assert "- Primary: ATRTD3 − TD3, episodes to a rolling Case-1 share of 50%" in page and "one-sided p " in page
    header = next(line for line in page.splitlines() if line.startswith("| test |"))
    assert "| one-sided p (corrected) | Wilcoxon p (corrected) |" in header
    assert any(line.startswith("| primary | ATRTD3 − TD3 | 42 | -") for line in page.splitlines())


def test_the_estimation_plot_draws_the_seconds_speed_primary_in_episodes():
    import matplotlib.pyplot as plt

    from replication.publish import figures

    values = _values(speedup=1000, gain=0.2)
    tests = confirmatory_tests(SECOND, values, streams=0)
    fig = figures.plot_confirmatory_differences(values, tests, "restricted_episodes_to_50")
    ax = fig.axes[0]
    labels = [t.get_text() for t in ax.get_yticklabels()]
    assert labels[0] == "ATRTD3 − TD3" and len(labels) == 3  # the comparison and the two controls
    assert "episodes" in ax.get_xlabel() and ax.texts[0].get_text() == "better"
    plt.close("all")
