"""Issue 32: every pointer a reader follows resolves: links and their anchors in the README, the pages
and the notebooks, "see …" references, and files named in the text (the help texts: tests/test_cli.py)."""

from pathlib import Path

from replication.publish.pointers import broken_links, broken_pointers, broken_references, slug

REPO = Path(__file__).resolve().parents[2]


def test_every_link_reference_and_named_file_in_the_pages_and_notebooks_resolves():
    assert broken_pointers(REPO) == []


def test_anchors_are_made_as_github_and_myst_make_them():
    assert slug("Many seeds") == "many-seeds"
    assert slug("The model, the task, the algorithms") == "the-model-the-task-the-algorithms"
    assert slug("Running one notebook with `papermill`") == "running-one-notebook-with-papermill"


def test_a_link_to_a_missing_file_or_heading_is_found(tmp_path):
    (tmp_path / "howto.md").write_text("# How-tos\n\n## Many seeds\n\n```bash\n# not a heading\n```\n")
    page = "[ok](howto.md#many-seeds) [gone](nowhere.md) [no](howto.md#not-a-heading) [self](#here)\n\n## Here\n"
    assert broken_links(page, tmp_path) == [
        "nowhere.md: no such file",
        "howto.md#not-a-heading: no heading #not-a-heading there",
    ]
    assert broken_links("[web](https://example.org/x.md#y) ![fig](howto.md)", tmp_path) == []


def test_see_references_resolve_to_a_heading_where_they_say(tmp_path):
    (tmp_path / "README.md").write_text("# Title\n\n## The answer\n")
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "method.md").write_text("## Our interpretations\n")
    assert (
        broken_references(
            "see 'Our interpretations' in docs/method.md; docs/method.md's 'Our interpretations'", tmp_path
        )
        == []
    )
    assert broken_references('## Many seeds\n\nsee "Many seeds" above', tmp_path, "page.md") == []
    assert broken_references('see "Many seeds" below\n\n## Elsewhere', tmp_path, "page.md") == [
        "'see \"Many seeds\" below': no heading 'Many seeds' below"
    ]
    assert broken_references("the README's 'Our interpretations' lists them", tmp_path) == [
        "\"the README's 'Our interpretations'\": no heading 'Our interpretations' in the README"
    ]
    assert broken_references("see the README for every interpretation", tmp_path) == [
        "'see the README for every interpretation': no section on 'interpretation' in the README"
    ]
    assert broken_references(
        "documented in docs/method.md and docs/gone.md, per <profile>: data/runs/<p>.csv", tmp_path
    ) == ["docs/gone.md: no such file or folder"]


def test_the_readme_gives_the_suites_measured_time_as_the_howto_does():
    """Issue 32: the README said nothing of how long the suite takes (measured idle, 2 cores: about
    215 s, and 400 s for the end-to-end checks that run apart, issue 31)."""
    readme = " ".join((REPO / "README.md").read_text().split())
    howto = " ".join((REPO / "docs" / "howto.md").read_text().split())
    assert "about 215 s on an idle 2-core machine" in readme and "about 215 s" in howto
    assert "python -m pytest -m slow -n auto --dist loadfile`, about 400 s" in readme and "about 400 s idle" in howto


def test_no_page_states_a_count_of_tests_that_the_next_test_makes_wrong():
    """Issue 44: the how-to said 573 tests when the suite had 625; a count goes stale with every test
    (pytest --collect-only counts them)."""
    import re

    for page in [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]:
        stale = re.findall(r"\b\d[\d,]* tests\b", page.read_text())
        assert stale == [], (page.name, stale)


def test_the_api_page_documents_every_module_of_the_package():
    import re

    documented = set(re.findall(r"^\.\. automodule:: (\S+)$", (REPO / "docs" / "api.md").read_text(), re.M))
    modules = {
        ".".join(p.relative_to(REPO).with_suffix("").parts)
        for p in (REPO / "replication").rglob("*.py")
        if p.name not in ("__init__.py", "__main__.py")
    }
    assert sorted(modules - documented) == []
