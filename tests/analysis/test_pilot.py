"""The pilot's analysis (replication.analysis.pilot): late-window shares per seed, when a setting 'learns',
the comparison with SB3, and the words computed from them."""

import numpy as np
import pandas as pd
import pytest

from replication.analysis import pilot
from replication.publish import study_words


def _logs(shares: dict[tuple[str, str], list[float]], episodes: int = 2000) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Runs whose last 10% of episodes succeed at the given shares (and fail before), with evaluations."""
    logs, evals = [], []
    for (setting, algorithm), values in shares.items():
        for group, share in zip(range(101, 101 + len(values)), values, strict=True):
            late = round(share * episodes * 0.1)
            success = np.zeros(episodes, dtype=bool)
            success[episodes - late :] = True
            keys = {"setting": setting, "algorithm": algorithm, "group": group}
            logs.append(pd.DataFrame({"episode": np.arange(1, episodes + 1), "success": success,
                                      "final_distance": 0.01}).assign(**keys))  # fmt: skip
            evals.append(
                pd.DataFrame({"env_steps": np.repeat([1000, 2000], 10), "success": share > 0.5}).assign(**keys)
            )
    return pd.concat(logs, ignore_index=True), pd.concat(evals, ignore_index=True)


def test_a_setting_learns_when_most_seeds_reach_the_bar_and_the_words_say_which():
    logs, evals = _logs(
        {
            ("td3_64", "td3"): [0.1, 0.2, 0.3, 0.9, 0.2],
            ("td3_128", "td3"): [0.9, 0.85, 0.95, 0.8, 0.1],
            ("td3_64_no_rewrite", "td3"): [0.1, 0.1, 0.2, 0.1, 0.3],
            ("td3_64_no_rewrite", "sb3_td3"): [0.8, 0.9, 0.7, 0.9, 0.95],
        }
    )
    measures = pilot.pilot_measures(logs, evals)
    assert measures.loc[("td3_64", "td3", 104), "late_success"] == pytest.approx(0.9)
    assert measures.loc[("td3_64", "td3", 104), "success_at_1500"] == 0  # nothing succeeds before the late window
    assert list(measures.index.get_level_values("setting").unique()) == ["td3_64", "td3_64_no_rewrite", "td3_128"]
    summary = pilot.pilot_summary(measures).set_index(["setting", "algorithm"])
    assert summary.loc[("td3_128", "td3"), "seeds_learned"] == 4 and summary.loc[("td3_128", "td3"), "learns"]
    assert not summary.loc[("td3_64", "td3"), "learns"]  # one seed of five is not 80%
    assert summary.loc[("td3_64", "td3"), "late_success_median"] == pytest.approx(0.2)
    contrasts = pilot.pilot_contrasts(measures, n_resamples=500)
    assert set(contrasts["contrast"]) == {
        "our TD3 vs SB3's, no rewrite",
        "the rewrite vs none",
        "128-128 vs 64-64 networks",
    }
    late = contrasts[
        (contrasts["contrast"] == "our TD3 vs SB3's, no rewrite") & (contrasts["measure"] == "late-window Case-1 share")
    ].iloc[0]
    assert late["seeds"] == 5 and late["poi"] < 0.1 and late["poi_high"] < 0.5  # SB3 better, said plainly
    assert late["difference"] == pytest.approx(0.16 - 0.85)  # paired means: 0.16 ours, 0.85 SB3's
    text = study_words.pilot_text(pilot.pilot_summary(measures), contrasts)
    assert "TD3 learns the paper-like task in `td3_128`" in text
    assert "- our TD3 vs SB3's, no rewrite (5 seeds): " in text and "the second is better" in text
    none = pilot.pilot_summary(measures.drop(index="td3_128", level="setting"))
    assert "In no setting of the pilot does TD3 learn" in study_words.pilot_text(none, contrasts.iloc[:0])


def test_the_held_out_comparison_says_what_tuning_bought_and_how_atrtd3_compares():
    rising = [0.5, 0.6, 0.7, 0.8, 0.9, 0.55]
    logs, evals = _logs(
        {
            ("tuned", "td3"): rising,
            ("defaults", "td3"): [v - 0.4 for v in rising],  # tuning bought +0.4 on every seed
            ("tuned", "atrtd3"): [v - 0.05 for v in rising],  # 0.05 behind TD3 on every seed
            ("defaults", "atrtd3"): [0.2, 0.1, 0.3, 0.6, 0.2, 0.1],
        }
    )
    measures = pilot.pilot_measures(logs, evals, order=["tuned", "defaults"])
    assert list(measures.index.get_level_values("setting").unique()) == ["tuned", "defaults"]
    assert list(measures.index.get_level_values("algorithm").unique()) == ["td3", "atrtd3"]  # the paper's order
    contrasts = pilot.held_out_contrasts(measures, n_resamples=500)
    late = contrasts[contrasts["measure"] == "late-window Case-1 share"].set_index("contrast")
    assert set(late.index) == {"td3: tuned vs defaults", "atrtd3: tuned vs defaults", "tuned: atrtd3 vs td3",
                               "defaults: atrtd3 vs td3"}  # fmt: skip
    assert late.loc["td3: tuned vs defaults", "difference"] == pytest.approx(0.4)
    assert late.loc["tuned: atrtd3 vs td3", "difference"] == pytest.approx(-0.05)
    text = study_words.held_out_text(pilot.pilot_summary(measures), contrasts)
    assert "- TD3: tuned 0.65 [" in text and "tuning bought +0.40 [+0.40, +0.40]" in text
    assert "the first is better" in text.split("- TD3: ")[1].split("\n")[0]
    assert "- tuned: atrtd3 vs td3, training episodes (the endpoint): -0.05 [-0.05, -0.05]" in text
    assert "the second is better" in text and "- tuned: atrtd3 vs td3, greedy evaluations (no noise): " in text
    assert "DDPG" not in text  # untrained cells are left out, not invented


def test_the_noise_confound_is_said_with_the_searched_values():
    constants = pd.DataFrame(
        {
            "algorithm": ["td3", "td3", "atrtd3"],
            "setting": ["agent.exploration_noise", "agent.actor_lr", "agent.tetanic_kappa"],
            "default": [0.1, 3e-4, 0.5],
            "tuned": [0.022, 2e-3, 0.6],
        }
    ).set_index(["algorithm", "setting"])
    text = study_words.noise_text(constants)
    assert "set it to TD3 0.022;" in text and "DDPG, RTD3, ATRTD3 did not search it and keeps 0.1" in text
