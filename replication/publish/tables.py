"""Tables: exported for papers (CSV for data, LaTeX for typesetting) and shown in the notebooks (an HTML
table for the reader and the docs site, its text for nbval)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from replication.common.files import atomic_write_text

__all__ = ["CSV_FLOAT_FORMAT", "RoundedTable", "export_table", "rounded_table", "rounded_text"]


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


def _rounded(frame: pd.DataFrame, decimals: int, scientific: bool) -> pd.DataFrame:
    floats = frame.select_dtypes("float").columns
    shown = frame.copy()
    if not scientific:
        shown[floats] = shown[floats].round(decimals) + 0.0  # + 0.0 turns −0 into 0
    return shown


def _float_format(decimals: int, scientific: bool) -> Callable[[float], str]:
    return (lambda x: f"{x:.{decimals}e}") if scientific else (lambda x: f"{x:.{decimals}f}")


def rounded_text(frame: pd.DataFrame, decimals: int = 3, *, scientific: bool = False) -> str:
    """``frame`` as text with its numbers rounded (``decimals`` after the point, or in scientific notation
    with ``decimals`` after the mantissa's point), −0 shown as 0: a stable notebook output for nbval to
    compare."""
    return _rounded(frame, decimals, scientific).to_string(float_format=_float_format(decimals, scientific))


@dataclass(frozen=True)
class RoundedTable:
    """A table as a notebook shows it: an HTML table (Jupyter, the docs site) and, as its text, exactly
    :func:`rounded_text` (what nbval compares, and what a terminal prints)."""

    frame: pd.DataFrame
    decimals: int = 3
    scientific: bool = False

    def _repr_html_(self) -> str:
        shown = _rounded(self.frame, self.decimals, self.scientific)
        return shown.to_html(float_format=_float_format(self.decimals, self.scientific), border=0)

    def __repr__(self) -> str:
        return rounded_text(self.frame, self.decimals, scientific=self.scientific)


def rounded_table(frame: pd.DataFrame, decimals: int = 3, *, scientific: bool = False) -> RoundedTable:
    """``frame`` with its numbers rounded as :func:`rounded_text` rounds them, for a notebook to show (its
    cell's last value, or ``display(...)``): an HTML table, not a block of text."""
    return RoundedTable(frame, decimals, scientific)
