"""Export of tables for papers: CSV for data, LaTeX (booktabs) for typesetting."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import pandas as pd

__all__ = ["atomic_write_text", "export_table"]


def atomic_write_text(path: Path, text: str) -> Path:
    """Write ``text`` to ``path`` through a temporary file and a rename: never a half-written file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.NamedTemporaryFile("w", dir=path.parent, prefix=f".{path.name}.", delete=False, encoding="utf-8") as tmp:
        tmp.write(text)
    os.replace(tmp.name, path)
    return path


def export_table(frame: pd.DataFrame, stem: str, directory: str | Path, float_format: str = "%.6g") -> list[Path]:
    """Write ``frame`` as ``<directory>/<stem>.csv`` and ``.tex``; returns the two paths."""
    directory = Path(directory)
    csv = frame.to_csv(float_format=float_format, lineterminator="\n")
    tex = frame.to_latex(float_format=lambda x: float_format % x, escape=True)
    return [atomic_write_text(directory / f"{stem}.csv", csv), atomic_write_text(directory / f"{stem}.tex", tex)]
