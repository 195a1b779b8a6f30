"""The calibration read (issue 30): each handicap against TD3's base, seed by seed, and the one the
second plan plants."""

import numpy as np
import pandas as pd
import pytest

from replication.analysis.calibration import calibration_table, chosen_handicap
from replication.analysis.confirmatory import power
from replication.experiments.calibration import FRACTIONS, setting_name


def _values(effects, rng, seeds=8):
    """Per-seed endpoints of the calibration's settings: the base drawn, each handicap the base plus its effect."""
    base = rng.uniform(0.5, 0.8, seeds)
    speed = rng.uniform(1000, 2000, seeds)
    rows = []
    for fraction in (0.0, *FRACTIONS):
        late = base + effects.get(fraction, 0.0) + rng.normal(0, 0.05, seeds)
        slow = speed - 4000 * effects.get(fraction, 0.0) + rng.normal(0, 100, seeds)  # a handicap: more episodes
        rows += [
            {"setting": setting_name(fraction), "algorithm": "td3", "group": 131 + i,
             "late_success": late[i], "restricted_episodes_to_50": slow[i]}
            for i in range(seeds)
        ]  # fmt: skip
    return pd.DataFrame(rows).set_index(["setting", "algorithm", "group"])


def test_each_handicap_is_read_against_the_base_seed_by_seed_and_the_nearest_to_the_effect_is_chosen():
    rng = np.random.default_rng(0)
    values = _values({0.25: -0.05, 0.5: -0.14, 0.75: -0.3}, rng)
    table = calibration_table(values, seeds=42, n_simulations=500)
    assert list(table["fraction"]) == [0.25, 0.25, 0.5, 0.5, 0.75, 0.75]
    late = table[table["endpoint"] == "late_success"].set_index("fraction")
    assert late.loc[0.75, "mean_difference"] == pytest.approx(-0.3, abs=0.06) and late.loc[0.75, "seeds_worse"] == 8
    d = (values.loc["td3_lr_50", "late_success"] - values.loc["td3_base", "late_success"]).to_numpy()
    assert late.loc[0.5, "mean_difference"] == pytest.approx(d.mean()) and late.loc[0.5, "sd"] == pytest.approx(
        np.std(d, ddof=1)
    )
    assert late.loc[0.5, "power"] == power(d, d.mean(), 42, 0.05, 500, 0)  # resampled as they are, not shifted
    slow = table[table["endpoint"] == "restricted_episodes_to_50"].set_index("fraction")
    assert slow.loc[0.75, "seeds_worse"] == 8  # more episodes to 50% is worse
    assert chosen_handicap(table, 0.15) == 0.5
    assert chosen_handicap(table, 0.3) == 0.75 and chosen_handicap(table, 0.0) == 0.25
