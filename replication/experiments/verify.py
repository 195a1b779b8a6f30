"""Retrain committed runs and say whether their bytes came back: ``replicate verify``.

A run's digest (:func:`run_digest`) is the sha256 of what its results are (the episode log, the
evaluation log, the final policy), not of its timing or manifest. :func:`verify_runs` retrains a
sample of committed runs into a scratch folder, each batch in a process of its own (its kernels are
the run's mode: :mod:`replication.experiments.kernels`), and sorts each run (:class:`Verified`):

- ``identical``: the same digest;
- ``defect``: different where the bytes are promised: a portable run on any CPU with AVX2, a native
  run on the same kind of CPU with the same kernels (model, ATen capability, MKL branch);
- ``drift``: a native run retrained on another kind of CPU (or one whose manifest does not say its
  CPU): its bytes are not promised, so the sample's per-seed endpoints are compared instead
  (the command's equivalence test, :func:`replication.analysis.confirmatory.equivalence`).

The golden digest (:data:`GOLDEN_CONFIG`, :func:`golden_digests`) is a short portable run of each
algorithm whose digests are committed (``data/kernels/golden.json``) with the CPU that made them;
the suite recomputes them on whatever CPU runs it.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import shutil
import tempfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np

from replication.common.files import atomic_write_text, stored_content
from replication.common.names import ALGORITHM_NAMES
from replication.domain.agents.config import AgentConfig
from replication.domain.policy import POLICY_SUFFIX
from replication.experiments.profiles import PROFILES
from replication.experiments.runs import RunConfig, RunSpec, config_hash, read_log, run_file_name

__all__ = [
    "BATCHING_SPEEDUP",
    "DIGEST_SUFFIXES",
    "GOLDEN_CONFIG",
    "GOLDEN_PATH",
    "CommittedRun",
    "Verified",
    "classify",
    "committed_runs",
    "compare_golden",
    "cpu_words",
    "draw_runs",
    "estimate_seconds",
    "golden_digests",
    "golden_specs",
    "outcome_line",
    "run_digest",
    "summary_line",
    "verify_runs",
    "write_golden",
]

DIGEST_SUFFIXES = (".csv", ".eval.csv", POLICY_SUFFIX)
"""The files of a run whose content is its result (:data:`~replication.experiments.runs.RUN_FILES`)."""

GOLDEN_PATH = Path("data/kernels/golden.json")
"""The committed golden digests, with the CPU and kernels that made them."""

GOLDEN_CONFIG = replace(
    PROFILES["quick"],
    episodes=25,
    agent=replace(PROFILES["quick"].agent, warmup_steps=300, rebirth_window=50, rebirth_threshold=0.45),
    kernels="portable",
)
"""The golden run: the quick profile's networks (64-64, mini-batch 256: MKL's products at the size
the studies use), 300 warm-up steps and 25 episodes (about 200 updates: enough for one rounding to
reach the final weights), a rebirth window and threshold at which RTD3's and ATRTD3's rebirths fire
within them, portable kernels."""


def run_digest(spec: RunSpec, suffixes: Sequence[str] = DIGEST_SUFFIXES) -> str:
    """The sha256 of a run's results: each of ``suffixes`` that it has, by name and content."""
    digest = hashlib.sha256()
    for suffix in suffixes:
        path = spec.path(suffix)
        if path.exists():
            digest.update(suffix.encode() + b"\0" + stored_content(path) + b"\0")
    return digest.hexdigest()


def golden_specs(output: Path) -> list[RunSpec]:
    """The golden runs: each algorithm, group 1, :data:`GOLDEN_CONFIG`, under ``output``."""
    return [RunSpec("golden", 1, algorithm, GOLDEN_CONFIG, output) for algorithm in ALGORITHM_NAMES]


def golden_digests(output: Path, train: Callable[[list[RunSpec]], object]) -> dict[str, Any]:
    """Train the golden runs with ``train`` (e.g. the grid, which gives each batch a fresh process):
    each algorithm's digest (``digests``), and the CPU and kernels they trained on, as their manifests
    record them (``cpu``), with the code's commit and packages."""
    specs = golden_specs(output)
    train(specs)
    manifest = json.loads(specs[0].path(".manifest.json").read_text())
    return {
        "cpu": manifest["cpu"],
        "git_commit": manifest["git_commit"],
        "git_dirty": manifest["git_dirty"],
        "packages": manifest["packages"],
        "digests": {spec.algorithm: run_digest(spec) for spec in specs},
    }


def write_golden(path: Path, golden: dict[str, Any]) -> Path:
    """Commit-ready golden digests (:func:`golden_digests`), saying what they are and what made them."""
    what = "run_digest of each golden run (replication.experiments.verify.GOLDEN_CONFIG), portable kernels"
    record = {"what": what, "command": "replicate verify --golden --write", **golden}
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, json.dumps(record, indent=2) + "\n")
    return path


def compare_golden(path: Path, golden: dict[str, Any]) -> tuple[list[str], bool]:
    """Lines that say, algorithm by algorithm, whether the digests of ``golden`` (:func:`golden_digests`,
    made here) are the committed ones at ``path``, naming the CPU that made those and this one; and
    whether all are."""
    record = json.loads(Path(path).read_text())
    lines = [f"golden digests made on {cpu_words(record['cpu'])}, checked on {cpu_words(golden['cpu'])}:"]
    for algorithm, digest in golden["digests"].items():
        same = record["digests"].get(algorithm) == digest
        lines.append(f"  {algorithm}: {'identical' if same else 'DIFFERENT'} ({digest[:16]})")
    return lines, all(record["digests"].get(a) == d for a, d in golden["digests"].items())


def cpu_words(cpu: dict[str, str]) -> str:
    """A manifest's CPU record in words: model, ATen capability, MKL branch."""
    if not cpu.get("model"):
        return "a CPU that its manifest does not record"
    return f"{cpu['model']} (ATen {cpu.get('torch_capability')}, MKL {cpu.get('mkl_cbwr', 'OFF')})"


def _config_from_manifest(config: dict[str, Any]) -> RunConfig:
    """The RunConfig a manifest records (JSON's lists back to tuples); ValueError for unknown fields."""

    def typed(cls: type, fields: dict[str, Any]) -> Any:
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(fields) - known)
        if unknown:
            raise ValueError(f"the manifest's config has fields this code does not know: {unknown}")
        return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in fields.items()})

    from replication.domain.env.config import EnvConfig

    rest = {k: v for k, v in config.items() if k not in ("env", "agent")}
    sections = {"env": typed(EnvConfig, config["env"]), "agent": typed(AgentConfig, config["agent"])}
    return typed(RunConfig, {**rest, **sections})


@dataclass(frozen=True)
class CommittedRun:
    """A complete run on disk, as its manifest describes it."""

    spec: RunSpec
    manifest: dict[str, Any]

    @property
    def seconds(self) -> float:
        """Its recorded training time, its share of its batch's wall clock: from its timing file, or,
        where that is not committed, from its manifest (start to finish, over the batch's seeds)."""
        path = self.spec.path(".timing.csv")
        if path.exists():
            lines = stored_content(path).decode().splitlines()[1:]
            return float(sum(float(line.split(",")[1]) for line in lines if line))
        wall = self._wall_seconds
        return 0.0 if wall is None else wall / max(1, self.batch_size)

    @property
    def core_minutes(self) -> float | None:
        """What it cost: its batch's wall clock (start to finish) × the batch's torch threads, over the
        batch's seeds, in minutes. None for a run trained over several sessions, whose start-to-finish
        clock includes the pauses between them."""
        wall = self._wall_seconds
        if len(self.manifest.get("sessions", [])) != 1 or wall is None:
            return None
        return wall / 60 * self.spec.config.torch_threads / self.batch_size

    @property
    def _wall_seconds(self) -> float | None:
        """Its manifest's start to finish, in seconds (None where either is missing)."""
        started, finished = self.manifest.get("started"), self.manifest.get("finished")
        if not (started and finished):
            return None
        return (datetime.fromisoformat(finished) - datetime.fromisoformat(started)).total_seconds()

    @property
    def batch_size(self) -> int:
        """The most seeds it trained beside in one session (1 where its manifest does not say)."""
        return max((len(s.get("batch", [])) for s in self.manifest.get("sessions", [])), default=1) or 1


def committed_runs(root: Path) -> list[CommittedRun]:
    """Every complete run under ``root`` that this package trained (not the SB3 peer's), in path order.
    Its spec is rebuilt from its manifest and checked against the manifest's config hash."""
    runs = []
    for path in sorted(Path(root).rglob("*.manifest.json")):
        manifest = json.loads(path.read_text())
        if manifest.get("status") != "complete" or "peer" in manifest:
            continue
        config = _config_from_manifest(manifest["config"])
        output = path.parents[2]
        study, _, _ = manifest["run"].rpartition(f"{manifest['profile']}/group{manifest['group']}/")
        spec = RunSpec(
            manifest["profile"],
            manifest["group"],
            manifest["algorithm"],
            config,
            output,
            study=study.rstrip("/"),
            compressed=path.with_name(run_file_name(manifest["algorithm"], ".csv")).exists(),
        )
        if config_hash(config) != manifest["config_hash"]:
            raise ValueError(f"{path}: its config gives hash {config_hash(config)}, it says {manifest['config_hash']}")
        runs.append(CommittedRun(spec, manifest))
    return runs


def draw_runs(runs: Sequence[CommittedRun], sample: int, seed: int) -> list[CommittedRun]:
    """``sample`` of ``runs`` drawn without replacement by ``seed``, the smallest (shortest recorded
    training) first; all of them when there are no more."""
    if isinstance(sample, bool) or not isinstance(sample, int) or sample < 1:
        raise ValueError(f"--sample must be a positive integer, got {sample!r}")
    chosen = list(runs)
    if sample < len(chosen):
        picks = np.random.default_rng(seed).choice(len(chosen), size=sample, replace=False)
        chosen = [chosen[i] for i in sorted(picks)]
    return sorted(chosen, key=lambda run: (run.seconds, run.spec.name))


BATCHING_SPEEDUP = 3.0
"""How much faster a seed trains in a large batch than alone, at most (``benchmarks/README.md``: 16
seeds at 64-64 are 2.8–3.1× one seed's seed-env-steps/s): the estimate's factor for a run that trained
in a batch and is retrained alone."""


def estimate_seconds(runs: Sequence[CommittedRun], jobs: int) -> float:
    """The wall-clock time to retrain ``runs`` alone on ``jobs`` processes: each run's recorded time
    (its share of its batch), times :data:`~replication.experiments.verify.BATCHING_SPEEDUP` or its batch's size if
    smaller."""
    total = sum(run.seconds * min(BATCHING_SPEEDUP, run.batch_size) for run in runs)
    return total / max(1, min(jobs, len(runs)))


@dataclass(frozen=True)
class Verified:
    """One retrained run against its committed self."""

    name: str
    outcome: str
    """``identical``, ``defect`` or ``drift`` (the module note)."""
    mode: str
    committed_cpu: dict[str, str]
    retrained_cpu: dict[str, str]
    committed_late_success: float
    retrained_late_success: float


def outcome_line(result: Verified) -> str:
    """One run's outcome in words."""
    where = f"committed on {cpu_words(result.committed_cpu)}, retrained on {cpu_words(result.retrained_cpu)}"
    if result.outcome == "identical":
        return f"{result.name}: identical ({result.mode} kernels)"
    promise = "a portable run" if result.mode == "portable" else "the same CPU kind and kernels"
    if result.outcome == "defect":
        return f"{result.name}: DIFFERENT, a defect: {promise} must give the same bytes ({where})"
    shares = (
        f"late-window Case-1 share {result.committed_late_success:.2f} committed, "
        f"{result.retrained_late_success:.2f} now"
    )
    return f"{result.name}: different, as a native run on another kind of CPU may be ({where}); {shares}"


def summary_line(results: Sequence[Verified]) -> str:
    """How many runs came back identical, drifted, or are defects."""
    count = {outcome: sum(r.outcome == outcome for r in results) for outcome in ("identical", "drift", "defect")}
    return (
        f"{len(results)} run(s): {count['identical']} identical, {count['drift']} different as native runs on "
        f"another kind of CPU may be, {count['defect']} defect(s)"
    )


def classify(identical: bool, mode: str, committed_cpu: dict[str, str], retrained_cpu: dict[str, str]) -> str:
    """A retrained run's outcome (:class:`Verified`): ``identical``; ``defect`` where its bytes are
    promised (``portable`` kernels, or the same CPU kind and kernels as the committed run); else ``drift``."""
    if identical:
        return "identical"
    return "defect" if mode == "portable" or _same_kernels(committed_cpu, retrained_cpu) else "drift"


def _same_kernels(committed: dict[str, str], retrained: dict[str, str]) -> bool:
    """The same kind of CPU computing with the same kernels; an older manifest, without MKL's branch,
    computed with MKL's default (no branch pinned)."""
    if not committed.get("model"):
        return False
    keys = ("model", "torch_capability")
    return all(committed.get(k) == retrained.get(k) for k in keys) and committed.get(
        "mkl_cbwr", "OFF"
    ) == retrained.get("mkl_cbwr")


def _late_success(spec: RunSpec) -> float:
    from replication.domain.metrics import late_window

    return float(late_window(read_log(spec.path(".csv")))["success"].mean())


def verify_runs(
    runs: Sequence[CommittedRun], train: Callable[[list[RunSpec]], object], scratch: Path | None = None
) -> list[Verified]:
    """Retrain ``runs`` with ``train`` into ``scratch`` (a temporary folder, removed afterwards, by
    default) and compare each with its committed files (:class:`Verified`). Writes nothing beside them."""
    folder = Path(scratch) if scratch is not None else Path(tempfile.mkdtemp(prefix="replicate-verify-"))
    try:
        copies = [replace(run.spec, output=folder / str(i)) for i, run in enumerate(runs)]
        train(copies)
        results = []
        for run, copy in zip(runs, copies, strict=True):
            retrained_cpu = json.loads(copy.path(".manifest.json").read_text()).get("cpu", {})
            committed_cpu = run.manifest.get("cpu", {})
            kept = [suffix for suffix in DIGEST_SUFFIXES if run.spec.path(suffix).exists()]  # what was committed
            same = run_digest(copy, kept) == run_digest(run.spec, kept)
            results.append(
                Verified(
                    run.spec.name,
                    classify(same, run.spec.config.kernels, committed_cpu, retrained_cpu),
                    run.spec.config.kernels,
                    committed_cpu,
                    retrained_cpu,
                    _late_success(run.spec),
                    _late_success(copy),
                )
            )
        return results
    finally:
        if scratch is None:
            shutil.rmtree(folder, ignore_errors=True)
