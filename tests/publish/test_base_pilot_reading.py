"""The base pilot's reading in words (issue 42): accepted or not by the declared rule, the horizon
levelled or not, and each candidate endpoint's mean and SD, from hand-made endpoints."""

import numpy as np
import pandas as pd
import pytest

from replication.experiments.readings import BASE_PILOT_SEEDS
from replication.publish.base_pilot import base_reading, base_text, read_base_pilot

LEVELLING = pd.Series([0.1, 0.3, 0.5, 0.6, 0.7, 0.75, 0.76, 0.77, 0.775, 0.78], index=range(500, 5001, 500))


def _endpoints(collapses: int = 0, greedy: float = 0.9) -> pd.DataFrame:
    n = len(BASE_PILOT_SEEDS)
    late = np.linspace(0.7, 0.9, n)
    return pd.DataFrame(
        {
            "late_success": late,
            "greedy_success": np.full(n, greedy),
            "episodes_to_50": np.linspace(500, 1500, n),
            "log_episodes_to_50": np.log(np.linspace(500, 1500, n)),
            "early_success": np.full(n, 0.4),
            "collapsed": np.arange(n) < collapses,
            "learned": (late >= 0.8) & (greedy >= 0.8),
        },
        index=pd.Index(BASE_PILOT_SEEDS, name="group"),
    )


def test_an_accepted_base_that_levels_off_says_so_with_its_numbers():
    from replication.analysis.base_pilot import CANDIDATE_ENDPOINTS
    from replication.publish.base_pilot import ENDPOINT_LABELS

    assert tuple(ENDPOINT_LABELS) == CANDIDATE_ENDPOINTS  # every candidate worded, none more
    text = base_text([base_reading(_endpoints(collapses=1), LEVELLING)])
    assert text.startswith(
        "**The base `td3_256` is accepted** (TD3 with the TD3 reference's 256-256 networks) by the rule committed "
        "before its new runs were read"
    )
    assert text.endswith("**The deciding study's base is `td3_256`**, the first of the candidates tried in turn "
                         "(`td3_256`, `td3_256_scaled`, `td3_128`) that the rule accepts.\n")  # fmt: skip
    assert "1 of 16 seeds collapsed, the median greedy late success is 0.90, and 8 of 16 seeds learned" in text
    assert "TD3's curve levels off at 4,500 episodes" in text and "failed on" not in text
    assert "| 4,500 | 0.78 | +0.015 |" in text and "| 500 | 0.10 | – |" in text  # 0.775 − 0.76
    assert "| late-window Case-1 share | 0.800 | 0.063 |" in text  # SD of 16 evenly from 0.7 to 0.9, ddof 1
    assert "| episodes to a rolling 50% share | 1,000 | 317 |" in text
    # 15.90% of the mean late share 0.800
    assert "(15.90% of TD3's level, our reading) is a difference of +0.127 in the late-window share" in text


def test_a_rejected_base_names_what_it_failed_on_and_a_rising_curve_is_said_to_rise():
    rising = pd.Series(np.linspace(0.1, 0.8, 10), index=range(500, 5001, 500))
    text = base_text([base_reading(_endpoints(collapses=3, greedy=0.7), rising)])
    assert text.startswith("**The base `td3_256` is not accepted**")
    assert "**No base is accepted yet.** The next candidate is `td3_256_scaled`, TD3 with 256-256 networks" in text
    assert "It failed on: 3 of 16 seeds collapsed (at most 1); median greedy late success 0.70 (at least 0.8)." in text
    assert "has not levelled off by 5,000 episodes" in text and "a curve still rising" in text


def test_a_dip_that_the_rule_reads_as_levelling_is_said_to_rise_again():
    """The 256-256 pilot's case: the median dips at 3,000 episodes, so the rule stops at 3,500, and
    the curve then rises by 0.14."""
    dip = pd.Series([0.13, 0.34, 0.43, 0.48, 0.57, 0.54, 0.58, 0.62, 0.69, 0.72], index=range(500, 5001, 500))
    text = base_text([base_reading(_endpoints(), dip)])
    assert "levels off at 3,500 episodes by the rule" in text
    assert "It rises again after that, by +0.14 to 5,000 episodes: the rule read a dip, not a plateau" in text
    assert "rises again" not in base_text([base_reading(_endpoints(), LEVELLING)])


def test_no_reading_until_every_seed_is_in_and_the_docs_block_reads_the_exports(tmp_path):
    with pytest.raises(ValueError, match="the base pilot is not complete: seeds \\[139, 140"):
        base_reading(_endpoints().drop(index=[139, 140]), LEVELLING)
    rejected, accepted = _endpoints(collapses=2), _endpoints()
    pd.concat({"td3_256_scaled": accepted, "td3_256": rejected}, names=["setting"]).reset_index("setting").to_csv(
        tmp_path / "base_pilot_endpoints.csv"
    )
    windows = LEVELLING.rename("median_success").rename_axis("episode")
    pd.concat({"td3_256": windows, "td3_256_scaled": windows}, names=["setting"]).reset_index("setting").to_csv(
        tmp_path / "base_pilot_windows.csv"
    )
    text = read_base_pilot(tmp_path / "base_pilot_endpoints.csv")  # read in the order tried, not as stored
    assert text == base_text(
        [base_reading(rejected, LEVELLING, "td3_256"), base_reading(accepted, LEVELLING, "td3_256_scaled")]
    )
    assert text.index("**The base `td3_256` is not accepted**") < text.index(
        "**The base `td3_256_scaled` is accepted**"
    )
    assert "**The deciding study's base is `td3_256_scaled`**" in text


def test_when_every_candidate_fails_the_words_say_the_study_has_no_base():
    failed = [base_reading(_endpoints(collapses=2), LEVELLING, c) for c in ("td3_256", "td3_256_scaled", "td3_128")]
    text = base_text(failed)
    assert text.rstrip().endswith("the deciding study has no base on which TD3 learns by the declared rule.")
    assert text.count("is not accepted**") == 3 and "next candidate" not in text


def test_the_deciding_design_block_gives_the_margins_and_the_speed_choice_of_the_committed_pilot():
    """The declared design on the committed base-pilot export: margins, the two candidates' noise
    and the looks' thresholds, each recomputed here from the CSV with pandas and scipy."""
    from pathlib import Path

    from scipy import stats

    from replication.analysis.claims import claimed
    from replication.publish.readme import TABLES

    export = Path(__file__).resolve().parents[2] / "data" / "tables" / "base_pilot_endpoints.csv"
    source, write = TABLES["deciding-design"]
    assert export.as_posix().endswith(source)
    text = write(export)
    pilot = pd.read_csv(export).query("setting == 'td3_256_scaled'")
    late = claimed("joint_stability_improvement") / 100 * pilot["late_success"].mean()
    assert f"margin of {late:+.3f}" in text and f"margin of {0.25 * pilot['early_success'].mean():+.3f}" in text
    early_noise = pilot["early_success"].std() / (0.25 * pilot["early_success"].mean())
    time_noise = np.log(pilot["episodes_to_50"]).std() / np.log(4 / 3)
    assert f"is {early_noise:.2f} such improvements, the log time's {time_noise:.2f}" in text
    assert early_noise < time_noise  # so speed is the first half's share
    first = 2 - 2 * stats.norm.cdf(stats.norm.ppf(1 - 0.0125 / 2) / np.sqrt(0.5))  # Lan-DeMets O'Brien-Fleming
    assert f"thresholds {first:.2g}, " in text and "seeds 145–150" in text
    bullets = [line.split("**")[1] for line in text.splitlines() if line.startswith("- **")]
    assert bullets == ["Two primaries.", "Looks.", "Size.", "Positive control.", "Secondaries", "Negative control."]
