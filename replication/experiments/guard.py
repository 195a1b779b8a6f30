"""The committed-data guard, and the hint that mends one run.

A run whose files git tracks is the package's reference data. No command writes over it without
``--replace-committed``: not ``--force``, and not a plain rerun after a file of it was changed or
deleted from the working tree (git's index still knows the path, so a deleted manifest or a deleted
folder does not make the run look new). When a run's files stand in the way, the hint names the
cheapest command that mends that run alone: ``git checkout`` for its committed files that changed,
the command that trains it into another folder, or, for a run that is not committed, the one
command that retrains just that run with ``--force``; no hint suggests deleting or editing a file.
"""

from __future__ import annotations

import shlex
from collections.abc import Callable, Iterable, Sequence
from dataclasses import replace
from pathlib import Path

from replication.common.files import tracked_by_git
from replication.experiments.profiles import override_words, resolve_config
from replication.experiments.readings import HELD_OUT, PILOT_SETTINGS, READINGS, THIRD_HELD_OUT, reading_specs
from replication.experiments.runs import RUN_FILES, RunInTheWay, RunSpec, config_hash
from replication.experiments.store import config_differences, run_state

__all__ = ["check_runs", "committed_files", "committed_refusals", "mend_command", "mend_hint", "run_files"]

COMMITTED = "it is committed data (the package's reference runs), which only --force --replace-committed replaces"
"""The first line of every hint about a committed run."""


def run_files(spec: RunSpec) -> list[Path]:
    """Every file ``spec`` may leave (:data:`~replication.experiments.runs.RUN_FILES`), present or not."""
    return [spec.path(suffix) for suffix in RUN_FILES]


def committed_files(specs: Iterable[RunSpec]) -> dict[str, list[Path]]:
    """Each committed run of ``specs`` (by name) with its files that git tracks, whether they are in
    the working tree or not."""
    files = {spec.name: run_files(spec) for spec in specs}
    tracked = set(tracked_by_git([p for paths in files.values() for p in paths]))
    return {name: [p for p in paths if p in tracked] for name, paths in files.items() if tracked.intersection(paths)}


def committed_refusals(
    specs: Sequence[RunSpec], states: dict[str, str], force: bool = False, replace_committed: bool = False
) -> list[RunInTheWay]:
    """The committed runs among ``specs`` that the work would write over, before any of it starts.
    ``states`` holds each run's state (:func:`~replication.experiments.store.run_state`; a run
    without one is already refused). With ``force``, any committed run is a ValueError naming them;
    without, a committed run that is not complete in the working tree (a file of it changed or
    deleted) is refused. ``replace_committed`` lifts the guard."""
    if replace_committed:
        return []
    committed = committed_files(specs)
    if force and committed:
        names = list(committed)
        shown = ", ".join(names[:3]) + (f" and {len(names) - 3} more" if len(names) > 3 else "")
        raise ValueError(
            f"--force would replace {len(names)} committed run(s) ({shown}), the package's reference "
            "data; add --replace-committed to replace them (git checkout restores them), or choose another --output"
        )
    refusals = []
    for spec in specs:
        state = states.get(spec.name)
        if spec.name in committed and state not in (None, "complete"):
            gone = [p.name for p in committed[spec.name] if not p.exists()]
            what = f"its committed {', '.join(gone)} missing from the working tree" if gone else "partial"
            refusals.append(RunInTheWay(spec, f"{spec.name} is {what}: training it would write over committed files"))
    return refusals


def check_runs(
    specs: Sequence[RunSpec],
    force: bool = False,
    replace_committed: bool = False,
    state: Callable[[RunSpec], str] = run_state,
) -> None:
    """Before a command trains ``specs`` itself (not through the grid, which checks them so too):
    ValueError for ``--force`` on committed runs, RunInTheWay for the first run whose files are in
    the way (damaged, made by another config, or committed and not complete)."""
    states = {spec.name: "missing" if force else state(spec) for spec in specs}
    refusals = committed_refusals(specs, states, force, replace_committed)
    if refusals:
        raise refusals[0]


def _candidates(spec: RunSpec) -> Iterable[tuple[list[str], list[RunSpec]]]:
    """Commands that may train ``spec`` with few other runs, narrowest first, each with the runs it
    would train."""
    if not spec.compressed:  # a grid run or the sensitivity study's: `train` names it alone
        base = resolve_config(spec.profile).to_dict()
        changes = {name: new for name, (_, new) in config_differences(base, spec.config.to_dict()).items()}
        config = resolve_config(spec.profile, changes)  # the typed changes; words only for the hint
        sets = [f"--set={words}" for words in override_words(changes)]
        words = ["train", "--algorithm", spec.algorithm, "--group", str(spec.group), "--profile", spec.profile]
        yield [*words, *sets, "--output", str(spec.output)], [replace(spec, config=config, study="")]
        return
    root, seed = str(Path(spec.output).parent), str(spec.group)
    for rounds, held_out in ((["--round", "third"], THIRD_HELD_OUT), ([], HELD_OUT)):
        if spec.study in held_out:
            table = {spec.study: replace(held_out[spec.study], algorithms=(spec.algorithm,))}
            words = ["held-out", *rounds, "--settings", spec.study, "--seeds", seed, "--algorithms", spec.algorithm]
            yield [*words, "--output", root], reading_specs(table, None, [spec.group], root)
    for command, option, table in (("study", "--readings", READINGS), ("pilot", "--settings", PILOT_SETTINGS)):
        if spec.study in table:
            words = [command, option, spec.study, "--seeds", seed, "--output", root]
            yield words, reading_specs(table, [spec.study], [spec.group], root)


def mend_command(spec: RunSpec) -> list[str] | None:
    """The narrowest ``replicate`` command that trains ``spec`` (its seed, algorithm, config and
    folder) and as few other runs as the command line allows, without ``--force``; None when no
    command but the one that made it names it (a tuning trial, the confirmatory study)."""
    for words, specs in _candidates(spec):
        same = [s for s in specs if s.directory == spec.directory and s.algorithm == spec.algorithm]
        if any(config_hash(s.config) == config_hash(spec.config) and s.compressed == spec.compressed for s in same):
            return ["replicate", *words]
    return None


ELSEWHERE = "../replication-runs"
"""The folder a hint proposes for training away from the committed data: beside the repository, so
that the hint, typed as printed, leaves the working tree as committed."""


def _elsewhere(command: list[str]) -> list[str]:
    """``command`` training into :data:`ELSEWHERE` (``--output``) instead of its own folder."""
    if "--output" in command:
        at = command.index("--output")
        return [*command[: at + 1], ELSEWHERE, *command[at + 2 :]]
    return [*command, "--output", ELSEWHERE]


def mend_hint(spec: RunSpec, fallback: Sequence[str] = ()) -> str:
    """What to do about ``spec``'s files in the way, one command a line: for a committed run, restore
    its changed files (``git checkout``) or train it elsewhere (``--output ../replication-runs``); else the command
    that retrains just that run with ``--force``. ``fallback`` is the user's own command, for a run
    that no narrower command names (without one, the hint says so in words)."""
    command = mend_command(spec) or list(fallback)
    files = run_files(spec)
    changed = tracked_by_git(files, changed=True)
    if not (changed or tracked_by_git(files)):
        if not command:
            return "to replace it: rerun the command that trained it with --force"
        return "to replace it: " + shlex.join([*command, *(["--force"] if "--force" not in command else [])])
    lines = [COMMITTED]
    if changed:
        lines.append("restore its committed files: " + shlex.join(["git", "checkout", "--", *map(str, changed)]))
    elsewhere = (
        shlex.join(_elsewhere(command)) if command else f"rerun the command that trained it with --output {ELSEWHERE}"
    )
    lines.append(("or train" if changed else "train") + " it into another folder: " + elsewhere)
    return "\n  ".join(lines)
