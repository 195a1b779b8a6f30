"""The paper's evaluation indexes (§4.5) as pure functions: per episode (average score, final distance,
final joint velocities), then over a run's late window (improvements, Tables 2–3, skill level, stability).

Statistical inference over these (bootstrap intervals, verdicts) is in :mod:`replication.analysis.stats`."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, cast

import numpy as np
from numpy.typing import ArrayLike

if TYPE_CHECKING:
    import pandas as pd

__all__ = [
    "COLLAPSE_DROP",
    "COLLAPSE_WINDOW",
    "EARLY_FRACTION",
    "JOINTS",
    "LATE_FRACTION",
    "Collapse",
    "average_score",
    "collapse",
    "episode_summary",
    "final_distance",
    "final_joint_velocities",
    "improvement",
    "joint_stability",
    "joint_statistics_of",
    "joint_velocity_statistics",
    "late_window",
    "rolling_successes",
    "skill_level",
]


def average_score(rewritten_rewards: ArrayLike) -> float:
    """§4.5, first index: the sum of an episode's rewards (after the rewrite of Eq. 7–8) / its number of steps."""
    rewards = np.asarray(rewritten_rewards, dtype=np.float64)
    if rewards.ndim != 1 or rewards.size == 0:
        raise ValueError(f"average_score needs the rewards of one non-empty episode, got shape {rewards.shape}")
    return float(rewards.sum() / rewards.size)


def final_distance(distances: ArrayLike) -> float:
    """The distance (m) between end effector and target at the episode's last step ("Final_Dis", Fig. 7b)."""
    distances = np.asarray(distances, dtype=np.float64)
    if distances.ndim != 1 or distances.size == 0:
        raise ValueError(f"final_distance needs one non-empty episode of distances, got shape {distances.shape}")
    return float(distances[-1])


def final_joint_velocities(omegas: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """§4.5, second index: the (signed, absolute) angular velocities of base, shoulder, elbow at the episode's end."""
    omegas = np.asarray(omegas, dtype=np.float64)
    if omegas.ndim != 2 or omegas.shape[1] != 3 or len(omegas) == 0:
        raise ValueError(
            f"final_joint_velocities needs an episode of joint velocities, shape (steps, 3), got {omegas.shape}"
        )
    return omegas[-1].copy(), np.abs(omegas[-1])


def episode_summary(
    rewritten_rewards: Sequence[float] | np.ndarray, distances: ArrayLike, omegas: ArrayLike, outcome: int
) -> dict[str, Any]:
    """The per-episode record behind the figures: steps, average score, final distance, final ω and |ω|, outcome."""
    signed, absolute = final_joint_velocities(omegas)
    summary: dict[str, Any] = {
        "steps": len(rewritten_rewards),
        "average_score": average_score(rewritten_rewards),
        "final_distance": final_distance(distances),
    }
    for name, s, a in zip(("base", "shoulder", "elbow"), signed, absolute, strict=True):
        summary[f"omega_{name}"] = float(s)
        summary[f"abs_omega_{name}"] = float(a)
    summary["outcome"] = int(outcome)
    summary["success"] = int(outcome) == 1
    return summary


# --- over a run's late window (§5: Figs. 9–11, Tables 2–3) ----------------------------------------------
#
# The paper does not define its improvement percentages, its late-training window or its smoothing.
# Ours (the paper defines none): improvement of a higher-is-better quantity = (x_ATRTD3 − x_other)/|x_other|,
# of a lower-is-better one = (x_other − x_ATRTD3)/|x_other|; "stability" = variance over the late
# window; late window = the last 10% of episodes. Applied to the paper's own Tables 2–3 the
# lower-is-better form gives exactly its Fig. 11 numbers (25.27%, 15.90%, −5.54%; tested).

JOINTS = ("base", "shoulder", "elbow")

LATE_FRACTION = 0.1
"""The late window's share of a run's episodes (its last 10%): the paper's "local magnification" of
Figs. 7–8, the primary endpoint of the confirmatory study and the tuning's objective. Ours (the paper
shows the window but gives no size)."""

EARLY_FRACTION = 0.5
"""The early window's share of a run's episodes (its first half): the mean Case-1 share over it is a
speed endpoint that needs no censoring (a run that learns sooner scores higher). Ours: the deciding
study's base pilot measured it beside the time to a rolling 50% share (issue 42)."""


def _late_width(n_episodes: ArrayLike, fraction: float) -> Any:
    """How many of a run's last episodes form the late window: round(fraction · n), at least one."""
    if not 0 < fraction <= 1:
        raise ValueError(f"late-window fraction must be in (0, 1], got {fraction!r}")
    return np.maximum(1, np.round(fraction * np.asarray(n_episodes)).astype(int))


def rolling_successes(success: ArrayLike, window: int) -> np.ndarray:
    """The Case-1 count of every full ``window`` of a run's consecutive episodes (outcomes in order):
    entry i counts episodes i + 1 … i + window, so a run of n episodes has n − window + 1 windows (none
    if it is shorter). Integers, so that shares compare exactly. The one rolling share: convergence
    speed reads it, and so does the collapse."""
    outcomes = np.asarray(success).astype(np.int64)
    if outcomes.ndim != 1:
        raise ValueError(f"rolling_successes needs one run's outcomes, got shape {outcomes.shape}")
    if isinstance(window, bool) or not isinstance(window, (int, np.integer)) or window < 1:
        raise ValueError(f"a rolling window needs at least one episode, got {window!r}")
    if len(outcomes) < window:
        return np.zeros(0, dtype=np.int64)
    return np.convolve(outcomes, np.ones(window, dtype=np.int64), mode="valid")


def late_window(log: pd.DataFrame | ArrayLike, fraction: float = LATE_FRACTION, by: Sequence[str] | None = None) -> Any:
    """The last ``fraction`` of a run's episodes, round(fraction · n) and at least one: the paper's
    "local magnification" of Figs. 7–8, and the one place the late window is chosen.

    ``log`` is a run's log (a frame with an ``episode`` column), or its per-episode values in order
    (an array: the window is its last entries). ``by`` names the columns that tell runs apart in a
    frame of many (e.g. ``["group", "algorithm"]``): then each run gets its own window."""
    if not hasattr(log, "columns"):  # values in order (pandas stays unimported in the domain)
        values = np.asarray(log)
        if values.ndim != 1:
            raise ValueError(f"late_window needs one run's values in order, got shape {values.shape}")
        return values[len(values) - int(_late_width(len(values), fraction)) :]
    frame = cast("pd.DataFrame", log)
    if by is None:
        episodes = frame["episode"]
        return frame[episodes > episodes.max() - _late_width(episodes.nunique(), fraction)]
    runs = frame.groupby(list(by), sort=False)["episode"]
    return frame[frame["episode"] > runs.transform("max") - _late_width(runs.transform("nunique"), fraction)]


COLLAPSE_WINDOW = 500
"""Episodes of the sliding window in which a run's Case-1 share is measured."""

COLLAPSE_DROP = 0.2
"""A run collapsed when its last window's Case-1 share is more than this below its best window's."""


@dataclass(frozen=True)
class Collapse:
    """A run's Case-1 episodes in its best and in its last sliding window, counted (so that a drop of
    exactly :data:`COLLAPSE_DROP` is not a collapse by a float rounding)."""

    best_successes: int
    last_successes: int
    window: int
    best_end: int
    """The episode that ends the best window (the first, where several tie)."""

    @property
    def best(self) -> float:
        return self.best_successes / self.window

    @property
    def last(self) -> float:
        return self.last_successes / self.window

    @property
    def drop(self) -> float:
        return (self.best_successes - self.last_successes) / self.window

    @property
    def collapsed(self) -> bool:
        return self.best_successes - self.last_successes > COLLAPSE_DROP * self.window


def collapse(success: ArrayLike, window: int = COLLAPSE_WINDOW) -> Collapse:
    """The best and the last ``window``-episode Case-1 counts of a run's per-episode outcomes (in order)."""
    sums = rolling_successes(success, window)  # sums[i]: episodes i+1 … i+window
    if not len(sums):
        raise ValueError(f"a run of {len(np.asarray(success))} episodes has no window of {window}")
    best = int(np.argmax(sums))
    return Collapse(int(sums[best]), int(sums[-1]), window, best + window)


def improvement(ours: ArrayLike, other: ArrayLike, higher_is_better: bool) -> Any:
    """ATRTD3's relative improvement over another algorithm, in % (see the module note)."""
    ours, other = np.asarray(ours, dtype=np.float64), np.asarray(other, dtype=np.float64)
    gain = ours - other if higher_is_better else other - ours
    with np.errstate(divide="ignore", invalid="ignore"):  # a zero reference gives ±inf or nan, not a warning
        return 100.0 * gain / np.abs(other)


def joint_velocity_statistics(late: pd.DataFrame) -> dict[str, float]:
    """Tables 2–3 for one run: mean and variance of each joint's signed final angular velocity in the window."""
    return joint_statistics_of(late[[f"omega_{joint}" for joint in JOINTS]].to_numpy(dtype=np.float64))


def joint_statistics_of(omegas: np.ndarray) -> dict[str, float]:
    """The same from an array of final angular velocities, one row per episode, one column per joint."""
    out = {}
    for k, joint in enumerate(JOINTS):
        out[f"{joint}_mean"] = float(omegas[:, k].mean())
        out[f"{joint}_variance"] = float(omegas[:, k].var())
    return out


def skill_level(statistics: dict[str, float]) -> float:
    """Fig. 11 "skill level": the accumulated |mean final angular velocity| of the three joints (lower is better)."""
    return float(sum(abs(statistics[f"{j}_mean"]) for j in JOINTS))


def joint_stability(statistics: dict[str, float]) -> float:
    """Fig. 11 "stability": the accumulated variance of the three joints' final angular velocity (lower is better)."""
    return float(sum(statistics[f"{j}_variance"] for j in JOINTS))
