"""The words after each figure and table are computed from its numbers (issue 12)."""

import pandas as pd

from replication.publish import words


def _summary(success):
    rows = [
        {"group": g, "algorithm": a, "success_rate": s, "final_distance": 0.01 * (k + 1), "average_score": s}
        for g, by_algorithm in success.items()
        for k, (a, s) in enumerate(by_algorithm.items())
    ]
    return pd.DataFrame(rows).set_index(["group", "algorithm"])


def test_fig7_words_follow_the_table():
    summary = _summary(
        {
            1: {"atrtd3": 1.0, "td3": 0.5, "rtd3": 0.2, "ddpg": 0.0},
            2: {"atrtd3": 0.0, "td3": 0.5, "rtd3": 0.2, "ddpg": 0.1},
        }
    )
    text = words.fig7_words(summary)
    assert "ATRTD3 50%, DDPG 5%, TD3 50%, RTD3 20%" in text
    assert "highest late average score in 1 of 2 groups" in text
    # highest in both groups and lowest in none: counting the lowest (idxmin) would say 0 of 2
    middle = _summary(
        {
            1: {"atrtd3": 0.9, "td3": 0.5, "rtd3": 0.2, "ddpg": 0.0},
            2: {"atrtd3": 0.8, "td3": 0.5, "rtd3": 0.6, "ddpg": 0.1},
        }
    )
    assert "highest late average score in 2 of 2 groups" in words.fig7_words(middle)


def test_claims_and_sensitivity_words_count_what_the_tables_hold():
    report = pd.DataFrame({"verdict": ["reproduced", "not reproduced", "inconclusive (one seed per group)"]})
    assert "1 are reproduced, 1 not reproduced and 1 inconclusive" in words.claims_words(report)
    summary = pd.DataFrame(
        {"setting": ["defaults", "defaults", "off", "off"], "group": [1, 2, 1, 2], "success_rate": [0.1, 0.2, 0.9, 1.0]}
    ).set_index(["setting", "group"])
    assert "defaults: Group1 10%, Group2 20%; the best setting on average is 'off' (Group1 90%, Group2 100%)" in (
        words.sensitivity_words(summary)
    )


def test_fig9_and_fig11_words_count_the_comparisons():
    table = pd.DataFrame(
        {
            "group": [1, 1, 1],
            "versus": ["ddpg", "td3", "rtd3"],
            "score": [60.0, 10.0, -5.0],
            "stability": [95.0, 0.0, 1.0],
        }
    )
    text = words.fig9_words(table)
    assert "49.89% on the average score in 1 of 3" in text and "89.27% on stability in 1" in text
    ours = pd.DataFrame(
        {"group": [1, 1], "versus": ["ddpg", "td3"], "skill_level": [5.0, -1.0], "stability": [-3.0, -2.0]}
    )
    paper = pd.DataFrame(
        {"group": [1, 1], "versus": ["ddpg", "td3"], "skill_level": [80.0, 90.0], "stability": [40.0, -5.0]}
    )
    text = words.fig11_words(ours, paper)
    assert "skill level: ATRTD3 improves on 1 of 2 comparisons, the paper's sign in 1" in text
    assert "stability: ATRTD3 improves on 0 of 2 comparisons, the paper's sign in 1" in text


def test_the_shared_paragraph_states_the_profiles_own_values():
    text = words.ours_not_the_papers("paper", 25, 0.2)
    assert "profile `paper`: 3,000 episodes per run, 256-256 networks" in text
    assert "(25 episodes)" in text and "the last 20% of episodes" in text
    assert "These runs train in the native kernels, whose bytes repeat only on the kind of CPU" in text
    quick = words.ours_not_the_papers("quick", 50, 0.1)
    assert "These runs train in the portable kernels, so that they repeat byte for byte on any x86-64" in quick


def _by_group_and_algorithm(values: dict[tuple[int, str], dict[str, float]]) -> pd.DataFrame:
    index = pd.MultiIndex.from_tuples(list(values), names=["group", "algorithm"])
    return pd.DataFrame(list(values.values()), index=index)


def test_fig8_and_fig10_words_compare_the_algorithms_per_group():
    spread = _by_group_and_algorithm(
        {
            (1, "atrtd3"): {"average_score_std": 0.1, "final_distance_std": 0.3},
            (1, "ddpg"): {"average_score_std": 0.2, "final_distance_std": 0.2},
            (1, "td3"): {"average_score_std": 0.05, "final_distance_std": 0.2},
            (2, "atrtd3"): {"average_score_std": 0.1, "final_distance_std": 0.1},
            (2, "ddpg"): {"average_score_std": 0.3, "final_distance_std": 0.2},
            (2, "td3"): {"average_score_std": 0.2, "final_distance_std": 0.2},
        }
    )
    text = words.fig8_words(spread)
    assert "varies less than DDPG's in 2 of 2 groups and its final distance in 1 of 2" in text
    assert "varies least of the four algorithms in 1 of 2 groups" in text
    magnitude = _by_group_and_algorithm(
        {
            (1, "atrtd3"): {"abs_omega_base": 0.01, "abs_omega_elbow": 0.06},
            (1, "td3"): {"abs_omega_base": 0.02, "abs_omega_elbow": 0.02},
            (2, "atrtd3"): {"abs_omega_base": 0.01, "abs_omega_elbow": 0.01},
            (2, "td3"): {"abs_omega_base": 0.04, "abs_omega_elbow": 0.04},
        }
    )
    text = words.fig10_words(magnitude, 0.05)
    assert "Group1: TD3, Group2: ATRTD3" in text and "3 of the 4 group × algorithm means lie below ξ = 0.05" in text
    assert text.endswith("so the stop threshold does not cap them all.")
    assert "measure the episode's end more than the algorithm" in words.fig10_words(magnitude, 0.1)


def test_joint_table_words_count_the_joints_where_atrtd3_is_smallest():
    def table(rows: dict[str, list[float]]) -> pd.DataFrame:
        columns = ["base_mean", "base_variance", "elbow_mean", "elbow_variance"]
        return pd.DataFrame.from_dict(rows, orient="index", columns=columns)

    ours = table({"atrtd3": [-0.01, 1e-4, 0.04, 1e-5], "td3": [0.02, 1e-5, -0.03, 1e-4]})
    paper = table({"atrtd3": [0.001, 1e-6, 0.002, 1e-6], "td3": [0.003, 1e-5, 0.004, 1e-5]})
    text = words.joint_table_words(ours, paper, 2, 0.05)
    assert text.startswith("Group2: ATRTD3 has the smallest |mean| on 1 of 2 joints and the smallest variance on 1")
    assert "(the paper: 2 and 2)" in text and "10^-2 rad/s, the paper's of 10^-3" in text
    assert "every |mean| of ours lies below ξ = 0.05" in text
    assert "some of ours reach ξ = 0.03" in words.joint_table_words(ours, paper, 2, 0.03)


def test_environment_words_check_the_cases_and_the_solvability():
    outcomes = pd.Series([1, 2, 2], index=[1, 2, 3])
    text = words.environment_words(outcomes, 0.97, 1000)
    assert text.startswith("2 of the 3 scripted rollouts end in the case they were designed for")
    assert "97.0% of 1,000 targets" in text and ": it is)" in text
    assert ": it is not)" in words.environment_words(outcomes, 0.9, 1000)
    assert "tells the cases of Fig. 5 apart" not in text
    assert "tells the cases of Fig. 5 apart" in words.environment_words(pd.Series([1, 2], index=[1, 2]), 0.97, 10)


def test_table1_words_count_the_checks_and_scale_the_rounding_by_the_tolerance():
    limits = {"fk_vs_product": 1e-12, "determinant": 1e-12}
    text = words.table1_words({"fk_vs_product": 1e-15, "determinant": 1e-9}, limits, 0.5, 0.02)
    assert text.startswith("1 of the 2 numerical checks of the derived model pass (failing: determinant).")
    assert "at most 0.50 mm against the exact UR5 table, 2.5% of the task's 2 cm distance tolerance" in text


def test_the_shared_paragraph_names_the_reading_its_length_and_its_command():
    text = words.ours_not_the_papers("quick", 50, 0.1, "strict_stop")
    assert "(profile `study`, reading `strict_stop` (ξ = 0.005 rad/s" in text and "1,500 episodes per run" in text
    assert "`replicate study --readings strict_stop`" in text
    assert words.runs_source("quick", "strict_stop") == "reading 'strict_stop' of the readings study"
    assert words.runs_source("paper") == "profile 'paper'"


def test_no_sentence_of_a_results_block_or_a_notebooks_words_is_built_in_an_f_string():
    """The modules that write the README's and the docs' results blocks and the notebooks' words hand
    their numbers to templates (replication/publish/templates): an f-string there with four words or
    more outside an error message is a sentence in Python, and fails."""
    import ast
    import re
    from pathlib import Path

    import replication.publish as publish

    root = Path(publish.__file__).parent
    modules = ("readme", "study_words", "second_study", "third_study", "words", "base_pilot", "rows", "templates")
    found = []
    for name in modules:
        tree = ast.parse((root / f"{name}.py").read_text())
        errors = {id(n) for r in ast.walk(tree) if isinstance(r, ast.Raise) for n in ast.walk(r)}
        for node in ast.walk(tree):
            if isinstance(node, ast.JoinedStr) and id(node) not in errors:
                text = " ".join(v.value for v in node.values if isinstance(v, ast.Constant))
                if len(re.findall(r"[A-Za-z']{2,}", text)) >= 4:
                    found.append(f"{name}.py:{node.lineno}: {text!r}")
    assert not found, found


def test_a_number_that_rounds_to_zero_is_written_without_a_minus_sign():
    from replication.publish.templates import number

    assert [number(-0.4), number(-0.4, sign=True), number(-1.6), number(-0.004, 2)] == ["0", "+0", "-2", "0.00"]
    assert number(1504.2) == "1,504" and number(0.049, 2, sign=True) == "+0.05"
