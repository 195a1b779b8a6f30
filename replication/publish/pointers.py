"""Pointers that must resolve: relative Markdown links (and their ``#anchors``) in the pages, the README
and the notebooks' markdown; "see 'Section' below / in FILE" references; "FILE's 'Section'" in any
text (the command line's help among them); and repository paths a text names.

Each check is a pure function of text, so that a test can give it a small case; :func:`broken_pointers`
runs them over the repository's pages and notebooks.
"""

from __future__ import annotations

import json
import re
from collections.abc import Iterable
from pathlib import Path

__all__ = [
    "broken_links",
    "broken_pointers",
    "broken_references",
    "heading_anchors",
    "headings",
    "markdown_texts",
    "slug",
]

_LINK = re.compile(r"\[[^\]]*\]\((?P<target>[^)\s]+)(?:\s+\"[^\"]*\")?\)")
"""A Markdown link or image: ``[text](target)`` or ``![alt](target "title")``."""

_FENCE = re.compile(r"^(```|~~~).*?^\1", re.MULTILINE | re.DOTALL)
_HEADING = re.compile(r"^#{1,6}\s+(?P<title>.+?)\s*#*\s*$", re.MULTILINE)

_QUOTED = r"[\"“'‘](?P<section>[^\"”'’]+)[\"”'’]"
_FILE = r"`?(?P<file>the README|[\w./-]+\.md)`?"
_SEE = re.compile(rf"\bsee {_QUOTED}\s+(?:(?P<where>below|above)|in (?:the )?{_FILE})")
"""``see "Many seeds" below``, ``see 'Our interpretations' in docs/method.md``."""
_POSSESSIVE = re.compile(rf"{_FILE}['’]s {_QUOTED}")
"""``the README's 'Our interpretations'``, ``docs/method.md's 'Our interpretations'``."""
_SEE_FOR = re.compile(rf"\bsee {_FILE} for (?:every |all |the )?(?P<topic>\w+)")
"""``see the README for every interpretation``: the file must have a section on that topic."""
_PATH = re.compile(
    r"(?<![\w./<-])(?P<path>(?:replication|docs|data|notebooks|tests|benchmarks|scripts|figures)/"
    r"(?:[\w-]+/)*[\w-]+\.[A-Za-z]\w*)(?![\w<*])"
)
"""A file of the repository that a text names (one with a placeholder, ``<profile>`` or ``*``, is no file)."""


def slug(title: str) -> str:
    """The anchor of a heading, as GitHub and MyST (``myst_heading_anchors``) make it: lower case,
    punctuation dropped, spaces as hyphens."""
    text = re.sub(r"[`*_]|\[([^\]]*)\]\([^)]*\)", lambda m: m.group(1) or "", title)
    return re.sub(r"[^\w\- ]", "", text.strip().lower()).replace(" ", "-")


def _prose(markdown: str) -> str:
    """``markdown`` without its fenced code blocks (their ``#`` lines are comments, not headings)."""
    return _FENCE.sub("", markdown)


def headings(markdown: str) -> list[str]:
    """The titles of ``markdown``'s headings, in order."""
    return [m["title"] for m in _HEADING.finditer(_prose(markdown))]


def heading_anchors(markdown: str) -> set[str]:
    """The anchors (:func:`slug`) of ``markdown``'s headings."""
    return {slug(title) for title in headings(markdown)}


def broken_links(markdown: str, folder: Path, read: dict[Path, str] | None = None) -> list[str]:
    """The relative links and images of ``markdown`` (a text in ``folder``) whose file does not exist,
    or whose ``#anchor`` is no heading of the Markdown file it names (or of ``markdown`` itself)."""
    broken = []
    for match in _LINK.finditer(_prose(markdown)):
        target = match["target"]
        if re.match(r"[a-z][a-z+.-]*:", target):  # https:, mailto:
            continue
        name, _, anchor = target.partition("#")
        path = (folder / name).resolve() if name else None
        if path is not None and not path.exists():
            broken.append(f"{target}: no such file")
        elif anchor and (path is None or path.suffix == ".md"):
            text = markdown if path is None else _read(path, read)
            if anchor not in heading_anchors(text):
                broken.append(f"{target}: no heading #{anchor} there")
    return broken


def _read(path: Path, read: dict[Path, str] | None) -> str:
    if read is not None and path in read:
        return read[path]
    return path.read_text()


def _file(name: str, root: Path) -> Path:
    return root / "README.md" if name == "the README" else root / name


def _is_section(section: str, markdown: str) -> bool:
    return slug(section) in heading_anchors(markdown)


def broken_references(text: str, root: Path, here: str | None = None) -> list[str]:
    """The references of ``text`` (a page, a notebook's markdown, a help text) that do not resolve:
    "see 'Section' below/above" to a heading of ``here`` (the page's own Markdown), "see 'Section' in
    FILE" and "FILE's 'Section'" to a heading of FILE (a path from ``root``, or "the README"), "see
    FILE for TOPIC" to a file with a heading on that topic, and every repository file named to one
    that exists."""
    broken = []
    for match in _SEE.finditer(text):
        section = match["section"]
        if match["where"]:
            before, after = text[: match.start()], text[match.end() :]
            scope = after if match["where"] == "below" else before
            if here is None or not _is_section(section, scope):
                broken.append(f"{match[0]!r}: no heading {section!r} {match['where']}")
        elif not _resolves(section, _file(match["file"], root)):
            broken.append(f"{match[0]!r}: no heading {section!r} in {match['file']}")
    for match in _SEE_FOR.finditer(text):
        path, topic = _file(match["file"], root), match["topic"].lower().rstrip("s")
        if not path.is_file() or not any(topic in title.lower() for title in headings(path.read_text())):
            broken.append(f"{match[0]!r}: no section on {match['topic']!r} in {match['file']}")
    for match in _POSSESSIVE.finditer(text):
        if not _resolves(match["section"], _file(match["file"], root)):
            broken.append(f"{match[0]!r}: no heading {match['section']!r} in {match['file']}")
    for match in _PATH.finditer(text):
        if not (root / match["path"]).exists():
            broken.append(f"{match['path']}: no such file or folder")
    return broken


def _resolves(section: str, path: Path) -> bool:
    return path.is_file() and _is_section(section, path.read_text())


def markdown_texts(root: Path) -> Iterable[tuple[str, Path, str]]:
    """Every Markdown text a reader meets: the README, ``docs/*.md``, each notebook's markdown cells
    and its stored Markdown outputs (the words the library writes), as (name, folder, text)."""
    for page in [root / "README.md", *sorted((root / "docs").glob("*.md"))]:
        yield str(page.relative_to(root)), page.parent, page.read_text()
    for notebook in sorted((root / "notebooks").glob("[0-9]*.ipynb")):
        cells = json.loads(notebook.read_text())["cells"]
        for i, cell in enumerate(cells):
            texts = ["".join(cell["source"])] if cell["cell_type"] == "markdown" else []
            for output in cell.get("outputs", []):
                texts += ["".join(output.get("data", {}).get("text/markdown", []))]
            for text in texts:
                if text:
                    yield f"{notebook.relative_to(root)} cell {i}", notebook.parent, text


def broken_pointers(root: Path) -> list[str]:
    """Every pointer of :func:`markdown_texts` that does not resolve, named with where it is."""
    broken = []
    for name, folder, text in markdown_texts(root):
        here = name if name.endswith(".md") else None
        problems = broken_links(text, folder) + broken_references(text, root, here)
        broken += [f"{name}: {problem}" for problem in problems]
    return broken
