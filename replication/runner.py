"""Training runs and the grid: episode logs, manifests, checkpoints, resume, parallel execution.

The files a run leaves (its log, timing, manifest and checkpoint) are described in :mod:`replication.runs`.
Every file is written atomically (temporary file, then rename).
"""

from __future__ import annotations

import hashlib
import io
import json
import multiprocessing
import os
import subprocess
import threading
import time
from collections.abc import Callable, Iterable
from concurrent.futures import Future, ProcessPoolExecutor
from datetime import UTC, datetime
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

import pandas as pd
import torch
from tqdm import tqdm

from replication.agents.algorithms import make_agent
from replication.agents.core import TD3
from replication.env import ReachEnv
from replication.experiment import group_seed
from replication.files import atomic_write_bytes, atomic_write_text
from replication.metrics import episode_summary
from replication.runs import LOG_COLUMNS, RunSpec, config_hash, read_log
from replication.training import EpisodeResult, train_episode

if TYPE_CHECKING:
    from multiprocessing.queues import Queue

__all__ = ["Executor", "LocalProcessExecutor", "run_grid", "run_state", "train_run"]

_REPO = Path(__file__).resolve().parents[1]


def _read_manifest(spec: RunSpec) -> dict | None:
    path = spec.path(".manifest.json")
    if not path.exists():
        return None
    try:
        return json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise ValueError(f"{path} is corrupt ({err}); delete it or rerun with --force") from None


def run_state(spec: RunSpec) -> str:
    """ "complete", "partial" or "missing"; ValueError if the run's files are corrupt or were made by another config."""
    manifest = _read_manifest(spec)
    if manifest is None:
        return "partial" if spec.path(".ckpt").exists() else "missing"
    expected = config_hash(spec.config)
    if manifest.get("config_hash") != expected:
        differing = _differences(manifest.get("config", {}), spec.config.to_dict())
        what = (
            f"a different config (differs in {differing})"
            if differing
            else "older code (same config, another config hash)"
        )
        raise ValueError(
            f"{spec.path('.manifest.json')} was made by {what}; "
            "rerun with --force to replace it, or choose another --output"
        )
    if manifest.get("status") == "complete":
        try:
            log = read_log(spec.path(".csv"))
        except (OSError, ValueError, pd.errors.ParserError) as err:
            raise ValueError(f"{spec.path('.csv')} is missing or corrupt ({err}); rerun with --force") from None
        if len(log) != spec.config.episodes:
            raise ValueError(
                f"{spec.path('.csv')} has {len(log)} episodes, "
                f"its manifest says complete with {spec.config.episodes}; rerun with --force"
            )
        return "complete"
    return "partial"


def _differences(old: dict, new: dict, prefix: str = "") -> list[str]:
    keys = sorted(set(old) | set(new))
    out = []
    for key in keys:
        a, b = old.get(key), new.get(key)
        if isinstance(a, dict) and isinstance(b, dict):
            out += _differences(a, b, f"{prefix}{key}.")
        elif a != b and not (isinstance(a, list) and isinstance(b, (list, tuple)) and list(a) == list(b)):
            out.append(f"{prefix}{key}")
    return out


def _provenance() -> dict:
    lock = _REPO / "environment.lock"
    git: dict[str, Any] = {
        "cwd": _REPO,
        "capture_output": True,
        "text": True,
        "timeout": 10,
        "env": {**os.environ, "GIT_OPTIONAL_LOCKS": "0"},
    }
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], **git).stdout.strip() or None
        dirty = bool(subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], **git).stdout.strip())
    except (OSError, subprocess.SubprocessError):
        commit, dirty = None, None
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
    spec: RunSpec, status: str, started: str, episodes_done: int, history: list[dict], agent: TD3
) -> None:
    manifest = {
        "run": spec.name,
        "profile": spec.profile,
        "group": spec.group,
        "algorithm": spec.algorithm,
        "seed": group_seed(spec.group),
        "status": status,
        "episodes_done": episodes_done,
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
    atomic_write_text(spec.path(".manifest.json"), json.dumps(manifest, indent=2, sort_keys=False) + "\n")


def _frame(rows: list[dict]) -> str:
    return pd.DataFrame(rows, columns=list(LOG_COLUMNS)).to_csv(index=False, float_format="%.9g", lineterminator="\n")


def _episode_row(episode: int, result: EpisodeResult, agent: TD3, rebirths: int) -> dict[str, Any]:
    info = result.final_info
    row: dict[str, Any] = {"episode": episode}
    row.update(episode_summary(result.rewritten, result.distances, [info["final_omega"]], info["outcome"]))
    row.update(
        episode_return=result.episode_return, rebirths=rebirths, env_steps=agent.env_steps, updates=agent.updates
    )
    return row


ProgressCallback = Callable[[str, int, dict], None]


def train_run(spec: RunSpec, force: bool = False, progress: ProgressCallback | None = None) -> str:
    """Train one run to completion, resuming from its checkpoint if it has one. Returns "complete"
    if it was already complete (and not ``force``), else "trained"."""
    if force:
        for suffix in (".csv", ".timing.csv", ".manifest.json", ".ckpt"):
            spec.path(suffix).unlink(missing_ok=True)
    state = run_state(spec)
    if state == "complete":
        return "complete"
    cfg = spec.config
    torch.set_num_threads(cfg.torch_threads)
    seed = group_seed(spec.group)
    env = ReachEnv(cfg.env)
    obs_dim, act_dim = env.observation_space.shape[0], env.action_space.shape[0]
    agent = make_agent(spec.algorithm, obs_dim, act_dim, cfg.env.max_acceleration, cfg.agent, seed=seed)
    rows, timing, started, history = [], [], _now(), []
    checkpoint = spec.path(".ckpt")
    if checkpoint.exists():
        saved = torch.load(checkpoint, weights_only=False)
        if saved["config_hash"] != config_hash(cfg):
            raise ValueError(f"{checkpoint} was made by a different config; rerun with --force")
        agent.load_state_dict(saved["agent"])
        env.set_state(saved["env"])
        rows, timing, started, history = saved["rows"], saved["timing"], saved["started"], saved.get("history", [])
    provenance = _provenance()
    history.append(
        {
            "from_episode": len(rows) + 1,
            "at": _now(),
            "git_commit": provenance["git_commit"],
            "git_dirty": provenance["git_dirty"],
        }
    )
    spec.directory.mkdir(parents=True, exist_ok=True)
    _write_manifest(spec, "partial", started, len(rows), history, agent)
    rewrite = (
        cfg.env.joint_velocity_reward_weight
    )  # the task's reward (Eq. 8) for the metrics; the agent decides what it learns from
    for episode in range(len(rows) + 1, cfg.episodes + 1):
        before = len(getattr(agent, "rebirths", ()))
        start = time.perf_counter()
        result = train_episode(env, agent, rewrite_weight=rewrite, reset_seed=seed if episode == 1 else None)
        rows.append(_episode_row(episode, result, agent, len(getattr(agent, "rebirths", ())) - before))
        timing.append({"episode": episode, "seconds": time.perf_counter() - start})
        if progress is not None:
            progress(spec.name, episode, rows[-1])
        if episode % cfg.checkpoint_every == 0 and episode < cfg.episodes:
            buffer = io.BytesIO()
            snapshot = {
                "config_hash": config_hash(cfg),
                "agent": agent.state_dict(),
                "env": env.get_state(),
                "rows": rows,
                "timing": timing,
                "started": started,
                "history": history,
            }
            torch.save(snapshot, buffer)
            atomic_write_bytes(checkpoint, buffer.getvalue())
            _write_manifest(spec, "partial", started, episode, history, agent)
    atomic_write_text(spec.path(".csv"), _frame(rows))
    atomic_write_text(
        spec.path(".timing.csv"), pd.DataFrame(timing).to_csv(index=False, float_format="%.6f", lineterminator="\n")
    )
    _write_manifest(spec, "complete", started, len(rows), history, agent)
    checkpoint.unlink(missing_ok=True)
    return "trained"


# --- the grid ----------------------------------------------------------------------------------


class Executor(Protocol):
    """Runs independent tasks; a distributed engine only has to provide this (``drain_progress()``,
    returning (run, episode, score, distance) tuples, is optional: without it no progress is shown)."""

    def submit(self, fn: Callable, *args: Any) -> Future: ...

    def shutdown(self) -> None: ...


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

    def submit(self, fn: Callable, *args: Any) -> Future:
        return self._pool.submit(fn, *args)

    def drain_progress(self) -> list[tuple]:
        messages = []
        while not self.queue.empty():
            messages.append(self.queue.get())
        return messages

    def shutdown(self) -> None:
        self._pool.shutdown(cancel_futures=True)


_progress_queue: Queue[Any] | None = None


def _init_worker(queue: Queue[Any], parent: int) -> None:
    """In each worker: keep the progress queue, and exit as soon as the parent process is gone."""
    global _progress_queue
    _progress_queue = queue

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(0.5)
        os._exit(1)

    threading.Thread(target=watch, daemon=True).start()


def _run_in_worker(spec: RunSpec, force: bool) -> str:
    def report(name: str, episode: int, row: dict) -> None:
        if _progress_queue is not None:
            _progress_queue.put((name, episode, row["average_score"], row["final_distance"]))

    return train_run(spec, force=force, progress=report)


def run_grid(
    specs: Iterable[RunSpec],
    jobs: int,
    force: bool = False,
    executor: Executor | None = None,
    show_progress: bool = True,
) -> dict[str, str]:
    """Train every run of ``specs`` (skipping complete ones unless ``force``), ``jobs`` at a time.

    Shows one progress bar over all episodes of the grid, with the latest average score and final
    distance. Returns each run's result ("complete", "trained"); a failed run raises after the others finish.
    """
    specs = list(specs)
    states = {spec.name: ("missing" if force else run_state(spec)) for spec in specs}  # checks every run first
    todo = [s for s in specs if states[s.name] != "complete"]
    results = {s.name: "complete" for s in specs if states[s.name] == "complete"}
    if not todo:
        return results
    executor = executor or LocalProcessExecutor(jobs)
    total = sum(s.config.episodes for s in todo)
    bar = tqdm(total=total, desc=f"grid ({len(todo)} runs)", unit="ep", disable=not show_progress, smoothing=0.05)
    done_episodes: dict[str, int] = {}
    try:
        futures = {executor.submit(_run_in_worker, spec, force): spec for spec in todo}
        pending = set(futures)
        failures = []
        while pending:
            for name, episode, score, distance in getattr(executor, "drain_progress", list)():
                bar.update(episode - done_episodes.get(name, 0))
                done_episodes[name] = episode
                bar.set_postfix_str(f"{name}: score {score:.3f}, final distance {distance:.3f} m", refresh=False)
            for future in [f for f in pending if f.done()]:
                pending.discard(future)
                spec = futures[future]
                try:
                    results[spec.name] = future.result()
                except Exception as err:
                    failures.append(f"{spec.name}: {type(err).__name__}: {err}")
            time.sleep(0.1)
    finally:
        bar.close()
        executor.shutdown()
    if failures:
        raise RuntimeError("runs failed:\n  " + "\n  ".join(failures))
    return results
