"""The hand-written backward (replication.domain.agents.backprop) is autograd's: layer by layer, through
the actor's padded tanh, and over whole updates of the four algorithms against the reference update
(the losses, ``backward()`` and the optimiser step, ``hand_written_backward=False``). It calls the
products and reductions autograd calls, so the two are bitwise equal where the CPU's BLAS blocks them
alike (the machine that made the committed runs); elsewhere (seen: AMD EPYC, AVX2) a weight gradient
can differ by a float32 rounding or two, which :func:`same` allows and nothing more."""

import subprocess
import sys
from itertools import pairwise

import numpy as np
import pytest
import torch

from replication.domain.agents import AgentConfig
from replication.domain.agents.algorithms import ALGORITHMS, make_agent
from replication.domain.agents.backprop import mlp_backward, padded_tanh_backward
from replication.domain.agents.networks import ALIGN, StackedMLP, linear_parameters, padded_tanh, stacked_linear

OBS, ACT, MAX_ACTION = 9, 3, 0.5


def mlp(members, sizes, seed):
    generator = torch.Generator().manual_seed(seed)
    return StackedMLP([[linear_parameters(a, b, generator) for a, b in pairwise(sizes)] for _ in range(members)])


def autograd_run(module, x, every=1, constant=False):
    """The MLPs as autograd sees them: differentiable views of ``flat`` (or of a constant copy)."""
    tensors = module.views(module.flat.detach() if constant else module.flat)
    for j in range(module.depth):
        x = stacked_linear(x, tensors[2 * j][::every], tensors[2 * j + 1][::every])
        if j < module.depth - 1:
            x = torch.relu(x)
    return x


def same(mine: torch.Tensor, theirs: torch.Tensor) -> None:
    """Equal up to float32 rounding in a product's blocking (a few ulps): a wrong gradient (a missing
    term, a transposed product, a wrong mask) is off by orders of magnitude more."""
    torch.testing.assert_close(mine, theirs, rtol=1e-5, atol=1e-6)


SHAPES = [  # (members, rows, sizes): one member with a vector-shaped last layer, one row, odd sizes
    (1, 16, (12, 8, 32, 1)),
    (2, 16, (12, 8, 32, 1)),
    (5, 7, (9, 13, 5, 3)),
    (1, 1, (9, 16, 16, 3)),
    (3, 1, (12, 16, 1)),
    (4, 256, (12, 64, 64, 1)),
]


@pytest.mark.parametrize(("members", "rows", "sizes"), SHAPES)
def test_parameter_gradients_are_autograds(members, rows, sizes):
    module = mlp(members, sizes, seed=members * 100 + rows)
    generator = torch.Generator().manual_seed(rows)
    x = torch.randn(members, rows, sizes[0], generator=generator)
    grad = torch.randn(members, rows, sizes[-1], generator=generator)
    grad[grad.abs() < 0.2] = 0  # exact zeros, as ReLU's backward makes them

    out, inputs = module.run_saving(x)
    mlp_backward(module, inputs, grad)
    ours = module.flat.grad.clone()
    module.flat.grad = None
    reference = autograd_run(module, x)
    reference.backward(grad)

    assert torch.equal(out, reference.detach()) and torch.equal(module.differentiable(x), reference)
    assert ours.abs().sum() > 0
    same(ours, module.flat.grad)


@pytest.mark.parametrize(("members", "rows", "sizes"), SHAPES)
@pytest.mark.parametrize("every", [1, 2])
def test_input_gradients_are_autograds_with_the_parameters_held_constant(members, rows, sizes, every):
    module = mlp(members * every, sizes, seed=7)  # members 0, every, 2·every, … are differentiated
    generator = torch.Generator().manual_seed(members + rows)
    x = torch.randn(members, rows, sizes[0], generator=generator)
    grad = torch.randn(members, rows, sizes[-1], generator=generator)

    _, inputs = module.run_saving(x, every=every)
    ours = mlp_backward(module, inputs, grad, parameters=False, every=every)
    leaf = x.clone().requires_grad_()
    autograd_run(module, leaf, every=every, constant=True).backward(grad)

    assert ours is not None and torch.equal(ours, leaf.grad)
    assert module.flat.grad is None  # the parameters' gradients are left alone


def test_parameter_gradients_of_every_other_member_are_refused():
    module = mlp(2, (4, 3, 1), seed=0)
    _, inputs = module.run_saving(torch.randn(1, 5, 4), every=2)
    with pytest.raises(ValueError, match="every=1"):
        mlp_backward(module, inputs, torch.ones(1, 5, 1), every=2)


@pytest.mark.parametrize("shape", [(1, 1, 3), (1, 16, 3), (3, 21, 3), (16, 256, 3), (2, 32, 1)])
def test_padded_tanh_backward_is_autograds(shape):
    generator = torch.Generator().manual_seed(shape[1])
    x = 2 * torch.randn(shape, generator=generator)
    grad = torch.randn(shape, generator=generator)
    n = x.numel()
    padded = torch.tanh(torch.nn.functional.pad(x.reshape(-1), (0, -n % ALIGN)))
    leaf = x.clone().requires_grad_()
    out = padded_tanh(leaf)
    out.backward(grad)
    assert torch.equal(padded[:n].view_as(x), out.detach())
    assert torch.equal(padded_tanh_backward(grad, padded), leaf.grad)


# --- whole updates against the reference update (autograd) ----------------------------------------------


def warm_agent(name, seeds, config):
    """An agent whose buffers hold ``config.warmup_steps`` random transitions per seed, in episodes of 10."""
    agent = make_agent(name, OBS, ACT, MAX_ACTION, config, seeds=seeds)
    rng = np.random.default_rng(len(seeds))
    shape = (len(seeds), OBS)
    for step in range(config.warmup_steps):
        obs, next_obs = rng.normal(size=shape).astype(np.float32), rng.normal(size=shape).astype(np.float32)
        agent.buffer.stage(
            obs, agent.random_action(), rng.normal(size=len(seeds)), next_obs, rng.uniform(size=len(seeds)) < 0.2
        )
        agent.env_steps += 1
        if step % 10 == 9:
            for k in range(len(seeds)):
                agent.buffer.end_episode(k, -0.1, 1.0)
    return agent


def everything(agent):
    tensors = [
        t.clone() for m in (agent.actor, agent.critics, agent.actor_target, agent.critics_target) for t in m.tensors()
    ]
    for optimizer, module in ((agent.actor_optimizer, agent.actor), (agent.critic_optimizer, agent.critics)):
        tensors += [v.clone() for v in optimizer.state.get(module.flat, {}).values()]
    return tensors


def autograd(config):
    return AgentConfig(**{**config.to_dict(), "hand_written_backward": False})


@pytest.mark.parametrize("name", list(ALGORITHMS))
@pytest.mark.parametrize("seeds", [[3], [1, 2, 3]])
def test_updates_are_the_autograd_updates(name, seeds):
    config = AgentConfig(
        hidden_sizes=(16, 32), batch_size=24, warmup_steps=60, rebirth_window=4, rebirth_threshold=0.45, tetanic_top_t=8
    )
    assert config.hand_written_backward  # on by default
    ours = warm_agent(name, seeds, config)
    reference = make_agent(name, OBS, ACT, MAX_ACTION, autograd(config), seeds=seeds)
    reference.load_seed_states([ours.seed_state(k) for k in range(len(seeds))])
    obs = np.random.default_rng(0).normal(size=(len(seeds), OBS)).astype(np.float32)
    for _ in range(12):
        for agent in (ours, reference):
            agent.act(obs)  # ATRTD3's amnesia, and the exploration streams, between updates
            agent.update()
        assert ours.critics.flat.grad.abs().sum() > 0
        for mine, theirs in zip(everything(ours), everything(reference), strict=True):
            same(mine, theirs)
    assert ours.updates == 12
    if name in ("rtd3", "atrtd3"):
        assert all(ours.rebirths) and ours.rebirths == reference.rebirths  # every seed reborn at least once


@pytest.mark.slow
def test_updates_cost_no_page_faults_once_freed_memory_is_kept():
    """glibc gives large freed blocks back to the kernel, so each update of 16 seeds at 64-64 maps its
    activations' pages afresh (≈ 2,000 page faults here); with retain_freed_memory it maps none
    (replication/experiments/malloc.py). In a fresh process, before and after."""
    code = """
import resource, numpy as np, torch
from replication.domain.agents import AgentConfig
from replication.domain.agents.algorithms import make_agent
from replication.experiments.malloc import retain_freed_memory
torch.set_num_threads(1)
seeds = list(range(16))
agent = make_agent("td3", 9, 3, 0.5, AgentConfig(hidden_sizes=(64, 64)), seeds=seeds)
rng = np.random.default_rng(0)
for _ in range(300):
    agent.buffer.stage(*(rng.normal(size=(16, n)).astype(np.float32) for n in (9, 3, 1, 9)), np.zeros(16, bool))
for k in seeds:
    agent.buffer.end_episode(k, 0.0, 1.0)
def faults():
    for _ in range(3):
        agent.update()
    start = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    for _ in range(5):
        agent.update()
    return (resource.getrusage(resource.RUSAGE_SELF).ru_minflt - start) / 5
before = faults()
assert retain_freed_memory()
print(before, faults())
"""
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, check=True)
    before, after = map(float, result.stdout.split())
    assert before > 500
    assert after < 20


def test_critics_that_see_normalised_actions_keep_autograds_updates_and_change_them():
    """normalize_critic_actions: the critics see a / max_action; the update is still autograd's."""
    config = AgentConfig(hidden_sizes=(16, 32), batch_size=24, warmup_steps=60, normalize_critic_actions=True)
    ours = warm_agent("td3", [1, 2], config)
    assert ours.critics.action_scale == 1 / MAX_ACTION
    others = [
        make_agent("td3", OBS, ACT, MAX_ACTION, c, seeds=[1, 2])
        for c in (autograd(config), AgentConfig(**{**config.to_dict(), "normalize_critic_actions": False}))
    ]
    for other in others:
        other.load_seed_states([ours.seed_state(k) for k in range(2)])
    reference, plain = others
    for _ in range(6):
        for agent in (ours, plain, reference):
            agent.update()
        for mine, theirs in zip(everything(ours), everything(reference), strict=True):
            same(mine, theirs)
    assert not all(torch.equal(a, b) for a, b in zip(everything(ours), everything(plain), strict=True))
