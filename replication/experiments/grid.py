"""The grid: runs planned into batches (:func:`plan_batches`), trained on local processes or another
:class:`Executor` (Ray: :mod:`replication.experiments.ray_executor`), with progress, locks, and clean
stops on Ctrl-C.
"""

from __future__ import annotations

import math
import multiprocessing
import os
import signal
import threading
import time
from collections.abc import Callable, Iterable
from concurrent.futures import Future, ProcessPoolExecutor
from typing import TYPE_CHECKING, Any, Protocol

from tqdm import tqdm

from replication.common.signals import raise_keyboard_interrupt
from replication.experiments.runs import (
    BUSY,
    RunInTheWay,
    RunSpec,
    config_hash,
    lock_path,
)

if TYPE_CHECKING:
    from multiprocessing.queues import Queue
from replication.experiments.batch import check_batch, train_batch
from replication.experiments.guard import committed_refusals, mend_hint
from replication.experiments.store import checkpoint_step, run_locks, run_state

__all__ = [
    "INTERRUPT_GRACE",
    "MAX_AUTO_BATCH",
    "Executor",
    "LocalProcessExecutor",
    "plan_batches",
    "run_grid",
    "set_progress_queue",
]


class Executor(Protocol):
    """Runs the grid's units of work; a distributed engine only has to provide this (``drain_progress()``,
    returning (run, episode, score, distance) tuples, is optional: without it no progress is shown).

    ``submit(fn, specs, *args)`` runs ``fn(specs, *args)`` somewhere and returns its future: ``specs``
    is one unit (a batch of :class:`~replication.experiments.runs.RunSpec`), whose files an executor without a shared
    disk moves."""

    def submit(self, fn: Callable, specs: list[RunSpec], *args: Any) -> Future: ...

    def shutdown(self) -> None: ...

    # optional: interrupt(), called on Ctrl-C or SIGTERM before shutdown, stops the running tasks now


class LocalProcessExecutor:
    """Tasks in local worker processes (``spawn``: each starts clean, no state shared with the parent).

    Workers report progress through a queue (:meth:`~replication.experiments.grid.LocalProcessExecutor.drain_progress`)
    and exit by themselves if the
    parent dies, so that a killed grid leaves no orphan training the same run twice. With
    ``fresh_workers``, each task has a process of its own (a process computes in one kernel mode:
    :mod:`replication.experiments.kernels`).
    """

    def __init__(self, jobs: int, fresh_workers: bool = False) -> None:
        context = multiprocessing.get_context("spawn")
        self.queue = context.Queue()
        self._pool = ProcessPoolExecutor(
            max_workers=jobs,
            mp_context=context,
            initializer=_init_worker,
            initargs=(self.queue, os.getpid()),
            max_tasks_per_child=1 if fresh_workers else None,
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
        """The (run, episode, score, distance) messages the workers have sent since the last call."""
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


def set_progress_queue(queue: _ProgressQueue) -> None:
    """Where ``_run_in_worker`` sends (run, episode, score, distance) in this worker process."""
    global _progress_queue
    _progress_queue = queue


def _init_worker(queue: Queue[Any], parent: int) -> None:
    """In each worker: keep the progress queue, and exit as soon as the parent process is gone. Ctrl-C
    reaches the whole process group: the parent alone handles it (:meth:`LocalProcessExecutor.interrupt`),
    and a worker stops on its SIGTERM."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _stop_worker)
    set_progress_queue(queue)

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
        step = None if force else checkpoint_step(spec)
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
                checkpoint_step(spec)  # a damaged checkpoint is found now, not in a worker
            states[spec.name] = state
        except RunInTheWay as err:
            blocked.append(err)
    return states, blocked


def run_grid(
    specs: Iterable[RunSpec],
    jobs: int,
    force: bool = False,
    executor: Executor | None = None,
    show_progress: bool = True,
    batch_size: int | None = None,
    replace_committed: bool = False,
) -> dict[str, str]:
    """Train every run of ``specs`` (skipping complete ones unless ``force``) in batches of seeds
    (:func:`plan_batches`), ``jobs`` batches at a time, on ``executor`` (the caller's, which the caller
    shuts down; by default a :class:`LocalProcessExecutor` of ``jobs`` processes, shut down here).
    Committed runs are written over only with ``replace_committed``
    (:func:`~replication.experiments.guard.committed_refusals`): ``force`` on them is a ValueError
    before any work, and a committed run that is not complete is left out like a damaged one.

    Shows one progress bar over all episodes of the grid, with the latest average score and final
    distance. Returns each run's result ("complete", "trained"); a failed batch raises after the others finish.
    """
    specs = list(specs)
    states, blocked = _check_runs(specs, force)
    refused = committed_refusals(specs, states, force, replace_committed)
    for way in refused:
        del states[way.spec.name]
    blocked += refused
    todo = [s for s in specs if states.get(s.name, "complete") != "complete"]
    results = {s.name: "complete" for s in specs if states.get(s.name) == "complete"}
    if blocked and not todo:
        raise blocked[0]
    for way in blocked:
        tqdm.write(f"skipped: {way}\n  {mend_hint(way.spec)}")
    if not todo:
        return results
    with run_locks(todo) as (mine, busy):  # one writer per run: another grid's runs are left to it
        for spec in busy:
            tqdm.write(f"skipped: {spec.name}: another process is training it (it holds {lock_path(spec)})")
            results[spec.name] = BUSY
        trained, failures = _run_units(mine, jobs, force, executor, show_progress, batch_size) if mine else ({}, [])
    results.update(trained)
    failures += [f"{way.spec.name}: not trained: {way}\n    {_hint(way)}" for way in blocked]
    if failures:
        raise RuntimeError("runs failed:\n  " + "\n  ".join(failures))
    return results


def _hint(way: RunInTheWay) -> str:
    """The hint that mends ``way``'s run, indented under the failure it follows."""
    return mend_hint(way.spec).replace("\n  ", "\n    ")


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
    modes = {spec.config.kernels for spec in todo}
    executor = executor or LocalProcessExecutor(jobs, fresh_workers=len(modes) > 1)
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
