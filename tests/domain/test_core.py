"""The TD3 core pinned by numbers (the mutants of ``core.py`` that survived the suite, docs/mutation.md):
the random streams are numpy's SeedSequence children, an exploring action and a smoothed target
action are the formulas of Alg. A1 l. 7 and l. 14 on copies of the same streams, and the state that a
checkpoint holds loads back at every point of training."""

from dataclasses import replace

import numpy as np
import pytest
import torch

from replication.domain.agents import AgentConfig
from replication.domain.agents.algorithms import make_agent
from replication.domain.agents.core import STREAMS, TD3, random_streams

TINY = AgentConfig(hidden_sizes=(8, 8), batch_size=16, warmup_steps=40, policy_delay=2)
MAX_ACTION = 0.5  # not 1, so that a scale multiplied and a scale divided differ


def _copies(generators):
    """Copies of torch generators at their current state (to replay their next draws)."""
    copies = []
    for g in generators:
        copy = torch.Generator()
        copy.set_state(g.get_state())
        copies.append(copy)
    return copies


def _filled(config=TINY, seeds=(0, 1), episodes=2):
    """An agent whose buffer holds ``episodes`` 20-step episodes of random transitions per seed."""
    agent = make_agent("td3", 9, 3, MAX_ACTION, config, seeds=list(seeds))
    rng, n = np.random.default_rng(0), len(seeds)
    for _ in range(episodes):
        for t in range(20):
            agent.buffer.stage(
                rng.normal(size=(n, 9)), rng.uniform(-0.5, 0.5, (n, 3)), -rng.uniform(size=n), rng.normal(size=(n, 9)),
                np.full(n, t == 19),
            )  # fmt: skip
        for k in range(n):
            agent.buffer.end_episode(k, -0.2, 1.0)
    return agent


def test_each_random_stream_is_seeded_by_its_seedsequence_child():
    for seed in (0, 7):
        children = np.random.SeedSequence(seed).spawn(len(STREAMS))
        streams = random_streams(seed)
        assert list(streams) == list(STREAMS)
        for name, child in zip(STREAMS, children, strict=True):
            assert streams[name].initial_seed() == int(child.generate_state(1, np.uint64)[0])


def test_an_agent_without_a_config_has_the_defaults_and_is_built_as_the_runs_were():
    agent = TD3(9, 3, MAX_ACTION)
    assert agent.config == AgentConfig() and agent.seeds == [0]
    assert agent.diagnosing is False  # counting what the mechanisms change is asked for, never the default
    # fused Adam: its steps differ from the unfused one's in the last bits, and every committed run took them
    assert agent.actor_optimizer.defaults["fused"] is True and agent.critic_optimizer.defaults["fused"] is True
    for target in (agent.actor_target, agent.critics_target):
        assert not any(p.requires_grad for p in target.parameters())  # targets move by Polyak averaging only


def test_an_exploring_action_is_the_policy_plus_scaled_noise_clipped_to_the_bounds():
    """Alg. A1 l. 7: a = clip(π(s) + σ·a_max·ε, −a_max, a_max), ε from each seed's exploration stream;
    a large σ, so that the clip is active."""
    agent = make_agent("td3", 9, 3, MAX_ACTION, replace(TINY, exploration_noise=3.0), seeds=list(range(8)))
    obs = np.random.default_rng(1).normal(size=(8, 9))  # float64, as the environment gives them
    streams = _copies(agent.streams("exploration"))
    greedy = agent.policy(obs.astype(np.float32)[:, None])[:, 0]
    noise = torch.stack([torch.randn(3, generator=g) for g in streams]).numpy()
    expected = np.clip(greedy + 3.0 * MAX_ACTION * noise, -MAX_ACTION, MAX_ACTION)
    action = agent.act(obs)
    np.testing.assert_array_equal(action, expected.astype(np.float32))
    assert (action == MAX_ACTION).any() and (action == -MAX_ACTION).any() and (np.abs(action) < MAX_ACTION).any()


def test_a_target_action_is_the_target_policy_plus_clipped_smoothing_noise_clipped_to_the_bounds():
    """Alg. A1 l. 14: ã = clip(π'(s') + clip(σ̃·a_max·ε, −c·a_max, c·a_max), −a_max, a_max), ε from each
    seed's smoothing stream; σ̃ large against c, so that both clips are active."""
    agent = make_agent("td3", 9, 3, MAX_ACTION, replace(TINY, target_noise=3.0, noise_clip=0.9), seeds=[0, 1])
    next_obs = torch.as_tensor(np.random.default_rng(2).normal(size=(2, 64, 9)), dtype=torch.float32)
    streams = _copies(agent.streams("smoothing"))
    with torch.no_grad():
        target = agent.actor_target(next_obs)
        noise = torch.stack([torch.randn(target.shape[1:], generator=g) for g in streams])
        clipped = (noise * (3.0 * MAX_ACTION)).clamp(-0.9 * MAX_ACTION, 0.9 * MAX_ACTION)
        expected = (target + clipped).clamp(-MAX_ACTION, MAX_ACTION)
        smoothed = agent.target_actions(next_obs)
    assert torch.equal(smoothed, expected)
    assert (clipped.abs() == 0.9 * MAX_ACTION).any() and (smoothed.abs() == MAX_ACTION).any()


def test_a_checkpoints_optimizer_states_keep_the_names_on_disk():
    """Checkpoints on disk name the optimizers' states "actor" and "critic": a renamed label would not
    load them."""
    agent = _filled()
    agent.update(), agent.update()
    assert set(agent.seed_state(0)["optimizers"]) == {"actor", "critic"}


@pytest.mark.parametrize("seeds", [(3,), (3, 4)])
def test_a_state_saved_before_the_first_actor_step_loads_back_exactly(seeds):
    """After one update the critics have Adam moments and the actor none yet (policy delay 2): both
    load back, for a batch of one seed as of two, and training on from there is the same."""
    straight, saved = _filled(seeds=seeds), _filled(seeds=seeds)
    straight.update(), saved.update()
    states = [saved.seed_state(k) for k in range(len(seeds))]
    assert states[0]["optimizers"]["actor"] == {} and states[0]["optimizers"]["critic"]
    resumed = _filled(seeds=seeds)
    resumed.load_seed_states(states)
    for agent in (straight, resumed):
        agent.update(), agent.update()
    for a, b in zip(straight.critics.parameters(), resumed.critics.parameters(), strict=True):
        assert torch.equal(a, b)
    for a, b in zip(straight.actor.parameters(), resumed.actor.parameters(), strict=True):
        assert torch.equal(a, b)


def test_states_of_other_seeds_are_refused_with_their_names():
    agent = _filled(seeds=(3, 4))
    other = _filled(seeds=(5, 6))
    with pytest.raises(ValueError, match=r"states of \[\('td3', 5\), \('td3', 6\)\] cannot be loaded into a 'td3' "):
        agent.load_seed_states([other.seed_state(0), other.seed_state(1)])
