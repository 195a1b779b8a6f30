"""The interaction loop of Alg. A1 (l. 5–33), one episode at a time, for any gymnasium environment."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from replication.agents.core import TD3
from replication.env.task import rewrite_episode_rewards

if TYPE_CHECKING:
    import gymnasium

__all__ = ["EpisodeResult", "train_episode"]


@dataclass
class EpisodeResult:
    """What one training episode gave: the environment's rewards, the rewritten ones, the last info."""

    rewards: np.ndarray
    """Rewards as the environment returned them."""
    rewritten: np.ndarray
    """Rewards as they entered the replay buffer (after the rewrite of Eq. 7–8, when it applies)."""
    distances: list[float] = field(default_factory=list)
    """``info["distance"]`` of each step, where the environment reports one."""
    final_info: dict = field(default_factory=dict)
    terminated: bool = False

    @property
    def steps(self) -> int:
        return len(self.rewards)

    @property
    def episode_return(self) -> float:
        return float(self.rewards.sum())


def train_episode(
    env: gymnasium.Env[Any, Any], agent: TD3, rewrite_weight: float | None = None, reset_seed: int | None = None
) -> EpisodeResult:
    """Run one episode, learning as it goes (one update per environment step once warmed up).

    Actions are uniform random for the first ``agent.config.warmup_steps`` environment steps, then the
    policy's with exploration noise. Transitions are staged; when the episode stops they are stored.
    With ``rewrite_weight`` (λ5) the episode's rewards are rewritten by Eq. 7–8 with the environment's
    ``info["R_joint_vel"]``: the returned ``rewritten`` rewards (the task's reward, which the metrics
    use) always, the stored ones only if the agent's ``reward_rewrite`` is on. Updates start once the
    buffer holds a mini-batch.
    """
    cfg = agent.config
    obs, _ = env.reset(seed=reset_seed)
    step_rewards: list[float] = []
    distances: list[float] = []
    while True:
        warm = agent.env_steps >= cfg.warmup_steps
        action = agent.act(obs) if warm else agent.random_action()
        next_obs, reward, terminated, truncated, info = env.step(action)
        agent.buffer.stage(obs, action, reward, next_obs, terminated)
        agent.env_steps += 1
        step_rewards.append(float(reward))
        if "distance" in info:
            distances.append(float(info["distance"]))
        if warm and len(agent.buffer) >= cfg.batch_size:
            agent.update()
        obs = next_obs
        if terminated or truncated:
            break
    rewards = np.asarray(step_rewards)
    if rewrite_weight is None:
        agent.buffer.end_episode()
        return EpisodeResult(rewards, rewards.copy(), distances, info, bool(terminated))
    if "R_joint_vel" not in info:
        raise ValueError("reward rewrite asked for, but the environment reports no R_joint_vel at the episode's end")
    agent.buffer.end_episode(info["R_joint_vel"] if cfg.reward_rewrite else None, rewrite_weight)
    rewritten = rewrite_episode_rewards(rewards, info["R_joint_vel"], rewrite_weight)
    return EpisodeResult(rewards, rewritten, distances, info, bool(terminated))
