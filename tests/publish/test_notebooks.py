"""Every notebook answers its question (issue 23): its first Markdown cell asks it, its last cell
gives the answer in words computed from the numbers, under the heading "The answer"."""

from pathlib import Path

import nbformat
import pytest

NOTEBOOKS = sorted((Path(__file__).resolve().parents[2] / "notebooks").glob("[0-9]*.ipynb"))


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_the_notebook_asks_its_question_first_and_answers_it_last_in_computed_words(path):
    cells = nbformat.read(path, as_version=4).cells
    first = cells[0]
    assert first.cell_type == "markdown" and first.source.startswith("# ")
    assert "?" in first.source.split("\n\n")[0] + first.source.split("\n\n")[1], "the first cell states a question"
    heading, answer = cells[-2], cells[-1]
    assert heading.cell_type == "markdown" and heading.source.startswith("## The answer")
    assert answer.cell_type == "code" and "Markdown(" in answer.source  # words computed by the library
    assert len(NOTEBOOKS) >= 13


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_the_stored_notebook_leaves_its_export_folders_to_the_environment(path):
    """papermill's injected cell sets no export folder, so that under nbval the notebook writes where
    REPLICATION_FIGURES_DIR / REPLICATION_TABLES_DIR say (a temporary folder), not over the artefacts."""
    injected = [
        c for c in nbformat.read(path, as_version=4).cells if "injected-parameters" in c.metadata.get("tags", [])
    ]
    for cell in injected:
        assert "figures_dir" not in cell.source and "tables_dir" not in cell.source, cell.source
