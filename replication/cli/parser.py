"""The command line's grammar: every ``replicate`` command, its options and their help, each command
bound to its handler (:data:`replication.cli.commands.HANDLERS`)."""

from __future__ import annotations

import argparse
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from replication.cli.commands import HANDLERS, PREREGISTRATION
from replication.common.names import ALGORITHM_NAMES
from replication.experiments.constants import CONSTANTS, TUNED_FILE
from replication.experiments.diagnosis import DIAGNOSIS_ARMS, DIAGNOSIS_SEEDS
from replication.experiments.profiles import PROFILES, parse_override
from replication.experiments.readings import (
    BASES,
    HELD_OUT,
    HELD_OUT_SEEDS,
    PEER_READINGS,
    PILOT,
    PILOT_PEER,
    PILOT_SEEDS,
    READINGS,
    SENSITIVITY_EPISODES,
    SENSITIVITY_GROUPS,
)
from replication.experiments.seeds import GROUPS
from replication.experiments.tuning import ROUNDS, TUNING_SETTING
from replication.experiments.verify import GOLDEN_PATH
from replication.publish.layout import ANIMATION_PATH, SITE_DIR

# The training, notebook and plotting modules (torch, papermill, matplotlib) are imported by the
# commands that use them, so that --help and bad arguments answer at once (benchmarks/bench_cli.py).


FORCE_HELP = (
    "retrain runs that are already complete; their files wait aside (.<name>.replaced) until the new run "
    "completes, and come back if it fails or is interrupted"
)
REPLACE_COMMITTED_HELP = (
    "with --force: also replace runs that are committed to git (the package's reference data); "
    "without it, --force refuses them"
)


class SetOverride(argparse.Action):
    """``--set FIELD=VALUE``, read where the command line is: each one into the namespace's dict of
    typed overrides (:func:`~replication.experiments.profiles.parse_override`), the later of two for one
    field winning; text that names no field is refused at once."""

    def __call__(
        self,
        parser: argparse.ArgumentParser,
        namespace: argparse.Namespace,
        values: str | Sequence[Any] | None,
        option_string: str | None = None,
    ) -> None:
        try:
            key, value = parse_override(str(values))
        except ValueError as err:
            parser.error(str(err))
        setattr(namespace, self.dest, {**getattr(namespace, self.dest, {}), key: value})


def _config_options(parser: argparse.ArgumentParser) -> None:
    """--profile and --set: which configuration a command's runs use."""
    parser.add_argument(
        "--profile", default="quick", help=f"named configuration, one of {list(PROFILES)} (default: quick)"
    )
    _set_option(parser, SET_HELP)


def _run_options(parser: argparse.ArgumentParser) -> None:
    _config_options(parser)
    parser.add_argument(
        "--constants",
        choices=list(CONSTANTS),
        default="defaults",
        help="each algorithm's constants: the configuration's defaults, or the equal-budget tuning's best "
        "(experiments.constants.TUNED); --set applies on top (default: defaults)",
    )
    parser.add_argument("--output", default="data/runs", help="root of the episode logs (default: data/runs)")
    _force_options(parser)


def _force_options(parser: argparse.ArgumentParser, help: str = "") -> None:
    """--force (``help``, default :data:`FORCE_HELP`) and --replace-committed."""
    parser.add_argument("--force", action="store_true", help=help or FORCE_HELP)
    parser.add_argument("--replace-committed", action="store_true", help=REPLACE_COMMITTED_HELP)


def _jobs_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--jobs", type=int, default=os.cpu_count() or 1, help="batches trained in parallel (default: one per core)"
    )


def _batch_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--batch-size", type=int, metavar="S", help=BATCH_HELP)


SET_HELP = (
    "override a field: episodes=100, env.stop_threshold=0.1, agent.tetanic_kappa=0.3 (the fields, "
    "documented: RunConfig in replication/experiments/runs.py, EnvConfig in replication/domain/env/config.py, "
    "AgentConfig in replication/domain/agents/config.py; docs/method.md's 'Our interpretations' lists the choices)"
)
SEEDS_HELP = "seeds: a count N for seeds 1…N, or a list; seed k ≤ 4 is the paper's Group k"
BATCH_HELP = "seeds per batch of one algorithm (default: as many as keep the workers busy, at most 32)"


def _executor_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--executor",
        choices=("local", "ray"),
        default="local",
        help="where batches train: local processes (default), or Ray tasks (pip install -e '.[ray]')",
    )
    parser.add_argument(
        "--address",
        metavar="HOST:PORT",
        help="the Ray cluster to join (default: $RAY_ADDRESS, else a local Ray of --jobs CPUs)",
    )


SET_LAST_HELP = "override a field of every run, last (e.g. kernels=portable); the fields as for train --set"


def _set_option(parser: argparse.ArgumentParser, words: str = SET_LAST_HELP) -> None:
    """``--set FIELD=VALUE``, any number of times, with its help ``words``."""
    parser.add_argument("--set", action=SetOverride, default={}, metavar="FIELD=VALUE", help=words)


def _study_options(parser: argparse.ArgumentParser) -> None:
    """--jobs, --force, --batch-size and the executor, as a study (sensitivity, readings) takes them."""
    _jobs_option(parser)
    _force_options(parser)
    _batch_option(parser)
    _executor_options(parser)


def _seed_options(parser: argparse.ArgumentParser) -> None:
    which = parser.add_mutually_exclusive_group()
    which.add_argument("--seeds", nargs="+", type=int, metavar="N", help=SEEDS_HELP + f" (default: {len(GROUPS)})")
    which.add_argument("--groups", nargs="+", type=int, metavar="G", help="these seeds (groups), by number")
    _batch_option(parser)


def _version() -> str:
    from importlib import metadata

    try:
        return metadata.version("atrtd3-replication")
    except metadata.PackageNotFoundError:  # run from a checkout that is not installed
        return "unknown (not installed)"


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="replicate", description="Train and regenerate the ATRTD3 replication's artefacts."
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    commands = parser.add_subparsers(dest="command", required=True)

    train = commands.add_parser(
        "train",
        help="train one algorithm in one group",
        description="Train one algorithm for one seed (--group) or a batch of seeds (--seeds) of a profile; a "
        "complete run is skipped unless --force, a partial one resumes from its checkpoint.",
    )
    train.add_argument("--algorithm", required=True, help=f"one of {list(ALGORITHM_NAMES)}")
    which = train.add_mutually_exclusive_group(required=True)
    which.add_argument("--group", type=int, help=f"one seed (group); the paper's are {list(GROUPS)}")
    which.add_argument("--seeds", nargs="+", type=int, metavar="N", help=SEEDS_HELP + ", trained as one batch")
    _run_options(train)
    train.set_defaults(run=HANDLERS["train"])

    grid = commands.add_parser(
        "grid",
        help="train the groups × algorithms grid in parallel",
        description="Train the groups (seeds) × algorithms grid of §4.5 for a profile, in batches of seeds on "
        "--jobs local processes or on Ray; complete runs are skipped unless --force, partial ones resume.",
    )
    _seed_options(grid)
    grid.add_argument(
        "--algorithms",
        nargs="+",
        default=list(ALGORITHM_NAMES),
        metavar="A",
        help=f"some of {list(ALGORITHM_NAMES)} (default: all four)",
    )
    _jobs_option(grid)
    _run_options(grid)
    _executor_options(grid)
    grid.set_defaults(run=HANDLERS["grid"])

    sensitivity = commands.add_parser(
        "sensitivity",
        help="train ATRTD3's sensitivity study (T, κ, τ_a, k)",
        description="Train ATRTD3 under each setting of experiments.readings.SENSITIVITY (each mechanism off, "
        "both off, each ten times stronger), profile quick; complete runs are skipped, partial ones resume.",
    )
    sensitivity.add_argument(
        "--groups",
        nargs="+",
        type=int,
        default=list(SENSITIVITY_GROUPS),
        metavar="G",
        help=f"seeds (groups) to train (default: {list(SENSITIVITY_GROUPS)})",
    )
    sensitivity.add_argument(
        "--episodes", type=int, default=SENSITIVITY_EPISODES, help=f"episodes per run (default {SENSITIVITY_EPISODES})"
    )
    sensitivity.add_argument(
        "--output", default="data/sensitivity", help="root of the study's runs (default: data/sensitivity)"
    )
    _set_option(sensitivity)
    _study_options(sensitivity)
    sensitivity.set_defaults(run=HANDLERS["sensitivity"])

    study = commands.add_parser(
        "study",
        help="train the readings study: each reading of the paper × its algorithms × its seeds",
        description="Train the readings study (profile study): "
        + "; ".join(f"{name}: {reading.doc}" for name, reading in READINGS.items())
        + ". Complete runs are skipped, partial ones resume.",
    )
    study.add_argument(
        "--readings", nargs="+", metavar="NAME", help=f"these readings (default: all of {list(READINGS)})"
    )
    study.add_argument(
        "--seeds", nargs="+", type=int, metavar="N", help=SEEDS_HELP + " (default: each reading's, 20 or 10)"
    )
    study.add_argument("--output", default="data/studies", help="root of the study's runs (default: data/studies)")
    _set_option(study)
    _study_options(study)
    study.set_defaults(run=HANDLERS["study"])

    pilot = commands.add_parser(
        "pilot",
        help="train the pilot of the paper-like task: where does TD3 learn it?",
        description="Train TD3 in each setting of the pilot (profile study, the paper-like reading, "
        f"{PILOT_SEEDS[0]}–{PILOT_SEEDS[-1]} as seeds): "
        + "; ".join(f"{name}: {setting.doc}" for name, setting in PILOT.items())
        + ". Complete runs are skipped, partial ones resume.",
    )
    pilot.add_argument(
        "--settings",
        nargs="+",
        metavar="NAME",
        help=f"these settings (default: all of {list(PILOT)}; the base pilot's, {list(BASES)}, when named)",
    )
    pilot.add_argument(
        "--seeds", nargs="+", type=int, metavar="N", help=f"seeds (default: {PILOT_SEEDS[0]}–{PILOT_SEEDS[-1]})"
    )
    pilot.add_argument("--output", default="data/pilot", help="root of the pilot's runs (default: data/pilot)")
    _set_option(pilot)
    _study_options(pilot)
    pilot.set_defaults(run=HANDLERS["pilot"])

    peer = commands.add_parser(
        "peer",
        help="train Stable-Baselines3's TD3 beside ours on the study's task, readings and seeds",
        description="Train SB3's TD3 (pip install -e '.[peer]') in the study's readings, logged like ours "
        "under data/studies/<reading>/study/group<G>/sb3_td3.*; notebook 10 compares it with our TD3.",
    )
    peer.add_argument(
        "--readings",
        nargs="+",
        metavar="NAME",
        help=f"readings (default: {', '.join(PEER_READINGS)}; with --pilot, {', '.join(PILOT_PEER)})",
    )
    peer.add_argument(
        "--seeds", nargs="+", type=int, metavar="N", help=SEEDS_HELP + " (default: 10; with --pilot, the pilot's)"
    )
    peer.add_argument("--pilot", action="store_true", help="train in the pilot's settings (readings.PILOT) instead")
    peer.add_argument("--output", help="root of the runs (default: data/studies; with --pilot, data/pilot)")
    _force_options(peer, "retrain runs that are already complete")
    peer.set_defaults(run=HANDLERS["peer"])

    held_out = commands.add_parser(
        "held-out",
        help="train the four algorithms at their tuned and default constants on held-out seeds",
        description="Train the held-out comparison (readings.HELD_OUT; profile study, the tuning's setting "
        f"{TUNING_SETTING}, seeds {HELD_OUT_SEEDS[0]}–{HELD_OUT_SEEDS[-1]}, which no trial saw): "
        + "; ".join(f"{name}: {setting.doc}" for name, setting in HELD_OUT.items())
        + ". Complete runs are skipped, partial ones resume.",
    )
    held_out.add_argument(
        "--settings", nargs="+", metavar="NAME", help=f"these settings (default: all of {list(HELD_OUT)})"
    )
    held_out.add_argument(
        "--seeds", nargs="+", type=int, metavar="N", help=f"seeds (default: {HELD_OUT_SEEDS[0]}–{HELD_OUT_SEEDS[-1]})"
    )
    held_out.add_argument(
        "--algorithms", nargs="+", default=list(ALGORITHM_NAMES), metavar="A", help="some of the four (default: all)"
    )
    held_out.add_argument(
        "--output", default="data/held_out", help="root of the comparison's runs (default: data/held_out)"
    )
    _set_option(held_out, "override a field of every run, after the constants (e.g. log_format=compact)")
    _study_options(held_out)
    held_out.set_defaults(run=HANDLERS["held-out"])

    confirm = commands.add_parser(
        "confirm",
        help="train the pre-registered confirmatory study",
        description="Train the confirmatory study as its pre-registration says (setting, constants, algorithms, "
        "seeds, controls, output folder), with compact logs; only from a committed tree and a committed "
        "pre-registration. Complete runs are skipped, partial ones resume.",
    )
    confirm.add_argument(
        "--preregistration",
        default=str(PREREGISTRATION),
        metavar="FILE",
        help=f"the pre-registration (default: {PREREGISTRATION})",
    )
    confirm.add_argument(
        "--arms",
        nargs="+",
        metavar="ARM",
        help="some of the arms (default: all of comparison, positive_control, negative_control)",
    )
    _set_option(confirm, "override a field of every run, last")
    confirm.add_argument(
        "--allow-dirty",
        action="store_true",
        help="train from uncommitted code or pre-registration anyway (a deviation: the manifests say git_dirty)",
    )
    _study_options(confirm)
    confirm.set_defaults(run=HANDLERS["confirm"])

    tune = commands.add_parser(
        "tune",
        help="tune one algorithm's most sensitive settings with Optuna, on tuning seeds, in a pilot setting",
        description="Search the settings of replication.experiments.tuning.SEARCH_SPACES for one algorithm (the "
        "same trials and seeds per trial for every algorithm), each trial scored by the primary endpoint (the "
        "late-window Case-1 share) on tuning seeds; the search lives in <output>/tuning.sqlite3 and a killed one "
        "resumes.",
    )
    tune.add_argument("--algorithm", help=f"one of {list(ALGORITHM_NAMES)} (required, but with --export)")
    tune.add_argument(
        "--export",
        nargs="?",
        const=str(TUNED_FILE),
        metavar="FILE",
        help="train nothing: write each round's best constants from <output>/tuning.sqlite3 to FILE "
        f"(default: {TUNED_FILE.relative_to(TUNED_FILE.parents[2])}, which --constants tuned reads)",
    )
    tune.add_argument(
        "--round",
        choices=list(ROUNDS),
        default="first",
        help="the declared round of replication.experiments.tuning.ROUNDS: "
        + "; ".join(f"{name}: {r.doc}, seeds {list(r.seeds)}" for name, r in ROUNDS.items())
        + " (default: first)",
    )
    tune.add_argument(
        "--trials",
        type=int,
        help="complete trials to reach (the same for every algorithm; default: the round's)",
    )
    tune.add_argument(
        "--setting", help=f"the pilot setting trials train in (default: the round's, else {TUNING_SETTING})"
    )
    tune.add_argument(
        "--seeds",
        nargs="+",
        type=int,
        metavar="S",
        help="the seeds of every trial, in the tuning block (default: the round's)",
    )
    tune.add_argument(
        "--output", default="data/tuning", help="root of the trials and the database (default: data/tuning)"
    )
    _study_options(tune)
    tune.set_defaults(run=HANDLERS["tune"])

    readme = commands.add_parser(
        "readme",
        help="rewrite the results tables of the README and of docs/*.md from data/tables and results/ (or check them)",
        description="Rewrite every <!-- results:NAME --> block of the README and of the docs pages beside it "
        "(docs/*.md) from the exported tables, so that no number in them is copied by hand.",
    )
    readme.add_argument("--readme", default="README.md", help="the README to rewrite (default: README.md)")
    readme.add_argument(
        "--check", action="store_true", help="change nothing; exit 1 if the tables differ from the data"
    )
    readme.set_defaults(run=HANDLERS["readme"])

    report = commands.add_parser(
        "report",
        help=f"build the docs site from docs/ and the executed notebooks ({SITE_DIR}/index.html)",
        description="Build the docs site offline with Sphinx and MyST-NB: the answer, the results, the method, "
        "the how-tos, every executed notebook (rendered as stored) and the API reference, with search; "
        "nothing in it loads from the network.",
    )
    report.add_argument("--docs", type=Path, default=Path("docs"), help="the site's pages (default: docs)")
    report.add_argument(
        "--notebooks", type=Path, default=Path("notebooks"), help="executed notebooks (default: notebooks)"
    )
    report.add_argument("--figures", type=Path, default=Path("figures"), help="the figures (default: figures)")
    report.add_argument(
        "--out",
        type=Path,
        default=SITE_DIR,
        help=f"site folder: new, empty, or an earlier site, which is replaced (default: {SITE_DIR})",
    )
    report.add_argument(
        "--strict",
        action="store_true",
        help="fail on any Sphinx warning, a cross-reference that resolves to nothing or to two targets among them "
        "(CI builds with it)",
    )
    report.set_defaults(run=HANDLERS["report"])

    animate = commands.add_parser(
        "animate",
        help="animate the arms of one seed's runs reaching the target (GIF)",
        description="Roll out once the final greedy policy that each algorithm's run of one seed saved "
        "(<runs>/<profile>/group<G>/<algorithm>.policy.npz; nothing is retrained), and write the arms side "
        "by side as an animated GIF.",
    )
    _config_options(animate)
    animate.add_argument("--runs", default="data/runs", help="root of the runs (default: data/runs)")
    animate.add_argument("--group", type=int, default=1, help="the seed: group G (default: 1)")
    animate.add_argument(
        "--algorithms", nargs="+", default=list(ALGORITHM_NAMES), metavar="A", help=f"default: {list(ALGORITHM_NAMES)}"
    )
    animate.add_argument("--output", type=Path, default=ANIMATION_PATH, help=f"the GIF (default: {ANIMATION_PATH})")
    animate.add_argument("--force", action="store_true", help="replace --output if it exists")
    animate.set_defaults(run=HANDLERS["animate"])

    regenerate = commands.add_parser(
        "regenerate",
        help="train what is missing, then re-execute every notebook with papermill",
        description="Train the runs the notebooks read that are missing (a profile's grid, the sensitivity "
        "study, the readings study's trained readings), then execute every notebook with papermill: in place "
        "for the quick profile, under results/<profile> for the others; list the artefacts in artefacts.json.",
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
    _jobs_option(regenerate)
    regenerate.add_argument(
        "--no-train", action="store_true", help="only execute the notebooks (fails where runs are missing)"
    )
    _seed_options(regenerate)
    _executor_options(regenerate)
    regenerate.set_defaults(run=HANDLERS["regenerate"])

    diagnose = commands.add_parser(
        "diagnose",
        help="why ATRTD3 falls late: its confirmatory runs with the diagnostics log, each mechanism off in turn",
        description="Retrain the confirmatory study's ATRTD3 runs of seeds that collapsed and seeds that did not "
        "(experiments.diagnosis.DIAGNOSIS_SEEDS) with the diagnostics log, in the full arm and with tetanic "
        "stimulation, amnesia and rebirth off in turn, under data/diagnosis/ARM (exploratory).",
    )
    diagnose.add_argument(
        "--preregistration", default="data/confirmatory/preregistration.yaml", help="the confirmatory plan"
    )
    diagnose.add_argument("--arms", nargs="+", metavar="ARM", help=f"default: {' '.join(DIAGNOSIS_ARMS)}")
    seeds = " ".join(str(s) for group in DIAGNOSIS_SEEDS.values() for s in group)
    diagnose.add_argument("--seeds", nargs="+", type=int, metavar="S", help=f"default: {seeds}")
    diagnose.add_argument("--output", default="data/diagnosis", help="root of the runs (default: data/diagnosis)")
    _set_option(diagnose)
    _study_options(diagnose)
    diagnose.set_defaults(run=HANDLERS["diagnose"])

    calibrate = commands.add_parser(
        "calibrate",
        help="the second study's positive control, calibrated: TD3 at its best and with handicapped learning rates",
        description="Train TD3 at its second-round tuned constants and with its learning rates moved part of the "
        "way towards the defaults (experiments.calibration.FRACTIONS), on seeds of their own "
        "(experiments.calibration.CALIBRATION_SEEDS), under <output>/SETTING (exploratory: it sizes the "
        "positive control of the second pre-registration). Needs TD3's second tuning round complete.",
    )
    calibrate.add_argument("--tuning", default="data/tuning", help="the tuning's root (default: data/tuning)")
    calibrate.add_argument("--output", default="data/calibration", help="root of the runs (default: data/calibration)")
    _set_option(calibrate)
    _study_options(calibrate)
    calibrate.set_defaults(run=HANDLERS["calibrate"])

    verify = commands.add_parser(
        "verify",
        help="retrain committed runs into a scratch folder and say whether their bytes came back",
        description="Retrain a seeded draw (or named runs) of the committed runs into a scratch folder, "
        "smallest first, and report each: identical; different where the bytes are promised (a portable run, "
        "or a native one on the same kind of CPU): a defect, exit status 1; or, for a native run from another "
        "kind of CPU, compared by its late-window Case-1 share in an equivalence test. Writes nothing in data/. "
        "--golden trains the short golden runs instead and compares their digests with the committed ones.",
    )
    verify.add_argument("--runs", default="data/runs/quick", help="where to draw from (default: data/runs/quick)")
    verify.add_argument("--sample", type=int, default=4, metavar="K", help="runs to draw (default: 4)")
    verify.add_argument("--seed", type=int, default=0, metavar="S", help="the draw's seed (default: 0)")
    verify.add_argument(
        "--run", dest="names", nargs="+", metavar="NAME", help="these runs instead of a draw, e.g. quick/group1/td3"
    )
    verify.add_argument("--golden", action="store_true", help="the golden digests (GOLDEN_PATH) instead")
    verify.add_argument("--write", action="store_true", help="with --golden: write this CPU's digests there")
    verify.add_argument("--golden-file", type=Path, default=GOLDEN_PATH, help=f"default: {GOLDEN_PATH}")
    _jobs_option(verify)
    verify.set_defaults(run=HANDLERS["verify"])
    return parser
