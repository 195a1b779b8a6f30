"""The base pilot of the deciding study (issue 42): does TD3 at the reference's 256-256 width and
hyperparameters learn the paper-like task on (nearly) every seed, at which horizon does its curve
level off, and how much does each candidate endpoint spread over seeds?

Every rule here was declared (committed) before the pilot's new runs were read: the acceptance of a
base (:data:`MAX_COLLAPSES`, :data:`MIN_MEDIAN_GREEDY`), the horizon (:func:`levelling_horizon`) and
the candidate endpoints (:func:`base_pilot_endpoints`). All of it is ours.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from replication.analysis.confirmatory import LOG_ENDPOINTS, endpoint_value, greedy_value, log_endpoint_value
from replication.analysis.evidence import load_complete_runs
from replication.analysis.pilot import LEARNED
from replication.domain.metrics import COLLAPSE_WINDOW
from replication.experiments.readings import BASE_PILOT_SEEDS, BASES, reading_specs

__all__ = [
    "CANDIDATES",
    "CANDIDATE_ENDPOINTS",
    "LEVEL_RISE",
    "LEVEL_STEP",
    "MAX_COLLAPSES",
    "MIN_MEDIAN_GREEDY",
    "BaseVerdict",
    "accepted_base",
    "base_pilot_endpoints",
    "base_verdict",
    "complete_candidates",
    "endpoint_spread",
    "levelling_horizon",
    "load_base_pilot",
    "window_medians",
    "window_rises",
]

CANDIDATES = tuple(BASES)
"""The bases tried in turn (issue 42, :data:`~replication.experiments.readings.BASES`), each on
:data:`~replication.experiments.readings.BASE_PILOT_SEEDS` and read by the same rules, until one is accepted."""

MAX_COLLAPSES = 1
"""A base is accepted when at most this many of its 16 seeds collapse
(:func:`~replication.domain.metrics.collapse`)."""

MIN_MEDIAN_GREEDY = 0.8
"""… and when its seeds' median greedy late success (held-out targets, no noise) is at least this."""

LEVEL_RISE = 0.02
"""TD3's curve has levelled off at a horizon H when the median over seeds of its Case-1 share in the
500-episode window ending at H is less than this above the window ending 1,000 episodes before."""


def complete_candidates(root: str | Path = "data/pilot") -> list[str]:
    """The candidates of :data:`CANDIDATES`, in their order, whose every seed of
    :data:`~replication.experiments.readings.BASE_PILOT_SEEDS` has a complete run under ``root``: a
    base is read only whole."""
    return [
        setting
        for setting in CANDIDATES
        if all(s.recorded_complete for s in reading_specs(BASES, [setting], list(BASE_PILOT_SEEDS), root, "base"))
    ]


def accepted_base(verdicts: dict[str, BaseVerdict]) -> str | None:
    """The base the deciding study takes: the first of :data:`CANDIDATES` (tried in turn) that its
    verdict accepts, or None while none is."""
    return next((c for c in CANDIDATES if c in verdicts and verdicts[c].accepted), None)


def load_base_pilot(root: str | Path = "data/pilot", setting: str = "td3_256") -> tuple[pd.DataFrame, pd.DataFrame]:
    """The base pilot's complete runs of ``setting`` on
    :data:`~replication.experiments.readings.BASE_PILOT_SEEDS`: episode and evaluation
    logs with setting, algorithm and group columns."""
    specs = reading_specs(BASES, [setting], list(BASE_PILOT_SEEDS), root, "base")
    return load_complete_runs(specs, "setting", f"no complete base-pilot run under {root}; train: replicate pilot")


def base_pilot_endpoints(logs: pd.DataFrame, evaluations: pd.DataFrame) -> pd.DataFrame:
    """One row per seed (index group): each candidate endpoint (the late-window share, the greedy late
    share, the episodes to a rolling 50% share and their log, the early share), whether it collapsed,
    whether it learned (late and greedy shares both at least 0.8), and the late window's
    :data:`~replication.analysis.confirmatory.LOG_ENDPOINTS` (score, final distance and its variance:
    the deciding study's secondaries)."""
    rows = {}
    evaluated = dict(iter(evaluations.groupby("group")))
    for group, log in logs.groupby("group"):
        success = log["success"].to_numpy(dtype=np.float64)
        time = endpoint_value("restricted_episodes_to_50", success)
        row = {
            "late_success": endpoint_value("late_success", success),
            "greedy_success": greedy_value(evaluated[group], len(success)),
            "episodes_to_50": time,
            "log_episodes_to_50": float(np.log(time)),
            "early_success": endpoint_value("early_success", success),
            "collapsed": bool(endpoint_value("collapsed", success)),
        }
        row["learned"] = row["late_success"] >= LEARNED and row["greedy_success"] >= LEARNED
        row |= {name: log_endpoint_value(name, log) for name in LOG_ENDPOINTS}
        rows[group] = row
    return pd.DataFrame.from_dict(rows, orient="index").rename_axis("group")


CANDIDATE_ENDPOINTS = ("late_success", "greedy_success", "episodes_to_50", "log_episodes_to_50", "early_success")
"""The columns of :func:`base_pilot_endpoints` that a study might take as its endpoints."""


def endpoint_spread(endpoints: pd.DataFrame) -> pd.Series:
    """Each candidate endpoint's SD over seeds (ddof 1), the basis of the study's power."""
    return endpoints[list(CANDIDATE_ENDPOINTS)].std(ddof=1)


def window_medians(logs: pd.DataFrame, window: int = COLLAPSE_WINDOW) -> pd.Series:
    """The median over seeds of each seed's Case-1 share in consecutive ``window``-episode windows,
    indexed by the window's last episode (500, 1,000, …)."""
    shares = {}
    for group, log in logs.groupby("group"):
        success = log["success"].to_numpy(dtype=np.float64)
        n = len(success) // window
        shares[group] = success[: n * window].reshape(n, window).mean(axis=1)
    table = pd.DataFrame(shares)
    table.index = (table.index + 1) * window
    return table.median(axis=1).rename_axis("episode")


LEVEL_STEP = 1000
"""The episodes over which :func:`levelling_horizon` measures the rise."""


def window_rises(medians: pd.Series, step: int = LEVEL_STEP) -> pd.Series:
    """Each window's median less the median ``step`` episodes before (NaN where there is none)."""
    before = medians.reindex(medians.index - step).to_numpy()
    return medians - before


def levelling_horizon(medians: pd.Series, rise: float = LEVEL_RISE, step: int = LEVEL_STEP) -> tuple[int, bool]:
    """The smallest horizon H at which ``medians`` (:func:`window_medians`) rose by less than ``rise``
    over the last ``step`` episodes; where none does, the longest horizon measured. Returns the horizon
    and whether the curve levelled off there."""
    for episode, rose in window_rises(medians, step).items():
        if rose < rise:  # NaN (no window that far back) is not less
            return int(episode), True
    return int(medians.index.max()), False


@dataclass(frozen=True)
class BaseVerdict:
    """The base pilot's acceptance, by the rule declared before its runs."""

    seeds: int
    collapses: int
    learned: int
    median_greedy: float

    @property
    def accepted(self) -> bool:
        return self.collapses <= MAX_COLLAPSES and self.median_greedy >= MIN_MEDIAN_GREEDY

    @property
    def failed_on(self) -> tuple[str, ...]:
        """What a rejected base failed on, in words."""
        failed = []
        if self.collapses > MAX_COLLAPSES:
            failed.append(f"{self.collapses} of {self.seeds} seeds collapsed (at most {MAX_COLLAPSES})")
        if self.median_greedy < MIN_MEDIAN_GREEDY:
            failed.append(f"median greedy late success {self.median_greedy:.2f} (at least {MIN_MEDIAN_GREEDY})")
        return tuple(failed)


def base_verdict(endpoints: pd.DataFrame, expected: Sequence[int] = BASE_PILOT_SEEDS) -> BaseVerdict:
    """The acceptance of a base from its seeds' endpoints (:func:`base_pilot_endpoints`); ValueError
    until every seed of ``expected`` is in (no verdict on part of the pilot)."""
    missing = sorted(set(expected) - set(endpoints.index))
    if missing:
        raise ValueError(f"the base pilot is not complete: seeds {missing} missing of {len(expected)}")
    return BaseVerdict(
        len(endpoints),
        int(endpoints["collapsed"].sum()),
        int(endpoints["learned"].sum()),
        float(endpoints["greedy_success"].median()),
    )
