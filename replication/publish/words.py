"""What each figure and table shows, in words computed from its numbers (so that the words stay true
when the data change). The notebooks display them as Markdown after the figure or table."""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from replication.analysis.claims import claimed
from replication.analysis.paper import runs_config
from replication.common.names import ALGORITHM_LABELS, BASELINES
from replication.experiments.readings import READINGS, STUDY_PROFILE
from replication.publish.templates import render

__all__ = [
    "claims_words",
    "environment_words",
    "fig7_words",
    "fig8_words",
    "fig9_words",
    "fig10_words",
    "fig11_words",
    "joint_table_words",
    "ours_not_the_papers",
    "runs_source",
    "sensitivity_words",
    "table1_words",
]

_NAMES = ALGORITHM_LABELS


def _words(name: str, **context: Any) -> str:
    """The notebook template ``notebooks/NAME.md.j2`` filled with ``context``, one paragraph."""
    return render(f"notebooks/{name}", **context).rstrip("\n")


def fig7_words(summary: pd.DataFrame) -> str:
    """Fig. 7's late-window summary (:func:`~replication.analysis.paper.late_summary`, index group × algorithm)."""
    means = summary.groupby(level="algorithm")[["success_rate", "final_distance"]].mean()
    scores = summary["average_score"].unstack("algorithm")
    shares = [(_NAMES[a], means.loc[a, "success_rate"]) for a in ("atrtd3", *BASELINES) if a in means.index]
    return _words(
        "fig7",
        groups=len(scores),
        shares=shares,
        distance=means["final_distance"].to_dict(),
        top=int((scores.idxmax(axis=1) == "atrtd3").sum()),
    )


def fig8_words(spread: pd.DataFrame) -> str:
    """Fig. 8's late spread (:func:`~replication.analysis.paper.late_spread`, index group × algorithm, ``*_std``
    columns)."""
    score = spread["average_score_std"].unstack("algorithm")
    distance = spread["final_distance_std"].unstack("algorithm")
    return _words(
        "fig8",
        groups=len(score),
        calmer_score=int((score["atrtd3"] < score["ddpg"]).sum()),
        calmer_distance=int((distance["atrtd3"] < distance["ddpg"]).sum()),
        calmest=int((score["atrtd3"] <= score.min(axis=1)).sum()),
    )


def fig10_words(magnitude: pd.DataFrame, stop_threshold: float) -> str:
    """Fig. 10's late mean |final ω| (index group × algorithm, one column per joint) and the task's ξ."""
    lowest = magnitude.mean(axis=1).unstack("algorithm").idxmin(axis=1)
    return _words(
        "fig10",
        lowest=[(g, _NAMES[a]) for g, a in lowest.items()],
        below=int((magnitude < stop_threshold).all(axis=1).sum()),
        means=len(magnitude),
        xi=stop_threshold,
    )


def joint_table_words(ours: pd.DataFrame, paper: pd.DataFrame, group: int, stop_threshold: float) -> str:
    """Table 2 or 3 (:func:`~replication.analysis.paper.joint_velocity_table` and the paper's, index
    algorithm): on how many joints ATRTD3 has the smallest |mean| and the smallest variance, ours
    against the paper's, and the order of their means."""

    def magnitudes(table: pd.DataFrame, kind: str) -> pd.DataFrame:
        return table[[c for c in table.columns if c.endswith(f"_{kind}")]].abs()

    def counts(table: pd.DataFrame) -> dict[str, int]:
        smallest = {
            k: int((v.loc["atrtd3"] <= v.min(axis=0)).sum())
            for k in ("mean", "variance")
            for v in [magnitudes(table, k)]
        }
        order = int(np.floor(np.log10(np.median(magnitudes(table, "mean").to_numpy()))))
        return smallest | {"order": order}

    our_means = magnitudes(ours, "mean")
    return _words(
        "joint_table",
        group=group,
        ours=counts(ours),
        paper=counts(paper),
        joints=our_means.shape[1],
        below=bool((our_means < stop_threshold).all().all()),
        xi=stop_threshold,
    )


def table1_words(errors: dict[str, float], limits: dict[str, float], gap_mm: float, tolerance_m: float) -> str:
    """Table 1's notebook: how many of the model's numerical checks pass, and how far the paper's rounded
    table puts the end effector from the manufacturer's exact one, against the task's distance tolerance."""
    failed = [name for name, limit in limits.items() if errors[name] > limit]
    return _words(
        "table1",
        passed=len(limits) - len(failed),
        checks=len(limits),
        failed=failed,
        gap_mm=gap_mm,
        share=gap_mm / (1000 * tolerance_m),
        tolerance_cm=100 * tolerance_m,
    )


def environment_words(outcomes: pd.Series, rate: float, n_targets: int) -> str:
    """The environment notebook: the scripted rollouts' cases (index: the case designed) and the
    scripted controller's Case-1 rate."""
    as_designed = int((outcomes.astype(int) == outcomes.index.astype(int)).sum())
    return _words("environment", as_designed=as_designed, rollouts=len(outcomes), rate=rate, targets=n_targets)


def fig9_words(table: pd.DataFrame, claimed_score: float | None = None, claimed_stability: float | None = None) -> str:
    """Fig. 9's improvements (:func:`~replication.analysis.paper.fig9_improvements`: group, versus, score,
    stability, …), against the paper's claims (default: the registry's, :mod:`replication.analysis.claims`)."""
    claimed_score = claimed("score_improvement") if claimed_score is None else claimed_score
    claimed_stability = claimed("stability_improvement") if claimed_stability is None else claimed_stability
    mean = table.groupby("versus")[["score", "stability"]].mean()
    return _words(
        "fig9",
        claimed_score=claimed_score,
        claimed_stability=claimed_stability,
        reach_score=int((table["score"] >= claimed_score).sum()),
        reach_stability=int((table["stability"] >= claimed_stability).sum()),
        comparisons=len(table),
        means=[(_NAMES[v], mean.loc[v]) for v in BASELINES],
    )


def fig11_words(ours: pd.DataFrame, paper: pd.DataFrame) -> str:
    """Fig. 11 (:func:`~replication.analysis.paper.fig11_improvements` beside the paper's): how many
    comparisons agree in sign."""
    merged = ours.merge(paper, on=["group", "versus"], suffixes=("", "_paper"))
    parts = [
        (label, int((merged[c] > 0).sum()), int(((merged[c] > 0) == (merged[f"{c}_paper"] > 0)).sum()))
        for c, label in (("skill_level", "skill level"), ("stability", "stability"))
    ]
    return _words("fig11", parts=parts, comparisons=len(merged))


def claims_words(report: pd.DataFrame) -> str:
    """The claims report (:func:`~replication.analysis.paper.claims_report`) in one sentence."""
    counts = report["verdict"].str.replace(" (one seed per group)", "", regex=False).value_counts()
    return _words("claims", claims=len(report), counts=counts.to_dict())


def sensitivity_words(summary: pd.DataFrame) -> str:
    """The sensitivity study (:func:`~replication.analysis.paper.sensitivity_summary`, index setting × group)."""
    success = summary["success_rate"].unstack("group")
    return _words("sensitivity", success=success, groups=list(success.columns), best=success.mean(axis=1).idxmax())


def runs_source(profile: str, reading: str = "") -> str:
    """Which runs a grid notebook reads, in words (:func:`~replication.analysis.paper.load_runs`)."""
    return _words("runs_source", profile=profile, reading=reading)


def ours_not_the_papers(profile: str, smoothing: int, late_fraction: float, reading: str = "") -> str:
    """The paragraph every grid notebook shares: which of its choices are ours, with their values, and
    why a group's numbers are one draw, on which CPUs they repeat (docs/reproducibility.md)."""
    return _words(
        "ours",
        profile=profile,
        reading=reading,
        study=STUDY_PROFILE,
        doc=READINGS[reading].doc if reading else "",
        config=runs_config(profile, reading),
        smoothing=smoothing,
        late_fraction=late_fraction,
    )
