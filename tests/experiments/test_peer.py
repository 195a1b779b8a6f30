"""Stable-Baselines3's TD3 as a peer (issue 11): same task, seeds and log format; reproducible."""

from dataclasses import replace

import numpy as np
import pandas as pd
import pytest

from replication.domain.env import ReachEnv
from replication.experiments.peer import _model, train_peer
from replication.experiments.profiles import resolve_config
from replication.experiments.readings import PEER, peer_specs
from replication.experiments.runs import EVAL_COLUMNS, LOG_COLUMNS, read_log

pytest.importorskip("stable_baselines3", reason="the SB3 peer is an optional extra: pip install -e '.[peer]'")


def _spec(tmp_path, episodes=30):
    spec = peer_specs(["base"], [2], tmp_path)[0]
    return replace(spec, config=resolve_config("smoke", {"episodes": episodes, "eval_every": 5}))


def test_the_peer_uses_our_hyperparameters_with_its_noises_in_the_scaled_action_space(tmp_path):
    spec = peer_specs(["base"], [3], tmp_path)[0]
    model = _model(spec, ReachEnv(spec.config.env))
    agent = spec.config.agent
    assert model.action_noise._sigma.tolist() == [agent.exploration_noise] * 3  # σ in [−1, 1] units = σ·max_action
    assert model.target_policy_noise == agent.target_noise and model.target_noise_clip == agent.noise_clip
    assert model.learning_starts == agent.warmup_steps and model.batch_size == agent.batch_size
    layers = [m.out_features for m in model.policy.actor.mu if hasattr(m, "out_features")]
    assert layers == [*agent.hidden_sizes, 3]
    assert model.action_space.high.tolist() == [0.5] * 3  # predict() returns actions in the env's units
    assert spec.path(".csv").name == f"{PEER}.csv.xz" and spec.study == "base"


@pytest.mark.slow
def test_a_peer_run_writes_our_log_format_and_reruns_byte_for_byte(tmp_path):
    first = _spec(tmp_path / "a")
    assert train_peer(first) == "trained"
    log = read_log(first.path(".csv"))
    assert list(log.columns) == list(LOG_COLUMNS) and len(log) == 30
    assert (log["rebirths"] == 0).all() and log["env_steps"].is_monotonic_increasing
    evaluations = pd.read_csv(first.path(".eval.csv"))
    assert list(evaluations.columns) == list(EVAL_COLUMNS) and (evaluations["env_steps"] % 100 == 0).all()
    assert set(evaluations["target"]) == {0}  # one fixed target per run
    second = _spec(tmp_path / "b")
    train_peer(second)
    for suffix in (".csv", ".eval.csv"):
        assert first.path(suffix).read_bytes() == second.path(suffix).read_bytes()
    assert train_peer(first) == "complete"
    assert np.isfinite(log["final_distance"]).all()
