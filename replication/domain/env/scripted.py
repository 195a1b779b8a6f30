"""Scripted controllers that use the known joint offsets of the target: proof that the task is solvable,
and the three outcomes of Fig. 5 on real rollouts."""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import gymnasium
import numpy as np

from replication.domain.env.config import EnvConfig
from replication.domain.env.reach import ReachEnv
from replication.domain.env.task import STILL_MOVING, STOPPED_SHORT, SUCCESS, rewrite_episode_rewards
from replication.domain.metrics import episode_summary

__all__ = ["bang_bang_accelerations", "rollout"]


def bang_bang_accelerations(
    offset: np.ndarray, config: EnvConfig, travel: float = 1.0, brake: bool = True
) -> np.ndarray:
    """Accelerations (steps, 3) that move each joint by ``travel · offset`` and stop, in the fewest steps.

    Each joint accelerates at a_i for n steps and decelerates at −a_i for n steps; with constant
    acceleration per interval (Eq. 4–6) that moves it by exactly a_i·(n·t)². n is the smallest
    number of steps for which every |a_i| ≤ ω̇_max. ``brake=False`` leaves out the deceleration
    (the arm passes through the target: Case 2); ``travel < 1`` stops short (Case 3).
    """
    goal = travel * np.asarray(offset, dtype=np.float64)
    largest = float(np.abs(goal).max())
    n = max(1, math.ceil(math.sqrt(largest / config.max_acceleration) / config.dt - 1e-9)) if largest > 0 else 1
    if 2 * n > config.max_steps:
        raise ValueError(f"offset {goal.tolist()} cannot be reached and stopped in {config.max_steps} steps")
    acceleration = goal / (n * config.dt) ** 2
    profile = np.concatenate([np.tile(acceleration, (n, 1)), np.tile(-acceleration if brake else acceleration, (n, 1))])
    return profile


def rollout(env: gymnasium.Env[Any, Any], accelerations: np.ndarray, hold: bool = True) -> list[dict]:
    """Step ``env`` (already reset) through ``accelerations``, then zero accelerations while ``hold``,
    until the episode ends. Returns one record per step: observation, reward and info."""
    records = []
    k = 0
    while True:
        action = accelerations[k] if k < len(accelerations) else np.zeros(3)
        observation, reward, terminated, truncated, info = env.step(action.astype(np.float32))
        records.append({"observation": observation, "reward": reward, **info})
        k += 1
        if terminated or truncated or (k >= len(accelerations) and not hold):
            return records


def case_rollouts(env: ReachEnv, seed: int | None = None) -> dict[int, list[dict]]:
    """The three outcomes of Fig. 5 on one target: a scripted success (Case 1), a pass through the
    target without braking (Case 2), and a stop at 30% of the way (Case 3)."""
    cases = {}
    variants: list[tuple[int, dict[str, Any]]] = [
        (SUCCESS, {}),
        (STILL_MOVING, {"brake": False}),
        (STOPPED_SHORT, {"travel": 0.3}),
    ]
    for case, kwargs in variants:
        env.reset(seed=seed)
        assert env.target_offset is not None  # set by reset()
        cases[case] = rollout(env, bang_bang_accelerations(env.target_offset, env.config, **kwargs))
    return cases


def summarize(records: list[dict], config: EnvConfig) -> dict:
    """The per-episode metrics (§4.5) of a rollout, with the rewards rewritten by Eq. 7–8."""
    rewards = rewrite_episode_rewards(
        [r["reward"] for r in records], records[-1]["R_joint_vel"], config.joint_velocity_reward_weight
    )
    omegas = [r["observation"][3:6] for r in records]
    return episode_summary(rewards, [r["distance"] for r in records], omegas, records[-1]["outcome"])


def scripted_success_rate(config: EnvConfig, n_targets: int, seed: int) -> float:
    """Share of ``n_targets`` sampled targets (one per episode) that the scripted controller solves (Case 1)."""
    env = ReachEnv(replace(config, target_mode="per_episode"))
    env.reset(seed=seed)
    successes = 0
    for _ in range(n_targets):
        env.reset()
        assert env.target_offset is not None  # set by reset()
        successes += rollout(env, bang_bang_accelerations(env.target_offset, env.config))[-1]["outcome"] == SUCCESS
    return successes / n_targets
