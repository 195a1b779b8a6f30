"""Per-episode evaluation indexes of the paper (§4.5) as pure functions."""

from __future__ import annotations

import numpy as np

__all__ = ["average_score", "final_distance", "final_joint_velocities", "episode_summary"]


def average_score(rewritten_rewards) -> float:
    """§4.5, first index: the sum of an episode's rewards (after the rewrite of Eq. 7–8) / its number of steps."""
    rewards = np.asarray(rewritten_rewards, dtype=np.float64)
    if rewards.ndim != 1 or rewards.size == 0:
        raise ValueError(f"average_score needs the rewards of one non-empty episode, got shape {rewards.shape}")
    return float(rewards.sum() / rewards.size)


def final_distance(distances) -> float:
    """The distance (m) between end effector and target at the episode's last step ("Final_Dis", Fig. 7b)."""
    distances = np.asarray(distances, dtype=np.float64)
    if distances.ndim != 1 or distances.size == 0:
        raise ValueError(f"final_distance needs one non-empty episode of distances, got shape {distances.shape}")
    return float(distances[-1])


def final_joint_velocities(omegas) -> tuple[np.ndarray, np.ndarray]:
    """§4.5, second index: the (signed, absolute) angular velocities of base, shoulder, elbow at the episode's end."""
    omegas = np.asarray(omegas, dtype=np.float64)
    if omegas.ndim != 2 or omegas.shape[1] != 3 or len(omegas) == 0:
        raise ValueError(f"final_joint_velocities needs an episode of joint velocities, shape (steps, 3), got {omegas.shape}")
    return omegas[-1].copy(), np.abs(omegas[-1])


def episode_summary(rewritten_rewards, distances, omegas, outcome: int) -> dict:
    """The per-episode record behind the figures: steps, average score, final distance, final ω and |ω|, outcome."""
    signed, absolute = final_joint_velocities(omegas)
    summary = {"steps": len(rewritten_rewards), "average_score": average_score(rewritten_rewards), "final_distance": final_distance(distances)}
    for name, s, a in zip(("base", "shoulder", "elbow"), signed, absolute):
        summary[f"omega_{name}"] = float(s)
        summary[f"abs_omega_{name}"] = float(a)
    summary["outcome"] = int(outcome)
    summary["success"] = int(outcome) == 1
    return summary
