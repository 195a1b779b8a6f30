"""data/ stays within its budget (150 MB committed: the studies, the second tuning round and the second
confirmatory study; the log format measured first, docs/method.md), because the
studies' logs are compact and their timings and final actors stay local."""

import json
import subprocess
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
BUDGET = 150_000_000


def _tracked(pattern: str) -> list[str]:
    done = subprocess.run(["git", "ls-files", pattern], cwd=REPO, capture_output=True, text=True, check=True)
    return done.stdout.split()


def test_the_committed_data_fit_the_budget():
    size = sum((REPO / p).stat().st_size for p in _tracked("data/*") if (REPO / p).exists())
    assert 50_000_000 < size < BUDGET, f"data/ holds {size / 1e6:.1f} MB of committed files"


def test_the_studies_commit_compact_logs_and_no_timings_or_actors():
    compressed = [
        p
        for p in _tracked("data/*.manifest.json")
        if (REPO / p).with_name((REPO / p).name.replace(".manifest.json", ".csv.gz")).exists()
    ]
    assert len(compressed) > 600
    formats = {json.loads((REPO / p).read_text())["config"].get("log_format", "full") for p in compressed}
    assert formats == {"compact"}
    assert _tracked("data/*.timing.csv.gz") == []
    assert [p for p in _tracked("data/*.policy.npz") if not p.startswith("data/runs/")] == []
    assert len(_tracked("data/runs/quick/*.policy.npz")) == 16  # the animation's
