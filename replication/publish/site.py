"""The docs site (``replicate report``): the pages of ``docs/`` (the answer, the results, the method,
the how-tos, the API reference from the docstrings) and every executed notebook, built by Sphinx with
MyST-NB into one folder that works offline (nothing loads from the network; search is Sphinx's own).

The site is built from a staging folder (:func:`stage_site`) so that the pages can sit in ``docs/``
and link the figures and notebooks as they lie in the repository (``../figures/…``), which is what
GitHub shows: staging puts them side by side and rewrites those links. Notebooks are rendered as
stored (executed by ``replicate regenerate``), their code folded and their papermill parameters left
out. The output folder is replaced whole, only if it is new, empty or an earlier site
(:func:`check_site_folder`).
"""

from __future__ import annotations

import re
import shutil
import tempfile
import warnings
from pathlib import Path

from replication.common.files import check_replaceable_folder, replace_folder
from replication.publish.layout import SITE_DIR
from replication.publish.notebooks import notebook_paths

__all__ = ["SITE_DIR", "SiteFailed", "build_site", "check_site_folder", "stage_site"]

_LINKS = re.compile(r"\]\(\.\./(figures|notebooks)/")
"""A page's links to the repository's figures and notebooks, as GitHub resolves them from ``docs/``."""

_FOLDED = "hide-input"
_REMOVED = ("parameters", "injected-parameters")
"""Cells the site leaves out: papermill's parameters (a run's settings, not the report's)."""


class SiteFailed(RuntimeError):
    """Sphinx could not build the site; its messages name the page."""


def _fold(notebook_path: Path, out: Path) -> None:
    import nbformat

    notebook = nbformat.read(notebook_path, as_version=4)
    for cell in notebook.cells:
        if cell.cell_type != "code":
            continue
        tags = list(cell.metadata.get("tags", []))
        if any(t in tags for t in _REMOVED):
            tags.append("remove-cell")
        elif _FOLDED not in tags:
            tags.append(_FOLDED)
        cell.metadata["tags"] = tags
    nbformat.write(notebook, out / notebook_path.name)


def stage_site(staging: Path, docs: Path, notebooks: Path, figures: Path) -> Path:
    """Assemble the site's sources in ``staging``: the pages and configuration of ``docs`` (links to
    ``../figures`` and ``../notebooks`` rewritten to their copies), the figures (PNG and GIF: what a
    browser shows), and every report notebook with its code folded. Returns ``staging``."""
    if not (docs / "conf.py").is_file():
        raise ValueError(f"no Sphinx configuration at {docs / 'conf.py'}; run from the repository root")
    for source in sorted(docs.rglob("*")):
        target = staging / source.relative_to(docs)
        if source.is_dir():
            target.mkdir(parents=True, exist_ok=True)
        elif source.suffix == ".md":
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_text(_LINKS.sub(r"](\1/", source.read_text(encoding="utf-8")), encoding="utf-8")
        elif "__pycache__" not in source.parts:
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(source, target)
    (staging / "figures").mkdir(exist_ok=True)
    for figure in sorted(figures.iterdir()):
        if figure.suffix in (".png", ".gif"):
            shutil.copyfile(figure, staging / "figures" / figure.name)
    (staging / "notebooks").mkdir(exist_ok=True)
    for path in notebook_paths(notebooks):
        _fold(path, staging / "notebooks")
    return staging


def check_site_folder(out: Path, what: str = "--out") -> None:
    """Raise ValueError, before any work, unless ``out`` may take the site: new, empty, or an earlier
    site or report of this package (:func:`~replication.common.files.check_replaceable_folder`)."""
    check_replaceable_folder(Path(out), what)


def build_site(
    out: Path = SITE_DIR,
    docs: Path = Path("docs"),
    notebooks: Path = Path("notebooks"),
    figures: Path = Path("figures"),
    strict: bool = False,
) -> Path:
    """Build the site into ``out`` (replaced whole, once the new one is complete); returns its index.
    SiteFailed if Sphinx reports an error, or with ``strict`` any warning, a reference that resolves
    to nothing or to two targets among them (the old site stays)."""
    try:
        from sphinx.cmd.build import build_main
    except ImportError:
        raise ValueError("the docs site needs Sphinx and MyST-NB: pip install -e '.[docs]'") from None
    out = Path(out)
    check_site_folder(out)
    with tempfile.TemporaryDirectory(prefix="replication-site-") as tmp:
        staging = stage_site(Path(tmp) / "src", Path(docs), Path(notebooks), Path(figures))
        with replace_folder(out) as building, warnings.catch_warnings():
            warnings.simplefilter("ignore")  # Sphinx's deprecation notices about its own extensions
            options = ["-b", "html", "-q", "--keep-going", *(["-W"] if strict else [])]
            status = build_main([*options, "-d", str(Path(tmp) / "doctrees"), str(staging), str(building)])
            if status:
                raise SiteFailed(f"Sphinx could not build the site (status {status}); its messages are above")
            (building / ".buildinfo").unlink(missing_ok=True)  # Sphinx's build hashes: the site needs none
    return out / "index.html"
