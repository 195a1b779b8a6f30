"""The paper's reaching environment (§4.1–4.4) with the gymnasium API."""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces
from numpy.typing import ArrayLike

from replication.domain.env.config import EnvConfig
from replication.domain.env.task import (
    clip_acceleration,
    episode_outcome,
    integrate_joints,
    is_success,
    joint_velocity_reward,
    sample_target_offset,
    step_by_step_reward,
)
from replication.domain.kinematics import GeneratedFunction, compiled_model, dh_table_by_name

__all__ = ["ReachEnv", "action_space", "draw_target", "observation_space", "validated_actions"]

_MAX_TARGET_TRIES = 10_000


def observation_space(config: EnvConfig) -> spaces.Box:
    """(dx, dy, dz) end effector − target (m), ω of base, shoulder, elbow (rad/s), their θ (rad).

    Bounds follow from Eq. 3–6 within one episode: |ω| ≤ ω̇_max·T, |θ − home| ≤ ω̇_max·T²/2, and
    no two points of the workspace are farther apart than twice the sum of the link dimensions.
    """
    dh = dh_table_by_name(config.dh)
    reach = sum(abs(v) for v in dh.a + dh.d)
    omega = config.max_acceleration * config.horizon
    travel = config.max_acceleration * config.horizon**2 / 2
    margin = 1.01  # float32 rounding
    high = np.concatenate([np.full(3, 2 * reach), np.full(3, omega), np.abs(config.home) + travel]) * margin
    return spaces.Box(-high.astype(np.float32), high.astype(np.float32), dtype=np.float32)


def action_space(config: EnvConfig) -> spaces.Box:
    """Angular accelerations of base, shoulder, elbow (rad/s²), bounded by Eq. 3."""
    bound = np.float32(config.max_acceleration)
    return spaces.Box(-bound, bound, shape=(3,), dtype=np.float32)


def position_function(config: EnvConfig) -> GeneratedFunction:
    """The generated end-effector position p(θ1…θ6) of the configured DH table."""
    return compiled_model(dh_table_by_name(config.dh)).position


def draw_target(
    rng: np.random.Generator, config: EnvConfig, position: GeneratedFunction
) -> tuple[np.ndarray, np.ndarray]:
    """A target FK(home + δ) reachable and stoppable within one episode, at least
    ``min_target_distance`` from the home position. Returns (δ, target position)."""
    home = np.asarray(config.home)
    start = np.array(position.scalar(*config.home, *config.wrist))
    for _ in range(_MAX_TARGET_TRIES):
        offset = sample_target_offset(rng, config.max_target_offset)
        target = np.array(position.scalar(*(home + offset).tolist(), *config.wrist))
        if math.dist(target, start) >= config.min_target_distance:
            return offset, target
    raise ValueError(
        f"no target at least min_target_distance={config.min_target_distance} m from home within "
        f"target_fraction={config.target_fraction} after {_MAX_TARGET_TRIES} draws; lower the first or raise the second"
    )


def validated_actions(action: ArrayLike, shape: tuple[int, ...], what: str = "action") -> np.ndarray:
    """``action`` as a float64 array of ``shape``, or a ValueError naming ``what`` it is and what was received."""
    try:
        arr = np.asarray(action, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{what} must be numbers of shape {shape}, got {action!r}") from None
    if arr.shape != shape:
        raise ValueError(f"{what} must have shape {shape}, got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{what} must be finite, got {arr.tolist()}")
    return arr


class ReachEnv(gymnasium.Env):
    """Reach a target with the arm's base, shoulder and elbow by commanding angular accelerations, then stop.

    Observation float32 (9,): end effector − target, joint angular velocities, joint angles (§4.3).
    Action float32 (3,): angular accelerations in [−0.5, 0.5] rad/s², clipped (Eq. 3).
    Dynamics Eq. 4–6; reward λ4·r_step per step (Eq. 8's first term); the λ5·R_joint_vel term of
    Eq. 7–8 is added to the episode's transitions by the agents' replay staging once it ends
    (``info["R_joint_vel"]`` at the last step). Success (Case 1) terminates; ``max_steps`` truncate.
    """

    # Typed as gymnasium's Env declares it (an instance attribute), so not ClassVar.
    metadata: dict[str, Any] = {"render_modes": []}  # noqa: RUF012

    def __init__(self, config: EnvConfig | None = None, **overrides: Any) -> None:
        config = config if config is not None else EnvConfig()
        self.config = replace(config, **overrides) if overrides else config
        self.observation_space: spaces.Box = observation_space(self.config)
        self.action_space: spaces.Box = action_space(self.config)
        self._position = position_function(self.config)
        assert self._position.varying == [0, 1, 2], "the fast path below assumes no constant position entry"
        self._wrist = list(self.config.wrist)
        self.home = np.asarray(self.config.home, dtype=np.float64)
        self.home_position = self.end_effector(self.home)
        self.target: np.ndarray | None = None
        """Current target position (3,) in the base frame (m)."""
        self.target_offset: np.ndarray | None = None
        """Joint offsets of the target from home (rad): θ_target = home + target_offset."""
        self.theta = self.home.copy()
        self.omega = np.zeros(3)
        self.steps = 0
        self.distance = math.nan
        self._done = True

    def end_effector(self, theta: np.ndarray) -> np.ndarray:
        """End-effector position (3,) for base, shoulder, elbow angles ``theta`` (wrists locked)."""
        return np.array(self._position.scalar(*theta.tolist(), *self._wrist))

    def _observation(self, offset: np.ndarray) -> np.ndarray:
        return np.concatenate([offset, self.omega, self.theta]).astype(np.float32)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        target_offset = (options or {}).get("target_offset")
        if target_offset is not None:
            self.target_offset = validated_actions(target_offset, (3,), "options['target_offset']").copy()
            self.target = self.end_effector(self.home + self.target_offset)
        elif self.target is None or seed is not None or self.config.target_mode == "per_episode":
            self.target_offset, self.target = draw_target(self.np_random, self.config, self._position)
        self.theta = self.home.copy()
        self.omega = np.zeros(3)
        self.steps = 0
        offset = self.home_position - self.target
        self.distance = math.hypot(*offset)
        self._done = False
        return self._observation(offset), {"distance": self.distance, "target": self.target.copy()}

    def step(self, action: ArrayLike) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """One control step (Eq. 3-6): ``action``'s accelerations, clipped, integrated over ``dt``.
        Returns the observation, λ4 · r_step (Eq. 8's first term; r_step = −d_t + λ_p · (d_{t−1} − d_t)
        is our interpretation), whether the episode ended on success (terminated) or at ``max_steps``
        (truncated), and ``info``: the distance and the reward's terms, and at the episode's end its
        outcome case, ``T_stop`` and ``R_joint_vel`` (Eq. 7)."""
        if self._done:
            raise RuntimeError("the episode has ended; call reset() before step()")
        cfg = self.config
        acceleration = clip_acceleration(validated_actions(action, (3,)), cfg.max_acceleration)
        self.theta, self.omega = integrate_joints(self.theta, self.omega, acceleration, cfg.dt)
        self.steps += 1
        offset = self.end_effector(self.theta) - self.target
        previous, self.distance = self.distance, math.hypot(*offset)
        r_step = float(step_by_step_reward(self.distance, previous, cfg.progress_weight))
        terminated = cfg.terminate_on_success and bool(
            is_success(self.distance, self.omega, cfg.distance_tolerance, cfg.stop_threshold)
        )
        truncated = not terminated and self.steps >= cfg.max_steps
        progress = cfg.progress_weight * (previous - self.distance)
        info: dict[str, Any] = {
            "distance": self.distance,
            "r_distance": -self.distance,
            "r_progress": progress,
            "r_step": r_step,
        }
        if terminated or truncated:
            self._done = True
            info["outcome"] = int(
                episode_outcome(self.distance, self.omega, cfg.distance_tolerance, cfg.stop_threshold)
            )
            info["T_stop"] = self.steps
            info["R_joint_vel"] = float(joint_velocity_reward(self.omega, self.steps, cfg.joint_velocity_weights))
            info["final_omega"] = self.omega.copy()
        return self._observation(offset), cfg.step_reward_weight * r_step, terminated, truncated, info
