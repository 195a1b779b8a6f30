"""The ``replicate`` command.

    replicate train --algorithm A (--group G | --seeds N ...) [--profile P] [--output DIR] [--set field=value ...]
    replicate grid [--profile P] [--seeds N ... | --groups G ...] [--algorithms A ...] [--jobs N] [--batch-size S]
    replicate sensitivity [--groups G ...] [--episodes N] [--jobs N] [--batch-size S]
    replicate study [--readings NAME ...] [--seeds N ...] [--jobs N] [--batch-size S]
    replicate regenerate [--profile P] [--seeds N ...] [--out DIR] [--only NAME ...] [--no-train]
    replicate pilot [--settings NAME ...] [--seeds N ...] [--jobs N] [--batch-size S]
    replicate peer [--readings NAME ...] [--seeds N ...] [--pilot]
    replicate tune --algorithm A [--round R] [--trials N] [--setting NAME] [--seeds S ...] [--jobs N] | --export [FILE]
    replicate held-out [--settings tuned defaults] [--seeds S ...] [--jobs N]
    replicate confirm [--preregistration FILE] [--arms ARM ...] [--jobs N] [--allow-dirty]
    replicate readme [--check]
    replicate report [--out DIR]   (the docs site)
    replicate animate [--profile P] [--group G] [--runs DIR] [--output FILE]
    replicate diagnose [--arms ARM ...] [--seeds S ...] [--jobs N]
    replicate calibrate [--tuning DIR] [--output DIR] [--jobs N]
    replicate verify [--sample K] [--runs DIR] [--seed S] [--run NAME ...] [--golden [--write]]

``study`` trains the readings study (``readings.READINGS``), ``pilot`` the pilot of the paper-like
task (``readings.PILOT``), ``held-out`` the four algorithms at their tuned and default constants
on held-out seeds (``readings.HELD_OUT``); ``--constants tuned`` gives any run the tuning's best.
``grid``, ``sensitivity``, ``study`` and ``regenerate`` train on local processes, or on a Ray cluster with
``--executor ray [--address HOST:PORT]`` (:mod:`replication.experiments.ray_executor`).

``train`` trains one run, ``grid`` the groups × algorithms of §4.5 in parallel processes (complete
runs are skipped unless ``--force``; partial ones resume from their checkpoint), and ``regenerate``
trains what is missing and re-executes every report notebook with papermill (in place for the
committed ``quick`` profile, under ``results/<profile>`` for the others), exporting figures and tables.
"""

from __future__ import annotations

import signal
import sys

from replication.cli.parser import SET_HELP, build_parser
from replication.common.signals import raise_keyboard_interrupt
from replication.experiments.runs import RunInTheWay

__all__ = ["SET_HELP", "build_parser", "main"]


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    if getattr(args, "batch_size", None) is not None and args.batch_size < 1:
        print(f"replicate: error: --batch-size must be at least 1, got {args.batch_size}", file=sys.stderr)
        return 2
    if getattr(args, "jobs", 1) < 1:
        print(f"replicate: error: --jobs must be at least 1, got {args.jobs}", file=sys.stderr)
        return 2
    signal.signal(signal.SIGTERM, raise_keyboard_interrupt)  # SIGTERM stops as Ctrl-C does
    try:
        return args.run(args)
    except KeyboardInterrupt:
        if getattr(args, "force", False):  # the runs it completed are new; the others are back as they were
            what = "the runs it completed are replaced, the others are back as they were (rerun with --force "
            what += "to replace them too)"
        else:
            what = "what was checkpointed is kept: rerun the same command to resume"
        print(f"\nreplicate: interrupted; {what}", file=sys.stderr)
        return 130
    except RunInTheWay as err:  # a run's files block the work: say which command mends just that run
        from replication.experiments.guard import mend_hint

        print(f"replicate: error: {err}\n  {mend_hint(err.spec, ['replicate', *argv])}", file=sys.stderr)
        return 2
    except ValueError as err:  # bad input, found before any long work
        print(f"replicate: error: {err}", file=sys.stderr)
        return 2
    except RuntimeError as err:  # a run of the grid failed; the others finished
        print(f"replicate: {err}", file=sys.stderr)
        return 1
