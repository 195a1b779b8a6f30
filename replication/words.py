"""What each figure and table shows, in words computed from its numbers (so that the words stay true
when the data change). The notebooks display them as Markdown after the figure or table."""

from __future__ import annotations

import pandas as pd

from replication.experiment import BASELINES, resolve_config

__all__ = ["claims_words", "fig7_words", "fig9_words", "fig11_words", "ours_not_the_papers", "sensitivity_words"]

_NAMES = {"atrtd3": "ATRTD3", "td3": "TD3", "rtd3": "RTD3", "ddpg": "DDPG"}


def _percent(value: float) -> str:
    return f"{100 * value:.0f}%"


def fig7_words(summary: pd.DataFrame) -> str:
    """Fig. 7's late-window summary (:func:`analysis.late_summary`, index group × algorithm)."""
    means = summary.groupby(level="algorithm")[["success_rate", "final_distance"]].mean()
    scores = summary["average_score"].unstack("algorithm")
    top = int((scores.idxmax(axis=1) == "atrtd3").sum())
    shares = ", ".join(
        f"{_NAMES[a]} {_percent(means.loc[a, 'success_rate'])}" for a in ("atrtd3", *BASELINES) if a in means.index
    )
    return (
        f"Late in training (the last 10% of episodes), the share of episodes that end in Case 1, averaged over "
        f"the {len(scores)} groups: {shares}. Mean final distance: "
        f"ATRTD3 {means.loc['atrtd3', 'final_distance']:.3f} m, TD3 {means.loc['td3', 'final_distance']:.3f} m. "
        f"ATRTD3 has the highest late average score in {top} of {len(scores)} groups (the paper reads it as "
        "scoring higher in all of them)."
    )


def fig9_words(table: pd.DataFrame, claimed_score: float = 49.89, claimed_stability: float = 89.27) -> str:
    """Fig. 9's improvements (:func:`analysis.fig9_improvements`: group, versus, score, stability, …)."""
    mean = table.groupby("versus")[["score", "stability"]].mean()
    reach_score = int((table["score"] >= claimed_score).sum())
    reach_stability = int((table["stability"] >= claimed_stability).sum())
    return (
        f"ATRTD3's improvement reaches the paper's {claimed_score}% on the average score in {reach_score} of "
        f"{len(table)} group × baseline comparisons and its {claimed_stability}% on stability in "
        f"{reach_stability}. Means over groups, score: "
        + ", ".join(f"{_NAMES[v]} {mean.loc[v, 'score']:.1f}%" for v in BASELINES)
        + "; stability: "
        + ", ".join(f"{_NAMES[v]} {mean.loc[v, 'stability']:.1f}%" for v in BASELINES)
        + ". Each group is one seed."
    )


def fig11_words(ours: pd.DataFrame, paper: pd.DataFrame) -> str:
    """Fig. 11 (:func:`analysis.fig11_improvements` beside the paper's): how many comparisons agree in sign."""
    merged = ours.merge(paper, on=["group", "versus"], suffixes=("", "_paper"))
    parts = []
    for column, label in (("skill_level", "skill level"), ("stability", "stability")):
        same = int(((merged[column] > 0) == (merged[f"{column}_paper"] > 0)).sum())
        positive = int((merged[column] > 0).sum())
        parts.append(f"{label}: ATRTD3 improves on {positive} of {len(merged)} comparisons, the paper's sign in {same}")
    return "Against the paper's Fig. 11, " + "; ".join(parts) + " (one seed per group)."


def claims_words(report: pd.DataFrame) -> str:
    """The claims report (:func:`analysis.claims_report`) in one sentence."""
    counts = report["verdict"].str.replace(" (one seed per group)", "", regex=False).value_counts()
    return (
        f"Of the paper's {len(report)} numeric claims (two readings of one of them), "
        f"{counts.get('reproduced', 0)} are reproduced, {counts.get('not reproduced', 0)} not reproduced and "
        f"{counts.get('inconclusive', 0)} inconclusive here. Fig. 11's rest on one seed per group; the readings "
        "study (notebook 10) judges them over many seeds."
    )


def sensitivity_words(summary: pd.DataFrame) -> str:
    """The sensitivity study (:func:`analysis.sensitivity_summary`, index setting × group)."""
    success = summary["success_rate"].unstack("group")
    best = success.mean(axis=1).idxmax()
    return (
        "Late-window Case-1 share with our defaults: "
        + ", ".join(f"Group{g} {_percent(success.loc['defaults', g])}" for g in success.columns)
        + f"; the best setting on average is {best!r} ("
        + ", ".join(f"Group{g} {_percent(success.loc[best, g])}" for g in success.columns)
        + "). Two seeds: read only large differences."
    )


def ours_not_the_papers(profile: str, smoothing: int, late_fraction: float) -> str:
    """The paragraph every grid notebook shares: which of its choices are ours, with their values."""
    config = resolve_config(profile)
    hidden = "-".join(str(h) for h in config.agent.hidden_sizes)
    return (
        f"**Ours, not the paper's:** the training length (profile `{profile}`: {config.episodes:,} episodes per "
        f"run, {hidden} networks), the smoothing of the curves ({smoothing} episodes) and the late window "
        f"(the last {late_fraction:.0%} of episodes). The runs come from `replicate grid --profile {profile}`; "
        "see the README for every interpretation of the task and the algorithms."
    )
