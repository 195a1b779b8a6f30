"""The docs site, built offline and opened in a real browser (headless Chromium, Debian's package,
driven by Playwright): every page opens with no console error and no request off the disk, every
image loads, nothing is wider than the column and no table cell breaks a word, the front page states
the verdict computed from the data, and search finds "tetanic".
Without the browser (or Playwright) the browser tests skip and say why, except where the environment
variable CI is set: CI installs Chromium, and there a missing browser fails them."""

import os
import shutil
from pathlib import Path
from typing import NoReturn

import nbformat
import pytest

from replication.publish.readme import answer
from replication.publish.site import SiteFailed, build_site

ROOT = Path(__file__).resolve().parents[2]


def _in_ci() -> bool:
    """Whether the environment variable CI is set (``CI=true``, as CI services set it; not to 0 or false)."""
    return os.environ.get("CI", "").strip().lower() not in ("", "0", "false", "no")


def _missing(reason: str) -> NoReturn:
    """No browser to run the test in: a failure in CI, which installs it, else a skip that says why."""
    if _in_ci():
        pytest.fail(f"{reason}; CI is set, where the browser tests must run, not skip")
    pytest.skip(reason)


def _chromium() -> str:
    path = shutil.which("chromium") or shutil.which("chromium-browser")
    if path is None:
        _missing("headless Chromium not found: apt-get install chromium (.ci/run installs it)")
    return path


def _figures_in(notebook: Path) -> int:
    cells = nbformat.read(notebook, as_version=4).cells
    removed = {"parameters", "injected-parameters"}
    return sum(
        "image/png" in output.get("data", {})
        for cell in cells
        if cell.cell_type == "code" and not removed & set(cell.metadata.get("tags", []))
        for output in cell.outputs
    )


@pytest.fixture(scope="module")
def browser():
    """Headless Chromium (the tests ask for it before the report, so that a skip builds no report)."""
    if _in_ci():  # a missing Playwright fails there too
        from playwright.sync_api import sync_playwright
    else:
        reason = "Playwright is not installed: pip install -r environment.lock"
        sync_playwright = pytest.importorskip("playwright.sync_api", reason=reason).sync_playwright
    executable = _chromium()
    with sync_playwright() as playwright:
        chromium = playwright.chromium.launch(executable_path=executable)
        yield chromium
        chromium.close()


def _open(browser, path: Path) -> tuple[object, list[str], list[str]]:
    """The page at ``path`` once loaded, its console errors and the requests that left the disk."""
    page = browser.new_page()
    errors: list[str] = []
    remote: list[str] = []
    page.on("console", lambda message: errors.append(message.text) if message.type == "error" else None)
    page.on("pageerror", lambda error: errors.append(str(error)))

    def only_files(route):
        if route.request.url.startswith("file:"):
            route.continue_()
        else:
            remote.append(route.request.url)
            route.abort()

    page.route("**/*", only_files)
    page.goto(path.as_uri(), wait_until="load")
    return page, errors, remote


def _images(page) -> list[tuple[str, int]]:
    return page.evaluate(
        "Array.from(document.images).map(i => [i.getAttribute('src'), i.complete ? i.naturalWidth : 0])"
    )


@pytest.fixture(scope="module")
def site(tmp_path_factory, browser):
    """The site, built once from the repository's docs, notebooks and figures (after the browser: a
    skip builds nothing); or, where ``$REPLICATION_SITE`` names one, the site ``replicate report``
    built there (CI builds the docs as a step of their own, then tests what that step built)."""
    if built := os.environ.get("REPLICATION_SITE"):
        if not (Path(built) / "index.html").is_file():
            pytest.fail(f"REPLICATION_SITE={built} holds no built site (no index.html); build it with replicate report")
        return Path(built)
    out = tmp_path_factory.mktemp("site") / "site"
    build_site(out, ROOT / "docs", ROOT / "notebooks", ROOT / "figures")
    return out


def _pages(site: Path) -> list[Path]:
    return sorted(p for p in site.rglob("*.html") if "_static" not in p.parts and p.name != "genindex.html")


def _broken_words(page) -> list[str]:
    """Words that a table cell breaks across two lines ("primar/y"): a run of letters or digits whose
    text spans more than one line box. Identifiers may wrap after ``_ . =``, which split runs."""
    return page.evaluate(
        """(() => {
            const broken = [];
            for (const cell of document.querySelectorAll('article th, article td')) {
                const walker = document.createTreeWalker(cell, NodeFilter.SHOW_TEXT);
                for (let node = walker.nextNode(); node; node = walker.nextNode()) {
                    for (const word of node.data.matchAll(/[\\p{L}\\p{N}]+/gu)) {
                        const range = document.createRange();
                        range.setStart(node, word.index);
                        range.setEnd(node, word.index + word[0].length);
                        const boxes = Array.from(range.getClientRects()).filter(r => r.width > 0);
                        const lines = new Set(boxes.map(r => Math.round(r.top)));
                        if (lines.size > 1) broken.push(word[0]);
                    }
                }
            }
            return broken;
        })()"""
    )


def _wider_than_the_column(page) -> list[str]:
    """Elements that reach past the page's column (the article) on either side, but for those inside
    a box that scrolls (a code block, a notebook's output, displayed maths): they scroll in it."""
    return page.evaluate(
        """(() => {
            const column = document.querySelector('article');
            if (!column) return [];
            const box = column.getBoundingClientRect();
            const scrolls = e => {
                for (let a = e.parentElement; a && a !== column; a = a.parentElement) {
                    if (['auto', 'scroll'].includes(getComputedStyle(a).overflowX)) return true;
                }
                return false;
            };
            return Array.from(column.querySelectorAll('*')).filter(e => {
                const r = e.getBoundingClientRect();
                return r.width > 0 && (r.right > box.right + 1 || r.left < box.left - 1) && !scrolls(e);
            }).map(e => `${e.tagName}.${e.className}: ${(e.innerText || '').slice(0, 40)}`);
        })()"""
    )


def _docs_tables_not_fitting(page) -> list[str]:
    """A docs page's tables that do not fit its column (sticking out, or scrolling sideways in
    furo's wrapper). A notebook's output (a DataFrame as pandas prints it) may scroll in its own box."""
    return page.evaluate(
        """(() => {
            const column = document.querySelector('article');
            if (!column) return [];
            const right = column.getBoundingClientRect().right + 1;
            return Array.from(column.querySelectorAll('table')).filter(t => !t.closest('.cell_output')).filter(t => {
                if (t.getBoundingClientRect().right > right) return true;
                for (let e = t.parentElement; e && e !== column; e = e.parentElement) {
                    if (e.scrollWidth > e.clientWidth + 1 && getComputedStyle(e).overflowX !== 'visible') return true;
                }
                return false;
            }).map(t => t.innerText.slice(0, 60));
        })()"""
    )


def _typeset(page) -> None:
    """Wait for MathJax to typeset the page's maths (where it has any), so that its width is final."""
    page.evaluate("window.MathJax?.startup?.promise ? MathJax.startup.promise.then(() => true) : true")


MAX_SCREENS = 10
"""The longest a page of the docs may be, in screens of 1280 × 800 px (the notebooks and the API
reference aside): a study to a page."""
REFERENCE_PAGES = {"api", "genindex", "search", "py-modindex"}

WIDTHS = (("screen", 1280), ("screen", 800), ("print", 680))
"""The widths every page must fit, words whole: a 1280 px screen, an 800 px one (a laptop's half, a
tablet), and a printed page (A4 less its margins, about 170 mm, in CSS pixels) with the print styles."""


def test_the_front_page_states_the_verdict_computed_from_the_data(browser, site):
    page, errors, remote = _open(browser, site / "index.html")
    assert errors == [] and remote == []
    headline = answer(ROOT).splitlines()[0].split("**")[1]  # e.g. "Not confirmed: ATRTD3 is not shown to beat TD3 (…)"
    assert page.locator("strong", has_text=headline).count() == 1
    assert all(width > 0 for _, width in _images(page)) and len(_images(page)) >= 1
    page.close()


@pytest.mark.slow
def test_every_page_opens_with_no_error_no_remote_request_its_images_loaded_and_fits_its_column(browser, site):
    pages = _pages(site)
    notebooks = sorted((ROOT / "notebooks").glob("[0-9]*.ipynb"))
    assert {p.stem for p in pages} >= {n.stem for n in notebooks} | {
        "index",
        "results",
        "readings",
        "pilot",
        "method",
        "howto",
        "api",
    }
    for path in pages:
        page, errors, remote = _open(browser, path)
        where = str(path.relative_to(site))
        assert errors == [] and remote == [], where
        images = _images(page)
        assert all(width > 0 for _, width in images), (where, [src for src, width in images if width == 0])
        _typeset(page)
        for media, width in WIDTHS:
            page.set_viewport_size({"width": width, "height": 800})
            page.emulate_media(media=media)
            assert _broken_words(page) == [], (where, media, width)
            assert _wider_than_the_column(page) == [], (where, media, width)
            assert _docs_tables_not_fitting(page) == [], (where, media, width)
        page.set_viewport_size({"width": 1280, "height": 800})
        page.emulate_media(media="screen")
        if path.parent == site and path.stem not in REFERENCE_PAGES:  # a page of the docs reads in a few screens
            assert page.evaluate("document.documentElement.scrollHeight") <= MAX_SCREENS * 800, where
        if path.parent.name == "notebooks":
            assert len(images) >= _figures_in(ROOT / "notebooks" / f"{path.stem}.ipynb"), where
            assert page.locator("text=# Parameters").count() == 0, "papermill's parameters cells are left out"
        page.close()


def test_search_finds_tetanic(browser, site):
    page, errors, remote = _open(browser, site / "search.html")
    page.goto((site / "search.html").as_uri() + "?q=tetanic", wait_until="load")
    page.wait_for_selector("#search-results li", timeout=20_000)
    assert page.locator("#search-results li").count() >= 3 and errors == [] and remote == []
    page.close()


def test_a_build_that_fails_leaves_the_previous_site(tmp_path):
    out = tmp_path / "site"
    out.mkdir()
    (out / "index.html").write_text("the previous site")
    (out / ".replication-output").write_text("")
    docs = tmp_path / "docs"
    docs.mkdir()
    (docs / "conf.py").write_text("raise RuntimeError('a broken configuration')\n")
    with pytest.raises(SiteFailed):
        build_site(out, docs, ROOT / "notebooks", ROOT / "figures")
    assert (out / "index.html").read_text() == "the previous site"
    with pytest.raises(ValueError, match="no Sphinx configuration"):
        build_site(out, tmp_path / "nowhere", ROOT / "notebooks", ROOT / "figures")


def test_a_strict_build_fails_on_a_reference_that_resolves_to_nothing(tmp_path):
    """``replicate report --strict`` (CI's build) turns Sphinx's warnings into a failed build."""
    import shutil

    docs, notebooks, figures = tmp_path / "docs", tmp_path / "notebooks", tmp_path / "figures"
    shutil.copytree(ROOT / "docs" / "_static", docs / "_static")
    for name in ("conf.py", "notebooks.md"):
        (docs / name).write_bytes((ROOT / "docs" / name).read_bytes())
    notebooks.mkdir()
    figures.mkdir()
    smallest = min(sorted((ROOT / "notebooks").glob("[0-9]*.ipynb")), key=lambda p: p.stat().st_size)
    (notebooks / smallest.name).write_bytes(smallest.read_bytes())
    page = "# A page\n\nSee {{doc}}`{}`.\n\n```{{toctree}}\nnotebooks\n```\n"
    (docs / "index.md").write_text(page.format("nowhere"))
    assert build_site(tmp_path / "lenient", docs, notebooks, figures).is_file()  # a warning only
    with pytest.raises(SiteFailed):
        build_site(tmp_path / "strict", docs, notebooks, figures, strict=True)
    (docs / "index.md").write_text(page.format("notebooks"))
    assert build_site(tmp_path / "strict", docs, notebooks, figures, strict=True).is_file()
