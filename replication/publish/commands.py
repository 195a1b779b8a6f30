"""The publishing commands, typed (:mod:`replication.common.options`): ``replicate readme``,
``report``, ``animate``, ``regenerate`` and ``verify``, each command's options one frozen dataclass
with its defaults and help, and the function that runs it. :data:`COMMANDS` lists them for the
command line (:mod:`replication.cli.parser`).

The notebook, site and plotting modules are imported by the functions that use them, so that
``--help`` answers at once."""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path

from replication.common.files import check_new_file, check_writable
from replication.common.names import ALGORITHM_NAMES
from replication.common.options import Command, Overrides, option
from replication.experiments.commands import SET_HELP, Jobs, Seeds, Workers
from replication.experiments.launch import executor
from replication.experiments.profiles import PROFILES
from replication.experiments.runs import RunSpec
from replication.experiments.seeds import check_grid
from replication.experiments.verify import GOLDEN_PATH
from replication.publish.layout import ANIMATION_PATH, SITE_DIR

__all__ = ["COMMANDS"]


@dataclass(frozen=True, kw_only=True)
class Readme:
    readme: str = option("README.md", help="the README to rewrite (default: README.md)")
    check: bool = option(False, help="change nothing; exit 1 if the tables differ from the data")


def readme(options: Readme) -> int:
    from replication.publish.readme import rewrite_pages

    pages, stale = rewrite_pages(Path(options.readme), options.check)
    names = ", ".join(str(p) for p in stale)
    if options.check and stale:
        print(f"{names}: results tables differ from the data; run: replicate readme", file=sys.stderr)
        return 1
    if options.check:
        print(f"{options.readme} and {len(pages) - 1} docs pages: their results tables equal the data")
    elif stale:
        print(f"results tables rewritten in {names}")
    else:
        print(f"{options.readme} and the docs pages: already up to date")
    return 0


@dataclass(frozen=True, kw_only=True)
class Report:
    docs: Path = option(Path("docs"), help="the site's pages (default: docs)")
    notebooks: Path = option(Path("notebooks"), help="executed notebooks (default: notebooks)")
    figures: Path = option(Path("figures"), help="the figures (default: figures)")
    out: Path = option(
        SITE_DIR, help=f"site folder: new, empty, or an earlier site, which is replaced (default: {SITE_DIR})"
    )
    strict: bool = option(
        False,
        help="fail on any Sphinx warning, a cross-reference that resolves to nothing or to two targets among them "
        "(CI builds with it)",
    )


def report(options: Report) -> int:
    from replication.publish.site import build_site, check_site_folder

    check_site_folder(options.out)
    check_writable(options.out.parent)
    start = time.perf_counter()
    index = build_site(options.out, options.docs, options.notebooks, options.figures, strict=options.strict)
    print(f"{index} ({time.perf_counter() - start:.1f} s)")
    return 0


@dataclass(frozen=True, kw_only=True)
class Animate:
    profile: str = option("quick", help=f"named configuration, one of {list(PROFILES)} (default: quick)")
    set: Overrides = option({}, metavar="FIELD=VALUE", help=SET_HELP)
    runs: str = option("data/runs", help="root of the runs (default: data/runs)")
    group: int = option(1, help="the seed: group G (default: 1)")
    algorithms: tuple[str, ...] = option(list(ALGORITHM_NAMES), metavar="A", help=f"default: {list(ALGORITHM_NAMES)}")
    output: Path = option(ANIMATION_PATH, help=f"the GIF (default: {ANIMATION_PATH})")
    force: bool = option(False, help="replace --output if it exists")


def animate(options: Animate) -> int:
    from replication.publish.animation import write_animation

    check_new_file(options.output, options.force)
    check_writable(options.output.parent)
    algorithms = list(options.algorithms)
    path = write_animation(options.profile, options.group, algorithms, options.output, options.set, Path(options.runs))
    print(f"{path}: {', '.join(algorithms)} on group {options.group} of profile {options.profile}")
    return 0


@dataclass(frozen=True, kw_only=True)
class Regenerate(Seeds, Workers):
    profile: str = option(
        "quick", help=f"one of {list(PROFILES)} (default: quick, the committed one, regenerated in place)"
    )
    output: str = option("data/runs", help="root of the episode logs (default: data/runs)")
    out: Path | None = option(
        None, help="where executed notebooks, figures and tables go (default: in place for quick, else results/PROFILE)"
    )
    notebooks: Path = option(Path("notebooks"), help="notebook folder (default: notebooks)")
    only: tuple[str, ...] | None = option(None, metavar="NAME", help="execute only these notebooks (file stems)")
    no_train: bool = option(False, help="only execute the notebooks (fails where runs are missing)")


def regenerate(options: Regenerate) -> int:
    from replication.publish.regenerate import regenerate as execute

    start = time.perf_counter()
    seeds = options.seed_list()
    check_grid(seeds, ALGORITHM_NAMES)
    only = list(options.only) if options.only else None
    with executor(options.executor, options.address, options.jobs) as on:
        status = execute(options.profile, options.notebooks, Path(options.output), options.out, only, options.jobs,
                         train=not options.no_train, seeds=seeds, batch_size=options.batch_size,
                         executor=on)  # fmt: skip
    print(f"regenerate --profile {options.profile}: {time.perf_counter() - start:.1f} s")
    return status


@dataclass(frozen=True, kw_only=True)
class Verify(Jobs):
    runs: str = option("data/runs/quick", help="where to draw from (default: data/runs/quick)")
    sample: int = option(4, metavar="K", help="runs to draw (default: 4)")
    seed: int = option(0, metavar="S", help="the draw's seed (default: 0)")
    names: tuple[str, ...] | None = option(
        None, flag="--run", metavar="NAME", help="these runs instead of a draw, e.g. quick/group1/td3"
    )
    golden: bool = option(False, help="the golden digests (GOLDEN_PATH) instead")
    write: bool = option(False, help="with --golden: write this CPU's digests there")
    golden_file: Path = option(GOLDEN_PATH, help=f"default: {GOLDEN_PATH}")


def verify(options: Verify) -> int:
    from replication.analysis.verification import choose_runs, verification_report, verify_golden
    from replication.experiments.grid import run_grid

    def train(specs: list[RunSpec]) -> None:
        run_grid(specs, jobs=options.jobs, show_progress=True)

    start = time.perf_counter()
    if options.golden:
        lines, status = verify_golden(options.golden_file, options.write, train)
    else:
        chosen, plan = choose_runs(Path(options.runs), options.names or (), options.sample, options.seed, options.jobs)
        print(plan)
        lines, status = verification_report(chosen, train)
        lines[-1] += f" ({time.perf_counter() - start:.0f} s)"
    print("\n".join(lines))
    return status


COMMANDS: tuple[Command, ...] = (
    Command(
        "readme",
        Readme,
        readme,
        "rewrite the results tables of the README and of docs/*.md from data/tables and results/ (or check them)",
        "Rewrite every <!-- results:NAME --> block of the README and of the docs pages beside it (docs/*.md) from "
        "the exported tables, so that no number in them is copied by hand.",
    ),
    Command(
        "report",
        Report,
        report,
        f"build the docs site from docs/ and the executed notebooks ({SITE_DIR}/index.html)",
        "Build the docs site offline with Sphinx and MyST-NB: the answer, the results, the method, the how-tos, "
        "every executed notebook (rendered as stored) and the API reference, with search; nothing in it loads "
        "from the network.",
    ),
    Command(
        "animate",
        Animate,
        animate,
        "animate the arms of one seed's runs reaching the target (GIF)",
        "Roll out once the final greedy policy that each algorithm's run of one seed saved "
        "(<runs>/<profile>/group<G>/<algorithm>.policy.npz; nothing is retrained), and write the arms side by side "
        "as an animated GIF.",
    ),
    Command(
        "regenerate",
        Regenerate,
        regenerate,
        "train what is missing, then re-execute every notebook with papermill",
        "Train the runs the notebooks read that are missing (a profile's grid, the sensitivity study, the "
        "readings study's trained readings), then execute every notebook with papermill: in place for the quick "
        "profile, under results/<profile> for the others; list the artefacts in artefacts.json.",
    ),
    Command(
        "verify",
        Verify,
        verify,
        "retrain committed runs into a scratch folder and say whether their bytes came back",
        "Retrain a seeded draw (or named runs) of the committed runs into a scratch folder, smallest first, and "
        "report each: identical; different where the bytes are promised (a portable run, or a native one on the "
        "same kind of CPU): a defect, exit status 1; or, for a native run from another kind of CPU, compared by "
        "its late-window Case-1 share in an equivalence test. Writes nothing in data/. --golden trains the short "
        "golden runs instead and compares their digests with the committed ones.",
    ),
)
"""The publishing commands, listed after the training ones by ``replicate --help``."""
