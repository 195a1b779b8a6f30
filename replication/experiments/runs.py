"""What a training run is and what it leaves behind: its configuration, its identity, the episode log.

The layer that both sides share: the runner writes what is defined here, and the analysis reads it.
Nothing here imports torch, so that reading and analysing logs needs none.

Files of one run, under ``<output>/<profile>/group<G>/``:

- ``<algorithm>.csv`` — the episode log (:data:`LOG_COLUMNS`), one row per training episode;
- ``<algorithm>.timing.csv`` — wall-clock seconds per episode, kept apart so that the log itself is
  identical from run to run;
- ``<algorithm>.eval.csv`` — the evaluation episodes (:data:`EVAL_COLUMNS`), when the run has them;
- ``<algorithm>.diagnostics.csv`` — the networks' diagnostics (``RunConfig.diagnostics_every``), when asked for;
- ``<algorithm>.manifest.json`` — resolved config, seeds, code and environment versions, status;
- ``<algorithm>.ckpt`` — the last checkpoint while the run is partial (removed when it completes).

A compressed run's CSV files are xz-compressed (``.csv.xz``, :data:`COMPRESSION`): they hold the same
CSV, in about 0.83 of gzip's bytes (``benchmarks/bench_log_format.py``).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import pandas as pd

from replication.domain.agents.config import AgentConfig
from replication.domain.env.config import EnvConfig

RUN_FILES = (".csv", ".timing.csv", ".eval.csv", ".diagnostics.csv", ".policy.npz", ".manifest.json", ".ckpt")
"""The suffixes of one run's files (above), after ``<algorithm>``."""

COMPRESSION = ".xz"
"""The suffix that a compressed run's CSV files add (``atrtd3.csv.xz``): xz, which
:func:`~replication.common.files.stored_bytes` writes and pandas reads by that suffix. The logs
committed before it were gzip-compressed (``.csv.gz``); ``scripts/compact_logs.py`` recompressed them."""

__all__ = [
    "ADDED_FIELDS",
    "BUSY",
    "COMPRESSION",
    "DERIVED_COLUMNS",
    "EVAL_COLUMNS",
    "KERNEL_MODES",
    "LOG_COLUMNS",
    "LOG_FORMATS",
    "RESULT_NEUTRAL_FIELDS",
    "RUN_FILES",
    "RunConfig",
    "RunInTheWay",
    "RunSpec",
    "config_hash",
    "lock_path",
    "log_columns",
    "read_log",
    "run_file_name",
]


KERNEL_MODES = ("native", "portable")
"""The float-kernel modes a run can train in (:mod:`replication.experiments.kernels`)."""


@dataclass(frozen=True)
class RunConfig:
    """One training run: its length, the task, the algorithm's hyperparameters, and bookkeeping."""

    episodes: int
    """Training episodes per run. The paper does not give its training length: each profile documents its choice."""
    env: EnvConfig = EnvConfig()  # noqa: RUF009 - frozen, immutable
    """The reaching task."""
    agent: AgentConfig = AgentConfig()  # noqa: RUF009 - frozen, immutable
    """Hyperparameters of the algorithm."""
    checkpoint_every: int = 200
    """Episodes between checkpoints (a killed run resumes from the last one)."""
    torch_threads: int = 1
    """Threads of each run's torch. One per run, so that the grid runs one run per core and a run's
    numbers do not depend on how many runs share the machine."""
    eval_every: int = 0
    """Evaluation episodes (no exploration noise, no amnesia; logged in ``<algorithm>.eval.csv``,
    apart from training) every ``eval_every × env.max_steps`` environment steps; 0: none. Ours: the
    paper logs only training episodes. Steps, not episodes, so that every algorithm is evaluated
    after the same experience and the seeds of a batch together."""
    eval_targets: int = 10
    """Targets of each evaluation when targets are drawn per episode: held-out targets drawn once
    from the seed (the same for every algorithm). With one fixed target per run, the evaluation is
    one episode on that target (the start is fixed and the policy deterministic). Ours."""
    log_format: str = "full"
    """How the episode and evaluation logs are written: ``"full"``, every column of
    :data:`LOG_COLUMNS` with 9 significant digits (float32's round trip); ``"compact"``, without the
    columns :func:`read_log` derives (:data:`DERIVED_COLUMNS`) and with 6 significant digits, about
    half the bytes, for studies of many long runs within the data budget. Changes no result. Ours."""
    diagnostics_every: int = 0
    """Updates between two records of the diagnostics log (``<algorithm>.diagnostics.csv``:
    :data:`~replication.domain.agents.diagnostics.DIAGNOSTIC_COLUMNS`, weight norms, the critic's
    scale, action saturation, what amnesia, tetanic stimulation and rebirth changed); 0: none.
    Observation only: changes no result. Ours."""
    kernels: str = "native"
    """Which CPU float kernels the run computes with (:mod:`replication.experiments.kernels`):
    ``"native"``, the machine's own (bytes repeat on the same kind of CPU), or ``"portable"``, pinned
    so that they repeat on any x86-64 CPU with AVX2, at a measured cost (``benchmarks/README.md``). Ours."""

    def __post_init__(self) -> None:
        for name in ("episodes", "checkpoint_every", "torch_threads", "eval_targets"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"RunConfig.{name} must be a positive integer, got {value!r}")
        if self.kernels not in KERNEL_MODES:
            raise ValueError(f"RunConfig.kernels must be one of {list(KERNEL_MODES)}, got {self.kernels!r}")
        if self.log_format not in LOG_FORMATS:
            raise ValueError(f"RunConfig.log_format must be one of {list(LOG_FORMATS)}, got {self.log_format!r}")
        for name in ("eval_every", "diagnostics_every"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise ValueError(f"RunConfig.{name} must be a non-negative integer, got {value!r}")
        needed = self.agent.batch_size + self.env.max_steps - 1
        if self.agent.warmup_steps < needed:
            raise ValueError(
                f"agent.warmup_steps={self.agent.warmup_steps} must be at least agent.batch_size + env.max_steps − 1 "
                f"= {needed}, so that every seed of a batch holds a mini-batch when learning starts (seeds learn "
                "in lockstep)"
            )

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


RESULT_NEUTRAL_FIELDS = ("checkpoint_every", "log_format", "diagnostics_every")
"""Fields (``section.name``) that do not change a run's results (left out of :func:`config_hash`)."""

ADDED_FIELDS: dict[str, object] = {
    "eval_every": 0,
    "eval_targets": 10,
    "env.terminate_on_success": True,
    "agent.tetanic_selection": "top_delta",
    "agent.normalize_critic_actions": False,
    "agent.hand_written_backward": True,  # bitwise autograd's on some CPUs only: part of a run's identity
    "kernels": "native",
}
"""Fields added after runs were committed, each with the value that does what the code did before:
at that value a field is left out of :func:`config_hash`, so that the committed runs keep their hash."""


def config_hash(config: RunConfig) -> str:
    """A short, stable digest of what a run's results depend on: the resolved configuration, less
    :data:`RESULT_NEUTRAL_FIELDS` (``torch_threads`` stays in: thread counts change float reductions)
    and less :data:`ADDED_FIELDS` at their former behaviour."""
    fields = config.to_dict()
    for path in RESULT_NEUTRAL_FIELDS:
        *sections, name = path.split(".")
        _section(fields, sections).pop(name, None)
    for path, former in ADDED_FIELDS.items():
        *sections, name = path.split(".")
        where = _section(fields, sections)
        if where.get(name) == former:
            del where[name]
    canonical = json.dumps(fields, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(canonical.encode()).hexdigest()[:16]


def _section(fields: dict, sections: list[str]) -> dict:
    for section in sections:
        fields = fields[section]
    return fields


def run_file_name(algorithm: str, suffix: str, compressed: bool = True) -> str:
    """The name of a run's file with ``suffix`` (:data:`RUN_FILES`): ``atrtd3.csv.xz`` for a
    compressed run's episode log, whose CSV files end in :data:`COMPRESSION`."""
    packed = COMPRESSION if compressed and suffix.endswith(".csv") else ""
    return f"{algorithm}{suffix}{packed}"


@dataclass(frozen=True)
class RunSpec:
    """Which run: profile, group, algorithm, its resolved config, and the output root."""

    profile: str
    group: int
    algorithm: str
    config: RunConfig
    output: Path = Path("data/runs")
    study: str = ""
    """A label for runs outside the grid (a sensitivity setting), part of the run's name."""
    compressed: bool = False
    """Write the run's CSV files compressed (``.csv.xz``, :data:`COMPRESSION`; the studies' many runs)."""

    @property
    def directory(self) -> Path:
        return Path(self.output) / self.profile / f"group{self.group}"

    def path(self, suffix: str, replaced: bool = False) -> Path:
        """The run's file with ``suffix`` (:data:`RUN_FILES`); a compressed run's CSV files end in
        :data:`COMPRESSION`.
        With ``replaced``, where ``--force`` keeps that file of the run it replaces until the new run
        completes (``.<name>.replaced``, hidden)."""
        name = run_file_name(self.algorithm, suffix, self.compressed)
        return self.directory / (f".{name}.replaced" if replaced else name)

    @property
    def recorded_complete(self) -> bool:
        """Whether the run's manifest says it is complete (its status only: no config check, no torch;
        :func:`~replication.experiments.store.run_state` checks the rest)."""
        manifest = self.path(".manifest.json")
        return manifest.exists() and json.loads(manifest.read_text()).get("status") == "complete"

    @property
    def name(self) -> str:
        run = f"{self.profile}/group{self.group}/{self.algorithm}"
        return f"{self.study}/{run}" if self.study else run


LOG_COLUMNS = {
    "episode": "episode number, from 1",
    "steps": "steps of the episode (T_stop)",
    "average_score": "sum of the episode's rewritten rewards (Eq. 8) / its steps (§4.5)",
    "final_distance": "distance end effector – target at the last step (m)",
    "omega_base": "signed angular velocity of the base at the last step (rad/s)",
    "omega_shoulder": "same, shoulder",
    "omega_elbow": "same, elbow",
    "abs_omega_base": "|ω| of the base at the last step (rad/s)",
    "abs_omega_shoulder": "same, shoulder",
    "abs_omega_elbow": "same, elbow",
    "outcome": "case of Fig. 5: 1 reached and stopped, 2 still moving, 3 stopped short",
    "success": "outcome == 1",
    "episode_return": "sum of the environment's rewards (λ4·r_step), before the rewrite",
    "rebirths": "target-critic rebirths during the episode (RTD3, ATRTD3)",
    "env_steps": "environment steps so far",
    "updates": "gradient updates so far",
}
"""The episode log's columns and their meaning."""

DERIVED_COLUMNS = ("abs_omega_base", "abs_omega_shoulder", "abs_omega_elbow", "success", "env_steps")
"""Columns a compact log leaves out and :func:`read_log` derives: |ω| from ω, success from the
outcome, the environment steps from the episodes' steps."""

LOG_FORMATS = {"full": "%.9g", "compact": "%.6g"}
"""Each log format's float format (:attr:`RunConfig.log_format`)."""


def log_columns(log_format: str) -> list[str]:
    """The columns a log of ``log_format`` holds, in order."""
    return [c for c in LOG_COLUMNS if log_format == "full" or c not in DERIVED_COLUMNS]


EVAL_COLUMNS = {
    "env_steps": "environment steps of training when the evaluation ran",
    "episodes": "training episodes the seed had finished by then",
    "target": "index of the evaluation target (0 with one fixed target per run)",
    "steps": "steps of the evaluation episode (T_stop)",
    "final_distance": "distance end effector – target at the last step (m)",
    "abs_omega_base": "|ω| of the base at the last step (rad/s)",
    "abs_omega_shoulder": "same, shoulder",
    "abs_omega_elbow": "same, elbow",
    "outcome": "case of Fig. 5",
    "success": "outcome == 1",
}
"""The evaluation log's columns: one row per (evaluation, target), greedy policy, no amnesia."""


def read_log(path: str | Path) -> pd.DataFrame:
    """An episode log, checked against :data:`LOG_COLUMNS`: every column present and numeric (a
    ValueError names the file, the column, the first bad row and its value)."""
    import pandas as pd  # here, not at import: the command line starts without it

    log = pd.read_csv(path)
    if "success" not in log.columns and {"outcome", "steps", "omega_base"} <= set(log.columns):  # a compact log
        derived = {f"abs_{c}": log[c].abs() for c in ("omega_base", "omega_shoulder", "omega_elbow")}
        derived |= {"success": log["outcome"] == 1, "env_steps": log["steps"].cumsum()}
        log = log.assign(**derived)[[c for c in LOG_COLUMNS if c in log.columns or c in derived]]
    missing = [c for c in LOG_COLUMNS if c not in log.columns]
    if missing:
        raise ValueError(f"{path} lacks the columns {missing}")
    for column in LOG_COLUMNS:
        if not (pd.api.types.is_numeric_dtype(log[column]) or pd.api.types.is_bool_dtype(log[column])):
            numbers = pd.to_numeric(log[column], errors="coerce")
            bad = int(numbers.isna().to_numpy().argmax())
            raise ValueError(
                f"{path}: column {column!r} must hold numbers, but row {bad + 1} (episode "
                f"{log['episode'].iloc[bad]}) holds {log[column].iloc[bad]!r}"
            )
    return log


def lock_path(spec: RunSpec) -> Path:
    """The file whose lock marks ``spec`` as being trained (hidden, beside the run's files)."""
    return spec.directory / f".{spec.algorithm}.lock"


BUSY = "busy"
"""A run's result when another process is training it: it is left to that process."""


class RunInTheWay(ValueError):
    """A run's files stand in the way of the work asked for: damaged, made by another config, or
    committed and not complete. The message says what is wrong and with which file; what mends it
    (the command that replaces just that run, or trains it elsewhere) is the hint of
    :func:`~replication.experiments.guard.mend_hint`, which depends on whether git tracks the run."""

    def __init__(self, spec: RunSpec, problem: str) -> None:
        super().__init__(problem)
        self.spec = spec
