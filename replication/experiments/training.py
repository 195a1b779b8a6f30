"""The interaction loop of Alg. A1 (l. 5–33) for a batch of seeds, one environment step at a time.

Each seed has its own sub-environment of a vector environment with same-step autoreset (a finished
episode restarts within the step, so that every seed takes one step per call and the seeds stay in
lockstep: they share the update count, and one batched update serves them all). Seeds' episodes end
at different steps; each seed's transitions are staged and stored when its own episode ends, with
the rewrite of Eq. 7–8 when the task has one.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv

from replication.domain.agents.core import TD3
from replication.domain.env.task import rewrite_episode_rewards

__all__ = ["BatchTraining", "EpisodeResult"]


@dataclass
class EpisodeResult:
    """One seed's finished training episode: the environment's rewards, the rewritten ones, the last info."""

    rewards: np.ndarray
    """Rewards as the environment returned them."""
    rewritten: np.ndarray
    """Rewards as the task scores them (after the rewrite of Eq. 7–8, when it applies)."""
    final_info: dict[str, Any] = field(default_factory=dict)
    """The environment's info at the last step, for this seed (distance, outcome, final_omega, …)."""
    terminated: bool = False

    @property
    def steps(self) -> int:
        return len(self.rewards)

    @property
    def episode_return(self) -> float:
        return float(self.rewards.sum())


def _row(info: dict[str, Any], k: int) -> dict[str, Any]:
    """Sub-environment k's entries of a vector environment's info (gymnasium's masked-dict layout)."""
    if "final_info" in info:  # gymnasium's own vector environments keep the last step's info apart
        rest = {key: value for key, value in info.items() if key not in ("final_info", "_final_info")}
        info = {**rest, **info["final_info"]}
    return {
        key: value[k]
        for key, value in info.items()
        if not key.startswith("_") and info.get(f"_{key}", [True] * (k + 1))[k]
    }


class BatchTraining:
    """Trains ``agent`` (a batch of S seeds) on ``env`` (S sub-environments, same-step autoreset).

    Actions are uniform random for the first ``agent.config.warmup_steps`` environment steps, then
    the policy's with exploration noise; once warmed up, one update per environment step. With
    ``rewrite_weight`` (λ5), each finished episode's rewards are rewritten by Eq. 7–8 with the
    environment's ``R_joint_vel``: the returned ``rewritten`` rewards (the task's reward, which the
    metrics use) always, the stored ones only if the agent's ``reward_rewrite`` is on.
    """

    def __init__(
        self, env: VectorEnv, agent: TD3, rewrite_weight: float | None = None, reset_seeds: list[int] | None = None
    ) -> None:
        if env.num_envs != len(agent.seeds):
            raise ValueError(f"{env.num_envs} environments for a batch of {len(agent.seeds)} seeds")
        if env.metadata.get("autoreset_mode") != AutoresetMode.SAME_STEP:
            raise ValueError("batched training needs an environment with same-step autoreset (AutoresetMode.SAME_STEP)")
        self.env, self.agent, self.rewrite_weight = env, agent, rewrite_weight
        self.obs, _ = env.reset(seed=reset_seeds)  # type: ignore[arg-type]  # one seed per sub-environment
        self.rewards: list[list[float]] = [[] for _ in agent.seeds]
        """The running episode's environment rewards, per seed."""

    def step(self) -> list[tuple[int, EpisodeResult]]:
        """One environment step of every seed (and one update once warmed up); returns the episodes
        that ended, as (seed number in the batch, result)."""
        agent, cfg = self.agent, self.agent.config
        warm = agent.env_steps >= cfg.warmup_steps
        actions = agent.act(self.obs) if warm else agent.random_action()
        next_obs, reward, terminated, truncated, info = self.env.step(actions)
        ended = [int(k) for k in np.flatnonzero(np.asarray(terminated) | np.asarray(truncated))]
        stored_next = np.array(next_obs, copy=True) if ended else next_obs
        for k in ended:  # the transition's s' is the episode's last observation, not the next one's first
            stored_next[k] = np.asarray(info["final_obs"][k])
        agent.buffer.stage(self.obs, actions, np.asarray(reward, np.float64), stored_next, np.asarray(terminated))
        agent.env_steps += 1
        for k in range(len(agent.seeds)):
            self.rewards[k].append(float(reward[k]))
        if warm:
            if (agent.buffer.sizes < cfg.batch_size).any():
                raise ValueError(
                    f"after {cfg.warmup_steps} warm-up steps some seeds' buffers hold fewer than a mini-batch "
                    f"({agent.buffer.sizes.tolist()} < {cfg.batch_size}); raise agent.warmup_steps to at least "
                    "batch_size + the longest episode − 1, so that every seed starts learning together"
                )
            agent.update()
        results = []
        for k in ended:
            final = _row(info, k)
            rewards = np.asarray(self.rewards[k])
            self.rewards[k] = []
            if self.rewrite_weight is None:
                agent.buffer.end_episode(k)
                results.append((k, EpisodeResult(rewards, rewards.copy(), final, bool(terminated[k]))))
                continue
            if "R_joint_vel" not in final:
                raise ValueError(
                    "reward rewrite asked for, but the environment reports no R_joint_vel at an episode's end"
                )
            r_joint_vel = float(final["R_joint_vel"])
            agent.buffer.end_episode(k, r_joint_vel if cfg.reward_rewrite else None, self.rewrite_weight)
            rewritten = rewrite_episode_rewards(rewards, r_joint_vel, self.rewrite_weight)
            results.append((k, EpisodeResult(rewards, rewritten, final, bool(terminated[k]))))
        self.obs = next_obs
        return results

    def seed_state(self, k: int) -> dict[str, Any]:
        """Seed number ``k``'s part of the loop (its running episode), beside ``agent.seed_state(k)``."""
        return {"obs": np.copy(self.obs[k]), "rewards": list(self.rewards[k])}

    def load_seed_states(self, states: list[dict[str, Any]]) -> None:
        for k, state in enumerate(states):
            self.obs[k] = state["obs"]
            self.rewards[k] = list(state["rewards"])
