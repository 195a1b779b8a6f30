"""The training commands, typed (:mod:`replication.common.options`): each command's options as one
frozen dataclass with its defaults and help, and the function that runs it, from checks to the
summary line. ``replicate train``, ``grid``, the studies (``sensitivity``, ``study``, ``pilot``,
``held-out``), ``confirm``, ``diagnose``, ``calibrate``, ``tune`` and ``peer``; :data:`COMMANDS`
lists them for the command line (:mod:`replication.cli.parser`), which only parses.

The training modules (torch) are imported by the functions that train, so that ``--help`` and a bad
argument answer at once (benchmarks/bench_cli.py)."""

from __future__ import annotations

import os
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from replication.common.files import check_writable
from replication.common.names import ALGORITHM_NAMES
from replication.common.options import Command, Overrides, option, positive
from replication.experiments.constants import CONSTANTS, DECIDING_FILE, TUNED_FILE, constant_overrides
from replication.experiments.diagnosis import DIAGNOSES, DIAGNOSIS_ARMS
from replication.experiments.launch import (
    check_block_seeds,
    check_committed,
    executor,
    guard_committed,
    summary_line,
    train_all,
    train_here,
    trial_trainer,
)
from replication.experiments.profiles import PROFILES, resolve_config, with_overrides
from replication.experiments.readings import (
    BASES,
    DECIDING_BASE,
    HELD_OUT,
    HELD_OUT_SEEDS,
    PEER_READINGS,
    PILOT,
    PILOT_PEER,
    PILOT_SEEDS,
    PILOT_SETTINGS,
    READINGS,
    SENSITIVITY_EPISODES,
    SENSITIVITY_GROUPS,
    THIRD_HELD_OUT,
    THIRD_HELD_OUT_SEEDS,
    distinct_runs,
    reading_specs,
    sensitivity_specs,
    stand_in,
    study_specs,
)
from replication.experiments.runs import RunSpec
from replication.experiments.seeds import GROUPS, check_grid, seed_list
from replication.experiments.tuning import ROUNDS, TUNING_SETTING

__all__ = ["COMMANDS", "PREREGISTRATION", "SET_HELP"]

PREREGISTRATION = Path("data/confirmatory/preregistration.yaml")
"""The confirmatory study's pre-registration (``replicate confirm``'s default)."""

FORCE_HELP = (
    "retrain runs that are already complete; their files wait aside (.<name>.replaced) until the new run "
    "completes, and come back if it fails or is interrupted"
)
REPLACE_COMMITTED_HELP = (
    "with --force: also replace runs that are committed to git (the package's reference data); "
    "without it, --force refuses them"
)
SET_HELP = (
    "override a field: episodes=100, env.stop_threshold=0.1, agent.tetanic_kappa=0.3 (the fields, "
    "documented: RunConfig in replication/experiments/runs.py, EnvConfig in replication/domain/env/config.py, "
    "AgentConfig in replication/domain/agents/config.py; docs/method.md's 'Our interpretations' lists the choices)"
)
SET_LAST_HELP = "override a field of every run, last (e.g. kernels=portable); the fields as for train --set"
SEEDS_HELP = "seeds: a count N for seeds 1…N, or a list; seed k ≤ 4 is the paper's Group k"
BATCH_HELP = "seeds per batch of one algorithm (default: as many as keep the workers busy, at most 32)"


# --- the options commands share ------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True)
class Jobs:
    jobs: int = option(os.cpu_count() or 1, help="batches trained in parallel (default: one per core)")

    def __post_init__(self) -> None:
        positive("--jobs", self.jobs)


@dataclass(frozen=True, kw_only=True)
class Workers(Jobs):
    """Where and in what batches a command trains."""

    batch_size: int | None = option(None, metavar="S", help=BATCH_HELP)
    executor: str = option(
        "local",
        choices=("local", "ray"),
        help="where batches train: local processes (default), or Ray tasks (pip install -e '.[ray]')",
    )
    address: str | None = option(
        None,
        metavar="HOST:PORT",
        help="the Ray cluster to join (default: $RAY_ADDRESS, else a local Ray of --jobs CPUs)",
    )

    def __post_init__(self) -> None:
        positive("--batch-size", self.batch_size)
        super().__post_init__()


@dataclass(frozen=True, kw_only=True)
class Forced:
    force: bool = option(False, help=FORCE_HELP)
    replace_committed: bool = option(False, help=REPLACE_COMMITTED_HELP)


@dataclass(frozen=True, kw_only=True)
class Runs(Workers, Forced):
    """A command that trains a table of runs: an override of every run, then how they train."""

    set: Overrides = option({}, metavar="FIELD=VALUE", help=SET_LAST_HELP)


@dataclass(frozen=True, kw_only=True)
class Configured(Forced):
    """Which configuration a grid's runs use, and where they go."""

    profile: str = option("quick", help=f"named configuration, one of {list(PROFILES)} (default: quick)")
    set: Overrides = option({}, metavar="FIELD=VALUE", help=SET_HELP)
    constants: str = option(
        "defaults",
        choices=tuple(CONSTANTS),
        help="each algorithm's constants: the configuration's defaults, or the equal-budget tuning's best "
        "(experiments.constants.TUNED); --set applies on top (default: defaults)",
    )
    output: str = option("data/runs", help="root of the episode logs (default: data/runs)")

    def specs(self, groups: Iterable[int], algorithms: Iterable[str]) -> list[RunSpec]:
        """The runs of ``groups`` × ``algorithms`` in this configuration, each algorithm at its constants."""
        groups, algorithms = check_grid(groups, algorithms)
        overrides = {a: {**constant_overrides(self.constants, a), **self.set} for a in algorithms}
        configs = {a: resolve_config(self.profile, overrides[a]) for a in algorithms}
        check_writable(Path(self.output) / self.profile)
        return [RunSpec(self.profile, g, a, configs[a], Path(self.output)) for g in groups for a in algorithms]


def _study(specs: Sequence[RunSpec], options: Runs | Grid, output: str | Path | None) -> int:
    """Train ``specs`` in parallel (complete runs skipped unless --force) and say what was done."""
    if output is not None:
        check_writable(Path(output))
    start = time.perf_counter()
    with executor(options.executor, options.address, options.jobs) as on:
        results = train_all(specs, options.jobs, options.force, options.batch_size, on, options.replace_committed)
    print(summary_line(results, time.perf_counter() - start))
    return 0


def _seeds(seeds: tuple[int, ...] | None) -> list[int] | None:
    return seed_list(list(seeds)) if seeds else None


def _block_seeds(seeds: tuple[int, ...] | None) -> list[int] | None:
    """The seeds named, in the pilot's block (the pilot, the held-out comparison), or None."""
    return check_block_seeds(_seeds(seeds), "pilot", "pilot")


# --- the commands --------------------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True)
class Train(Configured):
    algorithm: str = option(help=f"one of {list(ALGORITHM_NAMES)}")
    group: int | None = option(
        None, exclusive="which", required=True, help=f"one seed (group); the paper's are {list(GROUPS)}"
    )
    seeds: tuple[int, ...] | None = option(
        None, exclusive="which", required=True, metavar="N", help=SEEDS_HELP + ", trained as one batch"
    )


def train(options: Train) -> int:
    specs = options.specs(
        [options.group] if options.group is not None else seed_list(list(options.seeds or ())), [options.algorithm]
    )
    guard_committed(specs, options.force, options.replace_committed)  # reported before anything starts
    start = time.perf_counter()
    name = specs[0].name if len(specs) == 1 else f"{options.algorithm}, a batch of {len(specs)} seeds"
    print("\n".join(train_here(specs, options.force, name)))
    print(f"({time.perf_counter() - start:.1f} s)")
    return 0


@dataclass(frozen=True, kw_only=True)
class Seeds:
    """Which seeds of the paper's groups: a count or a list, or the groups by number."""

    seeds: tuple[int, ...] | None = option(
        None, exclusive="which", metavar="N", help=SEEDS_HELP + f" (default: {len(GROUPS)})"
    )
    groups: tuple[int, ...] | None = option(
        None, exclusive="which", metavar="G", help="these seeds (groups), by number"
    )

    def seed_list(self) -> list[int]:
        return seed_list(list(self.seeds)) if self.seeds is not None else list(self.groups or GROUPS)


@dataclass(frozen=True, kw_only=True)
class Grid(Seeds, Configured, Workers):
    algorithms: tuple[str, ...] = option(
        list(ALGORITHM_NAMES), metavar="A", help=f"some of {list(ALGORITHM_NAMES)} (default: all four)"
    )


def grid(options: Grid) -> int:
    specs = options.specs(options.seed_list(), options.algorithms)
    return _study(specs, options, None)


@dataclass(frozen=True, kw_only=True)
class Sensitivity(Runs):
    groups: tuple[int, ...] = option(
        list(SENSITIVITY_GROUPS), metavar="G", help=f"seeds (groups) to train (default: {list(SENSITIVITY_GROUPS)})"
    )
    episodes: int = option(SENSITIVITY_EPISODES, help=f"episodes per run (default {SENSITIVITY_EPISODES})")
    output: str = option("data/sensitivity", help="root of the study's runs (default: data/sensitivity)")


def sensitivity(options: Sensitivity) -> int:
    specs = sensitivity_specs(list(options.groups), options.episodes, options.output)
    return _study(with_overrides(specs, options.set), options, options.output)


@dataclass(frozen=True, kw_only=True)
class Study(Runs):
    readings: tuple[str, ...] | None = option(
        None, metavar="NAME", help=f"these readings (default: all of {list(READINGS)})"
    )
    seeds: tuple[int, ...] | None = option(None, metavar="N", help=SEEDS_HELP + " (default: each reading's, 20 or 10)")
    output: str = option("data/studies", help="root of the study's runs (default: data/studies)")


def study(options: Study) -> int:
    readings = list(options.readings) if options.readings else None
    specs = study_specs(readings, _seeds(options.seeds), options.output)
    return _study(with_overrides(specs, options.set), options, options.output)


@dataclass(frozen=True, kw_only=True)
class Pilot(Runs):
    settings: tuple[str, ...] | None = option(
        None,
        metavar="NAME",
        help=f"these settings (default: all of {list(PILOT)}; the base pilot's, {list(BASES)}, when named)",
    )
    seeds: tuple[int, ...] | None = option(
        None, metavar="N", help=f"seeds (default: {PILOT_SEEDS[0]}–{PILOT_SEEDS[-1]})"
    )
    output: str = option("data/pilot", help="root of the pilot's runs (default: data/pilot)")


def pilot(options: Pilot) -> int:
    settings = list(options.settings or PILOT)  # the bases train when named
    specs = reading_specs(PILOT_SETTINGS, settings, _block_seeds(options.seeds), options.output, "pilot setting")
    return _study(with_overrides(specs, options.set), options, options.output)


HELD_OUT_ROUNDS = {"first": (HELD_OUT, "data/held_out"), "third": (THIRD_HELD_OUT, "data/held_out_third")}
"""Each held-out comparison, by the tuning round it re-evaluates: its table of settings and its runs' root."""


@dataclass(frozen=True, kw_only=True)
class HeldOut(Runs):
    round: str = option(
        "first",
        choices=tuple(HELD_OUT_ROUNDS),
        help="the round whose winners are re-evaluated: first (readings.HELD_OUT, 64-64, the four algorithms) "
        f"or third (readings.THIRD_HELD_OUT: TD3 and ATRTD3 on {DECIDING_BASE}, seeds "
        f"{THIRD_HELD_OUT_SEEDS[0]}–{THIRD_HELD_OUT_SEEDS[-1]}) (default: first)",
    )
    settings: tuple[str, ...] | None = option(
        None, metavar="NAME", help=f"these settings (default: the round's, all of {list(HELD_OUT)} for the first)"
    )
    seeds: tuple[int, ...] | None = option(
        None, metavar="N", help=f"seeds (default: the round's, {HELD_OUT_SEEDS[0]}–{HELD_OUT_SEEDS[-1]} for the first)"
    )
    algorithms: tuple[str, ...] | None = option(None, metavar="A", help="some of the round's algorithms (default: all)")
    output: str | None = option(
        None, help="root of the comparison's runs (default: data/held_out; with --round third, data/held_out_third)"
    )
    set: Overrides = option(
        {}, metavar="FIELD=VALUE", help="override a field of every run, after the constants (e.g. log_format=compact)"
    )
    export: str | None = option(
        None,
        const=str(DECIDING_FILE),
        metavar="FILE",
        help="train nothing: with --round third, write the constants the deciding study keeps (each algorithm's "
        "third-round best, or its defaults where they score higher on the held-out runs) to FILE "
        f"(default: {DECIDING_FILE.name} beside replication.experiments.constants, which --constants deciding "
        "reads; made by this command)",
    )


def held_out(options: HeldOut) -> int:
    table, root = HELD_OUT_ROUNDS[options.round]
    output = options.output or root
    if options.export is not None:
        if options.round != "third":
            raise ValueError(f"--export writes the third round's choice; got --round {options.round}")
        from replication.experiments.tuning import write_held_out_choice

        print(f"wrote {write_held_out_choice(output, Path(options.export))}")
        return 0
    if options.algorithms:  # the named ones of each setting's
        _, named = check_grid([], options.algorithms)
        table = {name: replace(r, algorithms=tuple(a for a in r.algorithms if a in named)) for name, r in table.items()}
    settings = list(options.settings) if options.settings else None
    seeds = _block_seeds(options.seeds)
    specs = reading_specs(table, settings, seeds, output, "held-out setting", options.set)
    every = reading_specs(table, None, seeds, output, "held-out setting", options.set)
    # a best that is its defaults trains once, under the name the whole table trains it by
    return _study(distinct_runs(stand_in(s, every) for s in specs), options, output)


@dataclass(frozen=True, kw_only=True)
class Confirm(Runs):
    preregistration: str = option(
        str(PREREGISTRATION), metavar="FILE", help=f"the pre-registration (default: {PREREGISTRATION})"
    )
    arms: tuple[str, ...] | None = option(
        None, metavar="ARM", help="some of the arms (default: all of comparison, positive_control, negative_control)"
    )
    set: Overrides = option({}, metavar="FIELD=VALUE", help="override a field of every run, last")
    allow_dirty: bool = option(
        False,
        help="train from uncommitted code or pre-registration anyway (a deviation: the manifests say git_dirty)",
    )
    look: int | None = option(
        None, metavar="K", help="a group-sequential plan's look to train (1, 2, ...: its seeds up to that look)"
    )


def confirm(options: Confirm) -> int:
    from replication.experiments.preregistration import confirmatory_specs, load_preregistration

    plan = load_preregistration(Path(options.preregistration))
    arms = list(options.arms) if options.arms else None
    specs = confirmatory_specs(plan, arms, {"log_format": "compact", **options.set}, options.look)
    check_committed(Path(options.preregistration), options.allow_dirty)
    return _study(specs, options, plan.runs_dir)


@dataclass(frozen=True, kw_only=True)
class Diagnose(Runs):
    study: str = option(
        "first",
        choices=tuple(DIAGNOSES),
        help="whose ATRTD3 runs: first (the first confirmatory study's, 64-64: seeds that collapsed and seeds "
        "that did not, every arm, under data/diagnosis) or third (the deciding study's, 256-256: its first four "
        "seeds, the full arm, under data/diagnosis_third); default: first",
    )
    preregistration: str | None = option(None, help="the confirmatory plan (default: the study's)")
    arms: tuple[str, ...] | None = option(
        None, metavar="ARM", help=f"some of {' '.join(DIAGNOSIS_ARMS)} (default: the study's)"
    )
    seeds: tuple[int, ...] | None = option(
        None,
        metavar="S",
        help="default: the study's, "
        + "; ".join(f"{name}: {' '.join(str(s) for s in d.groups)}" for name, d in DIAGNOSES.items()),
    )
    output: str | None = option(None, help="root of the runs (default: the study's)")


def diagnose(options: Diagnose) -> int:
    from replication.experiments.diagnosis import diagnosis_specs

    study = DIAGNOSES[options.study]
    output = Path(options.output) if options.output else study.output
    specs = diagnosis_specs(
        Path(options.preregistration) if options.preregistration else study.preregistration,
        list(options.arms) if options.arms else list(study.arms),
        list(options.seeds) if options.seeds else study.groups,
        output,
    )
    return _study(with_overrides(specs, options.set), options, output)


@dataclass(frozen=True, kw_only=True)
class Calibrate(Runs):
    round: str = option(
        "second",
        choices=("second", "third"),
        help="whose positive control: second (TD3 at its second-round best, 64-64, seeds 131-138) or third "
        f"(TD3 at the deciding constants on {DECIDING_BASE}, its learning rates scaled, seeds "
        f"{THIRD_HELD_OUT_SEEDS[0]}-{THIRD_HELD_OUT_SEEDS[-1]}) (default: second)",
    )
    tuning: str = option("data/tuning", help="the tuning's root (default: data/tuning)")
    output: str | None = option(
        None, help="root of the runs (default: data/calibration; with --round third, data/calibration_third)"
    )


def calibrate(options: Calibrate) -> int:
    from replication.experiments.calibration import calibration_specs, deciding_calibration_specs
    from replication.experiments.tuning import SECOND, round_best

    if options.round == "third":
        output = options.output or "data/calibration_third"
        specs = deciding_calibration_specs(constant_overrides("deciding", "td3"), output)
        return _study(with_overrides(specs, options.set), options, output)
    output = options.output or "data/calibration"
    why = "the calibration trains on TD3's best"
    base = round_best(Path(options.tuning) / "tuning.sqlite3", "td3", TUNING_SETTING, SECOND, why)
    return _study(with_overrides(calibration_specs(base, output), options.set), options, output)


@dataclass(frozen=True, kw_only=True)
class Tune(Workers, Forced):
    algorithm: str | None = option(None, help=f"one of {list(ALGORITHM_NAMES)} (required, but with --export)")
    export: str | None = option(
        None,
        const=str(TUNED_FILE),
        metavar="FILE",
        help="train nothing: write each round's best constants from <output>/tuning.sqlite3 to FILE "
        f"(default: {TUNED_FILE.relative_to(TUNED_FILE.parents[2])}, which --constants tuned reads)",
    )
    round: str = option(
        "first",
        choices=tuple(ROUNDS),
        help="the declared round of replication.experiments.tuning.ROUNDS: "
        + "; ".join(f"{name}: {r.doc}, seeds {list(r.seeds)}" for name, r in ROUNDS.items())
        + " (default: first)",
    )
    trials: int | None = option(
        None, help="complete trials to reach (the same for every algorithm; default: the round's)"
    )
    setting: str | None = option(
        None, help=f"the pilot setting trials train in (default: the round's, else {TUNING_SETTING})"
    )
    seeds: tuple[int, ...] | None = option(
        None, metavar="S", help="the seeds of every trial, in the tuning block (default: the round's)"
    )
    output: str = option("data/tuning", help="root of the trials and the database (default: data/tuning)")


def tune(options: Tune) -> int:
    from replication.experiments.tuning import check_tuning_seeds, setting_of, write_tuned_constants
    from replication.experiments.tuning import tune as search

    tuning_round = ROUNDS[options.round]
    setting = setting_of(tuning_round, options.setting)
    database = Path(options.output) / "tuning.sqlite3"
    if options.export:
        path = write_tuned_constants(database, Path(options.export), setting)
        print(f"wrote {path}: each round's best constants from {database}")
        return 0
    if options.algorithm is None:
        raise ValueError(f"tune needs --algorithm, one of {list(tuning_round.spaces)} (or --export)")
    seeds = check_tuning_seeds(list(options.seeds or tuning_round.seeds))
    check_writable(options.output)
    start = time.perf_counter()
    with executor(options.executor, options.address, options.jobs) as on:
        train = trial_trainer(options.jobs, options.force, on, options.replace_committed)
        trials = options.trials or tuning_round.trials
        found = search(
            options.algorithm, setting, trials, seeds, Path(options.output), train, tuning_round=tuning_round
        )
    best = found.best_trial
    print(f"{found.study_name}: {len(found.trials)} trials; best: trial {best.number}, value {best.value:.3f}")
    print(f"  its settings: {best.params}")
    print(f"({time.perf_counter() - start:.1f} s)")
    return 0


@dataclass(frozen=True, kw_only=True)
class Peer(Forced):
    readings: tuple[str, ...] | None = option(
        None,
        metavar="NAME",
        help=f"readings (default: {', '.join(PEER_READINGS)}; with --pilot, {', '.join(PILOT_PEER)})",
    )
    seeds: tuple[int, ...] | None = option(
        None, metavar="N", help=SEEDS_HELP + " (default: 10; with --pilot, the pilot's)"
    )
    pilot: bool = option(False, help="train in the pilot's settings (readings.PILOT) instead")
    output: str | None = option(None, help="root of the runs (default: data/studies; with --pilot, data/pilot)")
    force: bool = option(False, help="retrain runs that are already complete")


def peer(options: Peer) -> int:
    from replication.experiments.peer import peer_state, train_peers
    from replication.experiments.readings import peer_specs

    output = options.output or ("data/pilot" if options.pilot else "data/studies")
    if options.pilot:  # the pilot's settings and seeds unless named
        specs = peer_specs(list(options.readings or PILOT_PEER), _seeds(options.seeds), output, PILOT)
    else:
        specs = peer_specs(list(options.readings or PEER_READINGS), seed_list(list(options.seeds or [10])), output)
    check_writable(output)
    guard_committed(specs, options.force, options.replace_committed, peer_state)
    start = time.perf_counter()
    print(summary_line(train_peers(specs, options.force), time.perf_counter() - start, "peer runs"))
    return 0


def _described(what: str, table: Mapping[str, Any]) -> str:
    """``what``, then each setting (or reading) of ``table`` with its doc."""
    return what + "; ".join(f"{name}: {setting.doc}" for name, setting in table.items())


COMMANDS: tuple[Command, ...] = (
    Command(
        "train",
        Train,
        train,
        "train one algorithm in one group",
        "Train one algorithm for one seed (--group) or a batch of seeds (--seeds) of a profile; a complete run is "
        "skipped unless --force, a partial one resumes from its checkpoint.",
    ),
    Command(
        "grid",
        Grid,
        grid,
        "train the groups × algorithms grid in parallel",
        "Train the groups (seeds) × algorithms grid of §4.5 for a profile, in batches of seeds on --jobs local "
        "processes or on Ray; complete runs are skipped unless --force, partial ones resume.",
    ),
    Command(
        "sensitivity",
        Sensitivity,
        sensitivity,
        "train ATRTD3's sensitivity study (T, κ, τ_a, k)",
        "Train ATRTD3 under each setting of experiments.readings.SENSITIVITY (each mechanism off, both off, each "
        "ten times stronger), profile quick; complete runs are skipped, partial ones resume.",
    ),
    Command(
        "study",
        Study,
        study,
        "train the readings study: each reading of the paper × its algorithms × its seeds",
        _described("Train the readings study (profile study): ", READINGS)
        + ". Complete runs are skipped, partial ones resume.",
    ),
    Command(
        "pilot",
        Pilot,
        pilot,
        "train the pilot of the paper-like task: where does TD3 learn it?",
        _described(
            "Train TD3 in each setting of the pilot (profile study, the paper-like reading, "
            f"{PILOT_SEEDS[0]}–{PILOT_SEEDS[-1]} as seeds): ",
            PILOT,
        )
        + ". Complete runs are skipped, partial ones resume.",
    ),
    Command(
        "peer",
        Peer,
        peer,
        "train Stable-Baselines3's TD3 beside ours on the study's task, readings and seeds",
        "Train SB3's TD3 (pip install -e '.[peer]') in the study's readings, logged like ours under "
        "data/studies/<reading>/study/group<G>/sb3_td3.*; notebook 10 compares it with our TD3.",
    ),
    Command(
        "held-out",
        HeldOut,
        held_out,
        "train the four algorithms at their tuned and default constants on held-out seeds",
        _described(
            "Train the held-out comparison (readings.HELD_OUT; profile study, the tuning's setting "
            f"{TUNING_SETTING}, seeds {HELD_OUT_SEEDS[0]}–{HELD_OUT_SEEDS[-1]}, which no trial saw): ",
            HELD_OUT,
        )
        + ". Complete runs are skipped, partial ones resume.",
    ),
    Command(
        "confirm",
        Confirm,
        confirm,
        "train the pre-registered confirmatory study",
        "Train the confirmatory study as its pre-registration says (setting, constants, algorithms, seeds, "
        "controls, output folder), with compact logs; only from a committed tree and a committed "
        "pre-registration. Complete runs are skipped, partial ones resume.",
    ),
    Command(
        "tune",
        Tune,
        tune,
        "tune one algorithm's most sensitive settings with Optuna, on tuning seeds, in a pilot setting",
        "Search the settings of replication.experiments.tuning.SEARCH_SPACES for one algorithm (the same trials "
        "and seeds per trial for every algorithm), each trial scored by the primary endpoint (the late-window "
        "Case-1 share) on tuning seeds; the search lives in <output>/tuning.sqlite3 and a killed one resumes.",
    ),
    Command(
        "diagnose",
        Diagnose,
        diagnose,
        "why ATRTD3 falls late: its confirmatory runs with the diagnostics log, each mechanism off in turn",
        "Retrain a confirmatory study's ATRTD3 runs with the diagnostics log (experiments.diagnosis.DIAGNOSES): "
        "the first study's seeds that collapsed and seeds that did not, in the full arm and with tetanic "
        "stimulation, amnesia and rebirth off in turn, under data/diagnosis/ARM; or the deciding study's first "
        "four seeds in the full arm, under data/diagnosis_third/full (exploratory).",
    ),
    Command(
        "calibrate",
        Calibrate,
        calibrate,
        "the second study's positive control, calibrated: TD3 at its best and with handicapped learning rates",
        "Train TD3 at its second-round tuned constants and with its learning rates moved part of the way towards "
        "the defaults (experiments.calibration.FRACTIONS), on seeds of their own "
        "(experiments.calibration.CALIBRATION_SEEDS), under <output>/SETTING (exploratory: it sizes the positive "
        "control of the second pre-registration). Needs TD3's second tuning round complete.",
    ),
)
"""The training commands, in the order ``replicate --help`` lists them with the others."""
