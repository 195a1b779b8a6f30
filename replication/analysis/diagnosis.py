"""Why ATRTD3 falls late (exploratory): a run's collapse, and the diagnosis arms read against the
full one, seed by seed (``replicate diagnose``; :mod:`replication.experiments.diagnosis`)."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

from replication.domain.metrics import late_window, rolling_successes
from replication.experiments.runs import read_log, run_file_name

__all__ = ["COLLAPSE_DROP", "COLLAPSE_WINDOW", "Collapse", "collapse", "diagnosis_outcomes", "final_diagnostics"]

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


def diagnosis_outcomes(root: Path, arms: Iterable[str], seeds: Iterable[int]) -> pd.DataFrame:
    """Per arm and seed, from ``<root>/<arm>/study/group<seed>/atrtd3.csv.xz``: the best and the last
    window's share, the drop, whether it collapsed, the late-window share (last 10%), and each arm's
    late-window share minus the full arm's on the same seed (``vs_full``)."""
    rows = []
    for arm in arms:
        for seed in seeds:
            log = read_log(Path(root) / arm / "study" / f"group{seed}" / run_file_name("atrtd3", ".csv"))
            c = collapse(log["success"])
            late = float(late_window(log)["success"].mean())
            rows.append(
                {
                    "arm": arm,
                    "seed": seed,
                    "best": c.best,
                    "last": c.last,
                    "drop": c.drop,
                    "collapsed": c.collapsed,
                    "best_end": c.best_end,
                    "late_success": late,
                }
            )
    table = pd.DataFrame(rows).set_index(["arm", "seed"])
    full = table.loc["full", "late_success"] if "full" in table.index.get_level_values(0) else None
    if full is not None:
        table["vs_full"] = table["late_success"] - full.reindex(table.index.get_level_values("seed")).to_numpy()
    return table


def final_diagnostics(root: Path, arms: Iterable[str], seeds: Iterable[int]) -> pd.DataFrame:
    """Per arm and seed, the diagnostics log's first and last record
    (:data:`~replication.domain.agents.diagnostics.DIAGNOSTIC_COLUMNS`): the plastic layers' weight
    norm at both, critic 1's largest |Q| over the run, the last record's action saturation and counts."""
    rows = []
    for arm in arms:
        for seed in seeds:
            log = pd.read_csv(Path(root) / arm / "study" / f"group{seed}" / run_file_name("atrtd3", ".diagnostics.csv"))
            first, last = log.iloc[0], log.iloc[-1]
            rows.append(
                {
                    "arm": arm,
                    "seed": seed,
                    "plastic_norm_first": float(first["plastic_norm"]),
                    "plastic_norm_last": float(last["plastic_norm"]),
                    "q_abs_max": float(log["q_abs_max"].max()),
                    "saturation_last": float(last["saturation"]),
                    "tetanic_changed": int(last["tetanic_changed"]),
                    "amnesia_changed": int(last["amnesia_changed"]),
                    "rebirths": int(last["rebirths"]),
                }
            )
    return pd.DataFrame(rows).set_index(["arm", "seed"])
