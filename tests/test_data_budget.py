"""data/ stays within its budget (175 MB committed: the studies, the second tuning round, the second
confirmatory study, the deciding study's base, tuning, calibration and at most 84 runs; the log format
measured first, docs/method.md), because the studies' logs are compact and their timings and final
actors stay local."""

import json
import subprocess
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
BUDGET = 175_000_000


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
        if (REPO / p).with_name((REPO / p).name.replace(".manifest.json", ".csv.xz")).exists()
    ]
    assert len(compressed) > 600
    formats = {json.loads((REPO / p).read_text())["config"].get("log_format", "full") for p in compressed}
    assert formats == {"compact"}
    assert _tracked("data/*.timing.csv.xz") == []
    assert _tracked("data/*.csv.gz") == [], "every compressed log is xz (scripts/compact_logs.py recompresses)"
    assert [p for p in _tracked("data/*.policy.npz") if not p.startswith("data/runs/")] == []
    assert len(_tracked("data/runs/quick/*.policy.npz")) == 16  # the animation's


def test_the_compact_script_recompresses_gzip_logs_to_xz_with_the_same_content(tmp_path):
    """A run written before xz (its logs ``.csv.gz``) is recompressed: its ``.csv.xz`` holds the same
    bytes uncompressed, the ``.gz`` is gone, and a second pass changes nothing."""
    import gzip
    import importlib.util
    import lzma

    spec = importlib.util.spec_from_file_location("compact_logs", REPO / "scripts" / "compact_logs.py")
    assert spec is not None and spec.loader is not None
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    manifest = tmp_path / "group1" / "td3.manifest.json"
    manifest.parent.mkdir()
    manifest.write_text(json.dumps({"algorithm": "td3", "config": {"log_format": "compact"}}))
    log, evaluations = b"episode,steps,outcome\n1,20,3\n2,7,1\n", b"episode,success\n1,0\n"
    (manifest.parent / "td3.csv.gz").write_bytes(gzip.compress(log))
    (manifest.parent / "td3.eval.csv.gz").write_bytes(gzip.compress(evaluations))
    assert script.recompress_run(manifest) == 2
    assert sorted(p.name for p in manifest.parent.iterdir()) == ["td3.csv.xz", "td3.eval.csv.xz", "td3.manifest.json"]
    assert lzma.decompress((manifest.parent / "td3.csv.xz").read_bytes()) == log
    assert lzma.decompress((manifest.parent / "td3.eval.csv.xz").read_bytes()) == evaluations
    assert script.recompress_run(manifest) == 0 and not script.compact_run(manifest)
