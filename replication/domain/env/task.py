"""The reaching task's equations as pure functions (paper §4.3–4.4, Eq. 3–8, Fig. 5, Alg. A1 l. 8–10).

Each works elementwise on numpy arrays of any batch shape (the last axis is the joint axis where
there is one), so the scalar and the vectorised environment share them.
"""

from __future__ import annotations

from typing import TypeVar

import numpy as np
from numpy.typing import ArrayLike

__all__ = [
    "STILL_MOVING",
    "STOPPED_SHORT",
    "SUCCESS",
    "clip_acceleration",
    "episode_outcome",
    "integrate_joints",
    "is_success",
    "joint_velocity_reward",
    "rewrite_episode_rewards",
    "sample_target_offset",
    "step_by_step_reward",
]

SUCCESS, STILL_MOVING, STOPPED_SHORT = 1, 2, 3
"""The three outcomes of Fig. 5: Case 1 (reached and stopped), Case 2 (joints still moving, or a
pass through the target), Case 3 (stopped away from the target)."""

_Distance = TypeVar("_Distance", float, np.ndarray)
"""A distance: one float (the scalar environment) or an array of them (the vectorised one)."""


def clip_acceleration(acceleration: np.ndarray, max_acceleration: float) -> np.ndarray:
    """Eq. 3: commanded angular accelerations bounded to [−max, max] (rad/s²)."""
    return np.clip(acceleration, -max_acceleration, max_acceleration)


def integrate_joints(
    theta: np.ndarray, omega: np.ndarray, acceleration: np.ndarray, dt: float
) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 4–6: one interval of constant angular acceleration, integrated exactly.

    Δθ = ω·t + ½·ω̇·t² (Eq. 4), θ ← θ + Δθ (Eq. 5), ω ← ω + ω̇·t (Eq. 6). Returns new (θ, ω).
    """
    return theta + omega * dt + 0.5 * acceleration * dt * dt, omega + acceleration * dt


def step_by_step_reward(distance: _Distance, previous_distance: _Distance, progress_weight: float) -> _Distance:
    """r_step = −d_t + λ_p·(d_{t−1} − d_t): minus the distance to the target plus the progress of this step.

    The "step-by-step" reward of the authors' earlier work, described but not written in §4.4; this
    form and λ_p are our interpretation.
    """
    return -distance + progress_weight * (previous_distance - distance)


def joint_velocity_reward(final_omega: np.ndarray, steps: np.ndarray | int, weights: ArrayLike) -> np.ndarray:
    """Eq. 7: R_joint_vel = −(λ1|ω_base| + λ2|ω_shoulder| + λ3|ω_elbow|) / T_stop.

    ``final_omega`` (..., 3) are the joint velocities when the episode stops after ``steps`` = T_stop steps.
    """
    return -(np.abs(final_omega) @ np.asarray(weights, dtype=np.float64)) / steps


def rewrite_episode_rewards(rewards: ArrayLike, r_joint_vel: float, weight: float) -> np.ndarray:
    """Rewriting experience replay (Alg. A1 l. 8–10, Fig. 6, Eq. 8): once the episode stops, every one of its
    transitions gets λ5·R_joint_vel added to the reward the environment gave (λ4·r_step).

    Returns a new array; ``rewards`` is not modified.
    """
    return np.asarray(rewards, dtype=np.float64) + weight * r_joint_vel


def is_success(distance: np.ndarray | float, omega: np.ndarray, tolerance: float, stop_threshold: float) -> np.ndarray:
    """Case 1 of Fig. 5: within ``tolerance`` of the target with every |ω_i| < ξ."""
    return (distance <= tolerance) & (np.abs(omega) < stop_threshold).all(axis=-1)


def episode_outcome(
    distance: np.ndarray | float, omega: np.ndarray, tolerance: float, stop_threshold: float
) -> np.ndarray:
    """The case of Fig. 5 in which an episode ends: 1 success, 2 still moving, 3 stopped short."""
    stopped = (np.abs(omega) < stop_threshold).all(axis=-1)
    reached = distance <= tolerance
    return np.where(stopped & reached, SUCCESS, np.where(stopped, STOPPED_SHORT, STILL_MOVING))


def sample_target_offset(rng: np.random.Generator, max_offset: float) -> np.ndarray:
    """Joint offsets δ ~ U(−max_offset, max_offset)³ of a target from home (rad). Ours: the paper says only
    that targets are generated at random in the workspace (§4.3)."""
    return rng.uniform(-max_offset, max_offset, size=3)
