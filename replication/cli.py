"""The ``replicate`` command.

    replicate regenerate [--notebooks DIR] [--only NAME ...]

``regenerate`` re-executes every report notebook with papermill, in place, so that each artefact
(table, figure) is rewritten from the library and the data.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from tqdm import tqdm

from replication.notebooks import NotebookFailed, execute_notebook, notebook_paths


def _regenerate(args: argparse.Namespace) -> int:
    paths = notebook_paths(args.notebooks)
    if args.only:
        known = {p.stem: p for p in paths}
        unknown = [name for name in args.only if name not in known]
        if unknown:
            raise ValueError(f"unknown notebook(s) {unknown}; expected names among {sorted(known)}")
        paths = [known[name] for name in args.only]
    failures: list[NotebookFailed] = []
    for path in tqdm(paths, desc="notebooks", unit="nb", disable=None):
        try:
            execute_notebook(path)
        except NotebookFailed as failure:
            failures.append(failure)
            tqdm.write(f"FAILED {failure}", file=sys.stderr)
    print(f"{len(paths) - len(failures)} of {len(paths)} notebooks executed")
    return 1 if failures else 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="replicate", description="Regenerate the ATRTD3 replication's artefacts.")
    commands = parser.add_subparsers(dest="command", required=True)
    regenerate = commands.add_parser("regenerate", help="re-execute every report notebook with papermill")
    regenerate.add_argument("--notebooks", type=Path, default=Path("notebooks"), help="notebook folder (default: notebooks)")
    regenerate.add_argument("--only", nargs="+", metavar="NAME", help="execute only these notebooks (file stems)")
    regenerate.set_defaults(run=_regenerate)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.run(args)
    except ValueError as err:
        print(f"replicate: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
