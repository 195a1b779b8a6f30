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


def test_the_deciding_calibration_reads_each_lr_factor_against_the_held_out_base_and_plants_the_nearest():
    from replication.analysis.calibration import chosen_factor, deciding_calibration_table
    from replication.experiments.calibration import DECIDING_FACTORS, deciding_setting_name

    rng = np.random.default_rng(1)
    late, early = rng.uniform(0.6, 0.9, 6), rng.uniform(0.3, 0.45, 6)
    effects = {0.7: -0.04, 0.5: -0.11, 0.25: -0.3}
    rows = [{"setting": "td3_base", "algorithm": "td3", "group": 145 + i, "late_success": late[i],
             "early_success": early[i]} for i in range(6)]  # fmt: skip
    for factor in DECIDING_FACTORS:
        rows += [{"setting": deciding_setting_name(factor), "algorithm": "td3", "group": 145 + i,
                  "late_success": late[i] + effects[factor] + rng.normal(0, 0.01),
                  "early_success": early[i] + effects[factor] / 2} for i in range(6)]  # fmt: skip
    values = pd.DataFrame(rows).set_index(["setting", "algorithm", "group"]).sort_index()
    table = deciding_calibration_table(values)
    assert list(table["factor"]) == [0.7, 0.7, 0.5, 0.5, 0.25, 0.25]
    by = table.set_index(["factor", "endpoint"])
    assert by.loc[(0.5, "early_success"), "mean_difference"] == pytest.approx(-0.055)
    assert by.loc[(0.25, "late_success"), "seeds_worse"] == 6 and by.loc[(0.7, "late_success"), "seeds"] == 6
    assert chosen_factor(table, 0.126) == 0.5  # -0.11 is nearest -0.126
    assert chosen_factor(table, 0.04) == 0.7
    tie = table.assign(mean_difference=[-0.1, 0, -0.2, 0, -0.5, 0])  # 0.7 and 0.5 equally near -0.15
    assert chosen_factor(tie, 0.15) == 0.7  # the milder


@pytest.mark.parametrize("kept", ["third_round", "defaults"])
def test_the_held_out_runs_at_the_kept_constants_are_the_deciding_configuration_on_seeds_145_to_150(
    monkeypatch, tmp_path, kept
):
    from replication.analysis.calibration import held_out_kept_specs
    from replication.experiments import constants

    monkeypatch.setitem(constants.CONSTANTS, "third_round", {"atrtd3": {"agent.tetanic_kappa": 0.3}, "td3": {}})
    monkeypatch.setitem(constants.DECIDING_KEPT, "atrtd3", kept)
    specs = held_out_kept_specs("atrtd3", tmp_path)
    assert [s.group for s in specs] == list(range(145, 151)) and {s.algorithm for s in specs} == {"atrtd3"}
    assert {s.study for s in specs} == {"third_tuned" if kept == "third_round" else "third_defaults"}
    kappa = {s.config.agent.tetanic_kappa for s in specs}
    assert kappa == ({0.3} if kept == "third_round" else {0.5})  # 0.5: the configuration's default
    assert all(s.directory.is_relative_to(tmp_path) for s in specs)


def test_the_held_out_runs_at_the_kept_constants_refuse_until_they_are_chosen(monkeypatch):
    from replication.analysis.calibration import held_out_kept_specs
    from replication.experiments import constants

    monkeypatch.delitem(constants.DECIDING_KEPT, "atrtd3", raising=False)
    with pytest.raises(ValueError, match="deciding constants of 'atrtd3' are not chosen yet; run: replicate held-out"):
        held_out_kept_specs("atrtd3")
