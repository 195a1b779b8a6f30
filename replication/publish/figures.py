"""Plotting for the report notebooks, and export of figures for papers (PDF, SVG, PNG), byte-stable."""

from __future__ import annotations

import io
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import matplotlib

matplotlib.use("Agg")  # files only; the notebooks display the returned figures themselves
import matplotlib.pyplot as plt
import numpy as np
import seaborn as sns
from matplotlib import ticker

from replication.analysis.paper import seed_spread, smoothed
from replication.common.files import atomic_write_bytes
from replication.domain.env.config import EnvConfig
from replication.domain.kinematics import dh_table_by_name, frame_origins
from replication.domain.metrics import JOINTS, late_window_width
from replication.experiments.design import ALGORITHM_LABELS, BASELINES, GROUPS, PAPER_TABLE_GROUPS

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.axes import Axes
    from matplotlib.typing import RcKeyType
    from numpy.typing import ArrayLike

__all__ = [
    "ALGORITHM_COLORS",
    "ALGORITHM_LABELS",
    "FORMATS",
    "arm_points",
    "paper_style",
    "plot_arm",
    "plot_fig7",
    "plot_fig8",
    "plot_fig10",
    "plot_fig11",
    "plot_forest",
    "plot_held_out_curves",
    "plot_improvement_bars",
    "plot_outcome_cases",
    "plot_reward_decomposition",
    "plot_search_views",
    "plot_sensitivity",
    "plot_study_curves",
    "save_figure",
    "show",
]

FORMATS = ("pdf", "svg", "png")

_RC: dict[RcKeyType, Any] = {
    "pdf.fonttype": 42,  # TrueType fonts in PDF, as journals ask
    "ps.fonttype": 42,
    "svg.hashsalt": "atrtd3-replication",  # fixed ids in SVG: identical files from identical data
    "savefig.bbox": "tight",
    "figure.dpi": 100,
}
FULL_WIDTH = 7.0
"""Inches: a figure across both columns of a paper page (every figure is drawn at its print size, so
that its fonts print at the sizes set here)."""
COLUMN_WIDTH = 3.5
"""Inches: a figure in one column."""
_METADATA = {"pdf": {"CreationDate": None, "ModDate": None}, "svg": {"Date": None}, "png": {}}
CASE_COLORS = {1: "#2a9d3f", 2: "#d62728", 3: "#1f77b4"}
CASE_NAMES = {1: "Case 1: reached and stopped", 2: "Case 2: still moving", 3: "Case 3: stopped short"}


def paper_style() -> None:
    """Seaborn's paper context with the export settings above."""
    sns.set_theme(context="paper", style="whitegrid", rc=_RC)


def save_figure(
    fig: plt.Figure, stem: str, directory: str | Path, formats: Iterable[str] = FORMATS, dpi: int = 200
) -> list[Path]:
    """Write ``fig`` as ``<directory>/<stem>.<format>`` for each format, atomically; returns the paths.

    No dates in the metadata and a fixed SVG hash salt: the same figure gives the same bytes.
    """
    paths = []
    for fmt in formats:
        if fmt not in FORMATS:
            raise ValueError(f"unknown figure format {fmt!r}; expected some of {list(FORMATS)}")
        buffer = io.BytesIO()
        with plt.rc_context(_RC):
            fig.savefig(buffer, format=fmt, dpi=dpi, metadata=_METADATA[fmt])
        paths.append(atomic_write_bytes(Path(directory) / f"{stem}.{fmt}", buffer.getvalue()))
    return paths


def show(fig: plt.Figure, dpi: int = 100) -> None:
    """Show ``fig`` in the notebook as a PNG image, stored in the executed notebook (the same bytes on
    every run: no metadata), then close it. The Agg backend alone would store nothing."""
    from IPython.display import Image, display

    buffer = io.BytesIO()
    with plt.rc_context(_RC):
        fig.savefig(buffer, format="png", dpi=dpi, metadata=_METADATA["png"])
    display(Image(data=buffer.getvalue()))
    plt.close(fig)


def arm_points(theta: Sequence[float], config: EnvConfig) -> np.ndarray:
    """The frame origins (7, 3) of the arm at joint angles ``theta`` (base, shoulder, elbow), the wrist locked."""
    return frame_origins(
        np.concatenate([np.asarray(theta, dtype=np.float64), config.wrist]), dh_table_by_name(config.dh)
    )


def plot_arm(poses: dict[str, Sequence[float]], target: Sequence[float], config: EnvConfig) -> plt.Figure:
    """The arm (frame origins joined by links) in each labelled pose of base, shoulder, elbow, and the target."""
    fig = plt.figure(figsize=(COLUMN_WIDTH, 3.2))
    ax = fig.add_subplot(projection="3d")
    drawn = [np.asarray(target, dtype=np.float64)[None]]
    for (label, theta), color in zip(poses.items(), sns.color_palette("deep"), strict=False):
        points = arm_points(theta, config)
        drawn.append(points)
        ax.plot(*points.T, "-o", color=color, label=label, markersize=3, linewidth=2)
    ax.scatter(*np.asarray(target), color="black", marker="*", s=120, label="target", depthshade=False)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    everything = np.concatenate(drawn)
    centre, half = everything.mean(axis=0), (everything.max(axis=0) - everything.min(axis=0)).max() / 2 + 0.05
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)
    ax.set_box_aspect((1, 1, 1))  # equal scales: the links keep their true proportions
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):  # at one column's width, more ticks overlap
        axis.set_major_locator(ticker.MaxNLocator(4))
    ax.tick_params(labelsize=7)
    ax.legend(loc="upper left", fontsize=7)
    return fig


def plot_outcome_cases(cases: dict[int, list[dict]], config: EnvConfig) -> plt.Figure:
    """Fig. 5 on real rollouts: (a) distance to the target and (b) largest |ω_i| against step, one line per case."""
    fig, (ax_d, ax_w) = plt.subplots(1, 2, figsize=(FULL_WIDTH, 2.8), layout="constrained")
    for case, records in cases.items():
        steps = np.arange(1, len(records) + 1)
        distance = [r["distance"] for r in records]
        omega = [np.abs(r["observation"][3:6]).max() for r in records]
        ax_d.plot(steps, distance, "-o", markersize=3, color=CASE_COLORS[case], label=CASE_NAMES[case])
        ax_w.plot(steps, omega, "-o", markersize=3, color=CASE_COLORS[case], label=CASE_NAMES[case])
    ax_d.axhline(config.distance_tolerance, color="grey", linestyle="--", linewidth=1, label="distance tolerance")
    ax_w.axhline(config.stop_threshold, color="grey", linestyle=":", linewidth=1, label="stop threshold ξ")
    ax_d.set(xlabel="step", ylabel="distance to target (m)", title="(a) distance")
    ax_w.set(xlabel="step", ylabel="max |ω_i| (rad/s)", title="(b) joint angular velocity")
    handles: dict[str, Any] = {}
    for ax in (ax_d, ax_w):  # one legend below the panels: none covers a curve
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            handles.setdefault(label, handle)
    fig.legend(handles.values(), handles.keys(), loc="outside lower center", ncols=3, fontsize=7)
    return fig


def plot_reward_decomposition(records: list[dict], config: EnvConfig) -> plt.Figure:
    """Per-step reward of one episode split into the terms of Eq. 8: λ4·(−d), λ4·λ_p·(progress), λ5·R_joint_vel."""
    steps = np.arange(1, len(records) + 1)
    distance = config.step_reward_weight * np.array([r["r_distance"] for r in records])
    progress = config.step_reward_weight * np.array([r["r_progress"] for r in records])
    velocity = np.full(len(records), config.joint_velocity_reward_weight * records[-1]["R_joint_vel"])
    fig, ax = plt.subplots(figsize=(FULL_WIDTH * 0.7, 2.8), layout="constrained")
    colors = sns.color_palette("deep")
    above, below = np.zeros(len(records)), np.zeros(len(records))  # stacked bars of mixed sign
    terms = [
        (distance, "λ4 · (−d_t)", colors[0]),
        (progress, "λ4 · λ_p · (d_{t−1} − d_t)", colors[1]),
        (velocity, "λ5 · R_joint_vel (rewrite, Eq. 7)", colors[3]),
    ]
    for values, label, color in terms:
        ax.bar(steps, values, bottom=np.where(values >= 0, above, below), color=color, label=label, width=0.8)
        above += np.clip(values, 0, None)
        below += np.clip(values, None, 0)
    ax.plot(steps, distance + progress + velocity, "k-o", markersize=3, label="rewritten reward r′ (Eq. 8)")
    ax.axhline(0, color="black", linewidth=0.6)
    ax.set(xlabel="step", ylabel="reward", title="Reward of one episode, term by term")
    fig.legend(loc="outside lower center", ncols=2, fontsize=7)  # below the bars, covering none
    return fig


# --- the paper's figures (§5) --------------------------------------------------------------------

ALGORITHM_COLORS = {"atrtd3": "#d62728", "rtd3": "#1f77b4", "td3": "#2ca02c", "ddpg": "#ff7f0e"}
"""One colour per algorithm in every figure; ATRTD3 red, as in the paper."""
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
            axes[row, k].set_ylabel(_METRIC_LABELS[column], fontsize=7)
            axes[row, k].tick_params(labelsize=7)
    handles, labels = axes[-1, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=len(labels), fontsize=7)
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
                ax.text(0.99, 0.97, twins, transform=ax.transAxes, ha="right", va="top", fontsize=6)
            ax.set_ylabel(f"Group{group}", fontsize=8)
            if row == 0:
                ax.set_title(f"({'ab'[k]}) {_METRIC_LABELS[column]}", fontsize=9)
    for ax in axes[-1]:
        ax.set_xlabel("episode")
    axes[0, 1].legend(fontsize=7, ncol=2)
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
        if claimed and column in claimed:
            ax.axhline(
                claimed[column],
                color=ALGORITHM_COLORS["atrtd3"],
                linestyle="--",
                linewidth=1,
                label=f"paper: {claimed[column]:g}%",
            )
        ax.axhline(0, color="black", linewidth=0.6)
        _percent_scale(ax, table[column])
        ax.set_xticks(np.arange(len(others)), [f"vs {ALGORITHM_LABELS[o]}" for o in others])
        ax.set_ylabel("ATRTD3 improvement (%)")
        ax.set_title(title, fontsize=9)
    handles: dict[str, Any] = {}
    for ax in axes[0]:  # one legend for all panels, below them: none covers a bar
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            handles.setdefault(label, handle)
    fig.legend(handles.values(), handles.keys(), loc="outside lower center", ncols=len(handles), fontsize=7)
    return fig


def _percent_scale(ax: Axes, values: ArrayLike) -> None:
    """Linear up to ±150%; beyond, symmetric-log (relative changes against near-zero references run to
    thousands of %), linear within ±100% with ticks every 50%, beyond at 1, 2 and 5 times each power of
    ten, labelled as plain percentages."""
    values = np.asarray(values, dtype=np.float64)
    if np.nanmax(np.abs(values)) > 150:
        ax.set_yscale("symlog", linthresh=100)
        low, high = min(np.nanmin(values), 0.0), max(np.nanmax(values), 0.0)
        beyond = [m * 10.0**e for e in range(2, 9) for m in (1, 2, 5) if m * 10.0**e > 100]
        ticks = [-t for t in beyond] + [-100.0, -50.0, 0.0, 50.0, 100.0] + beyond
        ax.yaxis.set_major_locator(ticker.FixedLocator([t for t in ticks if low * 1.2 - 10 <= t <= high * 1.2 + 10]))
        ax.yaxis.set_major_formatter(ticker.FuncFormatter(lambda value, _: f"{value:,.0f}".replace("-", "−")))
        ax.yaxis.set_minor_locator(ticker.NullLocator())


def plot_fig10(grid: pd.DataFrame, groups: Sequence[int] = PAPER_TABLE_GROUPS, fraction: float = 0.1) -> plt.Figure:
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
        last = runs["episode"].max()
        start = last - int(late_window_width(runs["episode"].nunique(), fraction)) + 1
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
            late.tick_params(labelsize=7)
            twins = "; ".join(_coinciding(runs, f"omega_{joint}"))  # a curve exactly under another
            ax.set_title(f"({'ab'[row]}) Group{group}, {joint}" + (f"\n{twins}" if twins else ""), fontsize=9)
            late.set_title(f"episodes {start}–{last} magnified", fontsize=7)
            late.set_xlabel("episode", fontsize=8)
            if k == 0:
                ax.set_ylabel("final ω (rad/s)")
                late.set_ylabel("final ω (rad/s)", fontsize=7)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=len(labels), fontsize=7)
    return fig


def plot_fig11(ours: pd.DataFrame, paper: pd.DataFrame) -> plt.Figure:
    """Fig. 11: ATRTD3's skill-level and stability improvement (%) per comparison, reproduced beside the paper's."""
    fig, axes = plt.subplots(1, 2, figsize=(FULL_WIDTH, 3.2), layout="constrained")
    labels = [f"G{g} vs {ALGORITHM_LABELS[o]}" for g, o in zip(ours["group"], ours["versus"], strict=True)]
    x = np.arange(len(labels))
    for ax, column, title in zip(
        axes, ("skill_level", "stability"), ("(a) skill level: Σ|mean ω|", "(b) stability: Σ var ω"), strict=True
    ):
        merged = ours.merge(paper, on=["group", "versus"], how="left", suffixes=("", "_paper"))
        ax.bar(x - 0.2, merged[column], 0.4, color=ALGORITHM_COLORS["atrtd3"], label="reproduced")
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
        _percent_scale(ax, np.concatenate([merged[column], merged[f"{column}_paper"]]))
        ax.set_xticks(x, labels, rotation=30, ha="right", fontsize=7)
        ax.set_ylabel("ATRTD3 improvement (%)")
        ax.set_title(title, fontsize=9)
    handles, names = axes[0].get_legend_handles_labels()
    fig.legend(handles, names, loc="outside lower center", ncols=len(names), fontsize=7)  # below: covers no bar
    return fig


def plot_sensitivity(summary: pd.DataFrame) -> plt.Figure:
    """ATRTD3's late-window success rate and final distance under each setting of the sensitivity study."""
    table = summary.reset_index()
    settings = list(dict.fromkeys(table["setting"]))
    groups = sorted(table["group"].unique())
    fig, axes = plt.subplots(1, 2, figsize=(FULL_WIDTH, 3.0), layout="constrained")
    width = 0.8 / len(groups)
    palette = sns.color_palette("Reds", len(groups) + 1)[1:]
    for ax, column, label in zip(
        axes,
        ("success_rate", "final_distance"),
        ("late-window success rate", "late-window final distance (m)"),
        strict=True,
    ):
        for j, group in enumerate(groups):
            values = [table[(table["setting"] == s) & (table["group"] == group)][column].iloc[0] for s in settings]
            ax.bar(
                np.arange(len(settings)) + (j - (len(groups) - 1) / 2) * width,
                values,
                width,
                color=palette[j],
                label=f"Group{group}",
            )
        ax.set_xticks(np.arange(len(settings)), settings, rotation=30, ha="right", fontsize=7)
        ax.set_ylabel(label)
        ax.legend(fontsize=7)
    return fig


def plot_forest(evidence: pd.DataFrame, claims: Sequence[str], column: str = "poi") -> plt.Figure:
    """The readings study as a forest plot: one panel per claim, one row per reading, ATRTD3's
    probability of improvement over each baseline (marker) with its 95% interval over seeds (bar).
    0.5 (dashed) is no difference; right of it, ATRTD3 is better."""
    readings = list(dict.fromkeys(evidence["reading"]))
    columns = 3
    rows = -(-len(claims) // columns)
    fig, axes = plt.subplots(
        rows,
        columns,
        figsize=(FULL_WIDTH, 0.25 * len(readings) * rows + 1.2),
        sharey=True,
        layout="constrained",
        squeeze=False,
    )
    offsets = dict(zip(BASELINES, (-0.22, 0.0, 0.22), strict=True))
    for ax, claim in zip(axes.flat, claims, strict=False):
        part = evidence[evidence["claim"] == claim]
        for versus, rows_of in part.groupby("versus", sort=False):
            y = np.array([readings.index(r) for r in rows_of["reading"]]) + offsets[versus]
            low, high = rows_of[f"{column}_low"].to_numpy(), rows_of[f"{column}_high"].to_numpy()
            value = rows_of[column].to_numpy()
            ax.errorbar(
                value,
                y,
                xerr=[value - low, high - value],
                fmt="o",
                ms=3,
                lw=0.8,
                color=ALGORITHM_COLORS[versus],
                label=f"vs {ALGORITHM_LABELS[versus]}",
            )
        ax.axvline(0.5, color="0.4", ls="--", lw=0.8)
        ax.set_xlim(-0.02, 1.02)
        ax.set_title(claim, fontsize=8)
        ax.tick_params(labelsize=7)
        ax.set_yticks(range(len(readings)), readings)
    axes.flat[0].invert_yaxis()  # the first reading on top (the axes share y)
    for ax in list(axes.flat)[len(claims) :]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("P(ATRTD3 better)", fontsize=7)
    handles, labels = axes.flat[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=3, fontsize=7, frameon=False)
    return fig


def plot_study_curves(logs: pd.DataFrame, readings: Sequence[str], smoothing: int = 100) -> plt.Figure:
    """The readings study's learning curves: per reading, the rolling Case-1 share (``smoothing``
    episodes) of each algorithm, median and interquartile band over its seeds."""
    fig, axes = plt.subplots(
        1, len(readings), figsize=(FULL_WIDTH, 2.8), sharey=True, squeeze=False, layout="constrained"
    )
    for ax, reading in zip(axes[0], readings, strict=True):
        runs = logs[(logs["reading"] == reading) & logs["algorithm"].isin(list(ALGORITHM_COLORS))]
        spread = seed_spread(runs.assign(success=runs["success"].astype(float)), "success", smoothing)
        for algorithm, color in ALGORITHM_COLORS.items():
            band = spread[spread["algorithm"] == algorithm]
            if not band.empty:
                ax.fill_between(band["episode"], band["q25"], band["q75"], color=color, alpha=0.15, linewidth=0)
                ax.plot(band["episode"], band["median"], color=color, linewidth=1.2, label=ALGORITHM_LABELS[algorithm])
        seeds = runs["group"].nunique()
        ax.set_title(f"{reading} ({seeds} seeds)", fontsize=9)
        ax.set_xlabel("episode")
    axes[0, 0].set_ylabel(f"Case-1 share (rolling {smoothing})")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside right center", fontsize=7, frameon=False)
    return fig


def plot_pilot_curves(logs: pd.DataFrame, smoothing: int = 100) -> plt.Figure:
    """The pilot's learning curves: the rolling Case-1 share (``smoothing`` episodes) of each setting's
    TD3 (and of SB3's TD3, black and dashed, where it trained), median and interquartile band over the seeds."""
    fig, ax = plt.subplots(figsize=(FULL_WIDTH, 2.8), layout="constrained")
    runs = logs.assign(success=logs["success"].astype(float), algorithm=logs["setting"] + "/" + logs["algorithm"])
    spread = seed_spread(runs, "success", smoothing)
    ours = [n for n in dict.fromkeys(runs["algorithm"]) if not n.endswith("/sb3_td3")]
    colors = dict(zip(ours, sns.color_palette("tab10", len(ours)), strict=True))
    for name, band in spread.groupby("algorithm", sort=False):
        setting, algorithm = name.split("/")
        peer = algorithm == "sb3_td3"
        color = "black" if peer else colors[name]
        ax.fill_between(band["episode"], band["q25"], band["q75"], color=color, alpha=0.08, linewidth=0)
        label = f"SB3's TD3, {setting}" if peer else f"TD3, {setting}"
        ax.plot(band["episode"], band["median"], "--" if peer else "-", color=color, linewidth=1.0, label=label)
    ax.axhline(0.8, color="0.4", linewidth=0.7, linestyle=":", label="the bar: 80% Case 1")
    ax.set_xlabel("episode")
    ax.set_ylabel(f"Case-1 share (rolling {smoothing})")
    ax.set_ylim(0, 1)
    fig.legend(*ax.get_legend_handles_labels(), loc="outside right center", fontsize=7, frameon=False)
    return fig


def plot_tuning_history(trials: pd.DataFrame) -> plt.Figure:
    """Each algorithm's search (:func:`replication.experiments.tuning.trials_table`): every complete trial's value
    (dots) and the best so far (line), by trial number, as Optuna's optimisation history shows it."""
    fig, ax = plt.subplots(figsize=(COLUMN_WIDTH, 2.6), layout="constrained")
    for algorithm, group in trials.groupby(level="algorithm", sort=False):
        done = group[group["state"] == "COMPLETE"].droplevel("algorithm")["value"]
        color = ALGORITHM_COLORS.get(str(algorithm), "black")
        ax.plot(done.index, done.values, "o", color=color, markersize=3)
        ax.step(done.index, done.cummax().values, where="post", color=color, linewidth=1.1,
                label=ALGORITHM_LABELS.get(str(algorithm), str(algorithm)))  # fmt: skip
    ax.set_xlabel("trial")
    ax.set_ylabel("late-window Case-1 share\n(tuning seeds)")
    ax.set_ylim(0, 1)
    ax.xaxis.set_major_locator(ticker.MaxNLocator(integer=True))
    ax.legend(fontsize=7, frameon=False)
    return fig


def plot_search_views(study: Any, seed: int = 0) -> tuple[plt.Figure, plt.Figure]:
    """Optuna's own views of one algorithm's search (``optuna.visualization.matplotlib``): the fANOVA
    importance of each searched setting (the evaluator seeded ``seed``, so the figure is reproducible),
    and the contour of the objective over the two most important. Optuna's ggplot style stays inside."""
    import warnings

    import optuna
    from optuna.visualization import matplotlib as views

    label = ALGORITHM_LABELS.get(study.study_name.split("/")[-1], study.study_name)
    target = "late-window Case-1 share (tuning seeds)"
    with warnings.catch_warnings(), plt.rc_context():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        evaluator = optuna.importance.FanovaImportanceEvaluator(seed=seed)
        top = list(optuna.importance.get_param_importances(study, evaluator=evaluator))[:2]
        bars = views.plot_param_importances(
            study, evaluator=optuna.importance.FanovaImportanceEvaluator(seed=seed), target_name=target
        )
        drawn = views.plot_contour(study, params=top, target_name=target)
        contour = drawn if isinstance(drawn, plt.Axes) else drawn.flat[0]
    bars.set_title(f"{label}: fANOVA importance of each setting", loc="left", fontsize=8)
    bars.set_title("")
    legend = bars.get_legend()
    if legend is not None:  # one series: the label says what the bars are
        legend.remove()
    contour.set_title(f"{label}: the objective over its two most important settings", fontsize=8)
    figures = (bars.get_figure(root=True), contour.get_figure(root=True))
    for fig in figures:
        assert isinstance(fig, plt.Figure)
        fig.set_size_inches(COLUMN_WIDTH, 2.6)
    return figures  # type: ignore[return-value]


def plot_held_out_curves(logs: pd.DataFrame, smoothing: int = 100) -> plt.Figure:
    """The held-out comparison's learning curves: the rolling Case-1 share (``smoothing`` episodes) of
    each algorithm, median and interquartile band over the seeds, one panel per setting (tuned, defaults)."""
    settings = list(dict.fromkeys(logs["setting"]))
    fig, axes = plt.subplots(
        1, len(settings), figsize=(FULL_WIDTH, 2.6), sharey=True, layout="constrained", squeeze=False
    )
    for ax, setting in zip(axes[0], settings, strict=True):
        runs = logs[logs["setting"] == setting]
        spread = seed_spread(runs.assign(success=runs["success"].astype(float)), "success", smoothing)
        for algorithm, band in spread.groupby("algorithm", sort=False):
            color = ALGORITHM_COLORS.get(str(algorithm), "black")
            seeds = runs.loc[runs["algorithm"] == algorithm, "group"].nunique()
            ax.fill_between(band["episode"], band["q25"], band["q75"], color=color, alpha=0.12, linewidth=0)
            label = f"{ALGORITHM_LABELS.get(str(algorithm), algorithm)} ({seeds} seeds)"
            ax.plot(band["episode"], band["median"], color=color, linewidth=1.0, label=label)
        ax.set_title(f"{setting} constants", fontsize=9)
        ax.set_xlabel("episode")
        ax.set_ylim(0, 1)
        ax.legend(fontsize=7, frameon=False, loc="upper left")
    axes[0][0].set_ylabel(f"Case-1 share (rolling {smoothing})")
    return fig
