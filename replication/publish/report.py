"""The static HTML report: one page per executed notebook and an index with the claims table, the
animation and every figure as a thumbnail, all in one folder that works offline (no script, no
stylesheet or font from the network; figures as PNG files beside the pages)."""

from __future__ import annotations

import html
import re
import shutil
from dataclasses import dataclass
from pathlib import Path

import nbformat
import pandas as pd
from nbconvert import HTMLExporter
from nbconvert.preprocessors import ExtractOutputPreprocessor, TagRemovePreprocessor
from pygments.formatters import HtmlFormatter  # type: ignore[import-untyped]

from replication.common.files import OUTPUT_MARKER, check_replaceable_folder, protected_reason, replace_folder
from replication.publish.layout import REPORT_DIR
from replication.publish.notebooks import notebook_paths

__all__ = ["REPORT_DIR", "Page", "build_report", "check_report_folder"]


_HEADING = "ATRTD3 replication: the report"

_REPORT_SUFFIXES = {".html", ".png", ".gif", ".svg", ".css", ".js"}
"""The kinds of file a report holds (an old report without the marker is recognised by them)."""

_CSS = """
body { font: 15px/1.5 system-ui, sans-serif; color: #222; margin: 0; }
header, main, nav { max-width: 60rem; margin: 0 auto; padding: 0 1rem; }
header { border-bottom: 1px solid #ddd; padding-bottom: .5rem; }
nav { display: flex; justify-content: space-between; padding: .5rem 1rem; }
img { max-width: 100%; height: auto; }
table { border-collapse: collapse; font-size: 13px; margin: .5rem 0; }
th, td { border: 1px solid #ddd; padding: 2px 6px; vertical-align: top; }
th { background: #f4f4f4; }
pre { background: #f7f7f7; padding: .5rem; overflow-x: auto; font-size: 13px; }
.input_area pre { font-size: 12px; max-height: 14em; overflow-y: auto; color: #444; }
.input_prompt, .output_prompt, .prompt { display: none; }
.anchor-link { visibility: hidden; text-decoration: none; margin-left: .3em; }
:hover > .anchor-link { visibility: visible; }
.cards { display: grid; grid-template-columns: repeat(auto-fill, minmax(17rem, 1fr)); gap: 1rem; }
.card { border: 1px solid #ddd; border-radius: 4px; padding: .5rem; }
.card img { border: 1px solid #eee; margin: 2px 0; }
.verdict-reproduced { background: #e3f4e3; }
.verdict-not-reproduced { background: #fbe4e4; }
"""


@dataclass(frozen=True)
class Page:
    """One notebook's page of the report."""

    notebook: str
    """The notebook's file name."""
    title: str
    """Its first heading."""
    href: str
    """The page's file name in the report."""
    images: tuple[str, ...]
    """Its figures' files, relative to the report folder, in order."""


def _title(notebook: nbformat.NotebookNode, fallback: str) -> str:
    for cell in notebook.cells:
        if cell.cell_type == "markdown":
            match = re.search(r"^#+\s*(.+)$", cell.source, re.MULTILINE)
            if match:
                return match.group(1).strip()
    return fallback


def _html_page(title: str, body: str, nav: str = "") -> str:
    style = _CSS + HtmlFormatter().get_style_defs(".highlight")
    return (
        '<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        '<meta name="viewport" content="width=device-width, initial-scale=1">\n'
        f"<title>{html.escape(title)}</title>\n<style>{style}</style>\n</head>\n<body>\n"
        f"{nav}\n<main>\n{body}\n</main>\n{nav}\n</body>\n</html>\n"
    )


def _export(path: Path, out: Path) -> tuple[str, str, tuple[str, ...]]:
    """``path`` as an HTML fragment, its title and its figures (written under ``out/<stem>_files/``)."""
    try:
        notebook = nbformat.read(path, as_version=4)
    except (OSError, ValueError) as err:  # nbformat's NotJSONError and validation errors are ValueErrors
        raise ValueError(f"{path} is not a readable notebook ({err}); rerun: replicate regenerate") from None
    exporter = HTMLExporter(template_name="basic")
    exporter.register_preprocessor(  # papermill's parameters are the notebook's, not the report's
        TagRemovePreprocessor(remove_cell_tags={"parameters", "injected-parameters"}), enabled=True
    )
    exporter.register_preprocessor(
        ExtractOutputPreprocessor(output_filename_template="figure_{cell_index}_{index}{extension}"), enabled=True
    )
    body, resources = exporter.from_notebook_node(notebook, resources={"output_files_dir": f"{path.stem}_files"})
    images = []
    for name, data in sorted(resources.get("outputs", {}).items()):
        (out / name).parent.mkdir(parents=True, exist_ok=True)
        (out / name).write_bytes(data)
        if name.endswith((".png", ".svg", ".gif", ".jpg")):
            images.append(name)
    title = _title(notebook, path.stem)
    body = body.replace('alt="No description has been provided for this image"', f'alt="{html.escape(title)}"')
    return body, title, tuple(sorted(images, key=lambda n: [int(x) for x in re.findall(r"\d+", n)]))


def _claims_table(claims_csv: Path) -> str:
    claims = pd.read_csv(claims_csv)
    wanted = ("artefact", "statement", "paper (%)", "reproduced (%)", "95% CI low", "95% CI high", "verdict")
    shown = [c for c in wanted if c in claims.columns]
    rows = []
    for _, row in claims.iterrows():
        verdict = str(row["verdict"]).split(" (")[0].replace(" ", "-")
        cells = "".join(f"<td>{html.escape(_cell(row[c]))}</td>" for c in shown)
        rows.append(f'<tr class="verdict-{verdict}">{cells}</tr>')
    head = "".join(f"<th>{html.escape(c)}</th>" for c in shown)
    return f'<table id="claims">\n<thead><tr>{head}</tr></thead>\n<tbody>\n' + "\n".join(rows) + "\n</tbody></table>"


def _cell(value: object) -> str:
    if isinstance(value, float):
        return "" if pd.isna(value) else f"{value:.2f}"
    return str(value)


def build_report(
    notebooks: Path = Path("notebooks"),
    claims: Path = Path("data/tables/claims.csv"),
    animation: Path | None = Path("figures/reaching.gif"),
    out: Path = REPORT_DIR,
) -> list[Page]:
    """Write the report of the executed ``notebooks`` to ``out`` (``index.html`` and one page per
    notebook), with ``claims`` (the claims report's table) and ``animation`` (if it exists) on the
    index. The report is built in a temporary folder beside ``out`` and replaces it only when complete;
    ``out`` must be new, empty or an earlier report (:func:`~replication.common.files.check_replaceable_folder`)."""
    paths = notebook_paths(notebooks)
    if not claims.is_file():
        raise ValueError(f"claims table {str(claims)!r} not found; run: replicate regenerate")
    check_report_folder(Path(out))
    with replace_folder(out) as building:
        pages = _write_pages(paths, building)
        extra = ""
        if animation is not None and animation.is_file():
            shutil.copyfile(animation, building / animation.name)
            extra = (
                "<h2>The trained arms</h2>\n"
                f'<p><img id="animation" src="{animation.name}" alt="each algorithm\'s arm reaching its target"></p>'
            )
        index = (
            f"<h1>{_HEADING}</h1>\n"
            "<p>Every page below is a notebook of this package, executed on the committed data "
            "(<code>replicate regenerate</code>). The paper's claims, as this replication finds them:</p>\n"
            f'{_claims_table(claims)}\n{extra}\n<h2>The notebooks</h2>\n<div class="cards">\n'
            + "\n".join(_card(page) for page in pages)
            + "\n</div>"
        )
        (building / "index.html").write_text(_html_page("ATRTD3 replication", index), encoding="utf-8")
    return pages


def check_report_folder(out: Path, what: str = "--out") -> None:
    """Raise ValueError, before any work, unless ``out`` may take the report: new, empty, or an
    earlier report (:func:`~replication.common.files.check_replaceable_folder`). A report built before the
    marker file existed is recognised and marked as ours: its index has this report's heading and it
    holds nothing but the report's kinds of file (pages and images), in a folder that may be replaced."""
    out = Path(out)
    index = out / "index.html"
    if index.is_file() and not (out / OUTPUT_MARKER).exists() and _HEADING in index.read_text(errors="replace"):
        files = [p for p in out.rglob("*") if not p.is_dir()]
        ours = all(p.suffix in _REPORT_SUFFIXES and not p.is_symlink() for p in files)
        if ours and not out.is_symlink() and protected_reason(out.resolve()) is None:
            (out / OUTPUT_MARKER).write_text("adopted: a report built before this marker existed\n")
    check_replaceable_folder(out, what)


def _write_pages(paths: list[Path], out: Path) -> list[Page]:
    pages = []
    for i, path in enumerate(paths):
        body, title, images = _export(path, out)
        before = f'<a href="{paths[i - 1].stem}.html">← previous</a>' if i else "<span></span>"
        after = f'<a href="{paths[i + 1].stem}.html">next →</a>' if i + 1 < len(paths) else "<span></span>"
        nav = f'<nav>{before}<a href="index.html">index</a>{after}</nav>'
        (out / f"{path.stem}.html").write_text(_html_page(title, body, nav), encoding="utf-8")
        pages.append(Page(path.name, title, f"{path.stem}.html", images))
    return pages


def _card(page: Page) -> str:
    thumbnails = "".join(
        f'<a href="{page.href}"><img src="{image}" width="260" alt="{html.escape(page.title)}"></a>'
        for image in page.images
    )
    return (
        f'<div class="card"><h3><a href="{page.href}">{html.escape(page.title)}</a></h3>'
        f"<p><small>{html.escape(page.notebook)}</small></p>{thumbnails}</div>"
    )
