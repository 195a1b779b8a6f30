"""Export of tables for papers: CSV for data, LaTeX (booktabs) for typesetting."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from replication.common.files import atomic_write_text

__all__ = ["export_table", "rounded_text"]


def export_table(frame: pd.DataFrame, stem: str, directory: str | Path, float_format: str = "%.6g") -> list[Path]:
    """Write ``frame`` as ``<directory>/<stem>.csv`` and ``.tex``; returns the two paths."""
    directory = Path(directory)
    csv = frame.to_csv(float_format=float_format, lineterminator="\n")
    tex = frame.to_latex(float_format=lambda x: float_format % x, escape=True)
    return [atomic_write_text(directory / f"{stem}.csv", csv), atomic_write_text(directory / f"{stem}.tex", tex)]


def rounded_text(frame: pd.DataFrame, decimals: int = 3) -> str:
    """``frame`` as text with its numbers rounded, −0 shown as 0: a stable notebook output for nbval to compare."""
    floats = frame.select_dtypes("float").columns
    shown = frame.copy()
    shown[floats] = shown[floats].round(decimals) + 0.0
    return shown.to_string(float_format=lambda x: f"{x:.{decimals}f}")
