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
from replication.experiments.profiles import resolve_config
from replication.experiments.runs import RunSpec


def _run(root, algorithm="atrtd3", seeds=(3, 4)):
    specs = [RunSpec("smoke", g, algorithm, resolve_config("smoke", {"episodes": 6}), root) for g in seeds]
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


def _rollout(policy, env):
    """One greedy episode from the env's current target: (steps, outcome, final distance)."""
    obs, _ = env.reset()  # no seed: the run's fixed target stays
    for steps in range(1, env.config.max_steps + 1):
        obs, _, terminated, truncated, info = env.step(policy.act(obs))
        if terminated or truncated:
            return steps, info["outcome"], info["distance"]
    raise AssertionError("the episode did not end")


def test_a_committed_policy_rebuilds_the_task_it_was_trained_on_and_reaches_its_target():
    """Issue 32: the committed quick TD3 run of group 4 (read only) reaches its own target, which only
    its seed (2021 + 4) draws; on another seed's target the same policy misses."""
    from pathlib import Path

    from replication.domain.env import ReachEnv
    from replication.domain.env.config import EnvConfig

    run = Path(__file__).resolve().parents[2] / "data" / "runs" / "quick" / "group4" / "td3"
    policy = load_policy(run)
    assert policy.seed == 2025 and policy.env_config == EnvConfig()  # the quick profile's task
    env = policy.make_env()
    steps, outcome, distance = _rollout(policy, env)
    assert (steps, outcome) == (18, 1) and distance == pytest.approx(0.0123, abs=5e-5)  # Case 1 at step 18
    elsewhere = ReachEnv(policy.env_config)
    elsewhere.reset(seed=1)
    assert not np.allclose(elsewhere.target, env.target) and _rollout(policy, elsewhere)[1] != 1


def test_a_policy_without_its_manifest_says_its_task_is_unknown(tmp_path):
    specs, _ = _run(tmp_path, "td3", (1,))
    specs[0].path(".manifest.json").unlink()
    with pytest.raises(ValueError, match="without its run's manifest"):
        load_policy(specs[0].directory / "td3").make_env()


def test_fields_added_to_the_task_after_runs_were_committed_default_to_their_former_behaviour():
    """A manifest without a later field rebuilds the task the run had (run_task takes the defaults)."""
    from replication.domain.env.config import EnvConfig
    from replication.experiments.runs import ADDED_FIELDS

    for path, former in ADDED_FIELDS.items():
        if path.startswith("env."):
            assert getattr(EnvConfig(), path.removeprefix("env.")) == former, path


def test_the_howtos_rollout_runs_as_written_and_prints_what_it_says(monkeypatch, capsys):
    """docs/howto.md, 'A trained policy and its task': its code block, run from the repository root."""
    import re
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    section = (root / "docs" / "howto.md").read_text().split("## A trained policy and its task", 1)[1]
    code = re.search(r"```python\n(.*?)```", section, re.DOTALL)[1]
    monkeypatch.chdir(root)
    exec(compile(code, "docs/howto.md", "exec"), {})
    printed = capsys.readouterr().out.strip()
    assert printed == "18 1 0.0123"
    assert f"# {printed}: Case 1" in code  # the comment says what it prints
