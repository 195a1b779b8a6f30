"""The notebooks' papermill parameters are checked in one call before anything runs (issue 12)."""

import shutil
from pathlib import Path

import pytest

from replication.publish.notebooks import NotebookFailed, execute_notebook
from replication.publish.parameters import check_parameters

REPO = Path(__file__).resolve().parents[2]


def test_good_parameters_pass():
    check_parameters(profile="quick", seeds=[1, 2, 3, 4], late_fraction=0.1, smoothing=50, formats=["pdf", "png"])
    check_parameters(runs_dir="../data/runs", n_resamples=2000, seed=0, dh_table="paper", target_mode="fixed")
    check_parameters(reading="", studies_dir="../data/studies"), check_parameters(reading="paper_like")
    check_parameters(anything_else=object())  # names the notebooks do not share are not checked


@pytest.mark.parametrize(
    ("parameters", "message"),
    [
        ({"seeds": "[7]"}, r"seeds = '\[7\]' \(str\); expected a list of distinct positive.*-y 'seeds: \[7\]'"),
        ({"profile": "nonexistent"}, r"profile = 'nonexistent' \(str\); expected one of \['smoke', 'quick'"),
        ({"smoothing": "abc"}, r"smoothing = 'abc' \(str\); expected a positive integer"),
        ({"groups": [1, 1]}, r"groups = \[1, 1\] \(list\); expected a list of distinct positive integers"),
        ({"late_fraction": 1.5}, r"late_fraction = 1.5 \(float\); expected a fraction in \(0, 1\]"),
        ({"formats": ["gif"]}, r"formats = \['gif'\] \(list\); expected a non-empty list among \['pdf', 'svg'"),
        ({"seed": True}, r"seed = True \(bool\); expected an integer"),
        ({"reading": "paperlike"}, r"reading = 'paperlike' \(str\); expected \"\" \(the grid\) or a reading, one of"),
    ],
)
def test_a_bad_parameter_is_named_with_its_value_and_what_was_expected(parameters, message):
    with pytest.raises(ValueError, match=message):
        check_parameters(**parameters)


@pytest.mark.slow
def test_a_notebook_stops_at_its_parameters_with_that_message(tmp_path):
    copy = tmp_path / "notebooks" / "02_fig7_learning_curves.ipynb"
    copy.parent.mkdir()
    shutil.copy(REPO / "notebooks" / copy.name, copy)
    with pytest.raises(NotebookFailed, match="notebook parameter smoothing = 'abc'") as failure:
        execute_notebook(copy, {"smoothing": "abc", "runs_dir": str(REPO / "data" / "runs")})
    # cells: 0 the title, 1 the parameters, 2 papermill's injected ones, 3 the first code cell: before any data
    assert failure.value.cell == 3


def _parameter_defaults(notebook: Path) -> dict[str, object]:
    """The values a notebook's parameters cell sets (the literal ones)."""
    import ast
    import json

    cell = next(c for c in json.loads(notebook.read_text())["cells"] if "parameters" in c["metadata"].get("tags", []))
    values = {}
    for node in ast.parse("".join(cell["source"])).body:
        if isinstance(node, ast.Assign) and isinstance(node.targets[0], ast.Name):
            try:
                values[node.targets[0].id] = ast.literal_eval(node.value)
            except ValueError:  # os.environ.get(...): the export folders
                continue
    return values


def test_every_notebooks_defaults_are_the_committed_parameters():
    """The notebooks' parameters cells and the library agree on what made the committed artefacts
    (the late window's fraction is the library's LATE_FRACTION, the grid's seeds its GROUPS, …)."""
    from replication.domain.metrics import LATE_FRACTION
    from replication.publish.parameters import COMMITTED

    assert COMMITTED["late_fraction"] == LATE_FRACTION
    notebooks = sorted((Path(__file__).resolve().parents[2] / "notebooks").glob("[0-9]*.ipynb"))
    checked = 0
    for notebook in notebooks:
        for name, value in _parameter_defaults(notebook).items():
            if name in COMMITTED:
                assert value == COMMITTED[name], f"{notebook.name}: {name} = {value!r}, committed {COMMITTED[name]!r}"
                checked += 1
    assert checked > 60


def test_a_changed_parameter_may_not_write_into_the_committed_folders(monkeypatch, tmp_path):
    from replication.publish.parameters import REPOSITORY

    monkeypatch.chdir(REPOSITORY / "notebooks")
    committed = {"figures_dir": "../figures", "tables_dir": "../data/tables"}
    check_parameters(profile="quick", late_fraction=0.1, **committed)  # as committed: in place
    with pytest.raises(ValueError, match=r"^notebook parameter profile = 'smoke' is not the committed 'quick', and "):
        check_parameters(profile="smoke", **committed)
    with pytest.raises(ValueError, match=r"late_fraction = 0.2 is not the committed 0.1, and figures_dir = '\.\./fig"):
        check_parameters(late_fraction=0.2, **committed)
    check_parameters(profile="smoke", figures_dir=str(tmp_path / "f"), tables_dir=str(tmp_path / "t"))  # elsewhere


def test_papermill_with_a_changed_parameter_changes_no_tracked_file(monkeypatch, tmp_path):
    """As the how-to runs it, without the test suite's export folders: the notebook refuses in its
    second cell, and git sees no change."""
    import subprocess

    import papermill

    from replication.publish.parameters import REPOSITORY

    monkeypatch.delenv("REPLICATION_FIGURES_DIR", raising=False)
    monkeypatch.delenv("REPLICATION_TABLES_DIR", raising=False)

    def changed() -> str:
        return subprocess.run(
            ["git", "status", "--porcelain", "--", "figures", "data/tables"],
            cwd=REPOSITORY,
            capture_output=True,
            text=True,
            check=True,
        ).stdout

    before = changed()
    notebook = REPOSITORY / "notebooks" / "02_fig7_learning_curves.ipynb"
    with pytest.raises(papermill.PapermillExecutionError, match="holds the committed artefacts"):
        papermill.execute_notebook(
            str(notebook),
            str(tmp_path / "out.ipynb"),
            parameters={"profile": "smoke"},
            cwd=str(notebook.parent),
            progress_bar=False,
        )
    assert changed() == before
