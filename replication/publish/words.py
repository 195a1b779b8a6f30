"""What each figure and table shows, in words computed from its numbers (so that the words stay true
when the data change). The notebooks display them as Markdown after the figure or table."""

from __future__ import annotations

import numpy as np
import pandas as pd

from replication.analysis.claims import claimed
from replication.analysis.paper import runs_config
from replication.common.names import ALGORITHM_LABELS, BASELINES
from replication.experiments.readings import READINGS, STUDY_PROFILE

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


def _percent(value: float) -> str:
    return f"{100 * value:.0f}%"


def fig7_words(summary: pd.DataFrame) -> str:
    """Fig. 7's late-window summary (:func:`~replication.analysis.paper.late_summary`, index group × algorithm)."""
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


def fig8_words(spread: pd.DataFrame) -> str:
    """Fig. 8's late spread (:func:`~replication.analysis.paper.late_spread`, index group × algorithm, ``*_std``
    columns)."""
    score = spread["average_score_std"].unstack("algorithm")
    distance = spread["final_distance_std"].unstack("algorithm")
    groups = len(score)
    calmer_score = int((score["atrtd3"] < score["ddpg"]).sum())
    calmer_distance = int((distance["atrtd3"] < distance["ddpg"]).sum())
    calmest = int((score["atrtd3"] <= score.min(axis=1)).sum())
    return (
        f"Late in training, ATRTD3's average score varies less than DDPG's in {calmer_score} of {groups} groups "
        f"and its final distance in {calmer_distance} of {groups} (the paper reads ATRTD3's curves as straighter "
        f"than DDPG's). ATRTD3's score varies least of the four algorithms in {calmest} of {groups} groups. "
        "Each group is one seed."
    )


def fig10_words(magnitude: pd.DataFrame, stop_threshold: float) -> str:
    """Fig. 10's late mean |final ω| (index group × algorithm, one column per joint) and the task's ξ."""
    mean = magnitude.mean(axis=1).unstack("algorithm")
    lowest = ", ".join(f"Group{g}: {_NAMES[a]}" for g, a in mean.idxmin(axis=1).items())
    below = int((magnitude < stop_threshold).all(axis=1).sum())
    capped = (
        ": a successful episode ends as soon as every |ω| < ξ, so late in training these values measure the "
        "episode's end more than the algorithm (the readings study's `no_early_end` reading lifts that cap)."
        if below == len(magnitude)
        else ", so the stop threshold does not cap them all."
    )
    return (
        f"The algorithm with the smallest late mean |final ω| (over the three joints): {lowest}; the paper "
        f"reads ATRTD3's as the smallest. {below} of the {len(magnitude)} group × algorithm means lie below "
        f"ξ = {stop_threshold} rad/s on every joint{capped}"
    )


def joint_table_words(ours: pd.DataFrame, paper: pd.DataFrame, group: int, stop_threshold: float) -> str:
    """Table 2 or 3 (:func:`~replication.analysis.paper.joint_velocity_table` and the paper's, index algorithm): on how
    many
    joints ATRTD3 has the smallest |mean| and the smallest variance, ours against the paper's."""

    def magnitudes(table: pd.DataFrame, kind: str) -> pd.DataFrame:
        return table[[c for c in table.columns if c.endswith(f"_{kind}")]].abs()

    def smallest(table: pd.DataFrame, kind: str) -> int:
        values = magnitudes(table, kind)
        return int((values.loc["atrtd3"] <= values.min(axis=0)).sum())

    def order(table: pd.DataFrame) -> int:
        return int(np.floor(np.log10(np.median(magnitudes(table, "mean").to_numpy()))))

    our_means = magnitudes(ours, "mean")
    below = (
        f"every |mean| of ours lies below ξ = {stop_threshold} rad/s, the episode's stop threshold (see Fig. 10)."
        if (our_means < stop_threshold).all().all()
        else f"some of ours reach ξ = {stop_threshold} rad/s, the episode's stop threshold."
    )
    return (
        f"Group{group}: ATRTD3 has the smallest |mean| on {smallest(ours, 'mean')} of {our_means.shape[1]} joints "
        f"and the smallest variance on {smallest(ours, 'variance')} (the paper: {smallest(paper, 'mean')} and "
        f"{smallest(paper, 'variance')}). Our means are of the order of 10^{order(ours)} rad/s, the "
        f"paper's of 10^{order(paper)}; {below}"
    )


def table1_words(errors: dict[str, float], limits: dict[str, float], gap_mm: float, tolerance_m: float) -> str:
    """Table 1's notebook: how many of the model's numerical checks pass, and how far the paper's rounded
    table puts the end effector from the manufacturer's exact one, against the task's distance tolerance."""
    failed = [name for name, limit in limits.items() if errors[name] > limit]
    checks = f"{len(limits) - len(failed)} of the {len(limits)} numerical checks of the derived model pass"
    if failed:
        checks += f" (failing: {', '.join(failed)})"
    share = gap_mm / (1000 * tolerance_m)
    return (
        f"{checks}. The paper's rounded Table 1 moves the end effector by at most {gap_mm:.2f} mm against the "
        f"exact UR5 table, {share:.1%} of the task's {100 * tolerance_m:g} cm distance tolerance."
    )


def environment_words(outcomes: pd.Series, rate: float, n_targets: int) -> str:
    """The environment notebook: the scripted rollouts' cases (index: the case designed) and the
    scripted controller's Case-1 rate."""
    as_designed = int((outcomes.astype(int) == outcomes.index.astype(int)).sum())
    apart = ", so the environment tells the cases of Fig. 5 apart" if as_designed == len(outcomes) else ""
    return (
        f"{as_designed} of the {len(outcomes)} scripted rollouts end in the case they were designed for{apart}; "
        "the braking controller reaches Case 1 on "
        f"{rate:.1%} of {n_targets:,} targets within 20 steps (the task is solvable when this is at least 95%: "
        f"{'it is' if rate >= 0.95 else 'it is not'})."
    )


def fig9_words(table: pd.DataFrame, claimed_score: float | None = None, claimed_stability: float | None = None) -> str:
    """Fig. 9's improvements (:func:`~replication.analysis.paper.fig9_improvements`: group, versus, score, stability,
    …),
    against the paper's claims (default: the registry's, :mod:`replication.analysis.claims`)."""
    claimed_score = claimed("score_improvement") if claimed_score is None else claimed_score
    claimed_stability = claimed("stability_improvement") if claimed_stability is None else claimed_stability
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
    """Fig. 11 (:func:`~replication.analysis.paper.fig11_improvements` beside the paper's): how many comparisons agree
    in sign."""
    merged = ours.merge(paper, on=["group", "versus"], suffixes=("", "_paper"))
    parts = []
    for column, label in (("skill_level", "skill level"), ("stability", "stability")):
        same = int(((merged[column] > 0) == (merged[f"{column}_paper"] > 0)).sum())
        positive = int((merged[column] > 0).sum())
        parts.append(f"{label}: ATRTD3 improves on {positive} of {len(merged)} comparisons, the paper's sign in {same}")
    return "Against the paper's Fig. 11, " + "; ".join(parts) + " (one seed per group)."


def claims_words(report: pd.DataFrame) -> str:
    """The claims report (:func:`~replication.analysis.paper.claims_report`) in one sentence."""
    counts = report["verdict"].str.replace(" (one seed per group)", "", regex=False).value_counts()
    return (
        f"Of the paper's {len(report)} numeric claims (two readings of one of them), "
        f"{counts.get('reproduced', 0)} are reproduced, {counts.get('not reproduced', 0)} not reproduced and "
        f"{counts.get('inconclusive', 0)} inconclusive here. Fig. 11's rest on one seed per group; the readings "
        "study (notebook 10) judges them over many seeds."
    )


def sensitivity_words(summary: pd.DataFrame) -> str:
    """The sensitivity study (:func:`~replication.analysis.paper.sensitivity_summary`, index setting × group)."""
    success = summary["success_rate"].unstack("group")
    best = success.mean(axis=1).idxmax()
    return (
        "Late-window Case-1 share with our defaults: "
        + ", ".join(f"Group{g} {_percent(success.loc['defaults', g])}" for g in success.columns)
        + f"; the best setting on average is {best!r} ("
        + ", ".join(f"Group{g} {_percent(success.loc[best, g])}" for g in success.columns)
        + "). Two seeds: read only large differences."
    )


def runs_source(profile: str, reading: str = "") -> str:
    """Which runs a grid notebook reads, in words (:func:`~replication.analysis.paper.load_runs`)."""
    return f"reading {reading!r} of the readings study" if reading else f"profile {profile!r}"


def ours_not_the_papers(profile: str, smoothing: int, late_fraction: float, reading: str = "") -> str:
    """The paragraph every grid notebook shares: which of its choices are ours, with their values."""
    config = runs_config(profile, reading)
    hidden = "-".join(str(h) for h in config.agent.hidden_sizes)
    if reading:
        length = f"profile `{STUDY_PROFILE}`, reading `{reading}` ({READINGS[reading].doc})"
        command = f"replicate study --readings {reading}"
    else:
        length, command = f"profile `{profile}`", f"replicate grid --profile {profile}"
    return (
        f"**Ours, not the paper's:** the training length ({length}: {config.episodes:,} episodes per "
        f"run, {hidden} networks), the smoothing of the curves ({smoothing} episodes) and the late window "
        f"(the last {late_fraction:.0%} of episodes). The runs come from `{command}`; "
        "see 'Our interpretations' in docs/method.md for every interpretation of the task and the algorithms. "
        f"{_one_seed_words(config.kernels)}"
    )


def _one_seed_words(kernels: str) -> str:
    """Why a group's numbers are one draw, and on which CPUs they repeat (docs/reproducibility.md)."""
    where = (
        "so that they repeat byte for byte on any x86-64 CPU with AVX2"
        if kernels == "portable"
        else "whose bytes repeat only on the kind of CPU that trained them"
    )
    return (
        "Each group is one seed, and one seed's training is chaotic: a float rounding can send it to another "
        f"end (see docs/reproducibility.md). These runs train in the {kernels} kernels, {where}."
    )
