"""The ``replicate`` command.

    replicate train --algorithm A --group G [--profile P] [--output DIR] [--set field=value ...] [--force]
    replicate grid [--profile P] [--groups G ...] [--algorithms A ...] [--jobs N] [--set ...] [--force]
    replicate sensitivity [--groups G ...] [--episodes N] [--jobs N]
    replicate regenerate [--profile P] [--out DIR] [--only NAME ...] [--no-train]

``train`` trains one run, ``grid`` the groups × algorithms of §4.5 in parallel processes (complete
runs are skipped unless ``--force``; partial ones resume from their checkpoint), and ``regenerate``
trains what is missing and re-executes every report notebook with papermill (in place for the
committed ``quick`` profile, under ``results/<profile>`` for the others), exporting figures and tables.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Iterable, Sequence
from pathlib import Path

from tqdm import tqdm

from replication.experiment import (
    ALGORITHM_NAMES,
    GROUPS,
    PROFILES,
    SENSITIVITY_EPISODES,
    SENSITIVITY_GROUPS,
    check_grid,
    resolve_config,
    sensitivity_specs,
)
from replication.files import check_writable
from replication.regenerate import regenerate
from replication.runner import run_grid, run_state, train_run
from replication.runs import RunSpec


def _specs(args: argparse.Namespace, groups: Iterable[int], algorithms: Iterable[str]) -> list[RunSpec]:
    config = resolve_config(args.profile, args.set or [])
    groups, algorithms = check_grid(groups, algorithms)
    check_writable(Path(args.output) / args.profile)
    return [RunSpec(args.profile, g, a, config, Path(args.output)) for g in groups for a in algorithms]


def _train(args: argparse.Namespace) -> int:
    (spec,) = _specs(args, [args.group], [args.algorithm])
    if not args.force:
        run_state(spec)  # a corrupt or foreign run is reported before anything starts
    start = time.perf_counter()
    with tqdm(
        total=spec.config.episodes, desc=spec.name, unit="ep", disable=None
    ) as bar:  # in this process: kill -9 stops it

        def progress(name: str, episode: int, row: dict) -> None:
            bar.update(episode - bar.n)
            bar.set_postfix_str(
                f"score {row['average_score']:.3f}, final distance {row['final_distance']:.3f} m", refresh=False
            )

        result = train_run(spec, force=args.force, progress=progress)
    print(f"{spec.name}: {result} ({time.perf_counter() - start:.1f} s)")
    return 0


def _run_all(specs: Sequence[RunSpec], args: argparse.Namespace) -> int:
    """Train ``specs`` in parallel (complete runs skipped unless --force) and say what was done."""
    start = time.perf_counter()
    results = run_grid(specs, jobs=args.jobs, force=args.force)
    trained = sum(r == "trained" for r in results.values())
    print(
        f"{len(specs)} runs: {trained} trained, {len(specs) - trained} already complete "
        f"({time.perf_counter() - start:.1f} s)"
    )
    return 0


def _grid(args: argparse.Namespace) -> int:
    return _run_all(_specs(args, args.groups, args.algorithms), args)


def _sensitivity(args: argparse.Namespace) -> int:
    specs = sensitivity_specs(args.groups, args.episodes, args.output)
    check_writable(args.output)
    return _run_all(specs, args)


def _regenerate(args: argparse.Namespace) -> int:
    start = time.perf_counter()
    status = regenerate(
        args.profile, args.notebooks, Path(args.output), args.out, args.only, args.jobs, train=not args.no_train
    )
    print(f"regenerate --profile {args.profile}: {time.perf_counter() - start:.1f} s")
    return status


def _run_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--profile", default="quick", help=f"named configuration, one of {list(PROFILES)} (default: quick)"
    )
    parser.add_argument("--output", default="data/runs", help="root of the episode logs (default: data/runs)")
    parser.add_argument(
        "--set",
        action="append",
        metavar="FIELD=VALUE",
        help="override a field: episodes=100, env.stop_threshold=0.1, agent.tetanic_kappa=0.3",
    )
    parser.add_argument("--force", action="store_true", help="retrain runs that are already complete")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="replicate", description="Train and regenerate the ATRTD3 replication's artefacts."
    )
    commands = parser.add_subparsers(dest="command", required=True)

    train = commands.add_parser("train", help="train one algorithm in one group")
    train.add_argument("--algorithm", required=True, help=f"one of {list(ALGORITHM_NAMES)}")
    train.add_argument("--group", required=True, type=int, help=f"one of {list(GROUPS)}")
    _run_options(train)
    train.set_defaults(run=_train)

    grid = commands.add_parser("grid", help="train the groups × algorithms grid in parallel")
    grid.add_argument("--groups", nargs="+", type=int, default=list(GROUPS))
    grid.add_argument("--algorithms", nargs="+", default=list(ALGORITHM_NAMES))
    grid.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="parallel runs (default: one per core)")
    _run_options(grid)
    grid.set_defaults(run=_grid)

    sensitivity = commands.add_parser("sensitivity", help="train ATRTD3's sensitivity study (T, κ, τ_a, k)")
    sensitivity.add_argument("--groups", nargs="+", type=int, default=list(SENSITIVITY_GROUPS))
    sensitivity.add_argument(
        "--episodes", type=int, default=SENSITIVITY_EPISODES, help=f"episodes per run (default {SENSITIVITY_EPISODES})"
    )
    sensitivity.add_argument(
        "--output", default="data/sensitivity", help="root of the study's runs (default: data/sensitivity)"
    )
    sensitivity.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    sensitivity.add_argument("--force", action="store_true")
    sensitivity.set_defaults(run=_sensitivity)

    regenerate = commands.add_parser(
        "regenerate", help="train what is missing, then re-execute every notebook with papermill"
    )
    regenerate.add_argument(
        "--profile",
        default="quick",
        help=f"one of {list(PROFILES)} (default: quick, the committed one, regenerated in place)",
    )
    regenerate.add_argument("--output", default="data/runs", help="root of the episode logs (default: data/runs)")
    regenerate.add_argument(
        "--out",
        type=Path,
        help="where executed notebooks, figures and tables go (default: in place for quick, else results/PROFILE)",
    )
    regenerate.add_argument(
        "--notebooks", type=Path, default=Path("notebooks"), help="notebook folder (default: notebooks)"
    )
    regenerate.add_argument("--only", nargs="+", metavar="NAME", help="execute only these notebooks (file stems)")
    regenerate.add_argument(
        "--jobs", type=int, default=os.cpu_count() or 1, help="parallel training runs (default: one per core)"
    )
    regenerate.add_argument(
        "--no-train", action="store_true", help="only execute the notebooks (fails where runs are missing)"
    )
    regenerate.set_defaults(run=_regenerate)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if getattr(args, "jobs", 1) < 1:
        print(f"replicate: error: --jobs must be at least 1, got {args.jobs}", file=sys.stderr)
        return 2
    try:
        return args.run(args)
    except ValueError as err:  # bad input, found before any long work
        print(f"replicate: error: {err}", file=sys.stderr)
        return 2
    except RuntimeError as err:  # a run of the grid failed; the others finished
        print(f"replicate: {err}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
