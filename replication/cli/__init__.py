"""The ``replicate`` command: its grammar drawn from the typed commands
(:mod:`replication.experiments.commands`, :mod:`replication.publish.commands`) by
:mod:`replication.cli.parser`; ``replicate --help`` lists them, ``replicate COMMAND --help`` gives
each one's options. The errors a command can meet, each said in one line with its exit status:
bad input (2, before any long work), a run that blocks the work (2, with the command that mends it),
a failed run of a grid (1), an interruption (130, saying what was kept)."""

from __future__ import annotations

import signal
import sys

from replication.cli.parser import build_parser, parse
from replication.common.signals import raise_keyboard_interrupt
from replication.experiments.commands import SET_HELP
from replication.experiments.runs import RunInTheWay

__all__ = ["SET_HELP", "build_parser", "main"]


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    command, given = parse(build_parser(), argv)
    options = None
    signal.signal(signal.SIGTERM, raise_keyboard_interrupt)  # SIGTERM stops as Ctrl-C does
    try:
        options = command.options(**given)  # its checks (--jobs, --batch-size) before any work
        return command.run(options)
    except KeyboardInterrupt:
        if getattr(options, "force", False):  # the runs it completed are new; the others are back as they were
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
