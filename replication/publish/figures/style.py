"""The figures' style and export: print sizes, fonts, dateless PDF/SVG/PNG, the algorithms' colours."""

from __future__ import annotations

import io
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import matplotlib

matplotlib.use("Agg")  # files only; the notebooks display the returned figures themselves
import matplotlib.pyplot as plt
import numpy as np
import seaborn as sns
from matplotlib.patches import Rectangle

from replication.common.files import atomic_write_bytes
from replication.experiments.design import ALGORITHM_LABELS

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.typing import RcKeyType

__all__ = [
    "ALGORITHM_COLORS",
    "ALGORITHM_LABELS",
    "CASE_COLORS",
    "CASE_NAMES",
    "COLUMN_WIDTH",
    "FORMATS",
    "FULL_WIDTH",
    "mark_zero_and_missing",
    "paper_style",
    "save_figure",
    "show",
]

FORMATS = ("pdf", "svg", "png")

_RC: dict[RcKeyType, Any] = {
    "pdf.fonttype": 42,  # TrueType fonts in PDF, as journals ask
    "ps.fonttype": 42,
    "svg.hashsalt": "atrtd3-replication",  # fixed ids in SVG: identical files from identical data
    "savefig.bbox": "tight",
    "figure.dpi": 100,
}
FULL_WIDTH = 7.0
"""Inches: a figure across both columns of a paper page (every figure is drawn at its print size, so
that its fonts print at the sizes set here)."""
COLUMN_WIDTH = 3.5
"""Inches: a figure in one column."""
_METADATA = {"pdf": {"CreationDate": None, "ModDate": None}, "svg": {"Date": None}, "png": {}}
CASE_COLORS = {1: "#2a9d3f", 2: "#d62728", 3: "#1f77b4"}
CASE_NAMES = {1: "Case 1: reached and stopped", 2: "Case 2: still moving", 3: "Case 3: stopped short"}


def paper_style() -> None:
    """Seaborn's paper context with the export settings above."""
    sns.set_theme(context="paper", style="whitegrid", rc=_RC)


def save_figure(
    fig: plt.Figure, stem: str, directory: str | Path, formats: Iterable[str] = FORMATS, dpi: int = 200
) -> list[Path]:
    """Write ``fig`` as ``<directory>/<stem>.<format>`` for each format, atomically; returns the paths.

    No dates in the metadata and a fixed SVG hash salt: the same figure gives the same bytes.
    """
    paths = []
    for fmt in formats:
        if fmt not in FORMATS:
            raise ValueError(f"unknown figure format {fmt!r}; expected some of {list(FORMATS)}")
        buffer = io.BytesIO()
        with plt.rc_context(_RC):
            fig.savefig(buffer, format=fmt, dpi=dpi, metadata=_METADATA[fmt])
        paths.append(atomic_write_bytes(Path(directory) / f"{stem}.{fmt}", buffer.getvalue()))
    return paths


def show(fig: plt.Figure, dpi: int = 100) -> None:
    """Show ``fig`` in the notebook as a PNG image, stored in the executed notebook (the same bytes on
    every run: no metadata), then close it. The Agg backend alone would store nothing."""
    from IPython.display import Image, display

    buffer = io.BytesIO()
    with plt.rc_context(_RC):
        fig.savefig(buffer, format="png", dpi=dpi, metadata=_METADATA["png"])
    display(Image(data=buffer.getvalue()))
    plt.close(fig)


ALGORITHM_COLORS = {"atrtd3": "#d62728", "rtd3": "#1f77b4", "td3": "#2ca02c", "ddpg": "#ff7f0e"}
"""One colour per algorithm in every figure; ATRTD3 red, as in the paper."""


def mark_zero_and_missing(ax: Axes) -> None:
    """A bar of exactly 0 is drawn as a short black mark labelled "0", a missing one (NaN) as "n/a":
    neither looks like the other, nor like a bar too small to see."""
    for bar in ax.patches:
        if not isinstance(bar, Rectangle):
            continue
        height, x = bar.get_height(), bar.get_x() + bar.get_width() / 2
        if np.isnan(height):
            ax.annotate("n/a", (x, 0), xytext=(0, 2), textcoords="offset points", ha="center", fontsize=5)
        elif height == 0:
            ax.plot([bar.get_x(), bar.get_x() + bar.get_width()], [0, 0], color="black", linewidth=2.0)
            ax.annotate("0", (x, 0), xytext=(0, 2), textcoords="offset points", ha="center", fontsize=5)
