"""Every constant of the reaching task (paper §4.1–4.4), in one frozen, documented dataclass."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

from replication.domain.kinematics import DH_TABLES, LOCKED_WRIST

__all__ = ["TARGET_MODES", "EnvConfig"]

TARGET_MODES = ("fixed", "per_episode")


@dataclass(frozen=True)
class EnvConfig:
    """Constants of the reaching task. "Paper" marks a value the paper gives; the rest are ours.

    Units: seconds, radians, metres.
    """

    dt: float = 0.1
    """Control interval t of Eq. 4–6 (s). Paper."""
    max_steps: int = 20
    """Steps per episode (§4.2). Paper."""
    max_acceleration: float = 0.5
    """Bound of the commanded angular accelerations, Eq. 3 (rad/s²; the paper writes "θ/s²"). Paper."""
    dh: str = "paper"
    """DH table of the arm: "paper" (Table 1) or "ur5_cb3". Paper (Table 1)."""
    home: tuple[float, float, float] = (0.0, -math.pi / 2, math.pi / 2)
    """Start angles of base, shoulder, elbow (rad). Interpretation: upper arm vertical, forearm
    horizontal, away from the elbow (θ3 = 0, π) and shoulder singularities."""
    wrist: tuple[float, float, float] = LOCKED_WRIST
    """Angles of the locked wrist1..wrist3 (rad). Interpretation (the paper locks them, §4.3)."""
    target_mode: str = "fixed"
    """"fixed": one target per training run, drawn from the run's seed at the first (seeded) reset
    (§4.2); "per_episode": a new target every episode (§4.3). Interpretation: the paper says both."""
    target_fraction: float = 0.5
    """Targets are FK(home + δ) with each |δ_i| ≤ target_fraction · max_acceleration · T² / 4, the
    farthest a joint can travel from rest and stop again in T = max_steps · dt. Interpretation."""
    min_target_distance: float = 0.05
    """Smallest distance (m) between the home end-effector position and a target (rejection
    sampling), so that no episode starts solved. Interpretation."""
    distance_tolerance: float = 0.02
    """Case 1 needs the end effector within this distance (m) of the target. Interpretation."""
    stop_threshold: float = 0.05
    """ξ of Fig. 5: a joint counts as stopped when |ω| < ξ (rad/s). Interpretation."""
    terminate_on_success: bool = True
    """True: Case 1 ends the episode at once (T_stop = the step it is reached). False: every episode
    lasts ``max_steps`` and its case (Fig. 5) is judged at the last step, T_stop = max_steps.
    Interpretation: the paper says both ("stop" on success, T_stop = 20 in Eq. 7)."""
    joint_velocity_weights: tuple[float, float, float] = (1.0, 1.0, 1.0)
    """λ1, λ2, λ3 of Eq. 7 (base, shoulder, elbow). Interpretation (the paper only says λ_i > 0)."""
    step_reward_weight: float = 1.0
    """λ4 of Eq. 8, on the step-by-step reward. Interpretation."""
    joint_velocity_reward_weight: float = 1.0
    """λ5 of Eq. 8, on R_joint_vel of Eq. 7. Interpretation."""
    progress_weight: float = 10.0
    """λ_p of the step-by-step reward r_step = −d_t + λ_p · (d_{t−1} − d_t) (the authors' earlier
    reward, not given in this paper). Interpretation: form and value."""

    def __post_init__(self) -> None:
        positive = ("dt", "max_acceleration", "distance_tolerance", "stop_threshold")
        for name in positive:
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"EnvConfig.{name} must be a positive finite number, got {value!r}")
        if not (isinstance(self.max_steps, int) and self.max_steps >= 1):
            raise ValueError(f"EnvConfig.max_steps must be a positive integer, got {self.max_steps!r}")
        if not isinstance(self.terminate_on_success, bool):
            raise ValueError(f"EnvConfig.terminate_on_success must be true or false, got {self.terminate_on_success!r}")
        if self.dh not in DH_TABLES:
            raise ValueError(f"EnvConfig.dh must be one of {sorted(DH_TABLES)}, got {self.dh!r}")
        if self.target_mode not in TARGET_MODES:
            raise ValueError(f"EnvConfig.target_mode must be one of {list(TARGET_MODES)}, got {self.target_mode!r}")
        if not 0 < self.target_fraction <= 1:
            raise ValueError(f"EnvConfig.target_fraction must be in (0, 1], got {self.target_fraction!r}")
        if not self.min_target_distance >= 0:
            raise ValueError(f"EnvConfig.min_target_distance must be >= 0, got {self.min_target_distance!r}")
        for name in ("home", "wrist", "joint_velocity_weights"):
            value = getattr(self, name)
            try:
                value = tuple(float(v) for v in value)
            except (TypeError, ValueError):
                raise ValueError(f"EnvConfig.{name} must be 3 finite numbers, got {value!r}") from None
            if len(value) != 3 or not all(math.isfinite(v) for v in value):
                raise ValueError(f"EnvConfig.{name} must be 3 finite numbers, got {value!r}")
            object.__setattr__(self, name, value)  # lists (from JSON or --set) become hashable tuples
        if any(w <= 0 for w in self.joint_velocity_weights):
            raise ValueError(
                f"EnvConfig.joint_velocity_weights must be > 0 (Eq. 7), got {self.joint_velocity_weights!r}"
            )
        for name in ("step_reward_weight", "joint_velocity_reward_weight", "progress_weight"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"EnvConfig.{name} must be finite, got {getattr(self, name)!r}")

    @property
    def horizon(self) -> float:
        """T = max_steps · dt, the longest episode (s)."""
        return self.max_steps * self.dt

    @property
    def max_target_offset(self) -> float:
        """Largest |δ_i| of a target's joint offset from home (rad)."""
        return self.target_fraction * self.max_acceleration * self.horizon**2 / 4

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def field_names(cls) -> list[str]:
        return [f.name for f in fields(cls)]
