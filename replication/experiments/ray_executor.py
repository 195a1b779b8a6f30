"""The grid on a Ray cluster: :class:`RayExecutor`, the runner's
:class:`~replication.experiments.grid.Executor` on Ray.

Ray schedules the units of work of :func:`~replication.experiments.grid.run_grid` (one algorithm, one config,
a batch of seeds), each with ``num_cpus`` = its torch threads, on any node of the cluster. A cluster
has no shared disk by default, so the results travel to the driver:

- a task trains in a scratch folder of its node, after fetching its runs' files (logs, manifests,
  checkpoints) from the driver, so that it resumes wherever the runs stand;
- every file the runner writes or removes there (:func:`~replication.experiments.store.file_listener`) is sent,
  before training goes on, to a small actor pinned to the driver's node (``_ResultSink``),
  which writes it atomically under the path the driver asked for;
- a task whose worker dies is retried by Ray (``max_retries``) and resumes from the last checkpoint
  the driver received: the logs are byte-identical to an uninterrupted local run (tested).

Progress from the tasks goes through the same actor to the grid's progress bar.

Ray is optional (``pip install -e .[ray]``); this module imports it only when an executor is made.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Callable
from concurrent.futures import Future
from dataclasses import replace
from pathlib import Path
from typing import Any

from replication.common.files import atomic_write_bytes
from replication.experiments.runs import RUN_FILES, RunSpec

__all__ = ["RAY_INSTALL_HINT", "RayExecutor", "import_ray"]

WORKER_NICENESS = "RAY_worker_niceness"
"""Ray's setting (an environment variable its raylet reads) for its workers' niceness; 15 by default."""

RAY_INSTALL_HINT = "--executor ray needs Ray: pip install -e '.[ray]' (or pip install 'ray>=2.40')"

TASK_RETRIES = 3
"""How many times Ray reruns a task whose worker died (each rerun resumes from the last checkpoint)."""


def import_ray() -> Any:
    """The ``ray`` module, or a ValueError saying how to install it."""
    try:
        import ray
    except ImportError:
        raise ValueError(RAY_INSTALL_HINT) from None
    return ray


class _ResultSink:
    """Lives on the driver's node: holds the files of the grid's runs and the tasks' progress messages."""

    def __init__(self) -> None:
        self.messages: list[tuple] = []
        self.workers: dict[int, list[str]] = {}

    def read(self, paths: list[str]) -> dict[str, bytes | None]:
        return {p: Path(p).read_bytes() if Path(p).exists() else None for p in paths}

    def write(self, path: str, data: bytes | None) -> None:
        if data is None:
            Path(path).unlink(missing_ok=True)
        else:
            atomic_write_bytes(path, data)

    def progress(self, message: tuple) -> None:
        self.messages.append(message)

    def started(self, pid: int, runs: list[str]) -> None:
        self.workers[pid] = runs

    def finished(self, pid: int) -> None:
        self.workers.pop(pid, None)

    def drain(self) -> tuple[list[tuple], dict[int, list[str]]]:
        messages, self.messages = self.messages, []
        return messages, dict(self.workers)


class _SinkQueue:
    """The progress queue the runner's worker function writes to, forwarding to the sink (no waiting)."""

    def __init__(self, sink: Any) -> None:
        self.sink = sink

    def put(self, message: tuple) -> None:
        self.sink.progress.remote(message)


def _run_task(fn: Callable, specs: list[RunSpec], args: tuple, sink: Any) -> Any:
    """In a Ray worker: fetch the runs' files from the driver, run ``fn(local specs, *args)`` in a
    scratch folder, and send every file change back to the driver as it happens."""
    import ray

    from replication.experiments import grid, store

    scratch = Path(tempfile.mkdtemp(prefix="replication-ray-"))
    try:
        local = [replace(spec, output=scratch / str(i)) for i, spec in enumerate(specs)]
        to_driver = {
            str(mine.path(suffix, replaced)): str(theirs.path(suffix, replaced))
            for mine, theirs in zip(local, specs, strict=True)
            for suffix in RUN_FILES
            for replaced in (False, True)  # with the files a --force keeps until its run completes
        }
        for path, data in ray.get(sink.read.remote(list(to_driver.values()))).items():
            if data is not None:
                mine = next(m for m, t in to_driver.items() if t == path)
                atomic_write_bytes(mine, data)

        def forward(path: Path, data: bytes | None) -> None:
            ray.get(sink.write.remote(to_driver[str(path)], data))  # on the driver's disk before training goes on

        ray.get(sink.started.remote(os.getpid(), [s.name for s in specs]))
        grid.set_progress_queue(_SinkQueue(sink))
        with store.file_listener(forward):
            return fn(local, *args)
    finally:
        sink.finished.remote(os.getpid())
        shutil.rmtree(scratch, ignore_errors=True)


class RayExecutor:
    """Runs the grid's batches as Ray tasks (each with its runs' torch threads as ``num_cpus``), on a
    running cluster (``address``, or ``RAY_ADDRESS``) or on a local Ray of ``num_cpus`` CPUs when
    neither is given.

    ``submit(fn, specs, *args)`` runs ``fn(specs, *args)`` in a task: ``specs`` (a batch of
    :class:`~replication.experiments.runs.RunSpec`) names the runs whose files travel between the driver and the
    task."""

    def __init__(self, address: str | None = None, num_cpus: int | None = None) -> None:
        ray = import_ray()
        address = address or os.environ.get("RAY_ADDRESS") or None
        self._started = not ray.is_initialized()
        if self._started:
            if address is None:
                # A local Ray's workers at the local executor's priority: Ray starts them at niceness 15,
                # where beside any other busy process they barely run (measured beside two trainings: a
                # grid of 4 smoke runs took 194 s on Ray, 16 s on local processes). Set before Ray
                # starts its raylet, which reads it; a cluster keeps its own setting.
                os.environ.setdefault(WORKER_NICENESS, "0")
                ray.init(num_cpus=num_cpus, include_dashboard=False, log_to_driver=False)
            else:
                ray.init(address=address, log_to_driver=False)
        from ray.util.scheduling_strategies import NodeAffinitySchedulingStrategy

        here = NodeAffinitySchedulingStrategy(node_id=ray.get_runtime_context().get_node_id(), soft=False)
        self._ray = ray
        self.sink = ray.remote(num_cpus=0)(_ResultSink).options(scheduling_strategy=here).remote()
        # one task a worker: a process computes in one kernel mode (replication.experiments.kernels)
        self._task = ray.remote(max_retries=TASK_RETRIES, max_calls=1)(_run_task)
        self.workers: dict[int, list[str]] = {}
        """The tasks running at the last :meth:`~replication.experiments.ray_executor.RayExecutor.drain_progress`:
        worker pid → its runs."""
        self._tasks: list[Any] = []

    def submit(self, fn: Callable, specs: list[RunSpec], *args: Any) -> Future:
        driver_specs = [replace(spec, output=Path(spec.output).resolve()) for spec in specs]
        done: Future = Future()

        def settle(ray_future: Future) -> None:
            error = ray_future.exception()
            if error is None:
                done.set_result(ray_future.result())
            else:  # the task's own exception, not Ray's wrapper with its remote traceback
                done.set_exception(getattr(error, "cause", None) or error)

        task = self._task.options(num_cpus=specs[0].config.torch_threads)  # a batch shares one config
        ref = task.remote(fn, driver_specs, args, self.sink)
        self._tasks.append(ref)
        ref.future().add_done_callback(settle)
        return done

    def interrupt(self) -> None:
        """Cancel every task now (their workers are killed; the checkpoints the driver received stay)."""
        for ref in self._tasks:
            self._ray.cancel(ref, force=True)

    def drain_progress(self) -> list[tuple]:
        """The (run, episode, score, distance) messages the tasks have sent since the last call."""
        messages, self.workers = self._ray.get(self.sink.drain.remote())
        return messages

    def shutdown(self) -> None:
        self._ray.kill(self.sink)
        if self._started:
            self._ray.shutdown()
