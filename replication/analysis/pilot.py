"""The pilot of the paper-like task and the tuning, as evidence (issue 19): does TD3 learn the task in
some affordable setting, what explains the gap to Stable-Baselines3's TD3, and what tuning bought.

Reads the committed runs (``data/pilot``, ``data/tuning``); imports no torch (the analysis layer).
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Any

import pandas as pd

from replication.analysis.evidence import MEASURES, compare, load_complete_runs
from replication.common.names import ALGORITHM_NAMES
from replication.domain.metrics import LATE_FRACTION, late_window
from replication.experiments.readings import HELD_OUT, PEER, PILOT, PILOT_PEER, peer_specs, reading_specs
from replication.experiments.runs import RunSpec

__all__ = [
    "CONTRASTS",
    "HELD_OUT_CONTRASTS",
    "LEARNED",
    "LEARNED_SEEDS",
    "held_out_contrasts",
    "load_held_out_runs",
    "load_pilot_runs",
    "pilot_contrasts",
    "pilot_measures",
    "pilot_summary",
]


LEARNED = 0.8
"""A seed has learned the task when its late-window Case-1 share is at least this (issue 19's bar)."""

LEARNED_SEEDS = 0.8
"""A setting learns the task when at least this share of its seeds has learned it."""


def _specs(root: Path) -> list[RunSpec]:
    ours = reading_specs(PILOT, output=root, kind="pilot setting")
    return ours + peer_specs(list(PILOT_PEER), None, root, PILOT)


def load_pilot_runs(root: str | Path = "data/pilot") -> tuple[pd.DataFrame, pd.DataFrame]:
    """The pilot's complete runs: episode logs and evaluation logs, with setting, algorithm and group
    columns (a run not trained yet is left out)."""
    missing = f"no complete pilot run under {root}; train them with: replicate pilot"
    return load_complete_runs(_specs(Path(root)), "setting", missing)


def pilot_measures(
    logs: pd.DataFrame, evaluations: pd.DataFrame, fraction: float = LATE_FRACTION, order: Iterable[str] = PILOT
) -> pd.DataFrame:
    """One row per run (index setting, algorithm, group): the late-window Case-1 share (the primary
    endpoint), the share at episode 1,500 (the readings study's length: episodes 1,351–1,500), the
    Case-1 share of the last five evaluations, and the late-window final distance."""
    rows = []
    evals = dict(iter(evaluations.groupby(["setting", "algorithm", "group"])))
    for key, log in logs.groupby(["setting", "algorithm", "group"], sort=False):
        late = late_window(log, fraction)
        at_1500 = log[(log["episode"] > 1350) & (log["episode"] <= 1500)]
        row: dict[str, Any] = dict(zip(["setting", "algorithm", "group"], key, strict=True))
        row.update(
            late_success=float(late["success"].mean()),
            success_at_1500=float(at_1500["success"].mean()),
            late_final_distance=float(late["final_distance"].mean()),
        )
        if key in evals:
            e = evals[key]
            last = e[e["env_steps"].isin(sorted(e["env_steps"].unique())[-5:])]
            row["eval_success"] = float(last["success"].mean())
        rows.append(row)
    algorithms = [*ALGORITHM_NAMES, PEER]  # ours in the paper's order, then SB3's
    rank = {name: i for i, name in enumerate(order)} | {name: i for i, name in enumerate(algorithms)}
    frame = pd.DataFrame(rows).set_index(["setting", "algorithm", "group"])
    return frame.sort_index(key=lambda level: level.map(rank) if level.name != "group" else level)


def pilot_summary(measures: pd.DataFrame) -> pd.DataFrame:
    """Per setting and algorithm: seeds, the median and quartiles of the late-window Case-1 share,
    how many seeds learned (≥ :data:`LEARNED`), whether the setting learns the task, and the medians
    of the share at episode 1,500 and of the last evaluations."""
    rows = []
    for (setting, algorithm), runs in measures.groupby(["setting", "algorithm"], sort=False):
        late = runs["late_success"]
        learned = int((late >= LEARNED).sum())
        rows.append(
            {
                "setting": setting,
                "algorithm": algorithm,
                "seeds": len(runs),
                "late_success_median": float(late.median()),
                "late_success_q25": float(late.quantile(0.25)),
                "late_success_q75": float(late.quantile(0.75)),
                "seeds_learned": learned,
                "learns": learned >= LEARNED_SEEDS * len(runs),
                "success_at_1500_median": float(runs["success_at_1500"].median()),
                "eval_success_median": float(runs["eval_success"].median()),
            }
        )
    return pd.DataFrame(rows)


CONTRASTS: tuple[tuple[str, tuple[str, str], tuple[str, str]], ...] = (
    ("our TD3 vs SB3's, no rewrite", ("td3_64_no_rewrite", "td3"), ("td3_64_no_rewrite", PEER)),
    ("ours, critics see scaled actions, vs SB3's", ("td3_64_no_rewrite_scaled", "td3"), ("td3_64_no_rewrite", PEER)),
    (
        "critics see scaled actions vs not, no rewrite",
        ("td3_64_no_rewrite_scaled", "td3"),
        ("td3_64_no_rewrite", "td3"),
    ),
    ("critics see scaled actions vs not, the rewrite", ("td3_64_scaled", "td3"), ("td3_64", "td3")),
    ("the rewrite vs none", ("td3_64", "td3"), ("td3_64_no_rewrite", "td3")),
    ("128-128 vs 64-64 networks", ("td3_128", "td3"), ("td3_64", "td3")),
    ("256-256 vs 64-64 networks", ("td3_256", "td3"), ("td3_64", "td3")),
)
"""The pilot's paired comparisons: (label, first run, second run), each run a (setting, algorithm);
seed by seed, so that each pair shares its target and, between our runs, its initial model. SB3's
runs do not depend on ``normalize_critic_actions`` (SB3 always works in [−1, 1]), so its runs of
``td3_64_no_rewrite`` serve both of SB3's comparisons."""


def pilot_contrasts(
    measures: pd.DataFrame,
    n_resamples: int = 2000,
    seed: int = 0,
    contrasts: tuple[tuple[str, tuple[str, str], tuple[str, str]], ...] = CONTRASTS,
) -> pd.DataFrame:
    """Each of ``contrasts`` (:data:`CONTRASTS`) whose runs are trained, on the late-window Case-1 share (the primary
    endpoint) and the last evaluations' share: P(first better) and the mean difference, paired by
    seed, with 95% bootstrap intervals over seeds."""
    rows = []
    trained = set(measures.index.droplevel("group"))
    for label, first, second in contrasts:
        if first not in trained or second not in trained:
            continue
        a = measures.xs(first, level=("setting", "algorithm"))
        b = measures.xs(second, level=("setting", "algorithm"))
        both = a.index.intersection(b.index)
        for column in ("late_success", "eval_success"):
            row = compare(a.loc[both, column], b.loc[both, column], True, n_resamples, seed)
            keep = ("seeds", "poi", "poi_low", "poi_high", "difference", "difference_low", "difference_high")
            rows.append({"contrast": label, "measure": MEASURES[column].label, **{k: row[k] for k in keep}})
    return pd.DataFrame(rows)


def load_held_out_runs(root: str | Path = "data/held_out") -> tuple[pd.DataFrame, pd.DataFrame]:
    """The held-out comparison's complete runs (:data:`~replication.experiments.readings.HELD_OUT`), as
    :func:`load_pilot_runs` gives the pilot's."""
    missing = f"no complete held-out run under {root}; train them with: replicate held-out"
    return load_complete_runs(reading_specs(HELD_OUT, output=Path(root), kind="held-out setting"), "setting", missing)


HELD_OUT_CONTRASTS: tuple[tuple[str, tuple[str, str], tuple[str, str]], ...] = (
    *((f"{a}: tuned vs defaults", ("tuned", a), ("defaults", a)) for a in ALGORITHM_NAMES),
    *(
        (f"{constants}: atrtd3 vs {b}", (constants, "atrtd3"), (constants, b))
        for constants in ("tuned", "defaults")
        for b in ("td3", "rtd3", "ddpg")
    ),
    ("tuned: td3 vs ddpg", ("tuned", "td3"), ("tuned", "ddpg")),
)
"""The held-out comparison's paired contrasts: what tuning bought each algorithm, and ATRTD3 against
each baseline, tuned and at the defaults."""


def held_out_contrasts(measures: pd.DataFrame, n_resamples: int = 2000, seed: int = 0) -> pd.DataFrame:
    """:data:`HELD_OUT_CONTRASTS` as :func:`pilot_contrasts` computes the pilot's."""
    return pilot_contrasts(measures, n_resamples, seed, HELD_OUT_CONTRASTS)
