"""The studies' figures: sensitivity, the readings study's forest and curves, the pilot, the tuning and the
held-out comparison."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import matplotlib

matplotlib.use("Agg")  # files only; the notebooks display the returned figures themselves
import matplotlib.pyplot as plt
import numpy as np
import seaborn as sns
from matplotlib import ticker

from replication.analysis.confirmatory import endpoint_label, paired_by_position
from replication.analysis.paper import seed_spread
from replication.common.names import ALGORITHM_LABELS, BASELINES
from replication.publish.rows import side_label

if TYPE_CHECKING:
    import pandas as pd
from replication.publish.figures.style import ALGORITHM_COLORS, COLUMN_WIDTH, FULL_WIDTH, mark_zero_and_missing

__all__ = [
    "FRONT_FONT",
    "plot_base_pilot",
    "plot_confirmatory_curves",
    "plot_confirmatory_differences",
    "plot_forest",
    "plot_held_out_curves",
    "plot_pilot_curves",
    "plot_search_views",
    "plot_sensitivity",
    "plot_study_curves",
    "plot_tuning_history",
]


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
        mark_zero_and_missing(ax)  # a success rate of exactly 0 is drawn, not left looking missing
        ax.set_xticks(np.arange(len(settings)), [words_label(t) for t in settings], rotation=45, ha="right", fontsize=8)
        ax.set_ylabel(label)
        ax.legend(fontsize=8)
    return fig


def words_label(name: str) -> str:
    """A reading's, setting's or claim's code name in words for a figure: ``paper_like`` → "paper like"."""
    return name.replace("_", " ")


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
        ax.set_title(words_label(claim), fontsize=8)
        ax.tick_params(labelsize=8)
        ax.set_yticks(range(len(readings)), [words_label(r) for r in readings])
    axes.flat[0].invert_yaxis()  # the first reading on top (the axes share y)
    for ax in list(axes.flat)[len(claims) :]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("P(ATRTD3 better)", fontsize=8)
    handles, labels = axes.flat[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=3, fontsize=8, frameon=False)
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
        ax.set_title(f"{words_label(reading)} ({seeds} seeds)", fontsize=9)
        ax.set_xlabel("episode")
    axes[0, 0].set_ylabel(f"Case-1 share (rolling {smoothing})")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside right center", fontsize=8, frameon=False)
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
    fig.legend(*ax.get_legend_handles_labels(), loc="outside right center", fontsize=8, frameon=False)
    return fig


def plot_base_pilot(logs: pd.DataFrame, medians: pd.Series, horizon: int, smoothing: int = 100) -> plt.Figure:
    """The base pilot: each seed's rolling Case-1 share (``smoothing`` episodes, thin), the median over
    seeds of each 500-episode window's share (dots, :func:`~replication.analysis.base_pilot.window_medians`)
    and the horizon the pilot gives (dashed)."""
    fig, ax = plt.subplots(figsize=(FULL_WIDTH, 2.8), layout="constrained")
    for _, run in logs.groupby("group"):
        rolling = run["success"].astype(float).rolling(smoothing).mean()
        ax.plot(run["episode"], rolling, color="tab:orange", linewidth=0.5, alpha=0.45)
    ax.plot([], [], color="tab:orange", linewidth=0.5, label=f"one seed (rolling {smoothing})")
    step = int(medians.index[0])
    ax.plot(medians.index - step / 2, medians.to_numpy(), "o-", color="black", markersize=3, linewidth=1.0,
            label=f"median over seeds, per {step}-episode window")  # fmt: skip
    ax.axvline(horizon, color="0.3", linestyle="--", linewidth=0.8, label=f"horizon: {horizon:,} episodes")
    ax.axhline(0.8, color="0.4", linewidth=0.7, linestyle=":", label="the bar: 80% Case 1")
    ax.set_xlabel("episode")
    ax.set_ylabel("Case-1 share")
    ax.set_ylim(0, 1)
    fig.legend(*ax.get_legend_handles_labels(), loc="outside right center", fontsize=8, frameon=False)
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
    ax.legend(fontsize=8, frameon=False)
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
        for ax in fig.axes:  # a log axis labels its decades only: the minor labels crowd at one column
            for axis in (ax.xaxis, ax.yaxis):
                if axis.get_scale() == "log":
                    axis.set_minor_formatter(ticker.NullFormatter())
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
        ax.legend(fontsize=8, frameon=False, loc="upper left")
    axes[0][0].set_ylabel(f"Case-1 share (rolling {smoothing})")
    return fig


FRONT_FONT = 9
"""Points: the text of the front page's figure (:func:`plot_confirmatory_differences`), drawn at
7 in and shown 736 px wide on screen, 648 px in print, where 9 pt reads as 9.7 and 8.5 pt."""


def plot_confirmatory_differences(values: pd.DataFrame, tests: pd.DataFrame, endpoint: str) -> plt.Figure:
    """The confirmatory study's tests of one ``endpoint`` as an estimation plot, one row per test
    (:func:`~replication.analysis.confirmatory.confirmatory_tests`): each seed's paired difference
    x − y (dots), the mean with its 95% BCa interval (black), zero (line) and the pre-registered
    equivalence margin (grey band), with the verdict at the right. The front page shows it across
    its column: its text, at :data:`FRONT_FONT` pt, reads at 8 pt or more there and in print."""
    rows = tests[tests["endpoint"] == endpoint].reset_index(drop=True)
    if rows.empty:
        raise ValueError(f"no test of endpoint {endpoint!r}; the tests have {sorted(set(tests['endpoint']))}")
    fig, ax = plt.subplots(figsize=(FULL_WIDTH, 1.0 + 0.42 * len(rows)), layout="constrained")
    margin = float(rows["margin"].iloc[0])
    ax.axvspan(-margin, margin, color="0.9", linewidth=0, label=f"equivalence margin ±{margin:g}")
    ax.axvline(0, color="0.4", linewidth=0.8)
    jitter = np.random.default_rng(0)  # the dots' vertical spread only: the figure is the same every time
    for i, r in rows.iterrows():
        x, y = paired_by_position(values[endpoint], tuple(r["x"].split("/")), tuple(r["y"].split("/")))
        d = x - y
        ax.plot(d, i + jitter.uniform(-0.18, 0.18, len(d)), "o", color="tab:blue", alpha=0.45, markersize=3)
        ax.plot([r["low"], r["high"]], [i, i], color="black", linewidth=2.0)
        ax.plot(r["mean_difference"], i, "D", color="black", markersize=4)
        ax.annotate(str(r["verdict"]), (1.01, i), xycoords=("axes fraction", "data"), va="center", fontsize=FRONT_FONT)
    ax.set_yticks(range(len(rows)), [f"{side_label(r.x)} − {side_label(r.y)}" for r in rows.itertuples()])
    ax.invert_yaxis()
    ax.tick_params(labelsize=FRONT_FONT)
    ax.set_xlabel(f"per-seed difference x − y:\n{endpoint_label(endpoint)}", fontsize=FRONT_FONT)
    ax.plot([], [], "o", color="tab:blue", alpha=0.45, markersize=3, label="one seed")
    ax.plot([], [], "D-", color="black", markersize=4, label="mean, 95% BCa interval")
    fig.legend(fontsize=FRONT_FONT, frameon=False, loc="outside upper center", ncols=3)
    return fig


def plot_confirmatory_curves(logs: pd.DataFrame, smoothing: int = 100) -> plt.Figure:
    """The confirmatory study's learning curves: the rolling Case-1 share (``smoothing`` episodes) of
    each arm's algorithms, median and interquartile band over the seeds; the comparison's algorithms in
    their colours, the controls (TD3 changed by a known factor, or on other seeds) in black."""
    fig, ax = plt.subplots(figsize=(FULL_WIDTH, 2.8), layout="constrained")
    runs = logs.assign(success=logs["success"].astype(float), algorithm=logs["arm"] + "/" + logs["algorithm"])
    spread = seed_spread(runs, "success", smoothing)
    styles = {"positive_control": "--", "negative_control": ":"}
    for name, band in spread.groupby("algorithm", sort=False):
        arm, algorithm = str(name).split("/")
        color = ALGORITHM_COLORS.get(algorithm, "black") if arm == "comparison" else "black"
        seeds = runs.loc[runs["algorithm"] == name, "group"].nunique()
        ax.fill_between(band["episode"], band["q25"], band["q75"], color=color, alpha=0.08, linewidth=0)
        ax.plot(band["episode"], band["median"], styles.get(arm, "-"), color=color, linewidth=1.0,
                label=f"{side_label(str(name))}, {seeds} seeds")  # fmt: skip
    ax.set_xlabel("episode")
    ax.set_ylabel(f"Case-1 share (rolling {smoothing})")
    ax.set_ylim(0, 1)
    fig.legend(*ax.get_legend_handles_labels(), loc="outside right center", fontsize=8, frameon=False)
    return fig
