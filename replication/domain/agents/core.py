"""The off-policy core: TD3 (Fujimoto et al. 2018) for a batch of independent seeds, with hooks where its
variants differ.

DDPG, RTD3 and ATRTD3 (``algorithms.py``) are small subclasses. The update follows Alg. A1:
sample (l. 13), target with clipped double Q and smoothing noise (l. 14–15), ``on_target_values``
(RTD3's rebirth, l. 16–22), critic regression (l. 23), and every d updates the deterministic policy
gradient step (l. 25–26, ``update_actor``: ATRTD3 adds tetanic stimulation there, l. 27) and the
soft target update (l. 28–30). ``before_action`` runs once per environment step before the action is
chosen (ATRTD3's amnesia, l. 6).

Every tensor has a leading seed dimension S (``networks.py``): the agent trains S seeds at once, each
with its own networks, Adam moments, replay buffer and random streams, and no seed influences
another (tested: a seed's training is bitwise the same alone or in a batch, at any position). The
seeds step their environments in lockstep, so they share the update count. One seed is the batch of one.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from typing import Any, TypeVar

import numpy as np
import torch

from replication.domain.agents import backprop
from replication.domain.agents.config import AgentConfig
from replication.domain.agents.networks import Actor, Critics, StackedMLP
from replication.domain.agents.replay import Batch, ReplayBuffer

__all__ = ["STREAMS", "TD3", "random_streams"]

_Module = TypeVar("_Module", bound=torch.nn.Module)

STREAMS = ("init", "exploration", "sampling", "smoothing", "plasticity", "rebirth")
"""The random streams of a seed, one generator each (:func:`random_streams`), so that one mechanism's
draws never shift another's."""


def random_streams(seed: int) -> dict[str, torch.Generator]:
    """Independent torch generators, one per use, all derived from one seed (numpy's SeedSequence).

    The same seed gives every algorithm the same streams, so that what can be shared is shared:
    initial weights, warm-up actions, exploration noise, mini-batch indices.
    """
    children = np.random.SeedSequence(seed).spawn(len(STREAMS))
    return {
        name: torch.Generator().manual_seed(int(child.generate_state(1, np.uint64)[0]))
        for name, child in zip(STREAMS, children, strict=True)
    }


class TD3:
    """Twin critics, clipped double-Q target with target-policy smoothing, delayed actor and target updates."""

    name = "td3"
    n_critics = 2
    """Twin critics, clipped double-Q target (Alg. A1 l. 15)."""
    smoothing = True
    """Target-policy smoothing noise (l. 14)."""
    policy_delay: int | None = None
    """d of l. 24, when the algorithm fixes it (DDPG: 1); None takes ``AgentConfig.policy_delay``."""

    def __init__(
        self,
        obs_dim: int,
        act_dim: int,
        max_action: float,
        config: AgentConfig | None = None,
        seeds: Sequence[int] = (0,),
    ) -> None:
        self.config = config = config if config is not None else AgentConfig()
        self.obs_dim, self.act_dim, self.max_action = obs_dim, act_dim, float(max_action)
        self.seeds = [int(s) for s in seeds]
        self.generators = [random_streams(seed) for seed in self.seeds]
        """One dictionary of :data:`~replication.domain.agents.core.STREAMS` per seed."""
        init = [g["init"] for g in self.generators]
        self.actor = Actor(obs_dim, act_dim, config.hidden_sizes, max_action, init)
        scale = 1 / self.max_action if config.normalize_critic_actions else 1.0
        self.critics = Critics(self.n_critics, obs_dim, act_dim, config.hidden_sizes, init, action_scale=scale)
        self.actor_target = _frozen_copy(self.actor)
        self.critics_target = _frozen_copy(self.critics)
        # fused: one kernel per step instead of several passes per tensor (2.4× faster here, same maths);
        # Adam is elementwise, so stacked parameters are per-seed Adam
        self.actor_optimizer = torch.optim.Adam(self.actor.parameters(), lr=config.actor_lr, fused=True)
        self.critic_optimizer = torch.optim.Adam(self.critics.parameters(), lr=config.critic_lr, fused=True)
        self.buffer = ReplayBuffer(len(self.seeds), obs_dim, act_dim, config.buffer_size)
        self.delay: int = self.policy_delay or config.policy_delay
        """The policy delay d this agent uses."""
        self.updates = 0
        self.diagnosing = False
        """Whether the run records diagnostics: the mechanisms then count what they change (off by default,
        to keep the counting off the training loop)."""
        self.env_steps = 0

    def streams(self, name: str) -> list[torch.Generator]:
        """Stream ``name`` of every seed, in seed order."""
        return [g[name] for g in self.generators]

    # --- acting --------------------------------------------------------------------------------

    def act(self, obs: np.ndarray, explore: bool = True) -> np.ndarray:
        """The policy's actions (S, act_dim) for one observation per seed (S, obs_dim); with Gaussian
        exploration noise when ``explore`` (l. 7)."""
        if explore:
            self.before_action()
        with torch.no_grad():
            action = self.actor(torch.as_tensor(obs, dtype=torch.float32)[:, None])[:, 0]
            if explore:
                noise = torch.stack([torch.randn(self.act_dim, generator=g) for g in self.streams("exploration")])
                scale = self.config.exploration_noise * self.max_action
                action = (action + scale * noise).clamp(-self.max_action, self.max_action)
        return action.numpy()

    def policy(self, obs: np.ndarray) -> np.ndarray:
        """Greedy actions (S, rows, act_dim) for observations (S, rows, obs_dim): no noise, no amnesia
        (evaluation episodes)."""
        with torch.no_grad():
            return self.actor(torch.as_tensor(obs, dtype=torch.float32)).numpy()

    def random_action(self) -> np.ndarray:
        """Uniform random actions (S, act_dim) (warm-up)."""
        u = torch.stack([torch.rand(self.act_dim, generator=g) for g in self.streams("exploration")])
        return ((2 * u - 1) * self.max_action).numpy()

    def before_action(self) -> None:
        """Runs before each exploring action (Alg. A1 l. 6). TD3: nothing."""

    # --- learning ------------------------------------------------------------------------------

    def update(self) -> None:
        """One gradient update of every seed from its own sampled mini-batch (Alg. A1 l. 13–31)."""
        batch = self.buffer.sample(self.config.batch_size, self.streams("sampling"))
        with torch.no_grad():
            target_q = self.critics_target(batch.next_obs, self.target_actions(batch.next_obs))
            self.on_target_values(target_q)
            y = batch.reward + self.config.gamma * batch.not_done * target_q.min(dim=1).values
        self.step_critics(batch, y)
        self.updates += 1
        if self.updates % self.delay == 0:
            self.update_actor(batch)
            self.update_targets()

    def step_critics(self, batch: Batch, y: torch.Tensor) -> None:
        """Critic regression (l. 23): one Adam step on Σ_i mean_batch (Q_θi(s, a) − y)² of each seed.

        The seeds' losses are summed: each seed's parameters get its own loss's gradient."""
        if self.config.hand_written_backward:  # the same gradients, bitwise, without autograd's graph
            backprop.critic_gradients(self.critics, batch.obs, batch.action, y)
        else:
            q = self.critics.differentiable_forward(batch.obs, batch.action)
            critic_loss = (q - y[:, None]).pow(2).mean(dim=(2, 3)).sum()
            self.critic_optimizer.zero_grad()
            critic_loss.backward()
        self.critic_optimizer.step()

    def target_actions(self, next_obs: torch.Tensor) -> torch.Tensor:
        """ã = π_φ'(s') + clip(N(0, σ̃), −c, c), clipped to the action bounds (l. 14)."""
        action = self.actor_target(next_obs)
        if not self.smoothing:
            return action
        scale = self.max_action
        noise = torch.stack([torch.randn(action.shape[1:], generator=g) for g in self.streams("smoothing")])
        noise = (noise * (self.config.target_noise * scale)).clamp(
            -self.config.noise_clip * scale, self.config.noise_clip * scale
        )
        return (action + noise).clamp(-scale, scale)

    def on_target_values(self, target_q: torch.Tensor) -> None:
        """Sees the target critics' values (S, n_critics, batch, 1) of each update (l. 16). TD3: nothing."""

    def update_actor(self, batch: Batch) -> None:
        """The deterministic policy gradient step (l. 25–26): one Adam step on −mean_batch Q_θ1(s, π_φ(s))
        of each seed, the critics held constant."""
        if self.config.hand_written_backward:
            backprop.actor_gradients(self.actor, self.critics, batch.obs)
        else:
            q1 = self.critics.differentiable_q1(batch.obs, self.actor.differentiable_forward(batch.obs))
            actor_loss = -q1.mean(dim=(1, 2)).sum()
            self.actor_optimizer.zero_grad()
            actor_loss.backward()
        self.actor_optimizer.step()

    def update_targets(self) -> None:
        """θ'_i ← τθ_i + (1 − τ)θ'_i and φ' ← τφ + (1 − τ)φ' (l. 29–30)."""
        with torch.no_grad():
            for target, online in ((self.critics_target, self.critics), (self.actor_target, self.actor)):
                torch._foreach_lerp_(list(target.parameters()), list(online.parameters()), self.config.tau)

    # --- state, one seed at a time ---------------------------------------------------------------

    def _members(self, module: StackedMLP, k: int) -> slice:
        n = module.members // len(self.seeds)
        return slice(k * n, (k + 1) * n)

    def _optimized(self) -> list[tuple[str, torch.optim.Optimizer, StackedMLP]]:
        return [("actor", self.actor_optimizer, self.actor), ("critic", self.critic_optimizer, self.critics)]

    def seed_state(self, k: int) -> dict[str, Any]:
        """Everything of seed number ``k`` of the batch needed to resume it exactly, in this batch or
        another: its networks, Adam moments, replay buffer, random states, its own mechanism statistics."""
        networks = {}
        for name in ("actor", "critics", "actor_target", "critics_target"):
            module = getattr(self, name)
            networks[name] = [t.detach()[self._members(module, k)].clone() for t in module.tensors()]
        optimizers: dict[str, dict[str, Any]] = {}
        for label, optimizer, module in self._optimized():
            state = optimizer.state.get(module.flat, {})
            optimizers[label] = {
                key: [t[self._members(module, k)].clone() for t in module.views(value)]
                if value.dim()
                else value.clone()
                for key, value in state.items()
            }
        return {
            "algorithm": self.name,
            "seed": self.seeds[k],
            "networks": networks,
            "optimizers": optimizers,
            "buffer": self.buffer.seed_state(k),
            "generators": {name: g.get_state() for name, g in self.generators[k].items()},
            "updates": self.updates,
            "env_steps": self.env_steps,
        }

    def load_seed_states(self, states: Sequence[dict[str, Any]]) -> None:
        """Restore the whole batch from one :meth:`seed_state` per seed (in this agent's seed order);
        the seeds must be at the same point of training (they step in lockstep)."""
        if [s["seed"] for s in states] != self.seeds or any(s["algorithm"] != self.name for s in states):
            got = [(s["algorithm"], s["seed"]) for s in states]
            raise ValueError(f"states of {got} cannot be loaded into a {self.name!r} agent of seeds {self.seeds}")
        points = {(s["updates"], s["env_steps"]) for s in states}
        if len(points) != 1:
            raise ValueError(f"seeds at different points of training cannot share a batch: {sorted(points)}")
        with torch.no_grad():
            for name in ("actor", "critics", "actor_target", "critics_target"):
                for j, t in enumerate(getattr(self, name).views(getattr(self, name).flat.data)):
                    t.copy_(torch.cat([s["networks"][name][j] for s in states]))
        for label, optimizer, module in self._optimized():
            saved = [s["optimizers"][label] for s in states]
            if not saved[0]:
                continue
            state: dict[str, torch.Tensor] = {}
            for key, value in saved[0].items():
                if isinstance(value, torch.Tensor):  # the step count, shared by the lockstep seeds
                    state[key] = value.clone()
                    continue
                flat = torch.zeros_like(module.flat)
                for j, t in enumerate(module.views(flat)):
                    t.copy_(torch.cat([m[key][j] for m in saved]))
                state[key] = flat
            optimizer.state[module.flat] = state
        self.buffer.load_seed_states([s["buffer"] for s in states])
        for generators, state_k in zip(self.generators, states, strict=True):
            for name, value in state_k["generators"].items():
                generators[name].set_state(value)
        self.updates, self.env_steps = points.pop()


def _frozen_copy(module: _Module) -> _Module:
    target = copy.deepcopy(module)
    target.requires_grad_(False)
    return target
