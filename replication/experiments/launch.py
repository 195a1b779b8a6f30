"""The training front end that every training command shares (``replicate train``, ``grid``, the
studies, ``tune``, ``confirm``): the executor a command names, training runs in parallel and saying
what was done, training one batch in this process with a progress bar, and the checks that come
before any work (a seed block, the committed data).

The command line (:mod:`replication.cli`) parses and dispatches; the policies live here, so that a
script gets the same checks and messages as the command.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING

from replication.experiments.runs import BUSY, RunSpec, lock_path
from replication.experiments.seeds import SEED_BLOCKS

if TYPE_CHECKING:
    from replication.experiments.grid import Executor

__all__ = [
    "check_block_seeds",
    "check_committed",
    "executor",
    "guard_committed",
    "summary_line",
    "train_all",
    "train_here",
    "trial_trainer",
]


def check_block_seeds(seeds: list[int] | None, block: str, command: str) -> list[int] | None:
    """The seeds named, if every one lies in ``block`` of :data:`~replication.experiments.seeds.SEED_BLOCKS`
    (else ValueError, saying how to list them for ``command``); None if none are named."""
    blocks = SEED_BLOCKS[block]
    if seeds and any(seed not in blocks for seed in seeds):  # "--seeds 101" means 1…101: not the pilot's
        first = blocks.start
        raise ValueError(
            f"{command} seeds must lie in {first}–{blocks.stop - 1} (list them, e.g. --seeds {first} {first + 1}); "
            f"got {seeds}"
        )
    return seeds


def guard_committed(
    specs: Sequence[RunSpec], force: bool, replace_committed: bool, state: Callable[[RunSpec], str] | None = None
) -> None:
    """Refuse, before any work, what would write over committed runs without ``replace_committed``
    (:mod:`replication.experiments.guard`): ``force`` on them, or a committed run not complete in the
    tree; ``state`` tells a run's state (default: ours, :func:`~replication.experiments.store.run_state`)."""
    from replication.experiments.guard import check_runs
    from replication.experiments.store import run_state

    check_runs(specs, force, replace_committed, state or run_state)


def check_committed(path: Path, allow_dirty: bool = False) -> None:
    """A confirmatory study trains only from a committed tree and a committed pre-registration
    ``path`` (inside the package's repository): ValueError naming what is not committed, unless
    ``allow_dirty`` (a deviation its manifests record as git_dirty)."""
    from replication.experiments.store import REPO, uncommitted

    if not Path(path).resolve().is_relative_to(REPO):
        raise ValueError(f"the pre-registration {path} must be committed in the package's repository {REPO}")
    dirty = uncommitted(REPO, [path])
    if dirty and not allow_dirty:
        shown = ", ".join(dirty[:5]) + (f" and {len(dirty) - 5} more" if len(dirty) > 5 else "")
        raise ValueError(
            f"the confirmatory study trains only from a committed tree and a committed pre-registration; "
            f"not committed: {shown}. Commit them (or train elsewhere with --allow-dirty, which its manifests "
            "record as git_dirty)"
        )


@contextmanager
def executor(kind: str, address: str | None, jobs: int) -> Iterator[Executor | None]:
    """The executor ``kind`` names ("local": None, run_grid's local processes; "ray": a
    :class:`~replication.experiments.ray_executor.RayExecutor` of ``jobs`` CPUs at ``address``), shut
    down afterwards."""
    if kind == "local":
        if address is not None:
            raise ValueError(f"--address {address} joins a Ray cluster; it needs --executor ray")
        yield None
        return
    from replication.experiments.ray_executor import RayExecutor  # Ray is optional; its absence is reported here

    ray = RayExecutor(address=address, num_cpus=jobs)
    try:
        yield ray
    finally:
        ray.shutdown()


def train_all(
    specs: Sequence[RunSpec],
    jobs: int,
    force: bool = False,
    batch_size: int | None = None,
    on: Executor | None = None,
    replace_committed: bool = False,
) -> list[str]:
    """Train ``specs`` in parallel (:func:`~replication.experiments.grid.run_grid`: complete runs
    skipped unless ``force``) on ``on``; each run's result."""
    from replication.experiments.grid import run_grid

    results = run_grid(
        specs, jobs=jobs, force=force, batch_size=batch_size, executor=on, replace_committed=replace_committed
    )
    return list(results.values())


def summary_line(results: list[str], seconds: float, what: str = "runs") -> str:
    """What a training command did: trained, already complete, left to another process."""
    trained, busy = results.count("trained"), results.count(BUSY)
    others = f", {busy} left to another process training them (rerun once it is done)" if busy else ""
    complete = len(results) - trained - busy
    return f"{len(results)} {what}: {trained} trained, {complete} already complete{others} ({seconds:.1f} s)"


def train_here(specs: list[RunSpec], force: bool, name: str) -> list[str]:
    """Train ``specs`` (one algorithm's seeds) in this process, with a progress bar called ``name``
    (kill -9 stops it): each run's line, its result and who holds it if another process does."""
    from tqdm import tqdm

    from replication.experiments.batch import train_batch
    from replication.experiments.grid import plan_batches
    from replication.experiments.store import run_locks

    done: dict[str, int] = {}
    with tqdm(total=sum(spec.config.episodes for spec in specs), desc=name, unit="ep", disable=None) as bar:

        def progress(run: str, episode: int, row: dict) -> None:
            done[run] = episode
            bar.update(sum(done.values()) - bar.n)
            bar.set_postfix_str(
                f"{run}: score {row['average_score']:.3f}, final distance {row['final_distance']:.3f} m", refresh=False
            )

        # partial runs checkpointed at different steps (a batch killed between its seeds' checkpoints)
        # cannot share a batch: they resume in one batch per step, as the grid plans them
        with run_locks(specs) as (mine, busy):  # one writer per run
            results = {spec.name: BUSY for spec in busy}
            units = [mine] if force or not mine else plan_batches(mine, jobs=1, batch_size=len(mine))
            for unit in [u for u in units if u]:
                results.update(train_batch(unit, force=force, progress=progress))
    return [
        f"{spec.name}: {results[spec.name]}"
        + (f" (another process holds {lock_path(spec)})" if results[spec.name] == BUSY else "")
        for spec in specs
    ]


def trial_trainer(
    jobs: int, force: bool, on: Executor | None, replace_committed: bool
) -> Callable[[list[RunSpec]], None]:
    """How a tuning trial's runs train (:func:`~replication.experiments.tuning.tune`'s ``train``): in
    parallel, refusing to score runs that another process is still training (Optuna would be told a
    wrong value)."""

    def train(specs: list[RunSpec]) -> None:
        from replication.experiments.grid import run_grid

        results = run_grid(specs, jobs=jobs, force=force, executor=on, replace_committed=replace_committed)
        busy = [name for name, result in results.items() if result == BUSY]
        if busy:
            raise ValueError(f"another process is training {busy}; rerun once it is done")

    return train
