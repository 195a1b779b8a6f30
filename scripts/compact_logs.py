"""Re-encode committed study runs' logs in the compact format (``RunConfig.log_format``), to keep
``data/`` within its budget: the columns :func:`~replication.experiments.runs.read_log` derives
are left out, and floats keep 6 significant digits instead of 9. Logs still gzip-compressed
(``.csv.gz``, as the runs before xz were written) are first recompressed to xz (``.csv.xz``,
:data:`~replication.experiments.runs.COMPRESSION`): the same bytes uncompressed, checked, and the
``.gz`` removed.

    python scripts/compact_logs.py data/studies data/pilot data/tuning data/held_out

Each run's episode and evaluation logs are rewritten, checked (read back, every integer and
boolean column is the same, every float the old one rounded to 6 digits), and its manifest says so:
``config.log_format`` becomes ``"compact"`` and ``re_encoded`` records from what, how and when. A
run already compact is left alone, so a second pass changes nothing. No result changes: the
outcomes, steps and rebirths that every endpoint reads are kept exactly; retraining such a run in
the full format gives the git history's full log byte for byte (in the compact format, a few values
may differ in their 6th digit: rounding the 9-digit value is rounding twice).
"""

from __future__ import annotations

import json
import sys
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import pandas as pd

from replication.common.files import atomic_write_bytes, stored_bytes, stored_content
from replication.experiments.runs import (
    EVAL_COLUMNS,
    LOG_COLUMNS,
    LOG_FORMATS,
    RUN_FILES,
    log_columns,
    read_log,
    run_file_name,
)

FORMAT = LOG_FORMATS["compact"]


def _same_after_rounding(old: pd.DataFrame, new: pd.DataFrame, where: Path) -> None:
    for column in new.columns:
        a, b = old[column], new[column]
        if pd.api.types.is_float_dtype(a) or pd.api.types.is_float_dtype(b):
            rounded = np.array([float(FORMAT % x) for x in a.to_numpy(dtype=np.float64)])
            same = np.array_equal(rounded, b.to_numpy(dtype=np.float64), equal_nan=True)
        else:
            same = a.equals(b)
        if not same:
            raise AssertionError(f"{where}: column {column!r} changed beyond rounding")


def _write(path: Path, frame: pd.DataFrame) -> None:
    text = frame.to_csv(index=False, float_format=FORMAT, lineterminator="\n")
    atomic_write_bytes(path, stored_bytes(path, text.encode()))


def recompress_run(manifest_path: Path) -> int:
    """Recompress one run's gzip-compressed CSV files to xz (the same content, checked); how many."""
    algorithm = json.loads(manifest_path.read_text())["algorithm"]
    moved = 0
    for suffix in (s for s in RUN_FILES if s.endswith(".csv")):
        old = manifest_path.with_name(f"{algorithm}{suffix}.gz")
        if not old.exists():
            continue
        new = manifest_path.with_name(run_file_name(algorithm, suffix))
        content = stored_content(old)
        atomic_write_bytes(new, stored_bytes(new, content))
        if stored_content(new) != content:
            raise AssertionError(f"{new}: its content differs from {old}'s")
        old.unlink()
        moved += 1
    return moved


def compact_run(manifest_path: Path) -> bool:
    """Re-encode one run (its manifest's folder and algorithm); False if it was already compact."""
    manifest = json.loads(manifest_path.read_text())
    algorithm = manifest["algorithm"]
    folder = manifest_path.parent
    log_path, eval_path = folder / run_file_name(algorithm, ".csv"), folder / run_file_name(algorithm, ".eval.csv")
    if manifest["config"].get("log_format", "full") != "full" or not log_path.exists():
        return False
    old = read_log(log_path)
    _write(log_path, old[log_columns("compact")])
    new = read_log(log_path)
    _same_after_rounding(old, new, log_path)
    if eval_path.exists():
        old_eval = pd.read_csv(eval_path)
        _write(eval_path, old_eval[list(EVAL_COLUMNS)])
        _same_after_rounding(old_eval, pd.read_csv(eval_path), eval_path)
    manifest["config"]["log_format"] = "compact"
    manifest["log_columns"] = {c: LOG_COLUMNS[c] for c in log_columns("compact")}
    manifest["re_encoded"] = {
        "from_log_format": "full",
        "by": "scripts/compact_logs.py",
        "at": datetime.now(UTC).isoformat(timespec="seconds"),
        "note": "floats rounded to 6 significant digits, derived columns left out; outcomes, steps and rebirths exact",
    }
    atomic_write_bytes(manifest_path, (json.dumps(manifest, indent=2, sort_keys=False) + "\n").encode())
    return True


def main(folders: list[str]) -> int:
    manifests = sorted(m for folder in folders for m in Path(folder).rglob("*.manifest.json"))
    moved = sum(recompress_run(m) for m in manifests)
    changed = sum(compact_run(m) for m in manifests)
    print(f"{len(manifests)} runs: {moved} files recompressed from gzip to xz")
    print(f"{len(manifests)} runs: {changed} re-encoded, {len(manifests) - changed} already compact or uncompressed")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
