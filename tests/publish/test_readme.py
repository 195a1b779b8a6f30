"""The README's results tables equal the data (issue 11): they are written by ``replicate readme``."""

import re
import shutil
from pathlib import Path

import pandas as pd
import pytest

from replication.cli import main
from replication.publish.readme import TABLES, render_readme

REPO = Path(__file__).resolve().parents[2]


def test_every_results_table_of_the_readme_and_the_docs_equals_the_data():
    readme, results = (REPO / "README.md").read_text(), (REPO / "docs" / "results.md").read_text()
    for text, names in (
        (readme, ("answer", "headline")),
        (results, ("claims-quick", "claims-paper", "held-out-words")),
    ):
        for name in names:
            assert f"<!-- results:{name} -->" in text and f"<!-- /results:{name} -->" in text
    for page in [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]:
        assert render_readme(page.read_text(), REPO) == page.read_text(), f"{page.name} is stale: run replicate readme"


def test_the_readme_is_one_screen_and_points_at_nothing_outside_the_repository():
    text = (REPO / "README.md").read_text()
    assert len(text.splitlines()) <= 150
    assert "REPLICATION_SPEC" not in text and "../" not in text
    for link in re.findall(r"\]\(([^)#]+)\)", text):
        assert link.startswith("https://") or (REPO / link).exists(), link


def test_a_changed_number_in_the_data_changes_the_readme(tmp_path):
    source = TABLES["claims-quick"][0]
    (tmp_path / source).parent.mkdir(parents=True)
    claims = pd.read_csv(REPO / source)
    claims.loc[0, "reproduced (%)"] = 12345.6
    claims.to_csv(tmp_path / source, index=False)
    text = "<!-- results:claims-quick -->\n<!-- /results:claims-quick -->\n"
    assert "12345.6%" in render_readme(text, tmp_path)


def test_readme_check_reports_a_stale_table(tmp_path, capsys):
    for source, _ in TABLES.values():
        if (REPO / source).is_file():  # the provenance block reads a folder, not a file
            (tmp_path / source).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy(REPO / source, tmp_path / source)
    readme = tmp_path / "README.md"
    readme.write_text("intro\n<!-- results:claims-quick -->\n| stale |\n<!-- /results:claims-quick -->\n")
    assert main(["readme", "--readme", str(readme), "--check"]) == 1
    assert "differ from the data" in capsys.readouterr().err
    assert main(["readme", "--readme", str(readme)]) == 0
    assert main(["readme", "--readme", str(readme), "--check"]) == 0
    assert "| stale |" not in readme.read_text() and readme.read_text().startswith("intro\n")


def test_a_block_whose_table_is_not_exported_yet_is_named_with_what_to_run(tmp_path):
    text = "# R\n\n<!-- results:tuning -->\n<!-- /results:tuning -->\n"
    with pytest.raises(ValueError, match=r"results:tuning reads .*tuning_budget.csv, which does not exist"):
        render_readme(text, tmp_path)


def test_the_provenance_table_counts_dirty_runs_and_sessions_at_lost_commits(tmp_path):
    import json
    import subprocess

    from replication.publish.readme import TABLES

    git = ["git", "-c", "user.name=t", "-c", "user.email=t@t"]
    subprocess.run(["git", "init", "-q", str(tmp_path)], check=True)
    subprocess.run([*git, "commit", "-q", "--allow-empty", "-m", "x"], cwd=tmp_path, check=True)
    head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=tmp_path, capture_output=True, text=True).stdout.strip()
    sessions = {
        "a/g1/td3": [{"git_commit": head, "git_dirty": True}, {"git_commit": "0" * 40, "git_dirty": False}],
        "a/g2/td3": [{"git_commit": head, "git_dirty": False}],
        "b/g1/td3": [{"git_commit": "0" * 40, "git_dirty": False}],
    }
    for run, listed in sessions.items():
        (tmp_path / run).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / f"{run}.manifest.json").write_text(json.dumps({"sessions": listed}))
    rows = TABLES["provenance"][1](tmp_path).splitlines()[2:]
    assert rows == ["| `data/a` | 2 | 1 | 1 |", "| `data/b` | 1 | 0 | 1 |"]
