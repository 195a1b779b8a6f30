"""N reaching environments stepped at once, with the semantics of N
:class:`~replication.domain.env.reach.ReachEnv` in gymnasium's ``SyncVectorEnv`` (sub-environment i
seeded with seed + i, or with its own seed from a list), with next-step autoreset (gymnasium's
default) or same-step autoreset (the batched trainer: every sub-environment takes one step per call,
so that a batch of seeds stays in lockstep).

A sub-environment's numbers do not depend on how many share the vector (tested): the batched
kinematics give a pose the same result in a batch of any size, and everything else is per row."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numpy.typing import ArrayLike

from replication.domain.env.config import EnvConfig
from replication.domain.env.reach import (
    action_space,
    draw_target,
    observation_space,
    position_function,
    validated_actions,
)
from replication.domain.env.task import (
    clip_acceleration,
    episode_outcome,
    integrate_joints,
    is_success,
    joint_velocity_reward,
    step_by_step_reward,
)

__all__ = ["VectorReachEnv"]


class VectorReachEnv(VectorEnv):
    """``num_envs`` copies of the reaching task in arrays: same equations, same random streams."""

    # Typed as gymnasium's VectorEnv declares it (an instance attribute), so not ClassVar.
    metadata: dict[str, Any] = {"autoreset_mode": AutoresetMode.NEXT_STEP}  # noqa: RUF012

    def __init__(
        self,
        num_envs: int,
        config: EnvConfig | None = None,
        autoreset_mode: AutoresetMode = AutoresetMode.NEXT_STEP,
        **overrides: Any,
    ) -> None:
        if not (isinstance(num_envs, (int, np.integer)) and num_envs >= 1):
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        if autoreset_mode not in (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP):
            raise ValueError(f"autoreset_mode must be NEXT_STEP or SAME_STEP, got {autoreset_mode!r}")
        self.metadata = {"autoreset_mode": autoreset_mode}
        config = config if config is not None else EnvConfig()
        self.config = replace(config, **overrides) if overrides else config
        self.num_envs = int(num_envs)
        self.single_observation_space = observation_space(self.config)
        self.single_action_space = action_space(self.config)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._position = position_function(self.config)
        n = self.num_envs
        self._wrist = np.broadcast_to(np.asarray(self.config.wrist), (n, 3))
        self.home = np.asarray(self.config.home, dtype=np.float64)
        self.rngs: list[np.random.Generator | None] = [None] * n
        self.target = np.full((n, 3), np.nan)
        self.target_offset = np.full((n, 3), np.nan)
        self.theta = np.broadcast_to(self.home, (n, 3)).copy()
        self.omega = np.zeros((n, 3))
        self.steps = np.zeros(n, dtype=np.int64)
        self.distance = np.full(n, np.nan)
        self._autoreset = np.zeros(n, dtype=bool)
        self._has_target = np.zeros(n, dtype=bool)

    _STATE = ("target", "target_offset", "theta", "omega", "steps", "distance", "_autoreset", "_has_target")

    def env_state(self, i: int) -> dict[str, Any]:
        """Everything of sub-environment ``i``, mid-episode included (for checkpoints of a batch of seeds)."""
        rng = self.rngs[i]
        state = {name: np.copy(getattr(self, name)[i]) for name in self._STATE}
        return {**state, "rng": None if rng is None else rng.bit_generator.state}

    def set_env_state(self, i: int, state: dict[str, Any]) -> None:
        """Restore :meth:`env_state` into sub-environment ``i``."""
        for name in self._STATE:
            getattr(self, name)[i] = state[name]
        if state["rng"] is None:
            self.rngs[i] = None
        else:
            generator = np.random.Generator(np.random.PCG64())
            generator.bit_generator.state = state["rng"]
            self.rngs[i] = generator

    def observations(self) -> np.ndarray:
        """The current observation of every sub-environment (n, 9)."""
        return self._observations(self.end_effector(self.theta) - self.target)

    def end_effector(self, theta: np.ndarray) -> np.ndarray:
        """End-effector positions (n, 3) for joint angles ``theta`` (n, 3), wrists locked."""
        return self._position(np.concatenate([theta, self._wrist[: len(theta)]], axis=-1))[..., 0]

    def _reset_envs(self, index: np.ndarray, seeds: list[int | None] | None = None, draw: bool = True) -> None:
        """Reset sub-environments ``index`` exactly as ``ReachEnv.reset`` would (``draw=False``: keep the targets)."""
        for k, i in enumerate(index):
            seed = None if seeds is None else seeds[k]
            if seed is not None or self.rngs[i] is None:
                self.rngs[i], _ = seeding.np_random(seed)
            if not draw:
                continue
            if not self._has_target[i] or seed is not None or self.config.target_mode == "per_episode":
                self.target_offset[i], self.target[i] = draw_target(self.rngs[i], self.config, self._position)
                self._has_target[i] = True
        self.theta[index] = self.home
        self.omega[index] = 0.0
        self.steps[index] = 0
        self.distance[index] = np.linalg.norm(self.end_effector(self.theta[index]) - self.target[index], axis=-1)

    def _observations(self, offset: np.ndarray) -> np.ndarray:
        return np.concatenate([offset, self.omega, self.theta], axis=-1).astype(np.float32)

    def reset(
        self, *, seed: int | Sequence[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        options = dict(options or {})
        offsets = options.pop("target_offset", None)
        if options:
            raise ValueError(f"VectorReachEnv.reset takes only the option target_offset, got {sorted(options)}")
        seeds: list[int | None]
        if seed is None:
            seeds = [None] * self.num_envs
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"reset needs {self.num_envs} seeds, got {len(seeds)}")
        if offsets is not None:  # given targets, as ReachEnv's option of that name (one per sub-environment)
            self.target_offset[:] = validated_actions(offsets, (self.num_envs, 3), "options['target_offset']")
            self.target[:] = self.end_effector(self.home + self.target_offset)
            self._has_target[:] = True
        self._reset_envs(np.arange(self.num_envs), seeds, draw=offsets is None)
        self._autoreset[:] = False
        offset = self.end_effector(self.theta) - self.target
        return self._observations(offset), {"distance": self.distance.copy(), "_distance": np.ones(self.num_envs, bool)}

    def step(self, actions: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        cfg = self.config
        acceleration = clip_acceleration(validated_actions(actions, (self.num_envs, 3)), cfg.max_acceleration)
        resetting = self._autoreset.copy()
        self.theta, self.omega = integrate_joints(self.theta, self.omega, acceleration, cfg.dt)
        self.steps += 1
        offset = self.end_effector(self.theta) - self.target
        previous, self.distance = self.distance, np.linalg.norm(offset, axis=-1)
        r_step = step_by_step_reward(self.distance, previous, cfg.progress_weight)
        rewards = cfg.step_reward_weight * r_step
        success = is_success(self.distance, self.omega, cfg.distance_tolerance, cfg.stop_threshold)
        terminated = success & ~resetting & cfg.terminate_on_success
        truncated = (self.steps >= cfg.max_steps) & ~terminated & ~resetting
        ended = terminated | truncated
        stepped = ~resetting
        infos: dict[str, Any] = {
            "distance": self.distance.copy(),
            "_distance": np.ones(self.num_envs, bool),
            "r_distance": -self.distance,
            "_r_distance": stepped,
            "r_progress": cfg.progress_weight * (previous - self.distance),
            "_r_progress": stepped,
            "r_step": r_step,
            "_r_step": stepped,
        }
        if ended.any():
            infos.update(
                outcome=np.where(
                    ended, episode_outcome(self.distance, self.omega, cfg.distance_tolerance, cfg.stop_threshold), 0
                ),
                _outcome=ended,
                T_stop=np.where(ended, self.steps, 0),
                _T_stop=ended,
                R_joint_vel=np.where(
                    ended, joint_velocity_reward(self.omega, self.steps, cfg.joint_velocity_weights), 0.0
                ),
                _R_joint_vel=ended,
                final_omega=np.where(ended[:, None], self.omega, 0.0),
                _final_omega=ended,
            )
        if self.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP:
            observations = self._observations(offset)
            if ended.any():
                index = np.flatnonzero(ended)
                infos["final_obs"], infos["_final_obs"] = observations.copy(), ended
                self._reset_envs(index)
                offset = self.end_effector(self.theta[index]) - self.target[index]
                observations[index] = np.concatenate([offset, self.omega[index], self.theta[index]], axis=-1)
            return observations, rewards, terminated, truncated, infos
        if resetting.any():
            index = np.flatnonzero(resetting)
            self._reset_envs(index)
            offset[index] = self.end_effector(self.theta[index]) - self.target[index]
            rewards[index] = 0.0
            infos["distance"][index] = self.distance[index]
        self._autoreset = ended
        return self._observations(offset), rewards, terminated, truncated, infos
