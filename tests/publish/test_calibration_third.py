"""The deciding calibration's block (readme.calibration_third_text): how far it is, then each handicap
against TD3's held-out base and the factor the plan plants, with whether it lies above or below the
smallest effect of interest, on synthetic per-seed primaries whose effects are known."""

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from replication.experiments.calibration import DECIDING_FACTORS, deciding_setting_name
from replication.publish.readme import TABLES, calibration_third_text


def _values(effects: dict[float, float], noise: float = 0.02) -> pd.DataFrame:
    rng = np.random.default_rng(3)
    late, early = rng.uniform(0.6, 0.9, 6), rng.uniform(0.3, 0.45, 6)
    rows = [{"setting": "td3_base", "algorithm": "td3", "group": 145 + i, "late_success": late[i],
             "early_success": early[i]} for i in range(6)]  # fmt: skip
    for factor in DECIDING_FACTORS:
        shift = effects[factor] + rng.normal(0, noise, 6)
        shift += effects[factor] - shift.mean()  # the mean effect exactly as given
        rows += [{"setting": deciding_setting_name(factor), "algorithm": "td3", "group": 145 + i,
                  "late_success": late[i] + shift[i], "early_success": early[i] + shift[i] / 2}
                 for i in range(6)]  # fmt: skip
    return pd.DataFrame(rows).set_index(["setting", "algorithm", "group"]).sort_index()


def test_before_its_runs_the_block_says_how_far_the_calibration_is():
    assert "trains once the deciding constants are chosen" in calibration_third_text(None, 0.126, 0, 0)
    assert "has 7 of its 18 runs complete (seeds 145–150" in calibration_third_text(None, 0.126, 7, 18)
    assert TABLES["calibration-third"][0] == "data/calibration_third"


@pytest.mark.parametrize(
    ("effects", "chosen", "words"),
    [
        ({0.7: -0.04, 0.5: -0.14, 0.25: -0.3}, 0.5, "and within its 95% interval on these seeds"),
        ({0.7: -0.04, 0.5: -0.11, 0.25: -0.3}, 0.5, "and within its 95% interval on these seeds"),
        ({0.7: -0.04, 0.5: -0.17, 0.25: -0.3}, 0.5, "beyond it by 0.044, more than its 95% interval"),
        ({0.7: -0.09, 0.5: -0.2, 0.25: -0.3}, 0.7, "short of it by 0.036, more than its 95% interval"),
    ],
)
def test_the_block_plants_the_factor_nearest_the_margin_and_says_on_which_side(effects, chosen, words):
    values = _values(effects)
    text = calibration_third_text(values, 0.126, 18, 18)
    assert f"The plan plants the factor {chosen:g}: its mean effect on the late share, {effects[chosen]:+.3f}," in text
    assert words in text and "nearest -0.126" in text
    table_rows = [line for line in text.splitlines() if line.startswith("| 0.")]
    assert len(table_rows) == 2 * len(DECIDING_FACTORS)
    d = values.loc[(deciding_setting_name(chosen), "td3"), "late_success"].to_numpy()
    d = d - values.loc[("td3_base", "td3"), "late_success"].to_numpy()
    half = stats.t.ppf(0.975, 5) * d.std(ddof=1) / np.sqrt(6)
    assert f"(±{half:.3f})" in text and half < 0.03  # the side is named only beyond the interval
    named = "beyond it" in words or "short of it" in words
    assert ("planted above the smallest effect" in text or "planted below the smallest effect" in text) == named
