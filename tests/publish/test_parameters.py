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
