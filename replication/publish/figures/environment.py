"""Figures of the arm and the task (notebooks 00–01): poses, the outcome cases, the reward's terms."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import matplotlib

matplotlib.use("Agg")  # files only; the notebooks display the returned figures themselves
import matplotlib.pyplot as plt
import numpy as np
import seaborn as sns
from matplotlib import ticker

from replication.domain.env.config import EnvConfig
from replication.domain.kinematics import dh_table_by_name, frame_origins

if TYPE_CHECKING:
    pass
from replication.publish.figures.style import CASE_COLORS, CASE_NAMES, COLUMN_WIDTH, FULL_WIDTH

__all__ = ["arm_points", "plot_arm", "plot_outcome_cases", "plot_reward_decomposition"]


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
    ax.set_xlabel("x (m)", labelpad=8)  # clear of the tick labels at one column's width
    ax.set_ylabel("y (m)", labelpad=8)
    ax.set_zlabel("z (m)", labelpad=8)
    everything = np.concatenate(drawn)
    centre, half = everything.mean(axis=0), (everything.max(axis=0) - everything.min(axis=0)).max() / 2 + 0.05
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)
    ax.set_box_aspect((1, 1, 1))  # equal scales: the links keep their true proportions
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):  # at one column's width, more ticks overlap
        axis.set_major_locator(ticker.MaxNLocator(4))
    ax.tick_params(labelsize=8)
    ax.legend(loc="upper left", fontsize=8)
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
    fig.legend(handles.values(), handles.keys(), loc="outside lower center", ncols=3, fontsize=8)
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
    fig.legend(loc="outside lower center", ncols=2, fontsize=8)  # below the bars, covering none
    return fig
