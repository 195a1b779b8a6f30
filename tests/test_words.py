"""The words after each figure and table are computed from its numbers (issue 12)."""

import pandas as pd

from replication import words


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
