"""The static HTML report, opened in a real browser (headless Chromium, Debian's package, driven by
Playwright): no console error, no request off the disk, every figure loaded, the claims table there.
Without the browser (or Playwright) the browser tests skip and say why, except where the environment
variable CI is set: CI installs Chromium, and there a missing browser fails them."""

import os
import shutil
from pathlib import Path
from typing import NoReturn

import nbformat
import pandas as pd
import pytest

from replication.publish.report import build_report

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
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("report") / "report"
    pages = build_report(ROOT / "notebooks", ROOT / "data/tables/claims.csv", ROOT / "figures/reaching.gif", out)
    return out, pages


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


def test_the_index_shows_the_claims_table_the_animation_and_a_thumbnail_of_every_figure(browser, report):
    out, pages = report
    page, errors, remote = _open(browser, out / "index.html")
    assert errors == [] and remote == []
    claims = pd.read_csv(ROOT / "data/tables/claims.csv")
    assert page.locator("#claims tbody tr").count() == len(claims) > 0
    assert page.locator("#claims tbody tr").first.inner_text().startswith(claims["artefact"].iloc[0])
    images = _images(page)
    assert all(width > 0 for _, width in images), [src for src, width in images if width == 0]
    assert page.locator("#animation").count() == 1
    figures = sum(_figures_in(ROOT / "notebooks" / p.notebook) for p in pages)
    assert len(images) == figures + 1 >= 10  # every figure of every notebook, and the animation
    links = page.eval_on_selector_all(".card h3 a", "links => links.map(a => a.getAttribute('href'))")
    assert (
        links
        == [p.href for p in pages]
        == [f"{n.stem}.html" for n in sorted((ROOT / "notebooks").glob("[0-9]*.ipynb"))]
    )
    page.close()


@pytest.mark.slow
def test_every_notebook_page_loads_with_its_figures_and_no_error(browser, report):
    out, pages = report
    for entry in pages:
        page, errors, remote = _open(browser, out / entry.href)
        assert errors == [] and remote == [], entry.href
        images = _images(page)
        assert len(images) == _figures_in(ROOT / "notebooks" / entry.notebook), entry.href
        assert all(width > 0 for _, width in images), entry.href
        assert page.locator("h1").first.inner_text().startswith(entry.title), entry.href
        assert page.locator("text=# Parameters").count() == 0, "papermill's parameters cells are left out"
        page.close()


def test_a_build_that_fails_leaves_the_previous_report(tmp_path):
    notebooks = tmp_path / "notebooks"
    notebooks.mkdir()
    shutil.copy(ROOT / "notebooks/00_table1_dh_model.ipynb", notebooks)
    out = tmp_path / "report"
    build_report(notebooks, ROOT / "data/tables/claims.csv", None, out)
    before = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    (notebooks / "01_broken.ipynb").write_text("{not a notebook")
    with pytest.raises(ValueError, match=r"01_broken\.ipynb is not a readable notebook"):
        build_report(notebooks, ROOT / "data/tables/claims.csv", None, out)
    assert {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notebooks", "report"], "no temporary folder is left"


def test_a_missing_claims_table_is_reported_before_any_page_is_written(tmp_path):
    with pytest.raises(ValueError, match=r"claims table '.*nope.csv' not found; run: replicate regenerate"):
        build_report(ROOT / "notebooks", tmp_path / "nope.csv", None, tmp_path / "report")
    assert not (tmp_path / "report").exists()
