"""An animation of trained arms reaching their target: one seed, each algorithm side by side (ours; the
paper shows no rollout).

Each arm follows the greedy policy (no exploration noise, no amnesia) that its run saved when it
completed (``<algorithm>.policy.npz``, :func:`~replication.domain.policy.load_policy`): nothing is retrained.
"""

from __future__ import annotations

import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.animation import FuncAnimation, PillowWriter

from replication.common.files import atomic_write_bytes
from replication.common.names import ALGORITHM_NAMES
from replication.domain.env import VectorReachEnv
from replication.domain.env.config import EnvConfig
from replication.domain.policy import POLICY_SUFFIX, SavedPolicy, load_policy
from replication.experiments.evaluation import Policy
from replication.experiments.profiles import NO_OVERRIDES, Overrides, override_words, resolve_config
from replication.experiments.runs import RunSpec
from replication.experiments.seeds import check_grid, group_seed
from replication.publish.figures import ALGORITHM_COLORS, ALGORITHM_LABELS, arm_points
from replication.publish.layout import ANIMATION_PATH

__all__ = [
    "ANIMATION_PATH",
    "MissingPolicy",
    "Rollout",
    "animate_reaching",
    "final_policies",
    "rollout",
    "train_command",
    "write_animation",
]

HOLD_FRAMES = 5
"""Frames that repeat each arm's last pose at the end, before the GIF loops."""


@dataclass(frozen=True)
class Rollout:
    """One greedy episode: the joint angles at every step (from the start pose) and the target."""

    theta: np.ndarray
    """(steps + 1, 3) base, shoulder, elbow angles."""
    distance: np.ndarray
    """(steps + 1,) distance of the end effector to the target (m)."""
    target: np.ndarray
    """(3,) the target's position (m)."""
    outcome: int
    """The episode's case (1: reached and stopped, 2: still moving, 3: stopped short)."""


class MissingPolicy(ValueError):
    """A run has no saved policy (``spec``: which run)."""

    def __init__(self, spec: RunSpec, message: str) -> None:
        super().__init__(message)
        self.spec = spec


def final_policies(specs: Sequence[RunSpec]) -> dict[str, SavedPolicy]:
    """Each run's saved final policy, by algorithm; :class:`MissingPolicy` for a run that has none
    (runs completed before policies were saved keep none)."""
    policies = {}
    for spec in specs:
        path = spec.path(POLICY_SUFFIX)
        if not path.is_file():
            raise MissingPolicy(
                spec,
                f"no saved policy at {path}: the run is not trained, or it completed before runs saved their policies",
            )
        policies[spec.algorithm] = load_policy(path)
    return policies


def rollout(policy: Policy, config: EnvConfig, seed: int) -> Rollout:
    """One greedy episode of ``policy`` on the task ``config`` with ``seed`` (a run's seed gives that run's
    first target; with one target per run, its only one)."""
    env = VectorReachEnv(1, config)
    obs, _ = env.reset(seed=[seed])
    theta, distance = [env.theta[0].copy()], [float(env.distance[0])]
    while True:
        obs, _, terminated, truncated, info = env.step(policy(obs[None])[0])
        theta.append(env.theta[0].copy())  # next-step autoreset: the last step's pose is still there
        distance.append(float(info["distance"][0]))
        if terminated[0] or truncated[0]:
            return Rollout(np.array(theta), np.array(distance), env.target[0].copy(), int(info["outcome"][0]))


def animate_reaching(rollouts: dict[str, Rollout], config: EnvConfig, fps: int = 5) -> bytes:
    """An animated GIF of the rollouts side by side: each arm, its end effector's path and the target,
    with the step and the distance; a shorter episode holds its last pose."""
    frames = max(len(r.theta) for r in rollouts.values()) + HOLD_FRAMES
    fig = plt.figure(figsize=(2.6 * len(rollouts), 3.0), dpi=80)
    points = {name: np.stack([arm_points(theta, config) for theta in r.theta]) for name, r in rollouts.items()}
    everything = np.concatenate([p.reshape(-1, 3) for p in points.values()])
    centre, half = everything.mean(axis=0), (everything.max(axis=0) - everything.min(axis=0)).max() / 2 + 0.05
    axes, artists = {}, {}
    for i, (name, r) in enumerate(rollouts.items()):
        ax = fig.add_subplot(1, len(rollouts), i + 1, projection="3d")
        ax.scatter(*r.target, color="black", marker="*", s=80, depthshade=False)
        for set_lim, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre, strict=True):
            set_lim(c - half, c + half)
        ax.set_box_aspect((1, 1, 1))
        ax.set_xticklabels([]), ax.set_yticklabels([]), ax.set_zticklabels([])
        for set_label, axis in zip((ax.set_xlabel, ax.set_ylabel, ax.set_zlabel), "xyz", strict=True):
            set_label(f"{axis} (base frame)", fontsize=6, labelpad=-12)
        (arm,) = ax.plot([], [], [], "-o", color=ALGORITHM_COLORS.get(name, "black"), markersize=3, linewidth=2)
        (path,) = ax.plot([], [], [], ":", color=ALGORITHM_COLORS.get(name, "black"), linewidth=1)
        axes[name], artists[name] = ax, (arm, path)
    fig.subplots_adjust(left=0, right=1, bottom=0, top=0.85, wspace=0)

    def draw(frame: int) -> list:
        for name, r in rollouts.items():
            t = min(frame, len(r.theta) - 1)
            arm, path = artists[name]
            arm.set_data_3d(*points[name][t].T)
            path.set_data_3d(*points[name][: t + 1, -1].T)
            state = f"Case {r.outcome} at step {t}" if t == len(r.theta) - 1 else f"step {t}"
            label = ALGORITHM_LABELS.get(name, name)
            axes[name].set_title(f"{label}\n{state}, d = {100 * r.distance[t]:.1f} cm", fontsize=9)
        return [a for pair in artists.values() for a in pair]

    animation = FuncAnimation(fig, draw, frames=frames, blit=False)
    with tempfile.TemporaryDirectory() as scratch:
        gif = Path(scratch) / "reaching.gif"
        animation.save(gif, writer=PillowWriter(fps=fps))
        data = gif.read_bytes()
    plt.close(fig)
    return data


def train_command(spec: RunSpec, overrides: Overrides = NO_OVERRIDES) -> str:
    """The command that trains ``spec``'s run with its policy (a committed run: with --force into
    another --output, then --runs that folder)."""
    import shlex

    train = ["grid", "--profile", spec.profile, "--groups", str(spec.group), "--algorithms", spec.algorithm]
    train += [f"--set={o}" for o in override_words(overrides)] + ["--output", str(spec.output)]
    return (
        f"{shlex.join(['replicate', *train])} (a committed run: with --force into another --output, then --runs "
        "that folder)"
    )


def write_animation(
    profile: str = "quick",
    group: int = 1,
    algorithms: Sequence[str] = ALGORITHM_NAMES,
    output: Path = ANIMATION_PATH,
    overrides: Overrides = NO_OVERRIDES,
    runs: Path = Path("data/runs"),
) -> Path:
    """Roll out and animate the saved final policy of each algorithm's run of ``profile`` (with
    ``overrides``) and ``group`` under ``runs``; write the GIF."""
    check_grid([group], algorithms)
    config = resolve_config(profile, overrides)
    if output.exists() and not output.is_file():
        raise ValueError(f"--output {str(output)!r} is not a file")
    try:
        policies = final_policies([RunSpec(profile, group, a, config, Path(runs)) for a in algorithms])
    except MissingPolicy as err:
        raise ValueError(f"{err}; train it: {train_command(err.spec, overrides)}") from None
    rollouts = {name: rollout(policy, config.env, group_seed(group)) for name, policy in policies.items()}
    return atomic_write_bytes(output, animate_reaching(rollouts, config.env))
