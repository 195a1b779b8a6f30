"""A batch of seeds trains each seed as it would train alone: bitwise, at any position, in any batch,
and across a checkpoint into another batch; the padding that keeps the kernels batch-independent;
the seed list's validation."""

import copy
import io
from dataclasses import replace

import numpy as np
import pytest
import torch

from replication.domain.agents import AgentConfig
from replication.domain.agents.algorithms import ALGORITHMS, make_agent
from replication.domain.agents.networks import ALIGN, padded_tanh, stacked_linear
from replication.domain.agents.plasticity import q_value_utilization

OBS, ACT, MAX_ACTION = 9, 3, 0.5
SMALL = AgentConfig(
    hidden_sizes=(8, 32), batch_size=16, warmup_steps=40, rebirth_window=10, tetanic_top_t=8, amnesia_threshold=0.2
)
LONGEST = 20
"""Longest synthetic episode: warm-up 40 ≥ batch 16 + 20 − 1, so every seed's buffer holds a mini-batch."""


class SeedData:
    """One seed's synthetic environment: its own numpy stream of observations, rewards and episode
    lengths (1 … LONGEST steps, drawn per episode), with the next observation depending on the action,
    so that anything that changes a seed's actions changes its data too."""

    def __init__(self, seed: int) -> None:
        self.rng = np.random.default_rng(1000 + seed)
        self._new_episode()

    def _new_episode(self) -> None:
        self.obs = self.rng.normal(size=OBS)
        self.left = int(self.rng.integers(1, LONGEST + 1))

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool]:
        next_obs = self.rng.normal(size=OBS) + 0.1 * float(action.sum())
        reward = -float(np.abs(action).sum()) + 0.1 * float(self.rng.normal())
        self.left -= 1
        ended = self.left == 0
        terminated = ended and bool(self.rng.uniform() < 0.5)
        return next_obs, reward, terminated, ended

    def end_episode(self) -> float:
        r_joint_vel = -0.3 * float(self.rng.uniform())
        self._new_episode()
        return r_joint_vel


def drive(agent, data, steps):
    """``steps`` environment steps of every seed of ``agent`` on its own SeedData (as BatchTraining
    steps them: warm-up actions, staging, one update per step once warm, per-seed episode ends)."""
    for _ in range(steps):
        obs = np.stack([d.obs for d in data])
        warm = agent.env_steps >= agent.config.warmup_steps
        actions = agent.act(obs.astype(np.float32)) if warm else agent.random_action()
        out = [d.step(a) for d, a in zip(data, actions, strict=True)]
        agent.buffer.stage(
            obs,
            actions,
            np.array([o[1] for o in out]),
            np.stack([o[0] for o in out]),
            np.array([o[2] for o in out]),
        )
        agent.env_steps += 1
        if warm:
            agent.update()
        for k, (d, o) in enumerate(zip(data, out, strict=True)):
            if o[3]:
                agent.buffer.end_episode(k, d.end_episode(), 1.0)
            else:
                d.obs = o[0]


def trained(name, seeds, config=SMALL, steps=100):
    agent = make_agent(name, OBS, ACT, MAX_ACTION, config, seeds=seeds)
    drive(agent, [SeedData(s) for s in seeds], steps)
    return agent


def assert_same(a, b, path="state"):
    """Bitwise equality of nested dictionaries / lists of tensors, arrays and plain values."""
    if isinstance(a, torch.Tensor):
        assert isinstance(b, torch.Tensor) and a.dtype == b.dtype and torch.equal(a, b), path
    elif isinstance(a, np.ndarray):
        assert np.array_equal(a, b), path
    elif isinstance(a, dict):
        assert a.keys() == b.keys(), path
        for key in a:
            assert_same(a[key], b[key], f"{path}/{key}")
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            assert_same(x, y, f"{path}[{i}]")
    else:
        assert a == b, path


def seed_layers(agent, k):
    """Seed number k's layer views of every network and of both optimisers' Adam moments, read from
    the modules directly (not through seed_state)."""
    layers = {}
    for name in ("actor", "critics", "actor_target", "critics_target"):
        module = getattr(agent, name)
        n = module.members // len(agent.seeds)
        layers[name] = [t.detach()[k * n : (k + 1) * n] for t in module.tensors()]
    for name, optimizer, module in (
        ("actor", agent.actor_optimizer, agent.actor),
        ("critics", agent.critic_optimizer, agent.critics),
    ):
        n = module.members // len(agent.seeds)
        state = optimizer.state[module.flat]
        for key in ("exp_avg", "exp_avg_sq"):
            layers[f"{name} {key}"] = [t[k * n : (k + 1) * n] for t in module.views(state[key])]
        layers[f"{name} step"] = state["step"]
    return layers


def assert_seed_equal(a, ka, b, kb):
    assert a.seeds[ka] == b.seeds[kb]
    assert_same(seed_layers(a, ka), seed_layers(b, kb), f"seed {a.seeds[ka]}")
    assert_same(a.seed_state(ka), b.seed_state(kb), f"seed {a.seeds[ka]}")


def check_independence(name, config, seeds, steps):
    batch = trained(name, seeds, config, steps)
    assert batch.updates == steps - config.warmup_steps
    others = [trained(name, list(reversed(seeds[1:])), config, steps)]  # another order, other positions
    alone = {s: trained(name, [s], config, steps) for s in seeds}
    for k, seed in enumerate(seeds):
        assert_seed_equal(batch, k, alone[seed], 0)
        for other in others:
            if seed in other.seeds:
                assert_seed_equal(batch, k, other, other.seeds.index(seed))
    # not vacuous: the seeds trained to different weights, and the mechanisms were exercised
    for j in range(len(seeds) - 1):
        assert not torch.equal(batch.actor.tensors()[0][j], batch.actor.tensors()[0][j + 1])
    if name in ("rtd3", "atrtd3"):
        counts = [len(r) for r in batch.rebirths]
        assert max(counts) > 0 and len(set(map(tuple, batch.rebirths))) > 1, batch.rebirths  # per-seed schedules


@pytest.mark.parametrize("name", list(ALGORITHMS))
def test_a_seed_trains_bitwise_the_same_alone_or_in_any_batch(name):
    check_independence(name, SMALL, [11, 12, 13, 14, 15], steps=100)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("name", "variant"),
    [("ddpg", "copy_online"), ("td3", "copy_online")]
    + [(name, variant) for name in ("rtd3", "atrtd3") for variant in ("copy_online", "reinitialize")],
)
def test_a_seed_trains_bitwise_the_same_alone_or_in_any_batch_32_32(name, variant):
    config = replace(
        SMALL, hidden_sizes=(32, 32), batch_size=32, warmup_steps=60, tetanic_top_t=32, rebirth_variant=variant
    )
    check_independence(name, config, [3, 1, 4, 5, 9], steps=140)


@pytest.mark.parametrize("name", list(ALGORITHMS))
def test_seed_states_resume_exactly_in_another_batch(name):
    seeds = [21, 22, 23]
    straight = make_agent(name, OBS, ACT, MAX_ACTION, SMALL, seeds=seeds)
    data = [SeedData(s) for s in seeds]
    drive(straight, data, 67)  # mid-episode for some seeds: staged transitions travel too
    assert any(straight.buffer.staged(k) for k in range(3))
    buffer = io.BytesIO()
    torch.save([straight.seed_state(2), straight.seed_state(0)], buffer)
    buffer.seek(0)
    states = torch.load(buffer, weights_only=False)

    resumed = make_agent(name, OBS, ACT, MAX_ACTION, SMALL, seeds=[23, 21])  # another batch, another order
    drive(resumed, [SeedData(500), SeedData(501)], 45)  # trained elsewhere first: everything must come from the states
    with pytest.raises(ValueError, match="cannot be loaded"):
        resumed.load_seed_states(states[::-1])  # not in the agent's seed order
    resumed.load_seed_states(states)
    for k in range(2):  # a round trip: the loaded agent gives back exactly the states it loaded
        assert_same(resumed.seed_state(k), states[k], f"loaded seed {resumed.seeds[k]}")
    resumed_data = [copy.deepcopy(data[2]), copy.deepcopy(data[0])]
    drive(straight, data, 40)
    drive(resumed, resumed_data, 40)
    assert resumed.updates == straight.updates == 67 + 40 - SMALL.warmup_steps
    assert_seed_equal(straight, 2, resumed, 0)
    assert_seed_equal(straight, 0, resumed, 1)


def test_seeds_at_different_points_cannot_share_a_batch():
    early, late = trained("td3", [1], steps=50), trained("td3", [2], steps=60)
    with pytest.raises(ValueError, match="different points of training"):
        make_agent("td3", OBS, ACT, MAX_ACTION, SMALL, seeds=[1, 2]).load_seed_states(
            [early.seed_state(0), late.seed_state(0)]
        )


@pytest.mark.parametrize("seeds", [1, 2, 3, 5, 7])
@pytest.mark.parametrize("hidden", [(8, 8), (32, 32), (5,)])
def test_flat_parameters_are_padded_to_align_and_the_layers_alias_them(seeds, hidden):
    config = replace(SMALL, hidden_sizes=hidden, tetanic_top_t=5, warmup_steps=30)
    agent = make_agent("atrtd3", OBS, ACT, MAX_ACTION, config, seeds=list(range(seeds)))
    drive(agent, [SeedData(s) for s in range(seeds)], 50)
    modules = [agent.actor, agent.critics, agent.actor_target, agent.critics_target]
    optimizers = {id(agent.actor): agent.actor_optimizer, id(agent.critics): agent.critic_optimizer}
    for module in modules:
        flat, used = module.flat, module.offsets[-1]
        assert flat.dim() == 1 and flat.numel() % ALIGN == 0 and 0 <= flat.numel() - used < ALIGN
        assert used == sum(t.numel() for t in module.tensors())
        assert torch.equal(flat.detach()[used:], torch.zeros(flat.numel() - used))  # padding never trained
        for t, view in zip(module.tensors(), module.views(flat.detach()), strict=True):
            assert t.data_ptr() == view.data_ptr() and t.shape == view.shape  # layers are views of flat
        if id(module) in optimizers:
            state = optimizers[id(module)].state[flat]
            for key in ("exp_avg", "exp_avg_sq"):
                assert state[key].shape == flat.shape
                assert torch.equal(state[key][used:], torch.zeros(flat.numel() - used))
    assert agent.actor.tensors()[0].shape == (seeds, hidden[0], OBS)  # nn.Linear layout: row = neuron
    assert agent.actor.tensors()[1].shape == (seeds, 1, hidden[0])
    assert agent.critics.tensors()[0].shape == (2 * seeds, hidden[0], OBS + ACT)
    assert agent.critics.tensors()[-2].shape == (2 * seeds, 1, hidden[-1])


def test_padded_tanh_is_tanh_and_exactly_the_same_for_a_member_in_any_batch():
    generator = torch.Generator().manual_seed(0)
    x = 3 * torch.randn(7, 37, 3, generator=generator)
    g = torch.randn(7, 37, 3, generator=generator)
    y = padded_tanh(x)
    assert y.shape == x.shape
    torch.testing.assert_close(y, torch.tanh(x), rtol=2e-7, atol=6e-8)
    for shape in [(1,), (63,), (64,), (65,), (2, 1, 3), (5, 256, 3)]:
        z = torch.randn(shape, generator=generator)
        torch.testing.assert_close(padded_tanh(z), torch.tanh(z), rtol=2e-7, atol=6e-8)

    def value_and_grad(inputs, grads):
        leaf = inputs.clone().requires_grad_()
        out = padded_tanh(leaf)
        out.backward(grads)
        return out.detach(), leaf.grad

    alone = [value_and_grad(x[k : k + 1], g[k : k + 1]) for k in range(7)]
    for size in range(1, 8):
        for start in range(8 - size):
            out, grad = value_and_grad(x[start : start + size], g[start : start + size])
            for j in range(size):
                assert torch.equal(out[j], alone[start + j][0][0])
                assert torch.equal(grad[j], alone[start + j][1][0])


@pytest.mark.parametrize(
    ("rows", "fan_in", "fan_out"),
    [(1, 9, 8), (1, 32, 3), (16, 8, 1), (16, 32, 1), (16, 12, 8), (32, 16, 1), (256, 64, 1)],
)
def test_stacked_linear_gives_a_member_the_same_numbers_in_any_batch(rows, fan_in, fan_out):
    generator = torch.Generator().manual_seed(rows * 1000 + fan_in * 10 + fan_out)
    x = torch.randn(5, rows, fan_in, generator=generator)
    w = torch.randn(5, fan_out, fan_in, generator=generator)
    b = torch.randn(5, 1, fan_out, generator=generator)
    g = torch.randn(5, rows, fan_out, generator=generator)

    def run(members):
        leaves = [t[members].clone().requires_grad_() for t in (x, w, b)]
        out = stacked_linear(*leaves)
        out.backward(g[members])
        return [out.detach()] + [leaf.grad for leaf in leaves]

    torch.testing.assert_close(run(slice(0, 5))[0], torch.baddbmm(b, x, w.mT))
    reference = run(slice(0, 5))
    for members in (slice(0, 1), slice(2, 3), slice(4, 5), slice(1, 3), slice(0, 2), slice(3, 5)):
        got = run(members)
        for mine, full in zip(got, reference, strict=True):
            assert torch.equal(mine, full[members])


def test_q_value_utilization_per_seed():
    q = torch.randn(4, 2, 16, 1, generator=torch.Generator().manual_seed(3))
    q[1, 1] = q[1, 0]  # ties: 0.5 each
    ratios = q_value_utilization(q)
    assert ratios.shape == (4, 2)
    for k in range(4):
        assert torch.equal(ratios[k], q_value_utilization(q[k]))
    torch.testing.assert_close(ratios[1], torch.tensor([0.5, 0.5]))
    torch.testing.assert_close(ratios.sum(dim=1), torch.ones(4))


def test_one_seed_draws_the_same_initial_networks_in_any_batch():
    alone = make_agent("td3", OBS, ACT, MAX_ACTION, SMALL, seeds=[7])
    batch = make_agent("td3", OBS, ACT, MAX_ACTION, SMALL, seeds=[3, 7, 5])
    for name in ("actor", "critics", "actor_target", "critics_target"):
        module_alone, module_batch = getattr(alone, name), getattr(batch, name)
        n = module_alone.members
        for a, b in zip(module_alone.tensors(), module_batch.tensors(), strict=True):
            assert torch.equal(a.detach(), b.detach()[n : 2 * n])
    assert not torch.equal(batch.actor.tensors()[0][0], batch.actor.tensors()[0][1])


@pytest.mark.parametrize(
    ("seeds", "message"),
    [
        ([], r"non-empty list of integers, got \[\]"),
        ([1, 2, 1], r"distinct .*got \[1, 2, 1\]"),
        ([0, 1.5], r"list of integers, got \[0, 1.5\]"),
        ([0, "1"], r"list of integers, got \[0, '1'\]"),
        ([True], r"list of integers, got \[True\]"),
    ],
)
def test_make_agent_rejects_bad_seed_lists(seeds, message):
    with pytest.raises(ValueError, match=message):
        make_agent("td3", OBS, ACT, MAX_ACTION, SMALL, seeds=seeds)


def test_make_agent_accepts_numpy_integer_seeds():
    agent = make_agent("td3", OBS, ACT, MAX_ACTION, SMALL, seeds=np.array([4, 2]))
    assert agent.seeds == [4, 2] and all(type(s) is int for s in agent.seeds)
    assert len(agent.generators) == 2 and len(agent.streams("sampling")) == 2
