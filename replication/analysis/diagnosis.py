"""Why ATRTD3 falls late (exploratory): each run's collapse (:func:`replication.domain.metrics.collapse`),
and the diagnosis arms read against the full one, seed by seed (``replicate diagnose``;
:mod:`replication.experiments.diagnosis`)."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

import pandas as pd

from replication.domain.metrics import collapse, late_window
from replication.experiments.runs import read_log, run_file_name

__all__ = ["diagnosis_outcomes", "diagnosis_path", "final_diagnostics"]


def diagnosis_path(root: Path, arm: str, seed: int, suffix: str = ".csv") -> Path:
    """Where ``replicate diagnose`` keeps ATRTD3's run of ``seed`` in ``arm`` under ``root``: its file
    of ``suffix`` (``.csv``: the episode log, there once the run is complete)."""
    return Path(root) / arm / "study" / f"group{seed}" / run_file_name("atrtd3", suffix)


def diagnosis_outcomes(root: Path, arms: Iterable[str], seeds: Iterable[int]) -> pd.DataFrame:
    """Per arm and seed, from ``<root>/<arm>/study/group<seed>/atrtd3.csv.xz``: the best and the last
    window's share, the drop, whether it collapsed, the late-window share (last 10%), and each arm's
    late-window share minus the full arm's on the same seed (``vs_full``)."""
    rows = []
    for arm in arms:
        for seed in seeds:
            log = read_log(diagnosis_path(root, arm, seed))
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
            log = pd.read_csv(diagnosis_path(root, arm, seed, ".diagnostics.csv"))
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
