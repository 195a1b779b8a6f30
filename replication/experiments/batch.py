"""The batch trainer: one algorithm, one config, a batch of seeds trained together (Alg. A1 for each,
:mod:`replication.experiments.training`), checkpointed, resumed, and written to the run store
(:mod:`replication.experiments.store`) as each seed completes.
"""

from __future__ import annotations

import io
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd
import torch
from gymnasium.vector import AutoresetMode

from replication.domain.agents.algorithms import make_agent
from replication.domain.agents.core import TD3
from replication.domain.agents.diagnostics import DIAGNOSTIC_COLUMNS, agent_diagnostics
from replication.domain.env import VectorReachEnv
from replication.domain.env.reach import action_space, observation_space
from replication.domain.metrics import episode_summary
from replication.domain.policy import POLICY_SUFFIX, policy_bytes
from replication.experiments.evaluation import evaluate, evaluation_targets
from replication.experiments.kernels import use_kernels
from replication.experiments.malloc import retain_freed_memory
from replication.experiments.runs import EVAL_COLUMNS, LOG_FORMATS, RunConfig, RunSpec, config_hash, log_columns
from replication.experiments.seeds import group_seed
from replication.experiments.store import (
    drop_replaced,
    load_checkpoint,
    remove_file,
    restore_replaced,
    run_provenance,
    run_state,
    set_aside,
    utc_now,
    write_file,
    write_manifest,
)
from replication.experiments.training import BatchTraining, EpisodeResult

__all__ = ["CompletionCallback", "ProgressCallback", "check_batch", "train_batch", "train_run"]


def _frame(rows: list[dict], columns: Iterable[str], log_format: str = "full") -> str:
    frame = pd.DataFrame(rows, columns=list(columns))
    return frame.to_csv(index=False, float_format=LOG_FORMATS[log_format], lineterminator="\n")


def _episode_row(episode: int, result: EpisodeResult, agent: TD3, rebirths: int) -> dict[str, Any]:
    info = result.final_info
    row: dict[str, Any] = {"episode": episode}
    row.update(episode_summary(result.rewritten, [info["distance"]], [info["final_omega"]], info["outcome"]))
    row.update(
        episode_return=result.episode_return, rebirths=rebirths, env_steps=agent.env_steps, updates=agent.updates
    )
    return row


ProgressCallback = Callable[[str, int, dict], None]


def _rebirth_count(agent: TD3, k: int) -> int:
    events = getattr(agent, "rebirths", None)
    return len(events[k]) if events is not None else 0


def _checkpoint_every_steps(config: RunConfig) -> int:
    """Environment steps between checkpoints of a batch: ``checkpoint_every`` episodes of the longest length."""
    return config.checkpoint_every * config.env.max_steps


def check_batch(specs: list[RunSpec]) -> None:
    """ValueError unless ``specs`` can train as one batch: distinct seeds of one algorithm and one config."""
    if not specs:
        raise ValueError("a batch needs at least one run")
    first = specs[0]
    for spec in specs[1:]:
        if spec.algorithm != first.algorithm or config_hash(spec.config) != config_hash(first.config):
            raise ValueError(f"{spec.name} and {first.name} differ in algorithm or config; they cannot share a batch")
    groups = [s.group for s in specs]
    if len(set(groups)) != len(groups):
        raise ValueError(f"a batch trains each seed once, got seeds {groups}")


def train_run(spec: RunSpec, force: bool = False, progress: ProgressCallback | None = None) -> str:
    """Train one run: the batch of one (:func:`train_batch`)."""
    return train_batch([spec], force=force, progress=progress)[spec.name]


@dataclass
class _Run:
    """One seed's bookkeeping in a batch: its log so far and what its manifest and checkpoint record."""

    spec: RunSpec
    rows: list[dict] = field(default_factory=list)
    timing: list[dict] = field(default_factory=list)
    started: str = field(default_factory=lambda: utc_now())
    history: list[dict] = field(default_factory=list)
    seconds: float = 0.0
    """Wall-clock share of the running episode."""
    rebirths: int = 0
    """The agent's rebirth count for this seed when its running episode started."""
    evaluations: list[dict] = field(default_factory=list)
    """Rows of the evaluation log so far (:data:`~replication.experiments.runs.EVAL_COLUMNS`)."""
    diagnostics: list[dict] = field(default_factory=list)
    """Rows of the diagnostics log so far (:data:`~replication.domain.agents.diagnostics.DIAGNOSTIC_COLUMNS`)."""

    @property
    def done(self) -> bool:
        return len(self.rows) >= self.spec.config.episodes

    def restore(self, saved: dict[str, Any]) -> None:
        """Take back what :meth:`saved` gave a checkpoint."""
        self.rows, self.timing, self.started, self.history = (
            saved["rows"],
            saved["timing"],
            saved["started"],
            saved["history"],
        )
        self.evaluations = saved.get("evaluations", [])
        self.diagnostics = saved.get("diagnostics", [])

    def saved(self) -> dict[str, Any]:
        return {
            "rows": self.rows,
            "timing": self.timing,
            "started": self.started,
            "history": self.history,
            "evaluations": self.evaluations,
            "diagnostics": self.diagnostics,
        }


CompletionCallback = Callable[[RunSpec, TD3, int], None]
"""Told when a run completes: (its spec, the batch's agent, the run's seed number in the batch)."""


def train_batch(
    specs: list[RunSpec],
    force: bool = False,
    progress: ProgressCallback | None = None,
    on_complete: CompletionCallback | None = None,
) -> dict[str, str]:
    """Train runs that differ only in their seed as one batch, each to completion, resuming from their
    checkpoints. Returns each run's result: "complete" if it already was (and not ``force``), else "trained".

    The seeds train in lockstep on stacked networks (:mod:`replication.domain.agents.networks`); each writes its own
    episode log, timing and manifest, exactly as if it had trained alone (tested). A seed that
    finishes first keeps stepping, without logging, until the batch's last seed is done. Checkpoints
    (one file per seed) are written every ``checkpoint_every × max_steps`` environment steps; a batch
    resumes when all its partial seeds were checkpointed at the same step. A seed's timing is its
    share (1/S) of the batch's wall-clock time over its episode. ``on_complete`` sees the agent when a
    run completes: that seed's networks are then its run's final ones (:mod:`replication.publish.animation`).
    """
    check_batch(specs)
    cfg = specs[0].config
    use_kernels(cfg.kernels)  # before any torch operation of the batch; refused here, before any file changes
    seeds = [group_seed(spec.group) for spec in specs]
    VectorReachEnv(len(specs), cfg.env).reset(seed=seeds)  # a task that cannot be set up fails before any file goes
    if not force:
        return _train_batch(specs, progress, on_complete)
    try:
        for spec in specs:
            set_aside(spec)
        return _train_batch(specs, progress, on_complete)
    except BaseException:  # an error or an interrupt: the replaced runs come back as they were
        for spec in specs:
            restore_replaced(spec)
        raise


def _train_batch(
    specs: list[RunSpec], progress: ProgressCallback | None, on_complete: CompletionCallback | None
) -> dict[str, str]:
    cfg = specs[0].config
    results = {spec.name: "complete" for spec in specs if run_state(spec) == "complete"}
    runs = [_Run(spec) for spec in specs if spec.name not in results]
    if not runs:
        return results
    torch.set_num_threads(cfg.torch_threads)
    retain_freed_memory()
    seeds = [group_seed(run.spec.group) for run in runs]
    env = VectorReachEnv(len(runs), cfg.env, autoreset_mode=AutoresetMode.SAME_STEP)
    obs_dim, act_dim = observation_space(cfg.env).shape[0], action_space(cfg.env).shape[0]
    agent = make_agent(runs[0].spec.algorithm, obs_dim, act_dim, cfg.env.max_acceleration, cfg.agent, seeds=seeds)
    agent.diagnosing = bool(cfg.diagnostics_every)
    # the task's reward (Eq. 8) for the metrics; the agent's config decides what it learns from
    loop = BatchTraining(env, agent, rewrite_weight=cfg.env.joint_velocity_reward_weight, reset_seeds=seeds)
    for run, state in zip(runs, _resume([r.spec for r in runs], agent, loop, env), strict=False):
        run.restore(state)
    targets = np.stack([evaluation_targets(cfg.env, seed, cfg.eval_targets) for seed in seeds])
    provenance = run_provenance()
    for k, run in enumerate(runs):
        session = {"from_episode": len(run.rows) + 1, "at": utc_now(), "batch": [r.spec.group for r in runs]}
        run.history.append({**session, "git_commit": provenance["git_commit"], "git_dirty": provenance["git_dirty"]})
        run.rebirths = _rebirth_count(agent, k)
        run.spec.directory.mkdir(parents=True, exist_ok=True)
        write_manifest(run.spec, "partial", run.started, len(run.rows), run.history, agent)
    every = _checkpoint_every_steps(cfg)
    while not all(run.done for run in runs):
        start = time.perf_counter()
        ended = loop.step()
        share = (time.perf_counter() - start) / len(runs)
        for run in runs:
            run.seconds += share
        for k, result in ended:
            run = runs[k]
            rebirths, run.rebirths = _rebirth_count(agent, k) - run.rebirths, _rebirth_count(agent, k)
            seconds, run.seconds = run.seconds, 0.0
            if run.done:
                continue  # this seed only keeps the batch in lockstep now
            episode = len(run.rows) + 1
            run.rows.append(_episode_row(episode, result, agent, rebirths))
            run.timing.append({"episode": episode, "seconds": seconds})
            if progress is not None:
                progress(run.spec.name, episode, run.rows[-1])
            if run.done:
                _complete(run, agent, k)
                results[run.spec.name] = "trained"
                if on_complete is not None:
                    on_complete(run.spec, agent, k)
        _observe(runs, agent, targets)
        if agent.env_steps % every == 0:
            for k, run in enumerate(runs):
                if not run.done:
                    _write_checkpoint(run.spec, k, agent, loop, env, run.saved())
    return results


def _observe(runs: list[_Run], agent: TD3, targets: np.ndarray) -> None:
    """After a step: the evaluation episodes and the diagnostics record, where they are due."""
    cfg = runs[0].spec.config
    if cfg.eval_every and agent.env_steps % (cfg.eval_every * cfg.env.max_steps) == 0:
        _evaluate(runs, agent, targets)
    if cfg.diagnostics_every and agent.updates and agent.updates % cfg.diagnostics_every == 0:
        _diagnose(runs, agent)


def _evaluate(runs: list[_Run], agent: TD3, targets: np.ndarray) -> None:
    """Evaluation episodes of every seed on its ``targets`` (S, M, 3), logged for the unfinished runs."""
    for run, rows in zip(runs, evaluate(agent.policy, runs[0].spec.config.env, targets), strict=True):
        if not run.done:
            steps = {"env_steps": agent.env_steps, "episodes": len(run.rows)}
            run.evaluations += [{**steps, **row} for row in rows]


def _diagnose(runs: list[_Run], agent: TD3) -> None:
    """A diagnostics record of every unfinished seed (the update that just ran)."""
    for run, record in zip(runs, agent_diagnostics(agent), strict=True):
        if not run.done:
            run.diagnostics.append(
                {"update": agent.updates, "env_steps": agent.env_steps, "episodes": len(run.rows), **record}
            )


def _write_checkpoint(
    spec: RunSpec, k: int, agent: TD3, loop: BatchTraining, env: VectorReachEnv, saved: dict[str, Any]
) -> None:
    """Seed number ``k``'s checkpoint (its own file, so that it can resume in any batch at this step)."""
    state = {
        "config_hash": config_hash(spec.config),
        "env_steps": agent.env_steps,
        "agent": agent.seed_state(k),
        "loop": loop.seed_state(k),
        "env": env.env_state(k),
        **saved,
    }
    buffer = io.BytesIO()
    torch.save(state, buffer)
    write_file(spec.path(".ckpt"), buffer.getvalue())
    write_manifest(spec, "partial", saved["started"], len(saved["rows"]), saved["history"], agent, agent.env_steps)


def _resume(todo: list[RunSpec], agent: TD3, loop: BatchTraining, env: VectorReachEnv) -> list[dict[str, Any]]:
    """Load the batch's checkpoints, if it has any; returns each seed's saved bookkeeping."""
    saved = [load_checkpoint(spec) for spec in todo]
    if all(s is None for s in saved):
        return []
    steps = {None if s is None else s["env_steps"] for s in saved}
    if len(steps) != 1:
        raise ValueError(
            f"the runs {[s.name for s in todo]} were checkpointed at different steps ({sorted(map(str, steps))}); "
            "train them in separate batches (plan_batches plans them so) or retrain them from the start"
        )
    states = [s for s in saved if s is not None]
    agent.load_seed_states([s["agent"] for s in states])
    loop.load_seed_states([s["loop"] for s in states])
    for k, state in enumerate(states):
        env.set_env_state(k, state["env"])
    return states


def _complete(run: _Run, agent: TD3, k: int) -> None:
    """Write a finished run's log, timing, evaluations, final actor (seed ``k`` of the batch) and
    complete manifest, and drop its checkpoint."""
    spec = run.spec
    fmt = spec.config.log_format
    write_file(spec.path(".csv"), _frame(run.rows, log_columns(fmt), fmt).encode())
    layers = [(w[k].numpy(), b[k, 0].numpy()) for w, b in agent.actor.layers()]
    write_file(spec.path(POLICY_SUFFIX), policy_bytes(layers, agent.max_action))
    seconds = pd.DataFrame(run.timing).to_csv(index=False, float_format="%.6f", lineterminator="\n")
    write_file(spec.path(".timing.csv"), seconds.encode())
    if spec.config.eval_every:
        write_file(spec.path(".eval.csv"), _frame(run.evaluations, EVAL_COLUMNS, fmt).encode())
    if spec.config.diagnostics_every:
        write_file(spec.path(".diagnostics.csv"), _frame(run.diagnostics, DIAGNOSTIC_COLUMNS, "compact").encode())
    write_manifest(spec, "complete", run.started, len(run.rows), run.history, agent)
    remove_file(spec.path(".ckpt"))
    drop_replaced(spec)  # the run that --force replaced
