"""The second confirmatory study in words (replication.publish.second_study): its plain answer says
what its two primaries' pre-registered tests decided on planted effects, with the numbers of the
tests table, and the first study beside it from its committed tables."""

import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from replication.analysis.confirmatory import confirmatory_tests
from replication.experiments.preregistration import load_preregistration
from replication.publish.second_study import (
    SecondStudy,
    claim_headline,
    read_studies,
    second_reading,
    second_study_of,
    two_studies_answer,
)
from replication.publish.templates import endpoint_value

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


COMMITTED = read_studies(DATA)


def _study(values: pd.DataFrame, **changes: object) -> tuple[pd.DataFrame, SecondStudy]:
    """The second study's reading of planted ``values`` (the committed tuning and first study beside),
    with ``changes`` to its fields."""
    tests = confirmatory_tests(SECOND, values, streams=0)
    return tests, replace(second_study_of(SECOND, tests, values, COMMITTED.tuning, COMMITTED.first), **changes)


def _paragraph(answer: str) -> str:
    """The plain sentences under the answer's bold line."""
    return answer.split("\n\n")[0].split("** ", 1)[1]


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
    # an equivalence whose margin could not be crossed, or that no control vouches for, claims nothing
    both = {speed: "equivalent", late: "equivalent"}
    assert claim_headline(both, {speed: False, late: True}) == "ATRTD3 was not shown to beat TD3."
    assert claim_headline(both, {speed: True, late: False}) == "ATRTD3 was not shown to beat TD3."
    with pytest.raises(ValueError, match="no plain words for the primary endpoint 'greedy_success'"):
        claim_headline({"greedy_success": "worse"})


def test_the_committed_reading_recomputes_from_the_per_seed_endpoints():
    """Every number the second study's words rest on, recomputed here from the exported per-seed
    endpoints with pandas and scipy, and against the independent audit's figures."""
    from scipy.stats import binomtest

    values = pd.read_csv(DATA / "tables" / "confirmatory_second_endpoints.csv")
    arm = {
        a: values[(values["arm"] == "comparison") & (values["algorithm"] == a)].set_index("group")
        for a in ("atrtd3", "td3")
    }
    times = arm["td3"]["restricted_episodes_to_50"]
    s = COMMITTED
    assert (s.td3_time_mean, s.td3_time_median) == (times.mean(), times.median())
    assert (round(s.td3_time_mean), s.td3_time_median) == (667, 473)  # the audit's
    assert s.slower == int((arm["atrtd3"]["restricted_episodes_to_50"] > times).sum()) == 25
    assert (s.td3_collapses, s.atrtd3_collapses) == (17, 14)
    discordant = arm["atrtd3"]["collapsed"] - arm["td3"]["collapsed"]
    assert s.collapse_only == ((discordant > 0).sum(), (discordant < 0).sum()) == (6, 9)
    assert s.collapse_sign_p == pytest.approx(binomtest(6, 15).pvalue) and round(s.collapse_sign_p, 3) == 0.607
    assert s.paper_late_effect == pytest.approx(0.159 * arm["td3"]["late_success"].mean())
    assert not s.speed_informative and s.speed.margin == 750  # the margin exceeds TD3's own mean time
    assert not s.late_vouched and not s.paper_effect_excluded  # the control missed; +0.134 > +0.085
    assert (s.first.td3_collapses, s.first.atrtd3_collapses, s.first.seeds) == (2, 8, 26)
    assert s.tuning is not None and (s.tuning.td3_best, s.tuning.atrtd3_best) == (0.766, 0.646)
    assert (round(s.tuning.td3_study, 3), round(s.tuning.atrtd3_study, 3)) == (0.535, 0.589)
    assert (s.tuning.trials, s.tuning.trials_after_plan) == (12, 11)


def test_the_answer_is_three_plain_sentences_without_p_values_that_say_what_the_study_could_not_see():
    text = two_studies_answer(COMMITTED)
    plain = _paragraph(text)
    assert len(plain) <= 400 and not re.search(r"\bp\b|TOST|Holm", plain)
    assert len(re.findall(r"\.(\s|$)", plain)) == 3
    assert text.startswith("**ATRTD3 was not shown to beat TD3.** Both trained on the same 42 seeds;")
    assert "On average ATRTD3 took 59 more episodes to succeed in half of 100 in a row (range -299 to +244)" in plain
    assert "succeeded in 5 points more of its late episodes (-2 to +13)" in plain
    assert plain.endswith(
        "Neither difference is clear of chance; the study could not have seen a speed-up of its margin, nor can it "
        "rule out the paper's late-stage gain."
    )
    assert (
        "| second, primary | episodes to a rolling Case-1 share of 50% (the horizon where never) | +59 [-299, +244] "
        "| equivalent within ±750 * |" in text
    )
    assert "exceeds TD3's own mean time to the share (667)" in text
    # a margin TD3's own time could cross: no mark, no sentence about it, and the equivalence counts
    reachable = replace(COMMITTED, td3_time_mean=2000.0)
    text = two_studies_answer(reachable)
    assert "±750 * |" not in text and "could not have seen" not in text and "exceeds TD3's own" not in text


def test_a_planted_gain_on_both_primaries_is_said_as_a_gain_clear_of_chance():
    _, study = _study(_values(speedup=1000, gain=0.2))
    assert [study.speed.word, study.late.word] == ["better", "better"]
    text = two_studies_answer(study)
    assert text.startswith("**ATRTD3 beat TD3.**")
    plain = _paragraph(text)
    assert f"On average ATRTD3 took {-study.speed.mean:,.0f} fewer episodes" in plain
    assert f"succeeded in {100 * study.late.mean:.0f} points more of its late episodes" in plain
    assert plain.startswith("Both trained") and "Both differences are clear of chance" in plain
    assert "the positive control (TD3 with its learning rates 75% of the way (log space) from tuned to the " in text
    assert "defaults) was detected on every primary" in text


def test_a_speedup_alone_is_said_as_such():
    _, study = _study(_values(speedup=1000, gain=0.0))
    text = two_studies_answer(study)
    assert text.startswith("**ATRTD3 beat TD3 on speed only.**")
    assert "The difference in speed is clear of chance, not the one in the late share" in _paragraph(text)


def test_the_table_gives_atrtd3_against_td3_in_both_studies_and_the_first_is_beside_it():
    _, study = _study(_values(speedup=1000, gain=0.2))
    text = two_studies_answer(study)
    rows = [line for line in text.splitlines() if line.startswith("| ") and not line.startswith("| study")]
    assert [r.split(" | ")[0] for r in rows] == [
        "| second, primary",
        "| second, primary",
        "| second, secondary",
        "| second, secondary",
        "| first, primary",
        "| first, secondary",
    ]
    assert f"| {endpoint_value(study.speed.mean, study.speed.endpoint, '+')} [" in rows[0]
    assert rows[4] == "| first, primary | late-window Case-1 share | -0.13 [-0.25, +0.005] | inconclusive |"
    assert "| -447 [-1095, -9] | inconclusive |" in rows[5]
    assert 'an interval that excludes zero can stand beside "inconclusive"' in text
    assert text.splitlines()[-2].startswith(
        "The first pre-registered study (26 seeds per algorithm, both on TD3's tuned learning rates and noise, "
        "ATRTD3's constants searched at the default learning rates and noise) was inconclusive on its one primary, "
        "the late-window Case-1 share, at a planned power of 0.82 (about 0.49 on its own spread, by its erratum)."
    )


def test_a_control_that_misses_a_primary_is_said_with_what_it_costs():
    _, weak = _study(_values(speedup=1000, gain=0.2, control_gain=0.0))
    text = two_studies_answer(weak)
    assert "was detected on speed but not on the late share, so no planted effect vouches for the sensitivity" in text
    reading = second_reading(weak)
    assert "- **The positive control failed on the late share.**" in reading
    assert "the plan's own rule is that this qualifies the verdicts there" in reading
    _, strong = _study(_values(speedup=1000, gain=0.2))
    assert "- **The positive control was detected on every primary.**" in second_reading(strong)


def test_the_reading_says_each_claim_no_stronger_than_its_test():
    text = second_reading(COMMITTED)
    assert "- **Speed: the margin could not be crossed.**" in text
    assert (
        "says nothing about speed. The negative control, TD3 against TD3 on new seeds, moved by +339 [-62, +843]"
        in text
    )
    assert (
        "ATRTD3 was slower than its TD3 pair on 25 of 42 seeds, and its IQM is 630 episodes against TD3's 504" in text
    )
    assert "The two-sided signed-rank p is 0.031, 0.062 after Holm: not below α" in text
    assert "is +0.085.\n  The interval's upper end, +0.134, lies above it" in text
    assert "an exact sign test gives p 0.61 (the plan's normal approximation, 0.44)" in text
    assert "TD3's best 4-seed trial scored 0.766, and its mean late share on the study's 42 seeds is 0.535" in text
    assert "11 of its 12 trials started after the plan" in text
    assert "by the plan's own definition it is 2 of 26 (ATRTD3: 8)" in text
    crossed = second_reading(replace(COMMITTED, td3_time_mean=2000.0))
    assert "could not be crossed" not in crossed and "says nothing about speed" not in crossed
    assert "tuned scores" not in second_reading(replace(COMMITTED, tuning=None))


def test_the_readme_answers_from_both_studies_once_the_seconds_tests_are_exported(tmp_path, monkeypatch):
    """The README's answer: none while the second's tests are not exported (the block names the
    notebook to run), both (the second deciding) once they are; the docs page's block waits for
    every run, then gives each test with its one-sided p."""
    import shutil

    import replication.analysis.confirmatory as confirmatory
    from replication.publish.readme import TABLES

    for name in ("confirmatory/preregistration.yaml", "confirmatory_second/preregistration.yaml"):
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(DATA / name, tmp_path / name)
    (tmp_path / "tables").mkdir()
    for name in (
        "held_out_summary",
        "held_out_contrasts",
        "confirmatory_tests",
        "confirmatory_endpoints",
        "confirmatory_power_erratum",
    ):
        shutil.copy(DATA / "tables" / f"{name}.csv", tmp_path / "tables" / f"{name}.csv")
    source, answer = TABLES["answer"]
    table = tmp_path / Path(source).relative_to("data")
    with pytest.raises(FileNotFoundError, match="the second study's tests are not exported"):
        answer(table)
    result = TABLES["confirmatory-second"][1]
    second_table = tmp_path / "tables" / "confirmatory_second_tests.csv"
    assert "0 of its 168 runs complete" in result(second_table) and "no interim look" in result(second_table)
    values = _values(speedup=1000, gain=0.2)
    confirmatory_tests(SECOND, values, streams=0).to_csv(second_table, index=False)
    values.to_csv(tmp_path / "tables" / "confirmatory_second_endpoints.csv")
    assert answer(table).startswith("**ATRTD3 beat TD3.** Both trained on the same 42 seeds;")
    assert "about 0.49 on its own spread, by its erratum)" in answer(table)
    reading = TABLES["second-reading"][1](second_table)  # no tuning database nor history here: said without
    assert "- **Speed:" in reading and "tuned scores" not in reading
    done = confirmatory.StudyRuns(pd.DataFrame(), 168, 168, ())  # every run in (the tests exist only then)
    monkeypatch.setattr(confirmatory, "load_confirmatory_runs", lambda *args: done)
    page = result(second_table)
    assert "- Primary: ATRTD3 − TD3, episodes to a rolling Case-1 share of 50%" in page and "one-sided p " in page
    header = next(line for line in page.splitlines() if line.startswith("| test: x − y |"))
    assert "| one-sided p (corrected) | Wilcoxon p (corrected) |" in header
    assert any(line.startswith("| primary: ATRTD3 − TD3 | 42 | -") for line in page.splitlines())
    assert any(line.startswith("| positive control (TD3) − TD3 | 42 |") for line in page.splitlines())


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


def test_once_a_base_is_accepted_the_answer_says_the_study_on_it_decides_and_why_the_second_could_not():
    from replication.publish.base_pilot import read_readings

    study = read_studies(DATA)
    accepted = next(r for r in read_readings(DATA / "tables" / "base_pilot_endpoints.csv") if r.verdict.accepted)
    text = two_studies_answer(study, accepted)
    assert f"TD3 itself collapsed on {study.td3_collapses} of its {study.seeds} seeds" in text
    assert (
        f"A third study decides, pre-registered after its tuning, on a base where TD3 learns, `{accepted.setting}`"
        in text
    )
    assert f"TD3 collapsed there on {accepted.verdict.collapses} of 16 pilot seeds" in text
    assert "The second decides" not in text and "The second decides" in two_studies_answer(study)
