"""The diagnostics log (replication.domain.agents.diagnostics, RunConfig.diagnostics_every): observation
only, the same bytes with and without it, and counts that follow the mechanisms that made them."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pandas as pd
import pytest

from replication.domain.agents.diagnostics import DIAGNOSTIC_COLUMNS, recent_observations
from replication.domain.agents.replay import ReplayBuffer
from replication.experiments.batch import train_batch
from replication.experiments.profiles import PROFILES
from replication.experiments.runs import RunSpec, config_hash
from replication.experiments.verify import run_digest

SMOKE = replace(PROFILES["smoke"], agent=replace(PROFILES["smoke"].agent, amnesia_threshold=0.1))
"""Amnesia often enough to fire within a smoke run."""


def test_recent_observations_are_each_seeds_last_stored_ones_wrapping_a_full_buffer():
    buffer = ReplayBuffer(2, obs_dim=1, act_dim=1, capacity=5)
    for t in range(7):  # seed 0 wraps around (7 rows in 5), seed 1 stores 7 too
        buffer.stage(np.array([[t], [10 + t]]), np.zeros((2, 1)), np.zeros(2), np.zeros((2, 1)), np.zeros(2, bool))
    buffer.end_episode(0)
    buffer.end_episode(1)
    obs = recent_observations(buffer, 3)
    assert obs[..., 0].tolist() == [[4.0, 5.0, 6.0], [14.0, 15.0, 16.0]]
    assert recent_observations(buffer, 99).shape == (2, 5, 1)


@pytest.mark.parametrize("algorithm", ["td3", "atrtd3"])
def test_diagnostics_change_no_byte_of_a_run(tmp_path, algorithm):
    plain = RunSpec("smoke", 1, algorithm, SMOKE, tmp_path / "plain")
    logged = RunSpec("smoke", 1, algorithm, replace(SMOKE, diagnostics_every=20), tmp_path / "logged")
    train_batch([plain])
    train_batch([logged])
    assert config_hash(plain.config) == config_hash(logged.config)
    assert run_digest(plain) == run_digest(logged)
    assert not plain.path(".diagnostics.csv").exists()
    diagnostics = pd.read_csv(logged.path(".diagnostics.csv"))
    assert list(diagnostics.columns) == list(DIAGNOSTIC_COLUMNS)
    assert (diagnostics["update"] % 20 == 0).all() and diagnostics["update"].is_monotonic_increasing
    assert diagnostics["plastic_norm"].gt(0).all() and (diagnostics["actor_norm"] > diagnostics["plastic_norm"]).all()
    assert diagnostics["saturation"].between(0, 1).all()
    if algorithm == "td3":
        assert (diagnostics[["amnesia_changed", "tetanic_changed", "rebirths"]] == 0).all().all()
    else:  # cumulative counts of what each mechanism changed
        assert diagnostics["amnesia_changed"].is_monotonic_increasing and diagnostics["amnesia_changed"].iloc[-1] > 0
        assert diagnostics["tetanic_changed"].is_monotonic_increasing and diagnostics["tetanic_changed"].iloc[-1] > 0


def test_the_plasticity_counts_follow_each_mechanism(tmp_path):
    """Tetanic stimulation off (κ = 0) changes no weight, amnesia off (τ_a = 0) none either, and the
    other mechanism's count is untouched by the switch (the random streams stay aligned)."""
    counts = {}
    for name, overrides in {
        "both": {},
        "no_tetanic": {"tetanic_kappa": 0.0},
        "no_amnesia": {"amnesia_threshold": 0.0},
    }.items():
        config = replace(SMOKE, diagnostics_every=10, agent=replace(SMOKE.agent, **overrides))
        spec = RunSpec("smoke", 1, "atrtd3", config, tmp_path / name)
        train_batch([spec])
        counts[name] = pd.read_csv(spec.path(".diagnostics.csv"))[["amnesia_changed", "tetanic_changed"]].iloc[-1]
    assert counts["no_tetanic"]["tetanic_changed"] == 0 and counts["no_tetanic"]["amnesia_changed"] > 0
    assert counts["no_amnesia"]["amnesia_changed"] == 0 and counts["no_amnesia"]["tetanic_changed"] > 0
    assert counts["both"]["tetanic_changed"] > 0 and counts["both"]["amnesia_changed"] > 0
    # each amnesia event scales a whole row of fc1 (fan-in 9): its count is a multiple of 9
    assert counts["both"]["amnesia_changed"] % 9 == 0


def test_the_mechanisms_count_their_changes_only_when_the_run_records_diagnostics(tmp_path):
    """Counting costs about 8 µs a seed and step: off the training loop unless diagnostics are asked for."""
    counts = {}
    for every in (0, 10):
        spec = RunSpec("smoke", 1, "atrtd3", replace(SMOKE, diagnostics_every=every), tmp_path / str(every))
        train_batch([spec], on_complete=lambda s, agent, k, e=every: counts.__setitem__(e, agent.plasticity_changes[k]))
    assert counts[0].tolist() == [0, 0] and (counts[10] > 0).all()
