"""The four algorithms: TD3's target, delay and soft update by hand; the variants' differences; same
initialisation; determinism and exact resume; learning on gymnasium's Pendulum-v1."""

import io
from dataclasses import replace

import gymnasium
import numpy as np
import pytest
import torch

from replication.agents import AgentConfig
from replication.agents import algorithms as algorithms_module
from replication.agents.algorithms import ALGORITHMS, make_agent
from replication.env import ReachEnv
from replication.training import train_episode

TINY = AgentConfig(
    hidden_sizes=(8, 8), batch_size=16, warmup_steps=40, rebirth_window=10, tetanic_top_t=8, amnesia_threshold=0.05
)


def _agent(name, config=TINY, seed=0):
    return make_agent(name, 9, 3, 0.5, config, seed)


def _fill(agent, episodes=5, seed=0):
    rng = np.random.default_rng(seed)
    for _ in range(episodes):
        for t in range(20):
            agent.buffer.stage(
                rng.normal(size=9),
                rng.uniform(-0.5, 0.5, 3),
                -rng.uniform(),
                rng.normal(size=9),
                t == 19 and rng.uniform() < 0.5,
            )
        agent.buffer.end_episode(-0.2, 1.0)


def _mlp(x, layers):
    """An independent forward pass: explicit (weight (out, in), bias) pairs, ReLU between."""
    for j, (w, b) in enumerate(layers):
        x = x @ w.T + b
        if j < len(layers) - 1:
            x = torch.relu(x)
    return x


def _critic_layers(critics, i):
    return [(w[i].T, b[i, 0]) for w, b in zip(critics.weights, critics.biases, strict=True)]


def _actor_layers(actor):
    return [(layer.weight, layer.bias) for layer in actor.layers.values()]


def test_same_initialisation_for_all_four_algorithms():
    agents = {name: _agent(name, AgentConfig(hidden_sizes=(32, 32)), seed=7) for name in ALGORITHMS}
    reference = agents["td3"]
    for name, agent in agents.items():
        for p, q in zip(agent.actor.parameters(), reference.actor.parameters(), strict=True):
            assert torch.equal(p, q), name
        for p, q in zip(agent.critics.member(0), reference.critics.member(0), strict=True):  # DDPG takes critic 1
            assert torch.equal(p, q), name
        assert agent.critics.n == (1 if name == "ddpg" else 2)
        for p, q in zip(agent.critics_target.parameters(), agent.critics.parameters(), strict=True):
            assert torch.equal(p, q)  # θ' ← θ (Alg. A1 l. 3)
    other = _agent("td3", AgentConfig(hidden_sizes=(32, 32)), seed=8)
    assert not torch.equal(other.actor.layers["fc1"].weight, reference.actor.layers["fc1"].weight)


def test_critics_members_are_independent_mlps_and_actor_is_tanh_bounded():
    agent = _agent("td3")
    obs, act = torch.randn(5, 9), torch.rand(5, 3) - 0.5
    q = agent.critics(obs, act)
    for i in range(2):
        torch.testing.assert_close(q[i], _mlp(torch.cat([obs, act], -1), _critic_layers(agent.critics, i)))
    torch.testing.assert_close(agent.critics.q1(obs, act), q[0])
    a = agent.actor(100 * torch.randn(50, 9))
    assert a.abs().max() <= 0.5
    torch.testing.assert_close(agent.actor(obs), 0.5 * torch.tanh(_mlp(obs, _actor_layers(agent.actor))))


def test_td3_update_by_hand():
    agent = _agent("td3")
    _fill(agent)
    cfg = agent.config
    gens = {k: torch.Generator().set_state(agent.generators[k].get_state()) for k in ("sampling", "smoothing")}
    old_actor = [p.detach().clone() for p in agent.actor.parameters()]
    old_critics = [p.detach().clone() for p in agent.critics.parameters()]
    old_targets = [p.detach().clone() for p in agent.critics_target.parameters()]

    # The clipped double-Q target with smoothing noise (Alg. A1 l. 13–15), computed independently.
    index = torch.randint(len(agent.buffer), (cfg.batch_size,), generator=gens["sampling"])
    rows = agent.buffer.storage[index]
    obs, act, rew, nxt, not_done = rows[:, :9], rows[:, 9:12], rows[:, 12:13], rows[:, 13:22], rows[:, 22:]
    noise = (torch.randn(cfg.batch_size, 3, generator=gens["smoothing"]) * 0.2 * 0.5).clamp(-0.25, 0.25)
    with torch.no_grad():
        next_action = (0.5 * torch.tanh(_mlp(nxt, _actor_layers(agent.actor_target))) + noise).clamp(-0.5, 0.5)
        q_next = torch.stack(
            [_mlp(torch.cat([nxt, next_action], -1), _critic_layers(agent.critics_target, i)) for i in range(2)]
        )
        y = rew + cfg.gamma * not_done * q_next.min(dim=0).values
    params = [p.detach().clone().requires_grad_(True) for p in agent.critics.parameters()]
    w = params[: len(params) // 2]
    b = params[len(params) // 2 :]
    loss = sum(
        ((_mlp(torch.cat([obs, act], -1), [(w[j][i].T, b[j][i, 0]) for j in range(3)]) - y) ** 2).mean()
        for i in range(2)
    )
    grads = torch.autograd.grad(loss, params)

    agent.update()
    # Adam's first step is lr · g / (|g| + ε) ≈ lr · sign(g): the critics moved against the hand gradient.
    for p_old, p_new, g in zip(old_critics, agent.critics.parameters(), grads, strict=True):
        moved = (p_new.detach() - p_old)[g.abs() > 1e-6]
        expected = -cfg.critic_lr * torch.sign(g[g.abs() > 1e-6])
        torch.testing.assert_close(moved, expected, rtol=1e-2, atol=1e-7)
    # Delay d = 2: after one update the actor and the targets have not moved.
    for p_old, p_new in zip(old_actor, agent.actor.parameters(), strict=True):
        assert torch.equal(p_old, p_new)
    for p_old, p_new in zip(old_targets, agent.critics_target.parameters(), strict=True):
        assert torch.equal(p_old, p_new)

    # Second update: actor step, then θ' ← τθ + (1 − τ)θ' (l. 29–30) exactly.
    agent.update()
    assert any(not torch.equal(a, b) for a, b in zip(old_actor, agent.actor.parameters(), strict=True))
    for p_old, p_new, online in zip(
        old_targets, agent.critics_target.parameters(), agent.critics.parameters(), strict=True
    ):
        torch.testing.assert_close(p_new, torch.lerp(p_old, online.detach(), cfg.tau), rtol=0, atol=1e-7)


def test_ddpg_is_td3_without_its_three_changes():
    agent = _agent("ddpg")
    _fill(agent)
    nxt = torch.randn(7, 9)
    assert torch.equal(agent.target_actions(nxt), agent.actor_target(nxt))  # no smoothing
    old_actor = [p.detach().clone() for p in agent.actor.parameters()]
    agent.update()
    assert all(not torch.equal(a, b) for a, b in zip(old_actor, agent.actor.parameters(), strict=True))  # no delay
    assert agent.critics(torch.randn(4, 9), torch.zeros(4, 3)).shape == (1, 4, 1)  # one critic


def test_rebirth_triggers_when_one_target_critic_is_never_the_minimum():
    agent = _agent("rtd3", replace(TINY, rebirth_window=9, rebirth_threshold=0.2))
    _fill(agent)
    with torch.no_grad():
        agent.critics_target.biases[-1][0] += 100.0  # target critic 1 always far above: never the minimum
    for _ in range(8):
        agent.update()
    assert agent.rebirths == []  # the window of K = 9 updates is not full yet
    online_before = [p.detach().clone() for p in agent.critics.member(0)]
    agent.update()  # the 9th: odd, so no soft target update follows the rebirth
    assert agent.rebirths == [(9, 0)]  # during the 9th update
    for target, online in zip(agent.critics_target.member(0), online_before, strict=True):
        assert torch.equal(target, online)  # reborn: θ'_1 ← θ_1, before this update's critic step
    assert agent.since_rebirth == 0
    for _ in range(8):
        agent.update()
    assert len(agent.rebirths) == 1  # balanced again


def test_no_rebirth_when_target_critics_are_balanced():
    # τ = 0 keeps the target critics as they are: identical copies tie everywhere (ratios 0.5, 0.5).
    agent = _agent("rtd3", replace(TINY, rebirth_window=10, tau=0.0))
    _fill(agent)
    with torch.no_grad():
        for w, b in zip(agent.critics_target.weights, agent.critics_target.biases, strict=True):
            w[1] = w[0]
            b[1] = b[0]
    for _ in range(40):
        agent.update()
    assert agent.rebirths == []
    torch.testing.assert_close(agent.utilization.mean(dim=0), torch.tensor([0.5, 0.5]))


def test_rebirth_reinitialize_variant_draws_fresh_weights():
    agent = _agent("rtd3", replace(TINY, rebirth_variant="reinitialize"))
    old = [p.detach().clone() for p in agent.critics.member(1)]
    agent.rebirth(1)
    assert all(not torch.equal(a, b) for a, b in zip(old, agent.critics.member(1), strict=True))
    for target, online in zip(agent.critics_target.member(1), agent.critics.member(1), strict=True):
        assert torch.equal(target, online)


def test_atrtd3_wiring_follows_alg_a1(monkeypatch):
    calls = []
    real_amnesia, real_tetanic = algorithms_module.amnesia, algorithms_module.tetanic_stimulation
    monkeypatch.setattr(algorithms_module, "amnesia", lambda *a: calls.append("amnesia") or real_amnesia(*a))
    monkeypatch.setattr(
        algorithms_module, "tetanic_stimulation", lambda *a: calls.append("tetanic") or real_tetanic(*a)
    )
    agent = _agent("atrtd3", replace(TINY, tetanic_kappa=1.0))
    _fill(agent)
    agent.act(np.zeros(9, np.float32))
    agent.act(np.zeros(9, np.float32), explore=False)  # evaluation: no amnesia
    assert calls == ["amnesia"]
    calls.clear()
    agent.update()
    assert calls == []  # d = 2: no actor update yet
    fc1_target = agent.actor_target.layers["fc1"].weight.detach().clone()
    agent.update()
    assert calls == ["tetanic"]
    # Stimulation comes before the soft target update (l. 27 before l. 28–30).
    expected = torch.lerp(fc1_target, agent.actor.layers["fc1"].weight.detach(), agent.config.tau)
    torch.testing.assert_close(agent.actor_target.layers["fc1"].weight, expected, rtol=0, atol=1e-7)


def test_atrtd3_touches_only_the_plastic_layers():
    agent = _agent("atrtd3", replace(TINY, amnesia_threshold=1.0, amnesia_k=0.5))
    fc2 = agent.actor.layers["fc2"].weight.detach().clone()
    fc1 = agent.actor.layers["fc1"].weight.detach().clone()
    agent.before_action()
    assert torch.equal(agent.actor.layers["fc2"].weight, fc2)
    assert torch.all(agent.actor.layers["fc1"].weight.abs() < fc1.abs())


def _train(name, episodes, seed=3, agent=None, env=None):
    config = replace(TINY, warmup_steps=60)
    agent = agent or make_agent(name, 9, 3, 0.5, config, seed)
    env = env or ReachEnv()
    results = [
        train_episode(env, agent, rewrite_weight=1.0, reset_seed=seed if agent.env_steps == 0 else None)
        for _ in range(episodes)
    ]
    return agent, env, results


@pytest.mark.slow
@pytest.mark.parametrize("name", list(ALGORITHMS))
def test_same_seed_trains_to_bitwise_identical_weights(name):
    first, _, r1 = _train(name, 8)
    second, _, r2 = _train(name, 8)
    assert first.updates > 50
    for p, q in zip(
        first.state_dict()["networks"]["actor"].values(), second.state_dict()["networks"]["actor"].values(), strict=True
    ):
        assert torch.equal(p, q)
    for p, q in zip(first.critics.parameters(), second.critics.parameters(), strict=True):
        assert torch.equal(p, q)
    assert [r.rewritten.tolist() for r in r1] == [r.rewritten.tolist() for r in r2]


@pytest.mark.slow
@pytest.mark.parametrize("name", ["td3", "atrtd3"])
def test_save_and_load_resume_exactly(name):
    straight, _, _ = _train(name, 10)
    half, env, _ = _train(name, 5)
    buffer = io.BytesIO()
    torch.save(half.state_dict(), buffer)
    buffer.seek(0)
    resumed = make_agent(name, 9, 3, 0.5, half.config, seed=999)  # a different seed: everything comes from the state
    resumed.load_state_dict(torch.load(buffer, weights_only=False))
    _train(name, 5, agent=resumed, env=env)
    for p, q in zip(straight.actor.parameters(), resumed.actor.parameters(), strict=True):
        assert torch.equal(p, q)
    for p, q in zip(straight.critics_target.parameters(), resumed.critics_target.parameters(), strict=True):
        assert torch.equal(p, q)
    assert straight.updates == resumed.updates and len(straight.buffer) == len(resumed.buffer)


def test_rewritten_rewards_enter_the_buffer():
    agent, _, results = _train("td3", 1)
    r = results[0]
    stored = agent.buffer.storage[: len(agent.buffer), 12].double()
    expected = r.rewards + r.final_info["R_joint_vel"]
    np.testing.assert_allclose(stored.numpy(), expected, rtol=1e-6)
    np.testing.assert_allclose(r.rewritten, expected)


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
        _agent("td3").load_state_dict(_agent("ddpg").state_dict())


@pytest.mark.slow
def test_td3_learns_pendulum():
    # gymnasium's Pendulum-v1: a random policy scores about −1200 per episode; TD3 should reach better than −400.
    env = gymnasium.make("Pendulum-v1")
    agent = make_agent("td3", 3, 1, 2.0, AgentConfig(hidden_sizes=(64, 64), warmup_steps=1000), seed=0)
    returns = []
    while agent.env_steps < 10_000:
        returns.append(train_episode(env, agent, reset_seed=0 if not returns else None).episode_return)
    assert np.mean(returns[:5]) < -900
    assert np.mean(returns[-10:]) > -400, returns[-10:]


@pytest.mark.slow
def test_without_the_rewrite_the_agent_learns_from_the_step_reward_but_the_score_stays_the_tasks():
    config = replace(TINY, warmup_steps=60, reward_rewrite=False)
    agent = make_agent("td3", 9, 3, 0.5, config, seed=3)
    result = train_episode(ReachEnv(), agent, rewrite_weight=1.0, reset_seed=3)
    stored = agent.buffer.storage[: len(agent.buffer), 12].double().numpy()
    np.testing.assert_allclose(stored, result.rewards, rtol=1e-6)  # λ4·r_step only
    np.testing.assert_allclose(result.rewritten, result.rewards + result.final_info["R_joint_vel"])  # Eq. 8
