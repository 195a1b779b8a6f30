"""The run store: what a run has left on disk and how it is written. Its state (missing, partial,
complete), manifests with provenance, checkpoints, the files a ``--force`` keeps aside, and the lock that
makes one process the writer of a run. Every file is written atomically (temporary file, then rename);
the files themselves are described in :mod:`replication.experiments.runs`.
"""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
from collections.abc import Callable, Iterator, Sequence
from contextlib import ExitStack, contextmanager
from datetime import UTC, datetime
from importlib import metadata
from pathlib import Path
from typing import Any

import pandas as pd
import torch
from filelock import FileLock, Timeout

from replication.common.files import atomic_write_bytes, stored_bytes
from replication.domain.agents.core import TD3
from replication.experiments.kernels import kernel_state
from replication.experiments.runs import (
    ADDED_FIELDS,
    LOG_COLUMNS,
    RESULT_NEUTRAL_FIELDS,
    RUN_FILES,
    RunInTheWay,
    RunSpec,
    config_hash,
    lock_path,
    log_columns,
    read_log,
)
from replication.experiments.seeds import group_seed

__all__ = [
    "FileListener",
    "checkpoint_step",
    "config_differences",
    "drop_replaced",
    "file_listener",
    "git_state",
    "load_checkpoint",
    "remove_file",
    "restore_replaced",
    "run_locks",
    "run_provenance",
    "run_state",
    "set_aside",
    "utc_now",
    "write_file",
    "write_manifest",
]


REPO = Path(__file__).resolve().parents[2]
"""The checkout the package runs from (its manifests record its commit)."""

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


def write_file(path: Path, data: bytes) -> None:
    _write_stored(path, stored_bytes(path, data))  # compressed for a compressed run's .csv.xz


def _write_stored(path: Path, stored: bytes) -> None:
    """Write bytes as they are to lie on disk (a copy of a file, compressed or not)."""
    atomic_write_bytes(path, stored)
    if _listener is not None:
        _listener(path, stored)


def remove_file(path: Path) -> None:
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
    (:data:`~replication.experiments.runs.ADDED_FIELDS`) has its former value there, as
    :func:`~replication.experiments.runs.config_hash` has."""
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


def uncommitted(repo: Path, paths: Sequence[str | Path] = ()) -> list[str]:
    """What stands between ``repo`` and its commit, for work that must train from a committed tree
    (the confirmatory study): changed or untracked files outside ``data/`` (ignored ones aside), and
    each of ``paths`` (e.g. the pre-registration, inside ``data/``) that is untracked or changed. An
    empty list: clean. ValueError where git cannot tell (no repository, no git)."""
    # a fresh checkout's first status refreshes git's index (every file's stat): slow on a busy machine
    git: dict[str, Any] = {"cwd": repo, "capture_output": True, "text": True, "timeout": 120}
    try:
        status = subprocess.run(["git", "status", "--porcelain", "--", ".", ":(exclude)data"], **git)
        named = [str(Path(p).resolve().relative_to(repo.resolve())) for p in paths]
        tracked = subprocess.run(["git", "ls-files", "--", *named], **git) if named else None
        changed = subprocess.run(["git", "diff", "--name-only", "HEAD", "--", *named], **git) if named else None
    except (OSError, subprocess.SubprocessError) as err:
        raise ValueError(f"git cannot say whether {repo} is committed ({err})") from None
    if status.returncode:
        raise ValueError(f"git cannot say whether {repo} is committed: {status.stderr.strip()}")
    dirty = [line[3:] for line in status.stdout.splitlines()]
    if tracked is not None and changed is not None:
        known = set(tracked.stdout.split())
        dirty += [f"{p} (not committed)" for p in named if p not in known]
        dirty += [f"{p} (changed since the commit)" for p in changed.stdout.split()]
    return dirty


def _cpu() -> dict[str, str]:
    """The CPU a run trained on: its model name and the vector instructions torch's kernels use (a
    retrain on another kind of CPU can take other kernels, whose rounding training amplifies)."""
    model = ""
    try:
        model = next(
            (
                line.split(":", 1)[1].strip()
                for line in Path("/proc/cpuinfo").read_text().splitlines()
                if line.startswith("model name")
            ),
            "",
        )
    except OSError:
        pass
    import platform

    return {"model": model or platform.processor(), **_kernels()}


def _kernels() -> dict[str, str]:
    """The kernels the process computes with (:func:`~replication.experiments.kernels.kernel_state`),
    under the manifest's older name for ATen's capability."""
    state = kernel_state()
    return {"torch_capability": state["aten"], "mkl_cbwr": state["mkl_cbwr"]}


def run_provenance() -> dict:
    lock = REPO / "environment.lock"
    commit, dirty = git_state(REPO)
    packages: dict[str, str | None] = {}
    for name in ("torch", "numpy", "gymnasium", "sympy", "pandas"):
        try:
            packages[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            packages[name] = None
    return {
        "git_commit": commit,
        "git_dirty": dirty,
        "cpu": _cpu(),  # float kernels differ between CPUs: a run reproduces byte for byte on its own kind
        "environment_lock_sha256": hashlib.sha256(lock.read_bytes()).hexdigest() if lock.exists() else None,
        "packages": packages,
    }


def utc_now() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds")


def write_manifest(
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
        "log_columns": {c: LOG_COLUMNS[c] for c in log_columns(spec.config.log_format)},
        "started": started,
        "finished": utc_now() if status == "complete" else None,
        "sessions": history,  # one entry per start or resume: from which episode, with which code
        **run_provenance(),
    }
    write_file(spec.path(".manifest.json"), (json.dumps(manifest, indent=2, sort_keys=False) + "\n").encode())


def _has_replaced(spec: RunSpec) -> bool:
    """Whether a ``--force`` set files of ``spec`` aside that are still waiting for the new run."""
    return any(spec.path(suffix, replaced=True).exists() for suffix in RUN_FILES)


def set_aside(spec: RunSpec) -> None:
    """``--force``: the run's files move aside (:meth:`~replication.experiments.runs.RunSpec.path` with ``replaced``)
    until the new run
    completes, so that nothing is lost if it does not. Copies left by a forced start that was killed
    stay: they hold the last complete run, and the files beside them are that start's partial ones."""
    remove_file(spec.path(".ckpt"))  # a retrain starts afresh
    keep = not _has_replaced(spec)
    for suffix in RUN_FILES:
        path = spec.path(suffix)
        if path.exists():
            if keep:
                _write_stored(spec.path(suffix, replaced=True), path.read_bytes())
            remove_file(path)


def restore_replaced(spec: RunSpec) -> None:
    """Undo :func:`set_aside` for a run that did not complete: its partial files go, the old ones return."""
    if not _has_replaced(spec):
        return  # nothing was set aside, or the new run completed
    for suffix in RUN_FILES:
        remove_file(spec.path(suffix))
        aside = spec.path(suffix, replaced=True)
        if aside.exists():
            _write_stored(spec.path(suffix), aside.read_bytes())
            remove_file(aside)


def drop_replaced(spec: RunSpec) -> None:
    for suffix in RUN_FILES:
        aside = spec.path(suffix, replaced=True)
        if aside.exists():
            remove_file(aside)


def checkpoint_step(spec: RunSpec) -> int | None:
    """The environment step at which a partial run's checkpoint resumes, read from the checkpoint itself
    (its tensors mapped, not read): a kill between a checkpoint and its manifest leaves the manifest a
    checkpoint behind. None without a checkpoint."""
    path = spec.path(".ckpt")
    return int(_read_checkpoint(spec, mmap=True)["env_steps"]) if path.exists() else None


def load_checkpoint(spec: RunSpec) -> dict[str, Any] | None:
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
