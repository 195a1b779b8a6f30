"""The paper's figures (§5: Figs. 7–11) from our runs, beside the paper's numbers where it gives them."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import matplotlib

matplotlib.use("Agg")  # files only; the notebooks display the returned figures themselves
import matplotlib.pyplot as plt
import numpy as np
import seaborn as sns
from matplotlib import ticker

from replication.analysis.paper import seed_spread, smoothed
from replication.common.names import ALGORITHM_LABELS, BASELINES
from replication.domain.metrics import JOINTS, LATE_FRACTION, late_window
from replication.experiments.seeds import GROUPS, PAPER_TABLE_GROUPS

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.axes import Axes
    from numpy.typing import ArrayLike
from replication.publish.figures.style import ALGORITHM_COLORS, FULL_WIDTH, mark_zero_and_missing

__all__ = ["plot_fig7", "plot_fig8", "plot_fig10", "plot_fig11", "plot_improvement_bars"]

_METRIC_LABELS = {"average_score": "average score", "final_distance": "final distance (m)"}


def _curves(ax: Axes, grid: pd.DataFrame, group: int, column: str, smoothing: int) -> str:
    """The group's smoothed ``column`` of each algorithm on ``ax``; returns a note naming the curves drawn
    exactly under another (identical runs, e.g. RTD3 without a rebirth is TD3), "" if none."""
    runs = grid[grid["group"] == group]
    values = smoothed(runs, column, smoothing)
    for algorithm, color in ALGORITHM_COLORS.items():
        mask = runs["algorithm"] == algorithm
        if mask.any():
            ax.plot(
                runs.loc[mask, "episode"], values[mask], color=color, label=ALGORITHM_LABELS[algorithm], linewidth=1.2
            )
    return "; ".join(_coinciding(runs, column))


def _coinciding(runs: pd.DataFrame, column: str) -> list[str]:
    """ "B = A (identical runs)" for each algorithm whose ``column`` equals an earlier one's, episode by episode
    (e.g. RTD3 without a single rebirth is TD3)."""
    series = {a: r[column].to_numpy() for a, r in runs.groupby("algorithm", sort=False)}
    names = [a for a in ALGORITHM_COLORS if a in series]
    notes = []
    for i, later in enumerate(names):
        for earlier in names[i + 1 :]:
            if np.array_equal(series[later], series[earlier]):
                notes.append(f"{ALGORITHM_LABELS[later]} = {ALGORITHM_LABELS[earlier]} (identical runs)")
    return notes


def plot_fig7(grid: pd.DataFrame, smoothing: int = 50) -> plt.Figure:
    """Fig. 7: per group, (a) average score and (b) final distance against episode, four algorithms;
    the paper's four groups as rows of panels, then the median and interquartile band over all seeds."""
    groups = [g for g in sorted(grid["group"].unique()) if g in GROUPS]
    seeds = grid["group"].nunique()
    rows = len(groups) + 1
    fig, axes = plt.subplots(
        rows, 2, figsize=(FULL_WIDTH, 1.45 * rows + 0.8), sharex=True, squeeze=False, layout="constrained"
    )
    for k, column in enumerate(("average_score", "final_distance")):
        for row, group in enumerate(groups):
            twins = _curves(axes[row, k], grid, group, column, smoothing)
            axes[row, k].set_title(f"({'ab'[k]}) Group{group}" + (f": {twins}" if twins else ""), fontsize=8)
        ax = axes[-1, k]
        spread = seed_spread(grid, column, smoothing)
        for algorithm, color in ALGORITHM_COLORS.items():
            band = spread[spread["algorithm"] == algorithm]
            if not band.empty:
                ax.fill_between(band["episode"], band["q25"], band["q75"], color=color, alpha=0.2, linewidth=0)
                ax.plot(band["episode"], band["median"], color=color, linewidth=1.2, label=ALGORITHM_LABELS[algorithm])
        ax.set_title(f"({'ab'[k]}) all {seeds} seeds: median, interquartile band", fontsize=8)
        ax.set_xlabel("episode")
        for row in range(rows):
            axes[row, k].set_ylabel(_METRIC_LABELS[column], fontsize=8)
            axes[row, k].tick_params(labelsize=8)
    handles, labels = axes[-1, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=len(labels), fontsize=8)
    fig.suptitle(
        f"Average score and final distance during training (rolling mean over {smoothing} episodes)", fontsize=9
    )
    return fig


def plot_fig8(grid: pd.DataFrame, smoothing: int = 50) -> plt.Figure:
    """Fig. 8: the paper's four groups stacked, (a) final distance and (b) average score."""
    groups = [g for g in sorted(grid["group"].unique()) if g in GROUPS]
    fig, axes = plt.subplots(
        len(groups), 2, figsize=(FULL_WIDTH, 1.6 * len(groups) + 0.4), sharex=True, squeeze=False, layout="constrained"
    )
    for row, group in enumerate(groups):
        for k, column in enumerate(("final_distance", "average_score")):
            ax = axes[row, k]
            twins = _curves(ax, grid, group, column, smoothing)
            if twins:  # a curve drawn exactly under another is otherwise invisible
                ax.text(0.99, 0.97, twins, transform=ax.transAxes, ha="right", va="top", fontsize=8)
            ax.set_ylabel(f"Group{group}", fontsize=8)
            if row == 0:
                ax.set_title(f"({'ab'[k]}) {_METRIC_LABELS[column]}", fontsize=9)
    for ax in axes[-1]:
        ax.set_xlabel("episode")
    axes[0, 1].legend(fontsize=8, ncol=2)
    return fig


def plot_improvement_bars(
    table: pd.DataFrame, measures: dict[str, str], claimed: dict[str, float] | None = None
) -> plt.Figure:
    """Bars of ATRTD3's improvement (%) over each other algorithm, one bar per group, with the mean over
    groups as a black mark and the paper's claimed bound as a dashed line (Figs. 9 and 11)."""
    groups = sorted(table["group"].unique())
    others = [o for o in BASELINES if o in set(table["versus"])]
    fig, axes = plt.subplots(1, len(measures), figsize=(FULL_WIDTH, 3.0), squeeze=False, layout="constrained")
    width = 0.8 / len(groups)
    palette = sns.color_palette("Greys", len(groups) + 2)[2:]
    for ax, (column, title) in zip(axes[0], measures.items(), strict=True):
        for j, group in enumerate(groups):
            values = [table[(table["group"] == group) & (table["versus"] == o)][column].iloc[0] for o in others]
            ax.bar(
                np.arange(len(others)) + (j - (len(groups) - 1) / 2) * width,
                values,
                width,
                color=palette[j],
                label=f"Group{group}",
            )
        means = [table[table["versus"] == o][column].mean() for o in others]
        ax.scatter(np.arange(len(others)), means, color="black", zorder=3, marker="D", s=18, label="mean over groups")
        if claimed and column in claimed:  # its value in the title, where no bar covers it
            ax.axhline(claimed[column], color=ALGORITHM_COLORS["atrtd3"], linestyle="--", linewidth=1,
                       label="the paper's claimed bound")  # fmt: skip
            title += f"\n(paper: at least {claimed[column]:g}%)"
        ax.axhline(0, color="black", linewidth=0.6)
        if ax is axes[0, 0]:  # one label for the row: a label beside (b) would sit in the gap beside (a)
            ax.set_ylabel("ATRTD3 improvement (%)")
        if _percent_scale(ax, table[column]):
            title += f"\n{SYMLOG_NOTE}"
        mark_zero_and_missing(ax)
        ax.set_xticks(np.arange(len(others)), [ALGORITHM_LABELS[o] for o in others])
        ax.set_xlabel("ATRTD3 versus", fontsize=8)
        ax.set_title(title, fontsize=9)
    handles: dict[str, Any] = {}
    for ax in axes[0]:  # one legend for all panels, below them: none covers a bar
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            handles.setdefault(label, handle)
    fig.legend(handles.values(), handles.keys(), loc="outside lower center", ncols=len(handles), fontsize=8)
    return fig


SYMLOG_NOTE = "(linear within ±100%, log beyond)"
"""What a panel's title adds where :func:`_percent_scale` made its axis symmetric-log."""


def _percent_scale(ax: Axes, values: ArrayLike) -> bool:
    """Linear up to ±150%; beyond, symmetric-log (relative changes against near-zero references run to
    thousands of %), linear within ±100% with ticks every 50%, beyond at 1, 2 and 5 times each power of
    ten, labelled as plain percentages. True where it made the axis symmetric-log (the caller's title
    then says so, :data:`SYMLOG_NOTE`)."""
    values = np.asarray(values, dtype=np.float64)
    if np.nanmax(np.abs(values)) > 150:
        ax.set_yscale("symlog", linthresh=100)
        low, high = min(np.nanmin(values), 0.0), max(np.nanmax(values), 0.0)
        beyond = [m * 10.0**e for e in range(2, 9) for m in (1, 2, 5) if m * 10.0**e > 100]
        ticks = [-t for t in reversed(beyond)] + [-100.0, -50.0, 0.0, 50.0, 100.0] + beyond
        bottom = max(t for t in ticks if t <= low)  # the axis ends on a tick at or beyond each extreme,
        top = min(t for t in ticks if t >= high)  # so that the tallest bar can be read off it
        ax.set_ylim(bottom, top)
        ax.yaxis.set_major_locator(ticker.FixedLocator([t for t in ticks if bottom <= t <= top]))
        ax.yaxis.set_major_formatter(ticker.FuncFormatter(lambda value, _: f"{value:,.0f}".replace("-", "−")))
        ax.yaxis.set_minor_locator(ticker.NullLocator())
        return True
    return False


def plot_fig10(
    grid: pd.DataFrame, groups: Sequence[int] = PAPER_TABLE_GROUPS, fraction: float = LATE_FRACTION
) -> plt.Figure:
    """Fig. 10: final angular velocity of each joint against episode; under each panel, the late window
    (grey band) magnified in its own panel, where the paper has an inset (an inset would cover curves)."""
    fig, axes = plt.subplots(
        2 * len(groups),
        3,
        figsize=(FULL_WIDTH, 1.6 * 2 * len(groups) + 0.4),
        squeeze=False,
        layout="constrained",
        gridspec_kw={"height_ratios": [3, 2] * len(groups)},
    )
    for row, group in enumerate(groups):
        runs = grid[grid["group"] == group]
        last, start = int(runs["episode"].max()), int(late_window(runs, fraction, by=["algorithm"])["episode"].min())
        for k, joint in enumerate(JOINTS):
            ax, late = axes[2 * row, k], axes[2 * row + 1, k]
            for algorithm, color in ALGORITHM_COLORS.items():
                run = runs[runs["algorithm"] == algorithm]
                if run.empty:
                    continue
                label = ALGORITHM_LABELS[algorithm]
                ax.plot(run["episode"], run[f"omega_{joint}"], color=color, linewidth=0.5, alpha=0.8, label=label)
                window = run[run["episode"] >= start]
                late.plot(window["episode"], window[f"omega_{joint}"], color=color, linewidth=0.6)
            ax.axvspan(start, last, color="grey", alpha=0.15)
            late.set_facecolor((0.5, 0.5, 0.5, 0.06))
            late.tick_params(labelsize=8)
            twins = "; ".join(_coinciding(runs, f"omega_{joint}"))  # a curve exactly under another
            ax.set_title(f"({'ab'[row]}) Group{group}, {joint} joint" + (f"\n{twins}" if twins else ""), fontsize=9)
            late.set_title(f"episodes {start}–{last} magnified", fontsize=8)
            late.set_xlabel("episode", fontsize=8)
            if k == 0:
                ax.set_ylabel("final ω (rad/s)")
                late.set_ylabel("final ω (rad/s)", fontsize=8)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=len(labels), fontsize=8)
    return fig


def plot_fig11(ours: pd.DataFrame, paper: pd.DataFrame) -> plt.Figure:
    """Fig. 11: ATRTD3's skill-level and stability improvement (%) per comparison, ours beside the paper's."""
    fig, axes = plt.subplots(1, 2, figsize=(FULL_WIDTH, 3.2), layout="constrained")
    labels = [f"G{g} vs {ALGORITHM_LABELS[o]}" for g, o in zip(ours["group"], ours["versus"], strict=True)]
    x = np.arange(len(labels))
    for ax, column, title in zip(
        axes, ("skill_level", "stability"), ("(a) skill level: Σ|mean ω|", "(b) stability: Σ var ω"), strict=True
    ):
        merged = ours.merge(paper, on=["group", "versus"], how="left", suffixes=("", "_paper"))
        ax.bar(x - 0.2, merged[column], 0.4, color=ALGORITHM_COLORS["atrtd3"], label="ours (this replication)")
        ax.bar(
            x + 0.2,
            merged[f"{column}_paper"],
            0.4,
            color="white",
            edgecolor="black",
            hatch="//",
            label="paper (Tables 2–3)",
        )
        ax.axhline(0, color="black", linewidth=0.6)
        ax.set_ylabel("ATRTD3 improvement (%)")
        if _percent_scale(ax, np.concatenate([merged[column], merged[f"{column}_paper"]])):
            title += f"\n{SYMLOG_NOTE}"
        mark_zero_and_missing(ax)
        ax.set_xticks(x, labels, rotation=30, ha="right", fontsize=8)
        ax.set_title(title, fontsize=9)
    handles, names = axes[0].get_legend_handles_labels()
    fig.legend(handles, names, loc="outside upper center", ncols=len(names), fontsize=8)  # above: covers no bar
    return fig
