"""The independent recomputation of the deciding study (scripts/audit_third_study.py, which imports
nothing of the package) agrees with the committed exports, from the raw logs."""

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_the_independent_recomputation_finds_every_row_and_value_of_the_exports():
    done = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "audit_third_study.py"), "--data", str(ROOT / "data"), "--check"],
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert done.returncode == 0, done.stdout[-4000:] + done.stderr[-2000:]
    assert "every recomputed row and value equals the package's" in done.stdout
    assert "both planted discrepancies found: True" in done.stdout
    assert "diff against" in done.stdout and "confirmatory_third_endpoints.csv" in done.stdout


def test_the_recomputation_imports_nothing_of_the_package():
    import ast

    tree = ast.parse((ROOT / "scripts" / "audit_third_study.py").read_text())
    imported = {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    imported |= {n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
    assert imported and not {m for m in imported if m.split(".")[0] == "replication"}
