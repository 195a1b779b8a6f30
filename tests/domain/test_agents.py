"""The four algorithms: TD3's target, delay and soft update by hand; the variants' differences; same
initialisation; determinism and exact resume; learning on gymnasium's Pendulum-v1.

Every agent trains a batch of seeds (a leading seed dimension on every tensor); the tests check each
property for every seed of a small batch. That a seed trains the same alone as in any batch is
``test_batched_agents.py``'s subject.
"""

import io
import re
from dataclasses import replace

import gymnasium
import numpy as np
import pytest
import torch
from gymnasium.vector import AutoresetMode

from replication.domain.agents import AgentConfig
from replication.domain.agents import algorithms as algorithms_module
from replication.domain.agents.algorithms import ALGORITHMS, make_agent
from replication.domain.agents.networks import linear_parameters
from replication.domain.agents.plasticity import amnesia, sham_tetanic_stimulation, tetanic_stimulation
from replication.domain.env import VectorReachEnv
from replication.experiments.training import BatchTraining

TINY = AgentConfig(
    hidden_sizes=(8, 8), batch_size=16, warmup_steps=40, rebirth_window=10, tetanic_top_t=8, amnesia_threshold=0.05
)
SEEDS = (0, 1)


def _agent(name, config=TINY, seeds=SEEDS):
    return make_agent(name, 9, 3, 0.5, config, seeds=list(seeds))


def _fill(agent, episodes=5, seed=0):
    """Five 20-step episodes of random transitions per seed, each seed from its own numpy stream."""
    rngs = [np.random.default_rng(seed + 100 * k) for k in range(len(agent.seeds))]
    for _ in range(episodes):
        for t in range(20):
            agent.buffer.stage(
                np.stack([rng.normal(size=9) for rng in rngs]),
                np.stack([rng.uniform(-0.5, 0.5, 3) for rng in rngs]),
                np.array([-rng.uniform() for rng in rngs]),
                np.stack([rng.normal(size=9) for rng in rngs]),
                np.array([t == 19 and rng.uniform() < 0.5 for rng in rngs]),
            )
        for k in range(len(agent.seeds)):
            agent.buffer.end_episode(k, -0.2, 1.0)


def _mlp(x, layers):
    """An independent forward pass: explicit (weight (out, in), bias (out,)) pairs, ReLU between."""
    for j, (w, b) in enumerate(layers):
        x = x @ w.T + b
        if j < len(layers) - 1:
            x = torch.relu(x)
    return x


def _pairs(tensors):
    return list(zip(tensors[::2], tensors[1::2], strict=True))


def _critic_layers(critics, k, i):
    """Critic i of seed number k as (weight (out, in), bias (out,)) pairs."""
    return [(w, b[0]) for w, b in _pairs(critics.member(k, i))]


def _actor_layers(actor, k):
    return [(w[k], b[k, 0]) for w, b in _pairs(actor.tensors())]


def _clones(module):
    return [t.detach().clone() for t in module.tensors()]


def test_same_initialisation_for_all_four_algorithms():
    agents = {name: _agent(name, AgentConfig(hidden_sizes=(32, 32)), seeds=(7, 8)) for name in ALGORITHMS}
    reference = agents["td3"]
    for name, agent in agents.items():
        for p, q in zip(agent.actor.tensors(), reference.actor.tensors(), strict=True):
            assert torch.equal(p, q), name
        for k in range(2):
            for p, q in zip(agent.critics.member(k, 0), reference.critics.member(k, 0), strict=True):
                assert torch.equal(p, q), name  # DDPG takes critic 1
        assert agent.critics.n == (1 if name == "ddpg" else 2)
        assert agent.critics.members == 2 * agent.critics.n
        for p, q in zip(agent.critics_target.tensors(), agent.critics.tensors(), strict=True):
            assert torch.equal(p, q)  # θ' ← θ (Alg. A1 l. 3)
        for p, q in zip(agent.actor_target.tensors(), agent.actor.tensors(), strict=True):
            assert torch.equal(p, q)
    fc1 = reference.actor.layer_weight("fc1")
    assert fc1.shape == (2, 32, 9)
    assert not torch.equal(fc1[0], fc1[1])  # seed 8's networks are not seed 7's


def test_critics_members_are_independent_mlps_and_actor_is_tanh_bounded():
    agent = _agent("td3")
    obs, act = torch.randn(2, 5, 9), torch.rand(2, 5, 3) - 0.5
    q = agent.critics(obs, act)
    assert q.shape == (2, 2, 5, 1)
    for k in range(2):
        x = torch.cat([obs[k], act[k]], -1)
        for i in range(2):
            torch.testing.assert_close(q[k, i], _mlp(x, _critic_layers(agent.critics, k, i)))
    torch.testing.assert_close(agent.critics.q1(obs, act), q[:, 0])
    a = agent.actor(100 * torch.randn(2, 50, 9))
    assert a.shape == (2, 50, 3) and a.abs().max() <= 0.5
    for k in range(2):
        torch.testing.assert_close(agent.actor(obs)[k], 0.5 * torch.tanh(_mlp(obs[k], _actor_layers(agent.actor, k))))
    assert agent.act(np.zeros((2, 9), np.float32)).shape == (2, 3)
    assert np.abs(agent.random_action()).max() <= 0.5 and agent.random_action().shape == (2, 3)


def _hand_critic_gradients(agent, k, gens):
    """Seed number k's critic gradients of one update (Alg. A1 l. 13–15, 23), computed independently
    from its buffer, its sampling and smoothing generators and explicit layer pairs."""
    cfg = agent.config
    index = torch.randint(int(agent.buffer.sizes[k]), (cfg.batch_size,), generator=gens[k]["sampling"])
    rows = agent.buffer.storage[k, index]
    obs, act, rew, nxt, not_done = rows[:, :9], rows[:, 9:12], rows[:, 12:13], rows[:, 13:22], rows[:, 22:]
    noise = (torch.randn(cfg.batch_size, 3, generator=gens[k]["smoothing"]) * 0.2 * 0.5).clamp(-0.25, 0.25)
    with torch.no_grad():
        next_action = (0.5 * torch.tanh(_mlp(nxt, _actor_layers(agent.actor_target, k))) + noise).clamp(-0.5, 0.5)
        q_next = torch.stack(
            [_mlp(torch.cat([nxt, next_action], -1), _critic_layers(agent.critics_target, k, i)) for i in range(2)]
        )
        y = rew + cfg.gamma * not_done * q_next.min(dim=0).values
    params = [[t.detach().clone().requires_grad_(True) for t in agent.critics.member(k, i)] for i in range(2)]
    loss = sum(
        ((_mlp(torch.cat([obs, act], -1), [(w, b[0]) for w, b in _pairs(params[i])]) - y) ** 2).mean() for i in range(2)
    )
    grads = torch.autograd.grad(loss, [p for critic in params for p in critic])
    return [grads[: len(params[0])], grads[len(params[0]) :]]


def test_td3_update_by_hand():
    agent = _agent("td3")
    _fill(agent)
    cfg = agent.config
    gens = [
        {name: torch.Generator().set_state(g[name].get_state()) for name in ("sampling", "smoothing")}
        for g in agent.generators
    ]
    old_actor = _clones(agent.actor)
    old_critics = [[[t.detach().clone() for t in agent.critics.member(k, i)] for i in range(2)] for k in range(2)]
    old_targets = _clones(agent.critics_target)
    old_actor_target = _clones(agent.actor_target)
    grads = [_hand_critic_gradients(agent, k, gens) for k in range(2)]

    agent.update()
    # Adam's first step is lr · g / (|g| + ε) ≈ lr · sign(g): each seed's critics moved against its hand gradient.
    for k in range(2):
        for i in range(2):
            for p_old, p_new, g in zip(old_critics[k][i], agent.critics.member(k, i), grads[k][i], strict=True):
                moved = (p_new.detach() - p_old)[g.abs() > 1e-6]
                assert moved.numel() > 0
                expected = -cfg.critic_lr * torch.sign(g[g.abs() > 1e-6])
                torch.testing.assert_close(moved, expected, rtol=1e-2, atol=1e-7)
    # Delay d = 2: after one update the actor and the targets have not moved.
    for p_old, p_new in zip(old_actor, agent.actor.tensors(), strict=True):
        assert torch.equal(p_old, p_new)
    for p_old, p_new in zip(old_targets, agent.critics_target.tensors(), strict=True):
        assert torch.equal(p_old, p_new)
    for p_old, p_new in zip(old_actor_target, agent.actor_target.tensors(), strict=True):
        assert torch.equal(p_old, p_new)

    # Second update: actor step (every seed's), then θ' ← τθ + (1 − τ)θ' (l. 29–30) exactly.
    agent.update()
    for k in range(2):
        assert any(not torch.equal(a[k], b[k]) for a, b in zip(old_actor, agent.actor.tensors(), strict=True))
    for p_old, p_new, online in zip(old_targets, agent.critics_target.tensors(), agent.critics.tensors(), strict=True):
        torch.testing.assert_close(p_new, torch.lerp(p_old, online.detach(), cfg.tau), rtol=0, atol=1e-7)
    for p_old, p_new, online in zip(old_actor_target, agent.actor_target.tensors(), agent.actor.tensors(), strict=True):
        torch.testing.assert_close(p_new, torch.lerp(p_old, online.detach(), cfg.tau), rtol=0, atol=1e-7)


def test_ddpg_is_td3_without_its_three_changes():
    agent = _agent("ddpg")
    _fill(agent)
    nxt = torch.randn(2, 7, 9)
    assert torch.equal(agent.target_actions(nxt), agent.actor_target(nxt))  # no smoothing
    old_actor = _clones(agent.actor)
    agent.update()
    for k in range(2):  # no delay: every layer of every seed's actor moved in the first update
        assert all(not torch.equal(a[k], b[k]) for a, b in zip(old_actor, agent.actor.tensors(), strict=True))
    assert agent.critics(torch.randn(2, 4, 9), torch.zeros(2, 4, 3)).shape == (2, 1, 4, 1)  # one critic


def test_rebirth_triggers_when_one_target_critic_is_never_the_minimum():
    agent = _agent("rtd3", replace(TINY, rebirth_window=9, rebirth_threshold=0.2))
    _fill(agent)
    never = [(0, 0), (1, 1)]  # seed 0's target critic 1 and seed 1's target critic 2: always far above
    with torch.no_grad():
        for k, i in never:
            agent.critics_target.member(k, i)[-1] += 100.0
    for _ in range(8):
        agent.update()
    assert agent.rebirths == [[], []]  # the window of K = 9 updates is not full yet
    online_before = {(k, i): [t.detach().clone() for t in agent.critics.member(k, i)] for k, i in never}
    kept = {(k, 1 - i): [t.detach().clone() for t in agent.critics_target.member(k, 1 - i)] for k, i in never}
    agent.update()  # the 9th: odd, so no soft target update follows the rebirth
    assert agent.rebirths == [[(9, 0)], [(9, 1)]]  # during the 9th update, each seed its own critic
    for (k, i), before in online_before.items():
        for target, online in zip(agent.critics_target.member(k, i), before, strict=True):
            assert torch.equal(target, online)  # reborn: θ'_i ← θ_i, before this update's critic step
    for (k, i), before in kept.items():
        for target, old in zip(agent.critics_target.member(k, i), before, strict=True):
            assert torch.equal(target, old)  # the well-used target critic is not reborn
    assert agent.since_rebirth.tolist() == [0, 0]
    for _ in range(8):
        agent.update()
    assert [len(r) for r in agent.rebirths] == [1, 1]  # balanced again


def test_no_rebirth_when_target_critics_are_balanced():
    # τ = 0 keeps the target critics as they are: identical copies tie everywhere (ratios 0.5, 0.5).
    agent = _agent("rtd3", replace(TINY, rebirth_window=10, tau=0.0))
    _fill(agent)
    with torch.no_grad():
        for k in range(2):
            for second, first in zip(agent.critics_target.member(k, 1), agent.critics_target.member(k, 0), strict=True):
                second.copy_(first)
    for _ in range(40):
        agent.update()
    assert agent.rebirths == [[], []]
    assert agent.utilization.shape == (2, 10, 2)
    torch.testing.assert_close(agent.utilization.mean(dim=1), torch.full((2, 2), 0.5))


def test_rebirth_reinitialize_variant_draws_fresh_weights():
    agent = _agent("rtd3", replace(TINY, rebirth_variant="reinitialize"))
    _fill(agent)
    agent.update()  # Adam has moments to reset
    online = {(k, i): [t.detach().clone() for t in agent.critics.member(k, i)] for k in range(2) for i in range(2)}
    targets = {(k, i): [t.clone() for t in agent.critics_target.member(k, i)] for k in range(2) for i in range(2)}
    agent.rebirth(1, 1)  # seed number 1's critic 2
    assert all(not torch.equal(a, b) for a, b in zip(online[1, 1], agent.critics.member(1, 1), strict=True))
    for target, fresh in zip(agent.critics_target.member(1, 1), agent.critics.member(1, 1), strict=True):
        assert torch.equal(target, fresh)
    for key in [(0, 0), (0, 1), (1, 0)]:  # nothing else moved
        for old, new in zip(online[key], agent.critics.member(*key), strict=True):
            assert torch.equal(old, new)
        for old, new in zip(targets[key], agent.critics_target.member(*key), strict=True):
            assert torch.equal(old, new)
    state = agent.critic_optimizer.state[agent.critics.flat]
    for name in ("exp_avg", "exp_avg_sq"):
        moments = agent.critics.views(state[name])
        assert all(torch.count_nonzero(m[3]) == 0 for m in moments)  # member 1·2 + 1: fresh, no gradient history
        assert all(torch.count_nonzero(m[:3]) > 0 for m in moments)


def test_atrtd3_wiring_follows_alg_a1(monkeypatch):
    calls = []
    real_amnesia, real_tetanic = algorithms_module.amnesia, algorithms_module.tetanic_stimulation
    monkeypatch.setattr(algorithms_module, "amnesia", lambda *a: calls.append("amnesia") or real_amnesia(*a))
    monkeypatch.setattr(
        algorithms_module, "tetanic_stimulation", lambda *a: calls.append("tetanic") or real_tetanic(*a)
    )
    agent = _agent("atrtd3", replace(TINY, tetanic_kappa=1.0))
    _fill(agent)
    agent.act(np.zeros((2, 9), np.float32))
    agent.act(np.zeros((2, 9), np.float32), explore=False)  # evaluation: no amnesia
    assert calls == ["amnesia"] * 2  # once per seed (one plastic layer)
    calls.clear()
    agent.update()
    assert calls == []  # d = 2: no actor update yet
    fc1_target = agent.actor_target.layer_weight("fc1").detach().clone()
    agent.update()
    assert calls == ["tetanic"] * 2
    # Stimulation comes before the soft target update (l. 27 before l. 28–30).
    expected = torch.lerp(fc1_target, agent.actor.layer_weight("fc1").detach(), agent.config.tau)
    torch.testing.assert_close(agent.actor_target.layer_weight("fc1"), expected, rtol=0, atol=1e-7)


def _copy(generator):
    """A generator in the same state as ``generator``: the draws it will make next, made apart."""
    copy = torch.Generator()
    copy.set_state(generator.get_state())
    return copy


# κ, τ_a and k all different, and none 0 or 1: a mechanism given another's constant changes the numbers.
PINNED = replace(TINY, tetanic_top_t=8, tetanic_kappa=0.6, amnesia_threshold=0.5, amnesia_k=0.25)


def test_one_atrtd3_actor_update_is_td3s_then_tetanic_stimulation_on_the_same_stream():
    """Alg. A1 l. 25–27 by numbers: ATRTD3's actor step is TD3's Adam step, then Alg. 1 on each
    plastic layer's weights before and after it, with T and κ, on the seed's plasticity stream."""
    atrtd3, td3 = _agent("atrtd3", PINNED), _agent("td3", PINNED)  # the same initial networks (§4.5)
    _fill(atrtd3)
    batch = atrtd3.buffer.sample(PINNED.batch_size, [torch.Generator().manual_seed(s) for s in (5, 6)])
    before = {name: atrtd3.actor.layer_weight(name).detach().clone() for name in PINNED.plastic_layers}
    streams = [_copy(g) for g in atrtd3.streams("plasticity")]
    atrtd3.update_actor(batch)
    td3.update_actor(batch)
    for name, old in before.items():
        after = td3.actor.layer_weight(name).detach()
        expected = torch.stack(
            [
                tetanic_stimulation(old[k], after[k], PINNED.tetanic_top_t, PINNED.tetanic_kappa, streams[k])
                for k in (0, 1)
            ]
        )
        assert not torch.equal(expected, after)  # the stimulation changed something, so a wrong one shows
        assert torch.equal(atrtd3.actor.layer_weight(name), expected)
    plastic = {atrtd3.actor.layer_weight(name).data_ptr() for name in PINNED.plastic_layers}
    for ours, theirs in zip(atrtd3.actor.tensors(), td3.actor.tensors(), strict=True):
        if ours.data_ptr() not in plastic:
            assert torch.equal(ours, theirs)  # every other tensor: TD3's step, exactly


def test_the_sham_controls_update_is_td3s_then_the_sham_on_the_same_stream():
    """The sham control (``tetanic_selection="random"``) by numbers: TD3's step, then the same
    perturbation on T entries drawn uniformly, with κ, on the seed's plasticity stream."""
    config = replace(PINNED, tetanic_selection="random")
    sham, td3 = _agent("atrtd3", config), _agent("td3", config)
    _fill(sham)
    batch = sham.buffer.sample(config.batch_size, [torch.Generator().manual_seed(s) for s in (5, 6)])
    streams = [_copy(g) for g in sham.streams("plasticity")]
    sham.update_actor(batch)
    td3.update_actor(batch)
    for name in config.plastic_layers:
        after = td3.actor.layer_weight(name).detach()
        expected = torch.stack(
            [sham_tetanic_stimulation(after[k], config.tetanic_top_t, config.tetanic_kappa, streams[k]) for k in (0, 1)]
        )
        assert not torch.equal(expected, after)
        assert torch.equal(sham.actor.layer_weight(name), expected)


def test_amnesia_before_an_exploring_action_is_alg_2_with_tau_a_and_k_on_the_plasticity_stream():
    agent = _agent("atrtd3", PINNED)
    before = {name: agent.actor.layer_weight(name).detach().clone() for name in PINNED.plastic_layers}
    streams = [_copy(g) for g in agent.streams("plasticity")]
    agent.act(np.zeros((2, 9), np.float32))
    for name, old in before.items():
        expected = torch.stack(
            [amnesia(old[k], PINNED.amnesia_threshold, PINNED.amnesia_k, streams[k]) for k in (0, 1)]
        )
        assert not torch.equal(expected, old)
        assert torch.equal(agent.actor.layer_weight(name), expected)


def test_a_reinitialising_rebirth_draws_the_critics_layers_from_the_seeds_rebirth_stream():
    agent = _agent("rtd3", replace(TINY, rebirth_variant="reinitialize"))
    stream = _copy(agent.streams("rebirth")[1])
    agent.rebirth(1, 1)
    member = 1 * agent.n_critics + 1
    for j in range(agent.critics.depth):
        fan_out, fan_in = agent.critics.weight(j).shape[1:]
        weight, bias = linear_parameters(fan_in, fan_out, stream)
        assert torch.equal(agent.critics.weight(j)[member], weight)
        assert torch.equal(agent.critics.bias(j)[member], bias[None])


def test_atrtd3_touches_only_the_plastic_layers():
    agent = _agent("atrtd3", replace(TINY, amnesia_threshold=1.0, amnesia_k=0.5))
    before = _clones(agent.actor)
    fc1 = agent.actor.layer_weight("fc1").detach().clone()
    agent.before_action()
    assert agent.actor.layer_weight("fc1").data_ptr() == agent.actor.tensors()[0].data_ptr()
    for old, new in zip(before[1:], agent.actor.tensors()[1:], strict=True):  # fc1's bias, fc2, fc3
        assert torch.equal(old, new)
    assert torch.all(agent.actor.layer_weight("fc1").abs() < fc1.abs())  # every seed's


def _loop(agent, seeds):
    env = VectorReachEnv(len(seeds), autoreset_mode=AutoresetMode.SAME_STEP)
    return BatchTraining(env, agent, rewrite_weight=1.0, reset_seeds=list(seeds))


def _train(name, steps, seeds=(3, 4), agent=None, loop=None):
    """``steps`` environment steps of every seed on the reaching task; the episodes that ended."""
    agent = agent or make_agent(name, 9, 3, 0.5, replace(TINY, warmup_steps=60), seeds=list(seeds))
    loop = loop or _loop(agent, seeds)
    results = []
    for _ in range(steps):
        results.extend(loop.step())
    return agent, loop, results


@pytest.mark.slow
@pytest.mark.parametrize("name", list(ALGORITHMS))
def test_same_seed_trains_to_bitwise_identical_weights(name):
    first, _, r1 = _train(name, 160)
    second, _, r2 = _train(name, 160)
    assert first.updates > 50
    for k in range(2):
        s1, s2 = first.seed_state(k)["networks"]["actor"], second.seed_state(k)["networks"]["actor"]
        for p, q in zip(s1, s2, strict=True):
            assert torch.equal(p, q)
    for p, q in zip(first.critics.tensors(), second.critics.tensors(), strict=True):
        assert torch.equal(p, q)
    assert len(r1) > 8
    assert [(k, r.rewritten.tolist()) for k, r in r1] == [(k, r.rewritten.tolist()) for k, r in r2]


@pytest.mark.slow
@pytest.mark.parametrize("name", ["td3", "atrtd3"])
def test_save_and_load_resume_exactly(name):
    straight, loop, _ = _train(name, 100)
    buffer = io.BytesIO()
    states = [
        {"agent": straight.seed_state(k), "loop": loop.seed_state(k), "env": loop.env.env_state(k)} for k in range(2)
    ]
    torch.save(states, buffer)
    _, _, straight_results = _train(name, 100, agent=straight, loop=loop)

    # Another agent of the same seeds, trained elsewhere first, on an environment reset from other
    # seeds: everything must come from the states.
    resumed = make_agent(name, 9, 3, 0.5, straight.config, seeds=[3, 4])
    _fill(resumed, seed=99)
    for _ in range(3):
        resumed.act(np.ones((2, 9), np.float32))
        resumed.update()
    resumed_loop = _loop(resumed, (998, 999))
    buffer.seek(0)
    saved = torch.load(buffer, weights_only=False)
    resumed.load_seed_states([s["agent"] for s in saved])
    resumed_loop.load_seed_states([s["loop"] for s in saved])
    for k, s in enumerate(saved):
        resumed_loop.env.set_env_state(k, s["env"])
    _, _, resumed_results = _train(name, 100, agent=resumed, loop=resumed_loop)

    for p, q in zip(straight.actor.tensors(), resumed.actor.tensors(), strict=True):
        assert torch.equal(p, q)
    for p, q in zip(straight.critics_target.tensors(), resumed.critics_target.tensors(), strict=True):
        assert torch.equal(p, q)
    assert straight.updates == resumed.updates == 140
    assert np.array_equal(straight.buffer.sizes, resumed.buffer.sizes)
    assert [(k, r.rewritten.tolist()) for k, r in straight_results] == [
        (k, r.rewritten.tolist()) for k, r in resumed_results
    ]


def test_rewritten_rewards_enter_the_buffer():
    agent = make_agent("td3", 9, 3, 0.5, replace(TINY, warmup_steps=60), seeds=[3, 4])
    loop, seen = _loop(agent, (3, 4)), set()
    while len(seen) < 2:  # each seed's first episode, checked as it ends (they end at different steps)
        for k, r in loop.step():
            if k in seen:
                continue
            seen.add(k)
            assert int(agent.buffer.sizes[k]) == r.steps
            stored = agent.buffer.storage[k, : r.steps, 12].double()
            expected = r.rewards + r.final_info["R_joint_vel"]
            np.testing.assert_allclose(stored.numpy(), expected, rtol=1e-6)
            np.testing.assert_allclose(r.rewritten, expected)
            # s' of each transition is the next one's s, and of the last the episode's final observation
            # (same-step autoreset: not the next episode's first, which the loop holds now)
            obs, next_obs = agent.buffer.storage[k, : r.steps, :9], agent.buffer.storage[k, : r.steps, 13:22]
            assert torch.equal(next_obs[:-1], obs[1:])
            assert torch.equal(next_obs[-1], torch.as_tensor(r.final_info["final_obs"]))
            assert not torch.equal(next_obs[-1], torch.as_tensor(loop.obs[k]))


def test_batch_training_rejects_what_would_break_the_lockstep():
    agent = make_agent("td3", 9, 3, 0.5, replace(TINY, warmup_steps=10), seeds=[3, 4])
    with pytest.raises(ValueError, match="3 environments for a batch of 2 seeds"):
        BatchTraining(VectorReachEnv(3, autoreset_mode=AutoresetMode.SAME_STEP), agent)
    with pytest.raises(ValueError, match="same-step autoreset"):
        BatchTraining(VectorReachEnv(2), agent)  # next-step autoreset: a seed would skip a step
    loop = _loop(agent, (3, 4))
    with pytest.raises(ValueError, match=r"raise agent.warmup_steps to at least batch_size \+ the longest episode"):
        for _ in range(11):
            loop.step()


def test_batch_training_on_gymnasiums_vector_env_needs_r_joint_vel_for_the_rewrite():
    pendulum = gymnasium.make_vec(
        "Pendulum-v1", num_envs=1, vectorization_mode="sync", vector_kwargs={"autoreset_mode": AutoresetMode.SAME_STEP}
    )
    agent = make_agent("td3", 3, 1, 2.0, replace(TINY, warmup_steps=1000), seeds=[0])
    loop = BatchTraining(pendulum, agent, rewrite_weight=1.0, reset_seeds=[0])
    with pytest.raises(ValueError, match="reports no R_joint_vel"):
        for _ in range(200):
            loop.step()


def test_make_agent_rejects_bad_input():
    with pytest.raises(
        ValueError, match=r"unknown algorithm 'sac'; expected one of \['ddpg', 'td3', 'rtd3', 'atrtd3'\]"
    ):
        make_agent("sac", 9, 3, 0.5)
    with pytest.raises(
        ValueError, match=r"AgentConfig.tetanic_kappa must be a probability or fraction in \[0, 1\], got 1.5"
    ):
        AgentConfig(tetanic_kappa=1.5)
    with pytest.raises(ValueError, match=r"amnesia_threshold .* got -0.1"):
        AgentConfig(amnesia_threshold=-0.1)
    with pytest.raises(ValueError, match=r"tetanic_top_t=100 exceeds the 72 weights of actor layer fc1 \(8×9\)"):
        make_agent("atrtd3", 9, 3, 0.5, replace(TINY, tetanic_top_t=100))
    with pytest.raises(ValueError, match=r"plastic_layers .* among \['fc1', 'fc2', 'fc3'\], got \['fc9'\]"):
        AgentConfig(plastic_layers=("fc9",))
    with pytest.raises(ValueError, match="rebirth_variant"):
        AgentConfig(rebirth_variant="clone")
    with pytest.raises(ValueError, match="cannot be loaded"):
        _agent("td3").load_seed_states([_agent("ddpg").seed_state(k) for k in range(2)])  # another algorithm
    with pytest.raises(ValueError, match="cannot be loaded"):
        _agent("td3").load_seed_states([_agent("td3", seeds=(0, 2)).seed_state(k) for k in range(2)])  # other seeds


def test_make_agent_names_each_bad_size_and_checks_the_layer_tetanic_stimulation_acts_on():
    for args, message in (
        ((0, 3, 0.5), "obs_dim must be a positive integer, got 0"),
        ((2.5, 3, 0.5), "obs_dim must be a positive integer, got 2.5"),
        ((9, 0, 0.5), "act_dim must be a positive integer, got 0"),
        ((9, 3, 0.0), "max_action must be positive, got 0.0"),
    ):
        with pytest.raises(ValueError, match=re.escape(message)):
            make_agent("td3", *args)
    assert make_agent("td3", 9, 3, 0.5, None).config == AgentConfig()  # no config: the defaults
    # fc1 of 9 inputs and 8 units holds 72 weights, whatever the next layer's width
    uneven = replace(TINY, hidden_sizes=(8, 4), tetanic_top_t=50)
    assert make_agent("atrtd3", 9, 3, 0.5, uneven).config.tetanic_top_t == 50
    assert make_agent("atrtd3", 9, 3, 0.5, replace(uneven, tetanic_top_t=72)).config.tetanic_top_t == 72  # all of them
    with pytest.raises(ValueError, match=re.escape("tetanic_top_t=73 exceeds the 72 weights of actor layer fc1 (8×9)")):
        make_agent("atrtd3", 9, 3, 0.5, replace(uneven, tetanic_top_t=73))


@pytest.mark.parametrize("name", ["rtd3", "atrtd3"])
def test_the_algorithms_take_their_arguments_by_keyword_too(name):
    agent = ALGORITHMS[name](obs_dim=9, act_dim=3, max_action=0.5, config=TINY, seeds=[4, 5])
    assert agent.config == TINY and agent.seeds == [4, 5]


def test_atrtd3s_plasticity_counts_are_integers_that_a_checkpoint_keeps():
    agent = _agent("atrtd3", PINNED)
    agent.diagnosing = True
    _fill(agent)
    agent.act(np.zeros((2, 9), np.float32))
    for _ in range(2):
        agent.update()
    counts = agent.plasticity_changes.copy()
    assert counts.dtype == np.int64 and (counts > 0).all()  # both mechanisms changed weights of both seeds
    states = [agent.seed_state(k) for k in range(2)]
    assert [s["plasticity_changes"] for s in states] == counts.tolist()
    resumed = _agent("atrtd3", PINNED)
    resumed.load_seed_states(states)
    assert resumed.plasticity_changes.tolist() == counts.tolist()
    for state in states:  # a checkpoint from before the counts: they resume from zero
        del state["plasticity_changes"]
    older = _agent("atrtd3", PINNED)
    older.plasticity_changes[:] = 7
    older.load_seed_states(states)
    assert older.plasticity_changes.tolist() == [[0, 0], [0, 0]]


@pytest.mark.slow
def test_td3_learns_pendulum():
    # gymnasium's Pendulum-v1: a random policy scores about −1200 per episode; TD3 should reach better than −400.
    env = gymnasium.make_vec(
        "Pendulum-v1", num_envs=1, vectorization_mode="sync", vector_kwargs={"autoreset_mode": AutoresetMode.SAME_STEP}
    )
    agent = make_agent("td3", 3, 1, 2.0, AgentConfig(hidden_sizes=(64, 64), warmup_steps=1000), seeds=[0])
    loop = BatchTraining(env, agent, reset_seeds=[0])
    returns = []
    while agent.env_steps < 10_000:
        returns.extend(r.episode_return for _, r in loop.step())
    assert len(returns) == 50  # 200-step episodes
    assert np.mean(returns[:5]) < -900
    assert np.mean(returns[-10:]) > -400, returns[-10:]


@pytest.mark.slow
def test_without_the_rewrite_the_agent_learns_from_the_step_reward_but_the_score_stays_the_tasks():
    config = replace(TINY, warmup_steps=60, reward_rewrite=False)
    agent = make_agent("td3", 9, 3, 0.5, config, seeds=[3])
    loop, ended = _loop(agent, (3,)), []
    while not ended:
        ended = loop.step()
    [(k, result)] = ended
    stored = agent.buffer.storage[k, : int(agent.buffer.sizes[k]), 12].double().numpy()
    np.testing.assert_allclose(stored, result.rewards, rtol=1e-6)  # λ4·r_step only
    np.testing.assert_allclose(result.rewritten, result.rewards + result.final_info["R_joint_vel"])  # Eq. 8


def test_atrtd3_forgets_before_it_acts():
    """Alg. A1 l. 6 before l. 7: the first exploring action is the forgetful actor's, computed here by
    hand from a copy of the actor with amnesia applied to fc1 from a copy of the plasticity stream,
    then the exploration stream's noise; the same action from the actor before amnesia differs."""
    import copy

    agent = _agent("atrtd3", replace(TINY, amnesia_threshold=1.0, amnesia_k=0.9), seeds=(0,))
    obs = np.linspace(-1, 1, 9, dtype=np.float32)[None]
    plasticity = torch.Generator().manual_seed(0)
    plasticity.set_state(agent.streams("plasticity")[0].get_state())
    exploration = torch.Generator().manual_seed(0)
    exploration.set_state(agent.streams("exploration")[0].get_state())
    forgetful, unchanged = copy.deepcopy(agent.actor), copy.deepcopy(agent.actor)
    with torch.no_grad():
        fc1 = forgetful.layer_weight("fc1")
        fc1[0] = amnesia(fc1[0], 1.0, 0.9, plasticity)
    noise = 0.5 * agent.config.exploration_noise * torch.randn(3, generator=exploration)

    def explored(actor):
        with torch.no_grad():
            return (actor(torch.as_tensor(obs)[:, None])[0, 0] + noise).clamp(-0.5, 0.5).numpy()

    action = agent.act(obs)[0]
    np.testing.assert_array_equal(action, explored(forgetful))
    assert np.abs(action - explored(unchanged)).max() > 1e-3


def test_the_greedy_policy_takes_observations_of_any_float_width_and_answers_in_float32():
    """policy() casts the observations to the networks' float32: float64 ones (numpy's default, a
    user's array) give the same actions as float32 ones, not a dtype error."""
    agent = _agent("td3")
    obs = np.linspace(-1, 1, 2 * 3 * 9).reshape(2, 3, 9)
    single = agent.policy(obs.astype(np.float32))
    double = agent.policy(obs)
    assert double.dtype == np.float32 and np.array_equal(single, double)
