"""The log format measured before data/ grew (issue 30): the bytes of committed compact episode logs
in other encodings, as ratios against the gzip-compressed CSV they were stored in before xz (the
xz row is the format they are stored in now, ``replication.experiments.runs.COMPRESSION``).

    python benchmarks/bench_log_format.py [--logs 12]

Reads the first ``--logs`` ATRTD3/TD3/RTD3/DDPG logs of the confirmatory study's comparison arm and
re-encodes each: CSV under gzip (level 9), under xz (as stored: the standard library's lzma, preset 6,
whose dictionary already holds a whole log, so that presets 7-9 give the same bytes), under zstd (level 19) and as
Parquet with zstd (float64, byte-stream-split floats, float32). zstd and Parquet need ``pip install
zstandard pyarrow`` (not in the lock); without them their rows say so.
"""

from __future__ import annotations

import argparse
import gzip
import io
from pathlib import Path

import pandas as pd

from replication.common.files import stored_bytes, stored_content
from replication.experiments.runs import COMPRESSION

ROOT = Path(__file__).resolve().parents[1] / "data" / "confirmatory" / "comparison" / "study"


def _parquet(frame: pd.DataFrame, **options: object) -> int:
    buffer = io.BytesIO()
    frame.to_parquet(buffer, engine="pyarrow", compression="zstd", compression_level=19, index=False, **options)
    return buffer.tell()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--logs", type=int, default=12)
    args = parser.parse_args()
    paths = sorted(ROOT.glob(f"group3*/*.csv{COMPRESSION}"))
    paths = [p for p in paths if not p.name.endswith(f".eval.csv{COMPRESSION}")][: args.logs]
    sizes: dict[str, list[int | None]] = {}

    def add(name: str, size: int | None) -> None:
        sizes.setdefault(name, []).append(size)

    for path in paths:
        raw = stored_content(path)
        frame = pd.read_csv(io.BytesIO(raw))
        add("csv.gz level 9 (stored before)", len(gzip.compress(raw, compresslevel=9, mtime=0)))
        add("csv.xz preset 6 (stored)", len(stored_bytes(path, raw)))
        try:
            import zstandard

            add("csv.zst level 19", len(zstandard.ZstdCompressor(level=19).compress(raw)))
        except ImportError:
            add("csv.zst level 19", None)
        try:
            floats = [c for c in frame.columns if frame[c].dtype.kind == "f"]
            add("parquet zstd, float64", _parquet(frame))
            add("parquet zstd, byte-stream-split", _parquet(frame, use_byte_stream_split=floats, use_dictionary=False))
            add("parquet zstd, float32", _parquet(frame.astype({c: "float32" for c in floats})))
        except ImportError:
            for name in ("parquet zstd, float64", "parquet zstd, byte-stream-split", "parquet zstd, float32"):
                add(name, None)
    base = sum(s for s in sizes["csv.gz level 9 (stored before)"] if s is not None)
    print(f"{len(paths)} logs of {ROOT.relative_to(ROOT.parents[3])}")
    for name, each in sizes.items():
        if None in each:
            print(f"  {name:34s} needs zstandard/pyarrow")
            continue
        total = sum(s for s in each if s is not None)
        print(f"  {name:34s} {total / len(paths) / 1024:7.1f} KiB a log, {total / base:.2f}")


if __name__ == "__main__":
    main()
