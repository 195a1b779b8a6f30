"""Saved policies (issue 21): every completed run keeps its final actor in a file that loads without
torch or the training code, acts as the trained actor does, and is the same bytes when retrained."""

import subprocess
import sys

import numpy as np
import pytest
import torch

from replication import load_policy
from replication.domain.policy import POLICY_SUFFIX, SavedPolicy, policy_bytes
from replication.experiments.batch import train_batch
from replication.experiments.design import resolve_config
from replication.experiments.runs import RunSpec


def _run(root, algorithm="atrtd3", seeds=(3, 4)):
    specs = [RunSpec("smoke", g, algorithm, resolve_config("smoke", ["episodes=6"]), root) for g in seeds]
    agents = {}
    train_batch(specs, on_complete=lambda spec, agent, k: agents.setdefault(spec.group, (agent, k)))
    return specs, agents


def test_a_completed_run_saves_its_final_actor_which_acts_as_the_trained_one(tmp_path):
    specs, agents = _run(tmp_path / "a")
    obs = np.random.default_rng(1).normal(size=(7, 9)).astype(np.float32)
    for spec in specs:
        policy = load_policy(spec.directory / spec.algorithm)  # the run's stem, or the file itself
        same = load_policy(spec.path(POLICY_SUFFIX))
        assert isinstance(policy, SavedPolicy) and policy.max_action == same.max_action == 0.5
        assert all(
            np.array_equal(a, b)
            for a, b in zip(policy.weights + policy.biases, same.weights + same.biases, strict=True)
        )
        agent, k = agents[spec.group]
        with torch.no_grad():
            trained = agent.actor(torch.as_tensor(obs)[None].expand(len(specs), -1, -1).contiguous())[k].numpy()
        np.testing.assert_allclose(policy.act(obs), trained, atol=1e-6)
        assert policy.act(obs).shape == (7, 3) and np.abs(policy.act(obs)).max() <= agent.max_action
        assert policy(obs[None]).shape == (1, 7, 3)  # batched as the evaluation episodes call it
    first, second = (load_policy(s.path(POLICY_SUFFIX)) for s in specs)
    assert not np.array_equal(first.act(obs), second.act(obs))  # each seed its own actor
    again, _ = _run(tmp_path / "b")
    for mine, theirs in zip(specs, again, strict=True):
        assert mine.path(POLICY_SUFFIX).read_bytes() == theirs.path(POLICY_SUFFIX).read_bytes()


def test_the_file_is_plain_numpy_and_loads_without_torch(tmp_path):
    layers = [
        (np.full((4, 3), 0.5, np.float32), np.zeros(4, np.float32)),
        (np.eye(2, 4, dtype=np.float32), -np.ones(2)),
    ]
    path = tmp_path / f"td3{POLICY_SUFFIX}"
    path.write_bytes(policy_bytes(layers, 0.5))
    assert policy_bytes(layers, 0.5) == path.read_bytes()  # no date in the archive
    with np.load(path) as data:
        assert sorted(data.files) == ["bias0", "bias1", "max_action", "weight0", "weight1"]
    code = f"import sys; from replication import load_policy; p = load_policy({str(path)!r}); "
    code += "print(p.act([[1.0, 0.0, 0.0]]).tolist(), 'torch' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=60).stdout
    expected = 0.5 * np.tanh(np.array([0.5, 0.5]) - 1)  # relu(0.5) on rows 0 and 1, minus the bias 1
    assert out.split("]]")[1].strip() == "False"
    np.testing.assert_allclose(eval(out.split(" False")[0])[0], expected, rtol=1e-6)
    with pytest.raises(ValueError, match="no saved policy at"):
        load_policy(tmp_path / "ddpg")
