"""The deciding study's words, written before its runs (issue 42 item 5): no plan, a look waited
for, and each decision of the plan's rule, from a plan like the deciding one and per-seed endpoints."""

import shutil

import numpy as np
import pandas as pd
import pytest

from replication.publish.third_study import going_sentence, read_third_study, third_text


def _endpoints(seeds, effect, control_effect, noise, seed=0):
    rng = np.random.default_rng(seed)
    rows = []
    for i in range(seeds):
        late, early = rng.uniform(0.6, 0.9), rng.uniform(0.3, 0.45)
        for arm, algorithm, shift in (
            ("comparison", "td3", 0.0),
            ("comparison", "atrtd3", effect),
            ("positive_control", "td3", -control_effect),
        ):
            jitter = rng.normal(0, noise) if shift or arm != "comparison" or algorithm != "td3" else 0.0
            values = {"late_success": late + shift + jitter, "early_success": early + shift / 2 + jitter}
            values |= {  # the plan's secondaries (the second plan's): greedy success and the collapse rate
                "greedy_success": min(1.0, values["late_success"] + 0.05),
                "collapsed": float(values["late_success"] < 0.65),
            }
            rows.append({"arm": arm, "algorithm": algorithm, "group": 437 + i, **values})
    return pd.DataFrame(rows)


@pytest.fixture
def data(tmp_path, sequential_plan):
    root = tmp_path / "data"
    (root / "confirmatory_third").mkdir(parents=True)
    (root / "tables").mkdir()
    return root, lambda: shutil.copy(sequential_plan(), root / "confirmatory_third" / "preregistration.yaml")


def test_before_its_plan_and_before_its_first_look_the_study_says_what_it_waits_for(data):
    root, write_plan = data
    export = root / "tables" / "confirmatory_third_endpoints.csv"
    assert "has no plan yet" in third_text(read_third_study(root, export))
    write_plan()
    waiting = read_third_study(root, export)
    assert waiting.looks_tests is None
    text = third_text(waiting)
    assert "3 looks at 14, 21, 28 seeds per arm" in text and "0 of its 42 runs complete" in text
    assert "--look 1`" in text
    _endpoints(13, 0.3, 0.3, 0.05).to_csv(export, index=False)  # 13 of the first look's 14 seeds
    assert "0 of its 42 runs complete" in third_text(read_third_study(root, export))


def test_a_clear_effect_stops_at_the_first_look_and_says_better_with_the_control_detected(data):
    root, write_plan = data
    write_plan()
    export = root / "tables" / "confirmatory_third_endpoints.csv"
    _endpoints(14, 0.3, 0.3, 0.05).to_csv(export, index=False)
    study = read_third_study(root, export)
    assert study.reading.stopped_at == 1 and study.control_detected
    text = third_text(study)
    assert "read at look 1 of 3 (14 seeds per arm), and it stopped at look 1" in text
    assert text.count("**ATRTD3 is better** by the plan's rule (decided at look 1)") == 2
    late = next(e for e in study.comparison if e.endpoint == "late_success")
    assert late.low < 0.3 < late.high and f"ATRTD3 − TD3 {late.mean:+.3g}" in text
    assert "detected on the late share, as it must be" in text and "Deviation" not in text
    # each look's tests beside the words: here one look, its decisions the reading's
    tests = study.looks_tests
    assert list(tests["look"].unique()) == [1] and set(tests["decision"]) == {"superior"}
    assert (tests["p_superiority"] <= tests["threshold"]).all()
    assert "`data/tables/confirmatory_third_looks.csv`" in text
    # the secondaries, once it stopped, on the stopping look's 14 seeds; the plan names no Fig. 9 endpoint
    assert [s.endpoint for s in study.secondaries] == ["greedy_success", "collapsed"] and study.claims == ()
    assert "- Secondaries, read once on the stopping look's 14 seeds per arm" in text
    greedy = study.secondaries[0]
    said = f"no noise): **ATRTD3 better** (adjusted p {greedy.p_adjusted:.2g})"
    assert greedy.verdict == "better" and f"  - Late greedy-evaluation Case-1 share (held-out targets, {said}" in text
    only = study.secondaries[1].discordant
    assert only[0] == 0 and f"only ATRTD3 collapsed on 0 seeds, only TD3 on {only[1]} (McNemar's exact test)" in text


def test_no_effect_is_said_as_what_the_rule_decided_and_a_missed_control_qualifies_it(data):
    root, write_plan = data
    write_plan()
    export = root / "tables" / "confirmatory_third_endpoints.csv"
    _endpoints(28, 0.0, 0.0, 0.001).to_csv(export, index=False)  # the same runs, nearly: equivalent
    study = read_third_study(root, export)
    text = third_text(study)
    assert study.reading.decisions == {"late_success": "equivalent", "early_success": "equivalent"}
    assert "- Late-window Case-1 share: **no difference as large as the margin**: equivalent within ±0.126" in text
    assert "**not detected** on the late share" in text  # the control planted nothing here
    assert "Deviation: 2 looks trained after the study stopped" in text  # it stopped at look 1
    assert "- Secondaries" in text and "no difference as large as ±0.15 (adjusted p" in text  # greedy: the same
    _endpoints(21, 0.0, 0.0, 0.6, seed=1).to_csv(export, index=False)
    study = read_third_study(root, export)
    assert study.secondaries == () and study.claims == ()  # not read while the study goes on
    going = third_text(study)
    assert "and it goes on: of the runs up to look 3, 0 of 84 are complete" in going and "not decided yet" in going


def test_a_study_whose_primaries_are_decided_says_that_it_waits_for_its_control(data):
    root, write_plan = data
    write_plan()
    export = root / "tables" / "confirmatory_third_endpoints.csv"
    values = _endpoints(14, 0.3, 0.0, 0.05)
    control = values["arm"] == "positive_control"
    td3 = values.loc[(values["arm"] == "comparison") & (values["algorithm"] == "td3"), "late_success"].to_numpy()
    values.loc[control, "late_success"] = td3 + np.where(np.arange(14) % 2 == 0, 0.15, -0.15)  # neither way
    values.to_csv(export, index=False)
    text = third_text(read_third_study(root, export))
    assert (
        "and it goes on until its positive control is decided, as the plan's rule says: of the runs up to look 2"
        in text
    )
    assert text.count("(decided at look 1)") == 2 and "not detected yet on the late share" in text


def test_a_handicap_that_does_not_lower_td3_is_said_to_leave_the_study_unvouched(data):
    root, write_plan = data
    write_plan()
    export = root / "tables" / "confirmatory_third_endpoints.csv"
    _endpoints(14, 0.3, -0.3, 0.05).to_csv(export, index=False)  # the "handicap" beats TD3
    study = read_third_study(root, export)
    assert study.reading.control["late_success"] == "inferior" and not study.control_detected
    text = third_text(study)
    assert (
        "**worse than its handicap** on the late share" in text and "On the first half's share it is inferior" in text
    )


def test_a_stopped_study_reads_the_papers_fig9_claim_where_the_plan_names_its_endpoint(tmp_path, sequential_plan):
    root = tmp_path / "data"
    (root / "confirmatory_third").mkdir(parents=True)
    score = {"late_score": {"smallest_effect": 0.0018, "margin": 0.0018}}
    plan = sequential_plan(lambda plan: {"secondary_endpoints": plan["secondary_endpoints"] | score})
    shutil.copy(plan, root / "confirmatory_third" / "preregistration.yaml")
    export = tmp_path / "endpoints.csv"
    values = _endpoints(14, 0.3, 0.3, 0.05)
    values["late_score"] = values["late_success"] / 100  # ATRTD3 about +40% over TD3's mean
    values.to_csv(export, index=False)
    study = read_third_study(root, export)
    (claim,) = study.claims
    assert claim.claim == "score_improvement" and claim.high < 49.89 and claim.verdict == "not reproduced"
    assert (
        f"- The paper's Fig. 9 claim `score_improvement` (at least +49.89%): ATRTD3's mean improves on TD3's by "
        f"{claim.value:+.1f}% [{claim.low:+.1f}%, {claim.high:+.1f}%], **not reproduced**."
    ) in third_text(study)


def test_a_study_that_ends_at_its_last_look_undecided_says_inconclusive_and_control_not_detected(data):
    root, write_plan = data
    write_plan()
    export = root / "tables" / "confirmatory_third_endpoints.csv"
    _endpoints(28, 0.0, 0.0, 0.6, seed=1).to_csv(export, index=False)
    study = read_third_study(root, export)
    assert study.reading.stopped_at == 3 and study.reading.control["late_success"] == "open"
    text = third_text(study)
    assert "and it stopped at look 3" in text and "**inconclusive** at 28 seeds" in text
    assert "**not detected** on the late share: the study did not show that it could see an effect" in text
    assert "- Secondaries, read once on the stopping look's 28 seeds per arm" in text


def _answer_of(data, values):
    """The three studies' answer with the deciding study read from planted ``values`` (its plan like the
    deciding one), the two earlier studies and the accepted base from the committed tables."""
    from pathlib import Path

    from replication.publish.base_pilot import read_readings
    from replication.publish.second_study import read_studies
    from replication.publish.third_study import three_studies_answer

    committed = Path(__file__).resolve().parents[2] / "data"
    root, write_plan = data
    write_plan()
    export = root / "tables" / "confirmatory_third_endpoints.csv"
    values.to_csv(export, index=False)
    study = read_third_study(root, export)
    base = next(r for r in read_readings(committed / "tables" / "base_pilot_endpoints.csv") if r.verdict.accepted)
    return study, three_studies_answer(study, read_studies(committed), base)


def _plain(answer):
    """The headline and the plain sentences under it."""
    return answer.split("\n\n")[0]


def test_the_three_studies_answer_leads_with_the_deciding_study_in_plain_words_without_p_values(data):
    import re

    study, text = _answer_of(data, _endpoints(14, 0.3, 0.3, 0.05))
    late, early = study.comparison
    plain = _plain(text)
    assert plain.startswith(
        "**ATRTD3 beat TD3.** In the deciding study, on a base where TD3 learns, both trained on the same seeds, "
        "read on 14 of them per algorithm, where the pre-registered rule stopped the study;"
    )
    late_range = f"({100 * late.low:+.1f} to {100 * late.high:+.1f} points)"
    assert f"succeeded in {100 * late.mean:.0f} points more of its late episodes {late_range}" in plain
    assert f"and in {100 * early.mean:.0f} points more over the first half of training" in plain
    assert plain.endswith(
        "By the pre-registered rule the difference in the late share is clear of chance; the difference in speed is "
        "clear of chance, and a handicap of about the smallest effect of interest planted in TD3 was detected on both "
        "primaries, so the study could see an effect that large."
    )
    assert len(re.findall(r"\.(\s|$)", plain.split("** ", 1)[1])) == 3 and not re.search(r"\bp\b|TOST", plain)
    rows = [line for line in text.splitlines() if line.startswith("| deciding, ")]
    shown = f"{late.mean:+.3g} [{late.low:+.3g}, {late.high:+.3g}]"
    assert rows[0] == f"| deciding, primary | late-window Case-1 share | {shown} | better |"
    assert [r.split(" | ")[0] for r in rows] == ["| deciding, primary"] * 2 + ["| deciding, secondary"] * 2
    assert "| second, primary | episodes to a rolling Case-1 share of 50%" in text and "| first, primary |" in text
    assert "not adjusted for its stop at look 1 of 3" in text and "TD3 collapsing on 0 of 16 pilot seeds" in text
    assert "TD3 itself collapsed on 17 of its 42 seeds" in text and "The first pre-registered study (26 seeds" in text
    assert "Deviation" not in text


def test_the_three_studies_answer_reads_the_stopping_looks_seeds_and_names_looks_trained_past_it(data):
    study, text = _answer_of(data, _endpoints(28, 0.3, 0.3, 0.05))  # 28 seeds trained, stopped at look 1
    assert study.reading.stopped_at == 1 and study.seeds_read == 14 and study.reading.beyond_stop == 2
    assert "read on 14 of them per algorithm, where the pre-registered rule stopped the study" in text
    assert (
        "Deviation: 2 looks trained after the study stopped; the verdicts and intervals are the stopping look's."
        in text
    )


def test_the_three_studies_answer_counts_equivalence_only_where_the_control_was_detected(data):
    import re

    study, text = _answer_of(data, _endpoints(28, 0.0, 0.0, 0.001))  # equivalent; the control planted nothing
    assert not study.control_detected
    assert _plain(text).startswith("**ATRTD3 was not shown to beat TD3.**")
    assert (
        "By the pre-registered rule the difference in the late share is smaller than its margin; the difference in "
        "speed is smaller than its margin, and a handicap" in text
    )
    assert "was not detected, which qualifies every verdict of no difference." in text
    assert "| deciding, primary | late-window Case-1 share |" in text and "| equivalent within ±0.126 |" in text
    assert not re.search(r"[-+]0(?![.\d])", _plain(text))  # no signed whole zero: about as many, ends at a decimal
    assert "ATRTD3 succeeded in about as many of its late episodes" in text
    study, detected = _answer_of(data, _endpoints(28, 0.0, 0.3, 0.001))  # the same, the control planted
    assert study.control_detected and study.reading.control["early_success"] == "superior"
    assert _plain(detected).startswith(
        "**ATRTD3 was not shown to beat TD3, and any difference is smaller than the pre-registered margins.**"
    )
    _, one = _answer_of(data, _endpoints(28, 0.01, 0.3, 0.001))  # a point more, a point in words
    assert "ATRTD3 succeeded in 1 point more of its late episodes" in one


@pytest.mark.parametrize(
    ("late", "early", "said"),
    [
        ("superior", "open", "the difference in the late share is clear of chance; the difference in speed is neither "
         "clear of chance nor shown smaller than its margin at 28 seeds"),
        ("equivalent", "open", "the difference in the late share is smaller than its margin; the difference in speed "
         "is neither clear of chance nor shown smaller than its margin at 28 seeds"),
        ("open", "inferior", "the difference in the late share is neither clear of chance nor shown smaller than its "
         "margin at 28 seeds; the difference in speed is clear of chance"),
    ],
)  # fmt: skip
def test_each_primarys_decision_has_its_own_clause_in_every_combination(data, late, early, said):
    from dataclasses import replace

    study, _ = _answer_of(data, _endpoints(28, 0.0, 0.0, 0.6, seed=1))  # stops at look 3
    decided = replace(study.reading, decisions={"late_success": late, "early_success": early})
    study = replace(study, reading=decided)
    text = _three(study)
    assert f"By the pre-registered rule {said}, and a handicap" in text
    assert "is clear of chance nor" not in text and "the one in" not in text


def test_a_control_found_on_one_primary_qualifies_the_other(data):
    from dataclasses import replace

    study, _ = _answer_of(data, _endpoints(28, 0.0, 0.0, 0.001))
    control = {"late_success": "superior", "early_success": "equivalent"}
    decisions = {"late_success": "equivalent", "early_success": "equivalent"}
    study = replace(study, reading=replace(study.reading, control=control, decisions=decisions))
    text = _three(study)
    assert (
        "was detected on the late share but not on speed, which qualifies a verdict of no difference on speed." in text
    )
    assert _plain(text).startswith("**ATRTD3 was not shown to beat TD3.**")  # speed's equivalence unvouched


def _three(study):
    """The three studies' answer of ``study``, with the committed earlier studies and base."""
    from pathlib import Path

    from replication.publish.base_pilot import read_readings
    from replication.publish.second_study import read_studies
    from replication.publish.third_study import three_studies_answer

    committed = Path(__file__).resolve().parents[2] / "data"
    base = next(r for r in read_readings(committed / "tables" / "base_pilot_endpoints.csv") if r.verdict.accepted)
    return three_studies_answer(study, read_studies(committed), base)


def test_the_three_studies_answer_says_inconclusive_at_the_last_look_and_waits_while_the_study_goes_on(data):
    from pathlib import Path

    from replication.publish.base_pilot import read_readings
    from replication.publish.second_study import read_studies
    from replication.publish.third_study import three_studies_answer

    study, text = _answer_of(data, _endpoints(28, 0.0, 0.0, 0.6, seed=1))
    assert study.reading.stopped_at == 3
    assert "the difference in speed is neither clear of chance nor shown smaller than its margin at 28 seeds" in text
    root, _ = data
    export = root / "tables" / "confirmatory_third_endpoints.csv"
    _endpoints(21, 0.0, 0.0, 0.6, seed=1).to_csv(export, index=False)
    going = read_third_study(root, export)
    committed = Path(__file__).resolve().parents[2] / "data"
    base = next(r for r in read_readings(committed / "tables" / "base_pilot_endpoints.csv") if r.verdict.accepted)
    with pytest.raises(ValueError, match="has not stopped yet"):
        three_studies_answer(going, read_studies(committed), base)


def test_the_readme_answers_from_the_second_study_until_the_deciding_one_stops_then_from_all_three(data):
    """``replicate readme``'s answer block on a copy of the committed tables: the second study's
    answer while the deciding study has no plan or goes on, the three studies' once it stopped."""
    from pathlib import Path

    from replication.publish.readme import TABLES

    committed = Path(__file__).resolve().parents[2] / "data"
    root, write_plan = data
    shutil.copytree(committed / "tables", root / "tables", dirs_exist_ok=True)
    (root / "tables" / "confirmatory_third_endpoints.csv").unlink(missing_ok=True)
    for name in ("confirmatory", "confirmatory_second"):
        (root / name).mkdir(exist_ok=True)
        shutil.copy(committed / name / "preregistration.yaml", root / name / "preregistration.yaml")
    source, answer = TABLES["answer"]
    table = root / Path(source).relative_to("data")
    second = answer(table)
    assert "Until it reports, the answer above is the second study's." in second
    write_plan()
    export = root / "tables" / "confirmatory_third_endpoints.csv"
    _endpoints(21, 0.0, 0.0, 0.6, seed=1).to_csv(export, index=False)  # it goes on after look 2
    said = second.split(" Until it reports, the answer above is the second study's.")[0]
    going = answer(table).removeprefix(said)  # the second study's answer, then the looks read so far
    assert going.startswith(" Its look 2 of 3 (21 seeds per algorithm) is read, and it goes on: by its pre-registered")
    assert going.endswith(". Until it stops, the answer above is the second study's.\n")
    _endpoints(14, 0.3, 0.3, 0.05).to_csv(export, index=False)  # it stops at look 1
    three = answer(table)
    assert three.startswith("**ATRTD3 beat TD3.** In the deciding study, on a base where TD3 learns")
    assert "| deciding, primary |" in three and "| second, primary |" in three and "Until it reports" not in three


def test_an_equivalence_on_the_late_share_that_the_ceiling_made_is_said_as_not_worse_only(data):
    values = _endpoints(28, 0.0, 0.3, 0.001)  # equivalent, the control planted and detected
    values["late_success"] = np.minimum(values["late_success"] + 0.14, 1.0)  # TD3 near 0.89: no room for +0.126
    study, text = _answer_of(data, values)
    assert study.reading.decisions["late_success"] == "equivalent" and not study.late_gain_reachable
    assert study.control_detected and study.reading.stopped_at == 1 and study.seeds_read == 14
    td3 = values[(values["arm"] == "comparison") & (values["algorithm"] == "td3")]
    assert study.td3_late_mean == pytest.approx(td3["late_success"].iloc[:14].mean())  # the first look's seeds
    assert "| equivalent within ±0.126 † |" in text
    assert "By the pre-registered rule ATRTD3 is not worse on the late share by more than its margin (†);" in text
    headroom = f"{study.td3_late_mean:.3f}, leaves {1 - study.td3_late_mean:.3f} below the ceiling of 1"
    assert f"† TD3's mean late share here, {headroom}, less than the margin of 0.126" in text
    assert "(nor of the paper's 15.90%)" in text
    assert _plain(text).startswith("**ATRTD3 was not shown to beat TD3.**")  # the ceiling's equivalence not counted
    assert (
        f"- The late share's equivalence is one-sided in effect: TD3's mean late share, {headroom}, less than the "
        "margin, so a gain of the margin could not happen; the verdict says that ATRTD3 is not worse by more than "
        "0.126."
    ) in third_text(study)
    _, room = _answer_of(data, _endpoints(28, 0.0, 0.3, 0.001))  # TD3 near 0.75: a gain of the margin could happen
    assert "†" not in room and "any difference is smaller than the pre-registered margins" in room


def test_a_decision_whose_interval_lies_within_the_margin_is_said_to_be_by_less_than_it(data):
    from dataclasses import replace

    study, _ = _answer_of(data, _endpoints(14, 0.3, 0.3, 0.05))  # both better
    late, early = study.comparison
    study = replace(study, comparison=(replace(late, mean=0.05, low=0.02, high=0.08), early))
    text = _three(study)
    assert (
        "| deciding, primary | late-window Case-1 share | +0.05 [+0.02, +0.08] | better, by less than the margin |"
        in text
    )
    assert (
        "| deciding, primary | Case-1 share over the first 50% of training |" in text
        and text.count("by less than") == 1
    )


def test_while_the_study_goes_on_the_answer_says_what_its_rule_decided_at_the_looks_read(data):
    """A primary decided at look 1 (ATRTD3's first-half share 0.2 below TD3's on every seed, p 6.1e-5
    against a threshold of 4.1e-4) stands in the answer while the late share and the control are open;
    the second study's answer stays the answer. A stopped study answers from all three instead."""
    from pathlib import Path

    from replication.publish.base_pilot import read_readings
    from replication.publish.second_study import read_studies, two_studies_answer

    committed = Path(__file__).resolve().parents[2] / "data"
    root, write_plan = data
    write_plan()
    values = _endpoints(14, 0.0, 0.0, 0.6, seed=1)
    td3, atrtd3 = ((values["arm"] == "comparison") & (values["algorithm"] == a) for a in ("td3", "atrtd3"))
    values.loc[atrtd3, "early_success"] = values.loc[td3, "early_success"].to_numpy() - 0.2
    export = root / "tables" / "confirmatory_third_endpoints.csv"
    values.to_csv(export, index=False)
    going = read_third_study(root, export)
    assert going.reading.decisions == {"late_success": "open", "early_success": "inferior"}
    assert not going.reading.stopped
    base = next(r for r in read_readings(committed / "tables" / "base_pilot_endpoints.csv") if r.verdict.accepted)
    text = two_studies_answer(read_studies(committed), base, going_sentence(going))
    late = next(e for e in going.comparison if e.endpoint == "late_success")
    assert (
        "Its look 1 of 3 (14 seeds per algorithm) is read, and it goes on: by its pre-registered rule the late share"
        f" is not decided yet (late-window Case-1 share, {100 * late.mean:+.1f} points"
    ) in text
    early = "Case-1 share over the first 50% of training, -20.0 points [-20.0, -20.0]"
    assert f"; ATRTD3 is worse on speed ({early})." in text
    assert text.startswith("**ATRTD3 was not shown to beat TD3.** Both trained on the same 42 seeds")
    _answer_of(data, _endpoints(14, 0.3, 0.3, 0.05))  # it stops at look 1
    with pytest.raises(ValueError, match="must have a look read and go on"):
        going_sentence(read_third_study(root, export))
