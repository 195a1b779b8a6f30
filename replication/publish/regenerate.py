"""Batch regeneration: train what is missing, execute every notebook with the profile's parameters,
and write a manifest of every artefact (sha256, the notebook that made it, the data it came from)."""

from __future__ import annotations

import hashlib
import json
import os
import re
import shlex
import sys
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import papermill
from tqdm import tqdm

from replication.common.files import atomic_write_text, check_writable, stored_content, tracked_by_git
from replication.common.names import ALGORITHM_NAMES
from replication.experiments.grid import Executor, run_grid
from replication.experiments.profiles import resolve_config
from replication.experiments.readings import TRAINED_READINGS, sensitivity_specs, study_specs
from replication.experiments.runs import COMPRESSION, RunSpec
from replication.experiments.seeds import GROUPS
from replication.publish.layout import SITE_DIR
from replication.publish.notebooks import NotebookFailed, execute_notebook, notebook_paths, notebook_reads
from replication.publish.site import build_site, check_site_folder

__all__ = ["REFERENCE_PROFILE", "manifest_text", "merge_manifest", "progress_line", "regenerate", "write_manifest"]

REFERENCE_PROFILE = "quick"
"""The profile whose notebooks, figures and tables are committed; regenerating it works in place."""


Manifest = dict[str, Any]


def _failed_notebook(failure: str) -> str:
    """The notebook's name at the head of a ``failed`` line (``NotebookFailed``'s message)."""
    return failure.split(" failed ", 1)[0]


def manifest_text(manifest: Manifest) -> str:
    """The manifest in canonical form: artefacts sorted by notebook then path (their inputs sorted, each
    listed once), failures sorted, every object's keys sorted; the same manifest gives the same bytes
    however its entries were produced."""
    canonical = dict(manifest)
    if "artefacts" in canonical:
        entries = [{**a, "data": sorted(set(a["data"]))} if "data" in a else dict(a) for a in canonical["artefacts"]]
        canonical["artefacts"] = sorted(
            entries, key=lambda a: (a.get("notebook", ""), a.get("path", ""), json.dumps(a, sort_keys=True))
        )
    if "failed" in canonical:
        canonical["failed"] = sorted(canonical["failed"])
    return json.dumps(canonical, indent=2, sort_keys=True) + "\n"


def merge_manifest(previous: Manifest, new: Manifest, executed: Iterable[str]) -> Manifest:
    """``new`` (the manifest of a partial or failed regenerate, which executed the notebooks named in
    ``executed``) merged into ``previous``: every top-level field of ``previous`` stays unless ``new``
    sets it; the data digests that ``new`` did not recompute (the studies' among them) stay; the
    artefacts of the notebooks that did not succeed now stay (unless ``new`` lists their path), as do
    the failures of the notebooks not executed now."""
    executed = set(executed)
    failed_now = {_failed_notebook(f) for f in new.get("failed", [])}
    succeeded = executed - failed_now
    new_paths = {a["path"] for a in new.get("artefacts", [])}
    merged = {**previous, **new}
    merged["data_sha256"] = {**previous.get("data_sha256", {}), **new.get("data_sha256", {})}
    kept = [
        a
        for a in previous.get("artefacts", [])
        if a.get("notebook") not in succeeded and a.get("path") not in new_paths
    ]
    merged["artefacts"] = kept + list(new.get("artefacts", []))
    still_failed = [f for f in previous.get("failed", []) if _failed_notebook(f) not in executed]
    merged["failed"] = still_failed + list(new.get("failed", []))
    return merged


def write_manifest(listing: Path, manifest: Manifest, executed: Iterable[str] | None = None) -> Manifest:
    """Write ``manifest`` to ``listing`` atomically, in canonical form (:func:`manifest_text`), and
    return what was written. ``executed`` None: a complete regenerate, which replaces the listing;
    else the names of the notebooks a partial or failed regenerate executed, whose manifest is merged
    into the existing listing (:func:`merge_manifest`). An error before the rename leaves the listing
    as it was."""
    if executed is not None and listing.exists():
        manifest = merge_manifest(read_listing(listing), manifest, executed)
    atomic_write_text(listing, manifest_text(manifest))
    return manifest


def read_listing(listing: Path) -> Manifest:
    """The artefacts' listing at ``listing``; ValueError naming it if it is damaged (checked before
    any work by :func:`regenerate`, so that a partial regenerate can merge into it)."""
    try:
        manifest = json.loads(listing.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise ValueError(f"{listing} is damaged ({err}); {_listing_remedy(listing)}") from None
    if not isinstance(manifest, dict) or not isinstance(manifest.get("artefacts", []), list):
        raise ValueError(f"{listing} is not an artefacts listing; {_listing_remedy(listing)}")
    return manifest


def _listing_remedy(listing: Path) -> str:
    """What mends a damaged listing: git restores a committed one; one of the user's own output, which
    nothing else reads, may go."""
    if tracked_by_git([listing]):
        return f"restore it: {shlex.join(['git', 'checkout', '--', str(listing)])}"
    return "it is not committed: remove it, and the next complete regenerate writes it afresh"


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _study_digest(root: Path) -> str:
    """One SHA-256 over the study's logs, search and plan: each file's path (less its compression
    suffix) and the SHA-256 of its content, uncompressed (:func:`~replication.common.files.stored_content`),
    in order, so that the digest names what the logs say, not how they are compressed."""
    digest = hashlib.sha256()
    logs = [p for p in root.rglob(f"*.csv{COMPRESSION}") if not p.name.endswith(f".timing.csv{COMPRESSION}")]
    for path in sorted([*logs, *root.rglob("*.sqlite3"), *root.rglob("*.yaml")]):  # a search, a plan
        content = hashlib.sha256(stored_content(path)).hexdigest()
        name = str(path.relative_to(root)).removesuffix(COMPRESSION)
        digest.update(f"{name} {content}\n".encode())
    return digest.hexdigest()


def _snapshot(folders: list[Path]) -> dict[Path, int]:
    return {p: p.stat().st_mtime_ns for folder in folders if folder.exists() for p in folder.rglob("*") if p.is_file()}


_ENV_DEFAULT = re.compile(r"""os\.environ\.get\(\s*["']\w+["']\s*,\s*(?P<default>.+?)\s*\)""")
"""A parameter whose default is ``os.environ.get(NAME, DEFAULT)`` (the export folders, which the test
suite points elsewhere): its default is DEFAULT."""


def _parameters(path: Path, wanted: dict[str, object]) -> dict[str, object]:
    """The wanted parameters that the notebook declares and that differ from its defaults. A folder
    the notebook already defaults to is not injected, so that the stored notebook keeps reading the
    environment's override (nbval's runs export to a temporary folder, never over the artefacts)."""
    declared = papermill.inspect_notebook(str(path))

    def default(name: str) -> str:
        text = str(declared[name]["default"])
        match = _ENV_DEFAULT.fullmatch(text)
        return match["default"] if match else text

    return {k: v for k, v in wanted.items() if k in declared and default(k) not in (repr(v), json.dumps(v))}


def _duration(seconds: float) -> str:
    """``seconds`` as a reader says it: "45 s", "3 min 05 s", "1 h 02 min"."""
    seconds = round(seconds)
    if seconds < 60:
        return f"{seconds} s"
    if seconds < 3600:
        return f"{seconds // 60} min {seconds % 60:02d} s"
    return f"{seconds // 3600} h {seconds % 3600 // 60:02d} min"


def progress_line(done: int, total: int, name: str, elapsed: float) -> str:
    """The line a regenerate prints (outside a terminal) before its notebook number ``done + 1`` of
    ``total``: the count and, once a notebook has run, the time left, estimated as the mean time per
    notebook so far (``elapsed`` seconds for ``done``) times the notebooks left, this one included."""
    eta = f" (eta {_duration(elapsed / done * (total - done))})" if done else ""
    return f"[{done + 1}/{total}] executing {name}{eta}"


def _chosen(notebooks: Path, only: list[str] | None) -> list[Path]:
    """The notebooks to execute: all, or those ``only`` names (ValueError for an unknown name)."""
    paths = notebook_paths(notebooks)
    if not only:
        return paths
    known = {p.stem: p for p in paths}
    unknown = [name for name in only if name not in known]
    if unknown:
        raise ValueError(f"unknown notebook(s) {unknown}; expected names among {sorted(known)}")
    return [known[name] for name in only]


def regenerate(
    profile: str = REFERENCE_PROFILE,
    notebooks: Path = Path("notebooks"),
    runs: Path = Path("data/runs"),
    out: Path | None = None,
    only: list[str] | None = None,
    jobs: int = 1,
    train: bool = True,
    seeds: Sequence[int] = GROUPS,
    batch_size: int | None = None,
    executor: Executor | None = None,
    studies: Path = Path("data/studies"),
    pilot: Path = Path("data/pilot"),
    tuning: Path = Path("data/tuning"),
    held_out: Path = Path("data/held_out"),
    confirmatory: Path = Path("data/confirmatory"),
    confirmatory_second: Path = Path("data/confirmatory_second"),
) -> int:
    """Train missing runs of ``profile`` (``seeds``; the notebooks read the paper's four groups), execute
    the notebooks, write ``<out>/artefacts.json`` (canonical order, :func:`write_manifest`; a partial or
    failed run merges its entries into the existing listing). Training runs on ``executor`` (default: local processes);
    the sensitivity study (notebook 09) and the readings study under ``studies`` (notebook 10) are
    trained only when those notebooks are among the ones executed.

    The reference profile works in place (``notebooks/``, ``figures/``, ``data/tables/``); any other
    writes under ``out`` (default ``results/<profile>``), leaving the committed artefacts alone.
    Then, when every notebook ran, the docs site (:mod:`replication.publish.site`) goes to ``results/site``
    (in place) or ``<out>/site``; a partial run (``only``) leaves it as it was. Returns the exit status: 1
    if a notebook failed (the others still run), else 0.
    """
    paths = _chosen(notebooks, only)
    config = resolve_config(profile)
    where = _Where.of(profile, notebooks, out)
    where.check(runs)
    reads = {path: notebook_reads(path) for path in paths}  # a bad declaration is named before any work
    if train:  # what the chosen notebooks read and is not trained yet (the pilot, tuning: their own commands)
        trained = {
            "runs": lambda: [RunSpec(profile, g, a, config, runs) for g in seeds for a in ALGORITHM_NAMES],
            "sensitivity": sensitivity_specs,
            "studies": lambda: study_specs(TRAINED_READINGS, output=studies),
        }
        wanted_reads = {name for names in reads.values() for name in names}
        for specs in (specs for name, specs in trained.items() if name in wanted_reads):  # in this order
            run_grid(specs(), jobs=jobs, batch_size=batch_size, executor=executor)
    folders = {
        "studies": studies,
        "pilot": pilot,
        "tuning": tuning,
        "held_out": held_out,
        "confirmatory": confirmatory,
        "confirmatory_second": confirmatory_second,
    }

    def relative(p: Path) -> str:
        return os.path.relpath(p.resolve(), notebooks.resolve())

    wanted: dict[str, object] = {
        "seeds": list(seeds),
        "profile": profile,
        "runs_dir": relative(runs),
        "figures_dir": relative(where.figures),
        "tables_dir": relative(where.tables),
        **{f"{name}_dir": relative(folder) for name, folder in folders.items()},
    }
    data = {str(p): _sha256(p) for p in sorted((runs / profile).rglob("*.csv")) if not p.name.endswith(".timing.csv")}
    artefacts, failures = _execute(paths, reads, wanted, where, data, folders)
    manifest = {
        "profile": profile,
        "config_of_runs": config.to_dict(),
        "data_sha256": data,
        "artefacts": artefacts,
        "failed": [str(f) for f in failures],
    }
    complete = not failures and {p.name for p in paths} == {p.name for p in notebook_paths(notebooks)}
    written_manifest = write_manifest(where.listing, manifest, None if complete else {p.name for p in paths})
    listed = len(written_manifest["artefacts"])
    print(f"{len(paths) - len(failures)} of {len(paths)} notebooks executed; {listed} artefacts listed")
    if complete:
        print(f"site: {build_site(where.site, Path('docs'), where.executed, where.figures)}")
    return 1 if failures else 0


@dataclass(frozen=True)
class _Where:
    """Where a regeneration writes: in place for the reference profile (``notebooks/``, ``figures/``,
    ``data/tables/``, ``data/artefacts.json``, the site in ``results/site``), else all under ``out``."""

    figures: Path
    tables: Path
    executed: Path
    site: Path
    listing: Path

    @classmethod
    def of(cls, profile: str, notebooks: Path, out: Path | None) -> _Where:
        if out is None and profile == REFERENCE_PROFILE:
            return cls(Path("figures"), Path("data/tables"), notebooks, SITE_DIR, Path("data") / "artefacts.json")
        root = Path(out or Path("results") / profile)
        return cls(root / "figures", root / "tables", root / "notebooks", root / "site", root / "artefacts.json")

    def check(self, runs: Path) -> None:
        """What would fail late, named now: a damaged listing, a site folder that is a user's, a file in
        the way of a folder the work writes."""
        if self.listing.exists():
            read_listing(self.listing)  # a damaged listing is named now, not after every notebook has run
        check_site_folder(self.site, "the site folder")  # replaced whole at the end: a user's folder is refused now
        for folder in (self.figures, self.tables, self.executed, runs, self.site.parent):
            check_writable(folder)  # before any training or notebook: a file in the way is reported now


def _execute(
    paths: list[Path],
    reads: dict[Path, Any],
    wanted: dict[str, object],
    where: _Where,
    data: dict[str, str],
    folders: dict[str, Path],
) -> tuple[list[dict[str, object]], list[NotebookFailed]]:
    """Execute each notebook of ``paths`` with its parameters from ``wanted``, with a progress bar:
    the artefacts each wrote (its executed copy, the figures and tables that changed), each with the
    data it read (digested into ``data`` once per folder), and the notebooks that failed."""
    run_logs = sorted(data)
    artefacts: list[dict[str, object]] = []
    failures: list[NotebookFailed] = []
    bar = tqdm(paths, desc="notebooks", unit="nb", disable=None)  # count and ETA; disabled when not on a terminal
    started = time.perf_counter()
    for done, path in enumerate(bar):
        bar.set_postfix_str(path.name)
        if bar.disable:  # plain lines in logs and pipes, with the count and ETA too
            print(progress_line(done, len(paths), path.name, time.perf_counter() - started), flush=True)
        before = _snapshot([where.figures, where.tables])
        target = where.executed / path.name
        try:
            execute_notebook(path, _parameters(path, wanted), output=target)
        except NotebookFailed as failure:
            failures.append(failure)
            tqdm.write(f"FAILED {failure}", file=sys.stderr)
            continue
        written = sorted(p for p, t in _snapshot([where.figures, where.tables]).items() if before.get(p) != t)
        inputs = list(run_logs) if "runs" in reads[path] else []
        for name, folder in folders.items():
            if name in reads[path]:
                if str(folder) not in data:  # once per folder: the notebooks read it, nothing writes it
                    data[str(folder)] = _study_digest(folder)
                inputs.append(str(folder))
        for p in [target, *written]:
            artefacts.append({"path": str(p), "sha256": _sha256(p), "notebook": path.name, "data": inputs})
    return artefacts, failures
