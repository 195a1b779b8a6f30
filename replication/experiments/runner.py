"""Training runs and the grid: episode logs, manifests, checkpoints, resume, parallel execution.

The files a run leaves (its log, timing, manifest and checkpoint) are described in :mod:`replication.experiments.runs`.
Every file is written atomically (temporary file, then rename).
"""

from __future__ import annotations

import hashlib
import io
import json
import math
import multiprocessing
import os
import signal
import subprocess
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import Future, ProcessPoolExecutor
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass, field
from datetime import UTC, datetime
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
import pandas as pd
import torch
from filelock import FileLock, Timeout
from gymnasium.vector import AutoresetMode
from tqdm import tqdm

from replication.common.files import atomic_write_bytes, stored_bytes
from replication.common.signals import raise_keyboard_interrupt
from replication.domain.agents.algorithms import make_agent
from replication.domain.agents.core import TD3
from replication.domain.env import VectorReachEnv
from replication.domain.env.reach import action_space, observation_space
from replication.domain.metrics import episode_summary
from replication.domain.policy import POLICY_SUFFIX, policy_bytes
from replication.experiments.design import group_seed
from replication.experiments.evaluation import evaluate, evaluation_targets
from replication.experiments.malloc import retain_freed_memory
from replication.experiments.runs import (
    ADDED_FIELDS,
    BUSY,
    EVAL_COLUMNS,
    LOG_COLUMNS,
    RESULT_NEUTRAL_FIELDS,
    RUN_FILES,
    RunConfig,
    RunInTheWay,
    RunSpec,
    config_hash,
    lock_path,
    read_log,
)
from replication.experiments.training import BatchTraining, EpisodeResult

if TYPE_CHECKING:
    from multiprocessing.queues import Queue

__all__ = [
    "MAX_AUTO_BATCH",
    "Executor",
    "FileListener",
    "LocalProcessExecutor",
    "check_batch",
    "config_differences",
    "file_listener",
    "plan_batches",
    "run_grid",
    "run_locks",
    "run_state",
    "train_batch",
    "train_run",
]

_REPO = Path(__file__).resolve().parents[2]

FileListener = Callable[[Path, "bytes | None"], None]
"""Told of every change to a run's files: (path, its new bytes), or (path, None) when it is removed."""

_listener: FileListener | None = None


@contextmanager
def file_listener(listener: FileListener) -> Iterator[None]:
    """Within this block, every file the runner writes or removes is also reported to ``listener``,
    after the change (a remote executor forwards them to the machine that holds the results)."""
    global _listener
    previous, _listener = _listener, listener
    try:
        yield
    finally:
        _listener = previous


def _write_file(path: Path, data: bytes) -> None:
    _write_stored(path, stored_bytes(path, data))  # gzipped for a compressed run's .csv.gz


def _write_stored(path: Path, stored: bytes) -> None:
    """Write bytes as they are to lie on disk (a copy of a file, compressed or not)."""
    atomic_write_bytes(path, stored)
    if _listener is not None:
        _listener(path, stored)


def _remove_file(path: Path) -> None:
    path.unlink(missing_ok=True)
    if _listener is not None:
        _listener(path, None)


def _read_manifest(spec: RunSpec) -> dict | None:
    path = spec.path(".manifest.json")
    if not path.exists():
        return None
    try:
        manifest = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise RunInTheWay(spec, f"{path} is corrupt ({err})") from None
    if not isinstance(manifest, dict):
        raise RunInTheWay(spec, f"{path} is corrupt (a JSON {type(manifest).__name__}, not an object)")
    return manifest


def run_state(spec: RunSpec) -> str:
    """ "complete", "partial" or "missing"; ValueError if the run's files are corrupt or were made by another config."""
    manifest = _read_manifest(spec)
    checkpointed = spec.path(".ckpt").exists()
    if manifest is None:
        return "partial" if checkpointed else "missing"
    if manifest.get("status") != "complete" and manifest.get("episodes_done") == 0 and not checkpointed:
        return "missing"  # a start that failed or was killed before its first checkpoint left nothing to keep
    expected = config_hash(spec.config)
    if manifest.get("config_hash") != expected:
        differing = config_differences(manifest.get("config", {}), spec.config.to_dict())
        changes = "; ".join(f"{k}: {a!r} there, {b!r} asked for" for k, (a, b) in differing.items())
        what = f"a different config ({changes})" if differing else "older code (same config, another config hash)"
        raise RunInTheWay(spec, f"{spec.path('.manifest.json')} was made by {what}")
    if manifest.get("status") == "complete":
        try:
            log = read_log(spec.path(".csv"))
        except (OSError, ValueError, pd.errors.ParserError) as err:
            raise RunInTheWay(spec, f"{spec.path('.csv')} is missing or corrupt ({err})") from None
        if len(log) != spec.config.episodes:
            raise RunInTheWay(
                spec,
                f"{spec.path('.csv')} has {len(log)} episodes, its manifest says complete with {spec.config.episodes}",
            )
        return "complete"
    return "partial"


def config_differences(old: dict, new: dict) -> dict[str, tuple[Any, Any]]:
    """The fields (``section.name``) whose values differ between a manifest's config ``old`` and
    ``new``, with both values. A field that ``old`` lacks because it was added later
    (:data:`~replication.experiments.runs.ADDED_FIELDS`) has its former value there, as :func:`config_hash` has."""
    flat_old, flat_new = _flat(old), _flat(new)
    for name, former in ADDED_FIELDS.items():
        flat_old.setdefault(name, former)
    return {
        key: (flat_old.get(key), flat_new.get(key))
        for key in sorted(set(flat_old) | set(flat_new))
        if key not in RESULT_NEUTRAL_FIELDS and _plain(flat_old.get(key)) != _plain(flat_new.get(key))
    }


def _flat(config: dict, prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in config.items():
        if isinstance(value, dict):
            out.update(_flat(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def _plain(value: Any) -> Any:
    """Lists and tuples compare alike (JSON has no tuples)."""
    return list(value) if isinstance(value, (list, tuple)) else value


def git_state(repo: Path) -> tuple[str | None, bool | None]:
    """The commit checked out in `repo` and whether its code differs from that commit.

    Files under ``data/`` are outputs (a tuning search rewrites its committed database as it goes), so
    changes there do not make the code dirty; untracked files never do. ``(None, None)`` without git.
    """
    git: dict[str, Any] = {
        "cwd": repo,
        "capture_output": True,
        "text": True,
        "timeout": 10,
        "env": {**os.environ, "GIT_OPTIONAL_LOCKS": "0"},
    }
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], **git).stdout.strip() or None
        status = ["git", "status", "--porcelain", "--untracked-files=no", "--", ".", ":(exclude)data"]
        dirty = bool(subprocess.run(status, **git).stdout.strip())
    except (OSError, subprocess.SubprocessError):
        return None, None
    return commit, (dirty if commit else None)


def _provenance() -> dict:
    lock = _REPO / "environment.lock"
    commit, dirty = git_state(_REPO)
    packages: dict[str, str | None] = {}
    for name in ("torch", "numpy", "gymnasium", "sympy", "pandas"):
        try:
            packages[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            packages[name] = None
    return {
        "git_commit": commit,
        "git_dirty": dirty,
        "environment_lock_sha256": hashlib.sha256(lock.read_bytes()).hexdigest() if lock.exists() else None,
        "packages": packages,
    }


def _now() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds")


def _write_manifest(
    spec: RunSpec,
    status: str,
    started: str,
    episodes_done: int,
    history: list[dict],
    agent: TD3,
    checkpoint_env_steps: int | None = None,
) -> None:
    manifest = {
        "run": spec.name,
        "profile": spec.profile,
        "group": spec.group,
        "algorithm": spec.algorithm,
        "seed": group_seed(spec.group),
        "status": status,
        "episodes_done": episodes_done,
        "checkpoint_env_steps": checkpoint_env_steps,  # where a partial run resumes
        "config_hash": config_hash(spec.config),
        "config": spec.config.to_dict(),
        "effective": {  # what the algorithm actually uses where it overrides the config (DDPG)
            "n_critics": agent.n_critics,
            "policy_delay": agent.delay,
            "target_policy_smoothing": agent.smoothing,
        },
        "log_columns": LOG_COLUMNS,
        "started": started,
        "finished": _now() if status == "complete" else None,
        "sessions": history,  # one entry per start or resume: from which episode, with which code
        **_provenance(),
    }
    _write_file(spec.path(".manifest.json"), (json.dumps(manifest, indent=2, sort_keys=False) + "\n").encode())


def _frame(rows: list[dict], columns: dict[str, str] = LOG_COLUMNS) -> str:
    return pd.DataFrame(rows, columns=list(columns)).to_csv(index=False, float_format="%.9g", lineterminator="\n")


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
    started: str = field(default_factory=lambda: _now())
    history: list[dict] = field(default_factory=list)
    seconds: float = 0.0
    """Wall-clock share of the running episode."""
    rebirths: int = 0
    """The agent's rebirth count for this seed when its running episode started."""
    evaluations: list[dict] = field(default_factory=list)
    """Rows of the evaluation log so far (:data:`~replication.experiments.runs.EVAL_COLUMNS`)."""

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

    def saved(self) -> dict[str, Any]:
        return {
            "rows": self.rows,
            "timing": self.timing,
            "started": self.started,
            "history": self.history,
            "evaluations": self.evaluations,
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

    The seeds train in lockstep on stacked networks (:mod:`replication.domain.agents`); each writes its own
    episode log, timing and manifest, exactly as if it had trained alone (tested). A seed that
    finishes first keeps stepping, without logging, until the batch's last seed is done. Checkpoints
    (one file per seed) are written every ``checkpoint_every × max_steps`` environment steps; a batch
    resumes when all its partial seeds were checkpointed at the same step. A seed's timing is its
    share (1/S) of the batch's wall-clock time over its episode. ``on_complete`` sees the agent when a
    run completes: that seed's networks are then its run's final ones (:mod:`replication.publish.animation`).
    """
    check_batch(specs)
    cfg = specs[0].config
    seeds = [group_seed(spec.group) for spec in specs]
    VectorReachEnv(len(specs), cfg.env).reset(seed=seeds)  # a task that cannot be set up fails before any file goes
    if not force:
        return _train_batch(specs, progress, on_complete)
    try:
        for spec in specs:
            _set_aside(spec)
        return _train_batch(specs, progress, on_complete)
    except BaseException:  # an error or an interrupt: the replaced runs come back as they were
        for spec in specs:
            _restore_replaced(spec)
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
    # the task's reward (Eq. 8) for the metrics; the agent's config decides what it learns from
    loop = BatchTraining(env, agent, rewrite_weight=cfg.env.joint_velocity_reward_weight, reset_seeds=seeds)
    for run, state in zip(runs, _resume([r.spec for r in runs], agent, loop, env), strict=False):
        run.restore(state)
    targets = np.stack([evaluation_targets(cfg.env, seed, cfg.eval_targets) for seed in seeds])
    provenance = _provenance()
    for k, run in enumerate(runs):
        session = {"from_episode": len(run.rows) + 1, "at": _now(), "batch": [r.spec.group for r in runs]}
        run.history.append({**session, "git_commit": provenance["git_commit"], "git_dirty": provenance["git_dirty"]})
        run.rebirths = _rebirth_count(agent, k)
        run.spec.directory.mkdir(parents=True, exist_ok=True)
        _write_manifest(run.spec, "partial", run.started, len(run.rows), run.history, agent)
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
        if cfg.eval_every and agent.env_steps % (cfg.eval_every * cfg.env.max_steps) == 0:
            _evaluate(runs, agent, targets)
        if agent.env_steps % every == 0:
            for k, run in enumerate(runs):
                if not run.done:
                    _write_checkpoint(run.spec, k, agent, loop, env, run.saved())
    return results


def _evaluate(runs: list[_Run], agent: TD3, targets: np.ndarray) -> None:
    """Evaluation episodes of every seed on its ``targets`` (S, M, 3), logged for the unfinished runs."""
    for run, rows in zip(runs, evaluate(agent.policy, runs[0].spec.config.env, targets), strict=True):
        if not run.done:
            steps = {"env_steps": agent.env_steps, "episodes": len(run.rows)}
            run.evaluations += [{**steps, **row} for row in rows]


def _has_replaced(spec: RunSpec) -> bool:
    """Whether a ``--force`` set files of ``spec`` aside that are still waiting for the new run."""
    return any(spec.path(suffix, replaced=True).exists() for suffix in RUN_FILES)


def _set_aside(spec: RunSpec) -> None:
    """``--force``: the run's files move aside (:meth:`RunSpec.path` with ``replaced``) until the new run
    completes, so that nothing is lost if it does not. Copies left by a forced start that was killed
    stay: they hold the last complete run, and the files beside them are that start's partial ones."""
    _remove_file(spec.path(".ckpt"))  # a retrain starts afresh
    keep = not _has_replaced(spec)
    for suffix in RUN_FILES:
        path = spec.path(suffix)
        if path.exists():
            if keep:
                _write_stored(spec.path(suffix, replaced=True), path.read_bytes())
            _remove_file(path)


def _restore_replaced(spec: RunSpec) -> None:
    """Undo :func:`_set_aside` for a run that did not complete: its partial files go, the old ones return."""
    if not _has_replaced(spec):
        return  # nothing was set aside, or the new run completed
    for suffix in RUN_FILES:
        _remove_file(spec.path(suffix))
        aside = spec.path(suffix, replaced=True)
        if aside.exists():
            _write_stored(spec.path(suffix), aside.read_bytes())
            _remove_file(aside)


def _drop_replaced(spec: RunSpec) -> None:
    for suffix in RUN_FILES:
        aside = spec.path(suffix, replaced=True)
        if aside.exists():
            _remove_file(aside)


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
    _write_file(spec.path(".ckpt"), buffer.getvalue())
    _write_manifest(spec, "partial", saved["started"], len(saved["rows"]), saved["history"], agent, agent.env_steps)


def _resume(todo: list[RunSpec], agent: TD3, loop: BatchTraining, env: VectorReachEnv) -> list[dict[str, Any]]:
    """Load the batch's checkpoints, if it has any; returns each seed's saved bookkeeping."""
    saved = [_load_checkpoint(spec) for spec in todo]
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


def _checkpoint_step(spec: RunSpec) -> int | None:
    """The environment step at which a partial run's checkpoint resumes, read from the checkpoint itself
    (its tensors mapped, not read): a kill between a checkpoint and its manifest leaves the manifest a
    checkpoint behind. None without a checkpoint."""
    path = spec.path(".ckpt")
    return int(_read_checkpoint(spec, mmap=True)["env_steps"]) if path.exists() else None


def _load_checkpoint(spec: RunSpec) -> dict[str, Any] | None:
    path = spec.path(".ckpt")
    if not path.exists():
        return None
    saved = _read_checkpoint(spec)
    if saved["config_hash"] != config_hash(spec.config):
        raise RunInTheWay(spec, f"{path} was made by a different config")
    return saved


def _read_checkpoint(spec: RunSpec, mmap: bool = False) -> dict[str, Any]:
    """A run's checkpoint; RunInTheWay naming the file if it is truncated or not one of ours."""
    path = spec.path(".ckpt")
    try:
        saved = torch.load(path, mmap=mmap, weights_only=False)
    except Exception as err:  # torch reports a damaged zip archive as RuntimeError, a foreign pickle otherwise
        first = str(err).split(". ")[0]  # torch's message goes on about how checkpoints get damaged
        raise RunInTheWay(spec, f"{path} is truncated or not a checkpoint of this package ({first})") from None
    if not isinstance(saved, dict) or not {"config_hash", "env_steps"} <= set(saved):
        raise RunInTheWay(spec, f"{path} is not a checkpoint of this package")
    return saved


def _complete(run: _Run, agent: TD3, k: int) -> None:
    """Write a finished run's log, timing, evaluations, final actor (seed ``k`` of the batch) and
    complete manifest, and drop its checkpoint."""
    spec = run.spec
    _write_file(spec.path(".csv"), _frame(run.rows).encode())
    layers = [(w[k].numpy(), b[k, 0].numpy()) for w, b in agent.actor.layers()]
    _write_file(spec.path(POLICY_SUFFIX), policy_bytes(layers, agent.max_action))
    seconds = pd.DataFrame(run.timing).to_csv(index=False, float_format="%.6f", lineterminator="\n")
    _write_file(spec.path(".timing.csv"), seconds.encode())
    if spec.config.eval_every:
        _write_file(spec.path(".eval.csv"), _frame(run.evaluations, EVAL_COLUMNS).encode())
    _write_manifest(spec, "complete", run.started, len(run.rows), run.history, agent)
    _remove_file(spec.path(".ckpt"))
    _drop_replaced(spec)  # the run that --force replaced


# --- the grid ----------------------------------------------------------------------------------


class Executor(Protocol):
    """Runs the grid's units of work; a distributed engine only has to provide this (``drain_progress()``,
    returning (run, episode, score, distance) tuples, is optional: without it no progress is shown).

    ``submit(fn, specs, *args)`` runs ``fn(specs, *args)`` somewhere and returns its future: ``specs``
    is one unit (a batch of :class:`RunSpec`), whose files an executor without a shared disk moves."""

    def submit(self, fn: Callable, specs: list[RunSpec], *args: Any) -> Future: ...

    def shutdown(self) -> None: ...

    # optional: interrupt(), called on Ctrl-C or SIGTERM before shutdown, stops the running tasks now


class LocalProcessExecutor:
    """Tasks in local worker processes (``spawn``: each starts clean, no state shared with the parent).

    Workers report progress through a queue (:meth:`drain_progress`) and exit by themselves if the
    parent dies, so that a killed grid leaves no orphan training the same run twice.
    """

    def __init__(self, jobs: int) -> None:
        context = multiprocessing.get_context("spawn")
        self.queue = context.Queue()
        self._pool = ProcessPoolExecutor(
            max_workers=jobs, mp_context=context, initializer=_init_worker, initargs=(self.queue, os.getpid())
        )

    def submit(self, fn: Callable, specs: list[RunSpec], *args: Any) -> Future:
        if threading.current_thread() is not threading.main_thread():  # signals are the main thread's
            return self._pool.submit(fn, specs, *args)
        # a worker starts with Ctrl-C ignored (inherited), not only once its initializer has run
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
        try:
            return self._pool.submit(fn, specs, *args)
        finally:
            signal.signal(signal.SIGINT, previous)

    def drain_progress(self) -> list[tuple]:
        messages = []
        while not self.queue.empty():
            messages.append(self.queue.get())
        return messages

    def interrupt(self) -> None:
        """Stop every worker now (SIGTERM: a forced run puts back the run it replaces; after a grace
        period SIGKILL), so that an interrupted grid exits at once. Checkpoints written stay."""
        processes = list(getattr(self._pool, "_processes", {}).values())  # ProcessPoolExecutor's own
        for process in processes:
            process.terminate()
        deadline = time.monotonic() + INTERRUPT_GRACE
        for process in processes:
            process.join(max(0.0, deadline - time.monotonic()))
            if process.is_alive():
                process.kill()
        self._pool.shutdown(wait=False, cancel_futures=True)

    def shutdown(self) -> None:
        self._pool.shutdown(cancel_futures=True)


INTERRUPT_GRACE = 5.0
"""Seconds an interrupted worker has to put back what a ``--force`` set aside before it is killed."""


class _ProgressQueue(Protocol):
    def put(self, message: tuple) -> None: ...


_progress_queue: _ProgressQueue | None = None


def _set_progress_queue(queue: _ProgressQueue) -> None:
    """Where :func:`_run_in_worker` sends (run, episode, score, distance) in this worker process."""
    global _progress_queue
    _progress_queue = queue


def _init_worker(queue: Queue[Any], parent: int) -> None:
    """In each worker: keep the progress queue, and exit as soon as the parent process is gone. Ctrl-C
    reaches the whole process group: the parent alone handles it (:meth:`LocalProcessExecutor.interrupt`),
    and a worker stops on its SIGTERM."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _stop_worker)
    _set_progress_queue(queue)

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(0.5)
        os._exit(1)

    threading.Thread(target=watch, daemon=True).start()


_training = False
"""Whether this worker is training a batch now (its SIGTERM then stops the batch cleanly)."""


def _stop_worker(signum: int, frame: object) -> None:
    """A worker's SIGTERM: stop the batch as Ctrl-C does (a forced run puts back the run it
    replaces), or, idle between batches, exit at once and quietly."""
    if not _training:
        os._exit(0)
    raise_keyboard_interrupt(signum, frame)


def _run_in_worker(specs: list[RunSpec], force: bool) -> dict[str, str]:
    global _training

    def report(name: str, episode: int, row: dict) -> None:
        if _progress_queue is not None:
            _progress_queue.put((name, episode, row["average_score"], row["final_distance"]))

    _training = True
    try:
        return train_batch(specs, force=force, progress=report)
    finally:
        _training = False


MAX_AUTO_BATCH = 32
"""The largest batch :func:`plan_batches` forms by itself (a batch's memory and its idle seeds grow with it)."""


def plan_batches(
    specs: list[RunSpec], jobs: int, batch_size: int | None = None, force: bool = False
) -> list[list[RunSpec]]:
    """The units of work of a grid: runs that can share a batch (one algorithm, one config, partial
    runs checkpointed at the same step, unless ``force`` restarts them all), in batches of
    ``batch_size`` seeds, or by default as large as keeps ``jobs`` workers busy (at most
    :data:`MAX_AUTO_BATCH`)."""
    if batch_size is not None and (isinstance(batch_size, bool) or not isinstance(batch_size, int) or batch_size < 1):
        raise ValueError(f"batch size must be a positive integer, got {batch_size!r}")
    families: dict[tuple, list[RunSpec]] = {}
    for spec in specs:
        step = None if force else _checkpoint_step(spec)
        key = (spec.algorithm, config_hash(spec.config), str(spec.output), spec.profile, step)
        families.setdefault(key, []).append(spec)
    batches_per_family = math.ceil(jobs / len(families))  # enough units to keep every worker busy
    units = []
    for members in families.values():
        size = batch_size or min(MAX_AUTO_BATCH, math.ceil(len(members) / batches_per_family))
        units += [members[i : i + size] for i in range(0, len(members), size)]
    return units


def _stop_quietly(stop: Callable[[], None]) -> None:
    """Stop the executor's workers; a second Ctrl-C does not cut it short, and an error in it (Ray,
    interrupted too) is one line: the interrupt is what the user sees."""
    main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
    try:
        stop()
    except Exception as err:
        tqdm.write(f"(stopping the workers: {type(err).__name__}: {err})")
    finally:
        if main:
            signal.signal(signal.SIGINT, previous)


def _check_runs(specs: list[RunSpec], force: bool) -> tuple[dict[str, str], list[RunInTheWay]]:
    """Every run's state (:func:`run_state`; "missing" for all with ``force``), checked before any
    trains, and the runs whose files are in the way: those are left out, and the others still train."""
    states: dict[str, str] = {}
    blocked: list[RunInTheWay] = []
    for spec in specs:
        try:
            state = "missing" if force else run_state(spec)
            if not force:
                _checkpoint_step(spec)  # a damaged checkpoint is found now, not in a worker
            states[spec.name] = state
        except RunInTheWay as err:
            blocked.append(err)
    return states, blocked


@contextmanager
def run_locks(specs: list[RunSpec]) -> Iterator[tuple[list[RunSpec], list[RunSpec]]]:
    """Hold the lock of each run that no other process is training (an advisory lock of the operating
    system: released when its process ends, so a run killed with SIGKILL blocks nothing). Yields
    (the runs now held, the runs another process holds); the held ones are released on leaving."""
    with ExitStack() as held:
        mine, busy = [], []
        for spec in specs:
            spec.directory.mkdir(parents=True, exist_ok=True)
            try:
                held.enter_context(FileLock(lock_path(spec)).acquire(timeout=0))
                mine.append(spec)
            except Timeout:
                busy.append(spec)
        yield mine, busy


def run_grid(
    specs: Iterable[RunSpec],
    jobs: int,
    force: bool = False,
    executor: Executor | None = None,
    show_progress: bool = True,
    batch_size: int | None = None,
) -> dict[str, str]:
    """Train every run of ``specs`` (skipping complete ones unless ``force``) in batches of seeds
    (:func:`plan_batches`), ``jobs`` batches at a time, on ``executor`` (the caller's, which the caller
    shuts down; by default a :class:`LocalProcessExecutor` of ``jobs`` processes, shut down here).

    Shows one progress bar over all episodes of the grid, with the latest average score and final
    distance. Returns each run's result ("complete", "trained"); a failed batch raises after the others finish.
    """
    specs = list(specs)
    states, blocked = _check_runs(specs, force)
    todo = [s for s in specs if states.get(s.name, "complete") != "complete"]
    results = {s.name: "complete" for s in specs if states.get(s.name) == "complete"}
    if blocked and not todo:
        raise blocked[0]
    for way in blocked:
        tqdm.write(f"skipped: {way}")
    if not todo:
        return results
    with run_locks(todo) as (mine, busy):  # one writer per run: another grid's runs are left to it
        for spec in busy:
            tqdm.write(f"skipped: {spec.name}: another process is training it (it holds {lock_path(spec)})")
            results[spec.name] = BUSY
        trained, failures = _run_units(mine, jobs, force, executor, show_progress, batch_size) if mine else ({}, [])
    results.update(trained)
    failures += [f"{way.spec.name}: not trained: {way}" for way in blocked]
    if failures:
        raise RuntimeError("runs failed:\n  " + "\n  ".join(failures))
    return results


def _run_units(
    todo: list[RunSpec],
    jobs: int,
    force: bool,
    executor: Executor | None,
    show_progress: bool,
    batch_size: int | None,
) -> tuple[dict[str, str], list[str]]:
    """Train ``todo`` (runs this process holds) in batches on ``executor``: each run's result, and the
    failed batches' errors (the other batches finish)."""
    results: dict[str, str] = {}
    units = plan_batches(todo, jobs, batch_size, force)
    for unit in units:
        check_batch(unit)
    owned = executor is None
    executor = executor or LocalProcessExecutor(jobs)
    total = sum(s.config.episodes for s in todo)
    largest = max(len(u) for u in units)
    description = f"grid ({len(todo)} runs in {len(units)} batches of up to {largest} seeds)"
    bar = tqdm(total=total, desc=description, unit="ep", disable=not show_progress, smoothing=0.05)
    done_episodes: dict[str, int] = {}
    try:
        futures = {executor.submit(_run_in_worker, unit, force): unit for unit in units}
        pending = set(futures)
        failures = []
        while pending:
            for name, episode, score, distance in getattr(executor, "drain_progress", list)():
                bar.update(episode - done_episodes.get(name, 0))
                done_episodes[name] = episode
                bar.set_postfix_str(f"{name}: score {score:.3f}, final distance {distance:.3f} m", refresh=False)
            for future in [f for f in pending if f.done()]:
                pending.discard(future)
                unit = futures[future]
                try:
                    results.update(future.result())
                except Exception as err:
                    failures.append(f"{', '.join(s.name for s in unit)}: {type(err).__name__}: {err}")
            time.sleep(0.1)
    except KeyboardInterrupt:  # Ctrl-C or SIGTERM: the workers stop now, what they checkpointed stays
        bar.close()
        stop = getattr(executor, "interrupt", None)
        if stop is not None:
            _stop_quietly(stop)
        raise
    finally:
        bar.close()
        if owned:
            executor.shutdown()
    return results, failures
