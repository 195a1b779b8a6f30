"""The positive control's calibration (issue 30): TD3's learning rates moved part of the way from
tuned to the defaults, in log space, on seeds that no other study uses."""

import math

import pytest

from replication.domain.agents.config import AgentConfig
from replication.experiments.calibration import (
    CALIBRATION_SEEDS,
    FRACTIONS,
    calibration_specs,
    handicapped_rates,
    setting_name,
)
from replication.experiments.readings import HELD_OUT_SEEDS, PILOT_SEEDS
from replication.experiments.seeds import SEED_BLOCKS

TUNED = {"agent.actor_lr": 2.6e-3, "agent.critic_lr": 7.7e-4, "agent.exploration_noise": 0.022}


def test_a_handicap_moves_the_rates_geometrically_from_tuned_to_the_defaults():
    defaults = AgentConfig()
    assert handicapped_rates(TUNED, 0.0) == pytest.approx({"agent.actor_lr": 2.6e-3, "agent.critic_lr": 7.7e-4})
    assert handicapped_rates(TUNED, 1.0) == pytest.approx(
        {"agent.actor_lr": defaults.actor_lr, "agent.critic_lr": defaults.critic_lr}
    )
    half = handicapped_rates(TUNED, 0.5)
    assert half["agent.actor_lr"] == pytest.approx(math.sqrt(2.6e-3 * defaults.actor_lr))
    assert half["agent.critic_lr"] == pytest.approx(math.sqrt(7.7e-4 * defaults.critic_lr))
    with pytest.raises(ValueError, match=r"fraction must lie in \[0, 1\], got 1.5"):
        handicapped_rates(TUNED, 1.5)


def test_the_calibration_trains_td3_at_its_base_and_each_handicap_on_seeds_of_its_own(tmp_path):
    specs = calibration_specs(TUNED, tmp_path)
    names = [setting_name(f) for f in (0.0, *FRACTIONS)]
    assert names == ["td3_base", "td3_lr_25", "td3_lr_50", "td3_lr_75"]
    assert len(specs) == len(names) * 8 and {s.algorithm for s in specs} == {"td3"}
    assert CALIBRATION_SEEDS == tuple(range(131, 139)) and set(CALIBRATION_SEEDS) <= set(SEED_BLOCKS["pilot"])
    assert not set(CALIBRATION_SEEDS) & (set(HELD_OUT_SEEDS) | set(PILOT_SEEDS))
    by_setting = {s.study: s.config.agent for s in specs}
    assert by_setting["td3_base"].actor_lr == 2.6e-3 and by_setting["td3_base"].exploration_noise == 0.022
    quarter = handicapped_rates(TUNED, 0.25)
    assert by_setting["td3_lr_25"].actor_lr == quarter["agent.actor_lr"]  # the float itself, not a rounding
    assert by_setting["td3_lr_75"].critic_lr < by_setting["td3_lr_25"].critic_lr < 7.7e-4
    assert {s.config.agent.exploration_noise for s in specs} == {0.022}  # the noise stays as tuned
    assert {s.config.episodes for s in specs} == {5000}
    with pytest.raises(ValueError, match=r"must give TD3's \['agent.exploration_noise'\]"):
        calibration_specs({k: v for k, v in TUNED.items() if k != "agent.exploration_noise"}, tmp_path)


def test_replicate_calibrate_waits_for_td3s_second_round_and_says_the_command(tmp_path, capsys):
    from replication.cli import main

    assert main(["calibrate", "--tuning", str(tmp_path), "--output", str(tmp_path / "out")]) == 2
    error = capsys.readouterr().err
    assert "(the calibration trains on TD3's best); run first: replicate tune --algorithm td3 --round second" in error
    assert not (tmp_path / "out").exists()


def test_the_deciding_calibration_scales_the_deciding_constants_rates_on_the_deciding_base(monkeypatch, tmp_path):
    """Issue 42: TD3 at the constants the deciding study keeps, its learning rates × 0.7, 0.5 and 0.25,
    its noise as kept, on the deciding base and the third round's held-out seeds (their base runs)."""
    from replication import cli
    from replication.experiments import commands, constants
    from replication.experiments.calibration import DECIDING_FACTORS, deciding_calibration_specs, scaled_rates
    from replication.experiments.readings import THIRD_HELD_OUT_SEEDS

    defaults = AgentConfig()
    assert scaled_rates({}, 0.5) == pytest.approx({"agent.actor_lr": 1.5e-4, "agent.critic_lr": 1.5e-4})
    assert scaled_rates(TUNED, 1.0) == pytest.approx({"agent.actor_lr": 2.6e-3, "agent.critic_lr": 7.7e-4})
    for bad in (0.0, 1.2):
        with pytest.raises(ValueError, match="factor must lie in"):
            scaled_rates(TUNED, bad)
    specs = deciding_calibration_specs({"agent.exploration_noise": 0.15}, tmp_path)
    assert sorted({s.study for s in specs}) == ["td3_lr_x25", "td3_lr_x50", "td3_lr_x70"]
    assert len(specs) == 3 * 6 and sorted({s.group for s in specs}) == list(THIRD_HELD_OUT_SEEDS)
    for spec in specs:
        factor = {"td3_lr_x25": 0.25, "td3_lr_x50": 0.5, "td3_lr_x70": 0.7}[spec.study]
        agent = spec.config.agent
        assert agent.actor_lr == pytest.approx(factor * defaults.actor_lr) and agent.exploration_noise == 0.15
        assert agent.hidden_sizes == (256, 256) and agent.normalize_critic_actions
    assert DECIDING_FACTORS == (0.7, 0.5, 0.25)
    seen = []
    monkeypatch.setattr(commands, "_study", lambda specs, options, output: seen.append((specs, output)) or 0)
    monkeypatch.setitem(constants.CONSTANTS, "deciding", {})  # before the held-out export
    assert cli.main(["calibrate", "--round", "third", "--output", str(tmp_path)]) == 2  # no deciding constants yet
    assert seen == []
    monkeypatch.setitem(constants.CONSTANTS, "deciding", {"td3": {"agent.actor_lr": 4e-4}})
    assert cli.main(["calibrate", "--round", "third", "--jobs", "1"]) == 0
    trained, output = seen[-1]
    assert output == "data/calibration_third" and len(trained) == 18
    assert {round(s.config.agent.actor_lr, 12) for s in trained} == {2.8e-4, 2e-4, 1e-4}
    assert sorted({s.config.agent.critic_lr for s in trained}) == pytest.approx([0.25 * 3e-4, 0.5 * 3e-4, 0.7 * 3e-4])
