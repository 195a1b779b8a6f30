"""The commands' handlers: each turns parsed arguments into calls of the layer that owns the work
(:mod:`replication.experiments.launch` for training, the studies' modules, the modules of ``replication.publish``)
and prints what was done. :data:`HANDLERS` names them for the parser."""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Iterable, Sequence
from dataclasses import replace
from pathlib import Path

from replication.common.files import check_new_file, check_writable
from replication.common.names import ALGORITHM_NAMES
from replication.experiments.constants import constant_overrides
from replication.experiments.diagnosis import DIAGNOSIS_ARMS, DIAGNOSIS_SEEDS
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
from replication.experiments.profiles import resolve_config, with_overrides
from replication.experiments.readings import (
    HELD_OUT,
    PEER_READINGS,
    PILOT,
    PILOT_PEER,
    PILOT_SETTINGS,
    reading_specs,
    sensitivity_specs,
    study_specs,
)
from replication.experiments.runs import RunSpec
from replication.experiments.seeds import GROUPS, check_grid, seed_list
from replication.experiments.tuning import ROUNDS, TUNING_SETTING

# The training, notebook and plotting modules (torch, papermill, matplotlib) are imported by the
# commands that use them, so that --help and bad arguments answer at once (benchmarks/bench_cli.py).


PREREGISTRATION = Path("data/confirmatory/preregistration.yaml")
"""The confirmatory study's pre-registration (``replicate confirm``)."""


def _specs(args: argparse.Namespace, groups: Iterable[int], algorithms: Iterable[str]) -> list[RunSpec]:
    groups, algorithms = check_grid(groups, algorithms)
    configs = {
        a: resolve_config(args.profile, {**constant_overrides(args.constants, a), **args.set}) for a in algorithms
    }
    check_writable(Path(args.output) / args.profile)
    return [RunSpec(args.profile, g, a, configs[a], Path(args.output)) for g in groups for a in algorithms]


def _train(args: argparse.Namespace) -> int:
    specs = _specs(args, [args.group] if args.group is not None else seed_list(args.seeds), [args.algorithm])
    guard_committed(specs, args.force, args.replace_committed)  # reported before anything starts
    start = time.perf_counter()
    name = specs[0].name if len(specs) == 1 else f"{args.algorithm}, a batch of {len(specs)} seeds"
    print("\n".join(train_here(specs, args.force, name)))
    print(f"({time.perf_counter() - start:.1f} s)")
    return 0


def _run_all(specs: Sequence[RunSpec], args: argparse.Namespace, output: str | Path | None = None) -> int:
    """Train ``specs`` in parallel (complete runs skipped unless --force) and say what was done."""
    if output is not None:
        check_writable(Path(output))
    start = time.perf_counter()
    with executor(args.executor, args.address, args.jobs) as on:
        results = train_all(specs, args.jobs, args.force, args.batch_size, on, args.replace_committed)
    print(summary_line(results, time.perf_counter() - start))
    return 0


def _seeds(args: argparse.Namespace) -> list[int]:
    return seed_list(args.seeds) if args.seeds is not None else list(args.groups or GROUPS)


def _grid(args: argparse.Namespace) -> int:
    return _run_all(_specs(args, _seeds(args), args.algorithms), args)


def _sensitivity(args: argparse.Namespace) -> int:
    return _run_all(
        with_overrides(sensitivity_specs(args.groups, args.episodes, args.output), args.set), args, args.output
    )


def _study(args: argparse.Namespace) -> int:
    seeds = seed_list(args.seeds) if args.seeds else None
    return _run_all(with_overrides(study_specs(args.readings, seeds, args.output), args.set), args, args.output)


def _pilot_seeds(args: argparse.Namespace) -> list[int] | None:
    return check_block_seeds(seed_list(args.seeds) if args.seeds else None, "pilot", "pilot")


def _pilot(args: argparse.Namespace) -> int:
    settings = args.settings or list(PILOT)  # the bases train when named
    specs = reading_specs(PILOT_SETTINGS, settings, _pilot_seeds(args), args.output, "pilot setting")
    return _run_all(with_overrides(specs, args.set), args, args.output)


def _held_out(args: argparse.Namespace) -> int:
    _, algorithms = check_grid([], args.algorithms)
    table = {name: replace(r, algorithms=tuple(algorithms)) for name, r in HELD_OUT.items()}
    specs = reading_specs(table, args.settings, _pilot_seeds(args), args.output, "held-out setting", args.set)
    return _run_all(specs, args, args.output)


def _confirm(args: argparse.Namespace) -> int:
    from replication.experiments.preregistration import confirmatory_specs, load_preregistration

    plan = load_preregistration(Path(args.preregistration))
    specs = confirmatory_specs(plan, args.arms, {"log_format": "compact", **args.set})
    check_committed(Path(args.preregistration), args.allow_dirty)
    return _run_all(specs, args, plan.runs_dir)


def _diagnose(args: argparse.Namespace) -> int:
    from replication.experiments.diagnosis import diagnosis_specs

    seeds = args.seeds or [*DIAGNOSIS_SEEDS["collapsed"], *DIAGNOSIS_SEEDS["kept"]]
    specs = diagnosis_specs(Path(args.preregistration), args.arms or DIAGNOSIS_ARMS, seeds, Path(args.output))
    return _run_all(with_overrides(specs, args.set), args, args.output)


def _calibrate(args: argparse.Namespace) -> int:
    from replication.experiments.calibration import calibration_specs
    from replication.experiments.tuning import SECOND, round_best

    why = "the calibration trains on TD3's best"
    base = round_best(Path(args.tuning) / "tuning.sqlite3", "td3", TUNING_SETTING, SECOND, why)
    return _run_all(with_overrides(calibration_specs(base, args.output), args.set), args, args.output)


def _tune(args: argparse.Namespace) -> int:
    from replication.experiments.tuning import check_tuning_seeds, setting_of, tune, write_tuned_constants

    tuning_round = ROUNDS[args.round]
    setting = setting_of(tuning_round, args.setting)
    if args.export:
        path = write_tuned_constants(Path(args.output) / "tuning.sqlite3", Path(args.export), setting)
        print(f"wrote {path}: each round's best constants from {Path(args.output) / 'tuning.sqlite3'}")
        return 0
    if args.algorithm is None:
        raise ValueError(f"tune needs --algorithm, one of {list(ROUNDS[args.round].spaces)} (or --export)")
    seeds = check_tuning_seeds(args.seeds or list(tuning_round.seeds))
    check_writable(args.output)
    start = time.perf_counter()
    with executor(args.executor, args.address, args.jobs) as on:
        train = trial_trainer(args.jobs, args.force, on, args.replace_committed)
        trials = args.trials or tuning_round.trials
        study = tune(args.algorithm, setting, trials, seeds, Path(args.output), train, tuning_round=tuning_round)
    best = study.best_trial
    print(f"{study.study_name}: {len(study.trials)} trials; best: trial {best.number}, value {best.value:.3f}")
    print(f"  its settings: {best.params}")
    print(f"({time.perf_counter() - start:.1f} s)")
    return 0


def _peer(args: argparse.Namespace) -> int:
    from replication.experiments.peer import peer_state, train_peers
    from replication.experiments.readings import peer_specs

    output = args.output or ("data/pilot" if args.pilot else "data/studies")
    if args.pilot:  # the pilot's settings and seeds unless named
        specs = peer_specs(
            args.readings or list(PILOT_PEER), seed_list(args.seeds) if args.seeds else None, output, PILOT
        )
    else:
        specs = peer_specs(args.readings or list(PEER_READINGS), seed_list(args.seeds or [10]), output)
    check_writable(output)
    guard_committed(specs, args.force, args.replace_committed, peer_state)
    start = time.perf_counter()
    print(summary_line(train_peers(specs, args.force), time.perf_counter() - start, "peer runs"))
    return 0


def _readme(args: argparse.Namespace) -> int:
    from replication.publish.readme import rewrite_pages

    pages, stale = rewrite_pages(Path(args.readme), args.check)
    names = ", ".join(str(p) for p in stale)
    if args.check and stale:
        print(f"{names}: results tables differ from the data; run: replicate readme", file=sys.stderr)
        return 1
    if args.check:
        print(f"{args.readme} and {len(pages) - 1} docs pages: their results tables equal the data")
    else:
        print(
            f"results tables rewritten in {names}" if stale else f"{args.readme} and the docs pages: already up to date"
        )
    return 0


def _report(args: argparse.Namespace) -> int:
    from replication.publish.site import build_site, check_site_folder

    check_site_folder(args.out)
    check_writable(args.out.parent)
    start = time.perf_counter()
    index = build_site(args.out, args.docs, args.notebooks, args.figures, strict=args.strict)
    print(f"{index} ({time.perf_counter() - start:.1f} s)")
    return 0


def _animate(args: argparse.Namespace) -> int:
    from replication.publish.animation import write_animation

    check_new_file(args.output, args.force)
    check_writable(args.output.parent)
    path = write_animation(args.profile, args.group, args.algorithms, args.output, args.set, Path(args.runs))
    print(f"{path}: {', '.join(args.algorithms)} on group {args.group} of profile {args.profile}")
    return 0


def _regenerate(args: argparse.Namespace) -> int:
    from replication.publish.regenerate import regenerate

    start = time.perf_counter()
    seeds = _seeds(args)
    check_grid(seeds, ALGORITHM_NAMES)
    with executor(args.executor, args.address, args.jobs) as on:
        status = regenerate(args.profile, args.notebooks, Path(args.output), args.out, args.only, args.jobs,
                            train=not args.no_train, seeds=seeds, batch_size=args.batch_size, executor=on)  # fmt: skip
    print(f"regenerate --profile {args.profile}: {time.perf_counter() - start:.1f} s")
    return status


def _verify(args: argparse.Namespace) -> int:
    from replication.analysis.verification import choose_runs, verification_report, verify_golden
    from replication.experiments.grid import run_grid

    def train(specs: list[RunSpec]) -> None:
        run_grid(specs, jobs=args.jobs, show_progress=True)

    start = time.perf_counter()
    if args.golden:
        lines, status = verify_golden(args.golden_file, args.write, train)
    else:
        chosen, plan = choose_runs(Path(args.runs), args.names or (), args.sample, args.seed, args.jobs)
        print(plan)
        lines, status = verification_report(chosen, train)
        lines[-1] += f" ({time.perf_counter() - start:.0f} s)"
    print("\n".join(lines))
    return status


HANDLERS = {
    "train": _train,
    "grid": _grid,
    "sensitivity": _sensitivity,
    "study": _study,
    "pilot": _pilot,
    "held-out": _held_out,
    "confirm": _confirm,
    "diagnose": _diagnose,
    "calibrate": _calibrate,
    "tune": _tune,
    "peer": _peer,
    "readme": _readme,
    "report": _report,
    "animate": _animate,
    "regenerate": _regenerate,
    "verify": _verify,
}
"""Each command's handler, by the name ``replicate`` takes it (:mod:`replication.cli.parser` wires them)."""
