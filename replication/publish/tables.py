"""Export of tables for papers: CSV for data, LaTeX (booktabs) for typesetting."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from replication.common.files import atomic_write_text

__all__ = ["CSV_FLOAT_FORMAT", "export_table", "rounded_text"]


CSV_FLOAT_FORMAT = "%.9g"
"""The CSV tables' precision: enough that whatever reads them (the README's blocks) rounds the value
itself, not a rounded one (2038.2514 exported as 2038.25 would read back as 2038.2)."""


def export_table(frame: pd.DataFrame, stem: str, directory: str | Path, float_format: str = "%.6g") -> list[Path]:
    """Write ``frame`` as ``<directory>/<stem>.csv`` (data: :data:`CSV_FLOAT_FORMAT`) and ``.tex`` (for a
    paper: ``float_format``); returns the two paths."""
    directory = Path(directory)
    csv = frame.to_csv(float_format=CSV_FLOAT_FORMAT, lineterminator="\n")
    tex = frame.to_latex(float_format=lambda x: float_format % x, escape=True)
    return [atomic_write_text(directory / f"{stem}.csv", csv), atomic_write_text(directory / f"{stem}.tex", tex)]


def rounded_text(frame: pd.DataFrame, decimals: int = 3) -> str:
    """``frame`` as text with its numbers rounded, −0 shown as 0: a stable notebook output for nbval to compare."""
    floats = frame.select_dtypes("float").columns
    shown = frame.copy()
    shown[floats] = shown[floats].round(decimals) + 0.0
    return shown.to_string(float_format=lambda x: f"{x:.{decimals}f}")
