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
from replication.common.names import ALGORITHM_LABELS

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
    "MIN_POINTS",
    "illegible",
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


MIN_POINTS = 8.0
"""The smallest text a figure may print, in points, at its print size (every figure is drawn at the
width it prints at, :data:`FULL_WIDTH` or :data:`COLUMN_WIDTH`, so its points are the printed ones;
the docs show it at least as wide). Ours: journals ask for 6–8 pt; 8 reads at one column."""


def _drawn_texts(fig: plt.Figure) -> list[tuple[str, float, np.ndarray]]:
    """Every text the renderer draws when ``fig`` is drawn (tick labels outside the view are not):
    its string, its size in points and its box's four corners in pixels (rotated with it)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg, RendererAgg

    drawn: list[tuple[str, float, np.ndarray]] = []
    original = RendererAgg.draw_text

    def recording(self, gc, x, y, s, prop, angle, ismath=False, mtext=None):  # type: ignore[no-untyped-def]
        if s.strip():
            width, height, descent = self.get_text_width_height_descent(s, prop, ismath)
            corners = np.array([[0.0, -descent], [width, -descent], [width, height - descent], [0.0, height - descent]])
            theta = np.deg2rad(angle)
            rotation = np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])
            up = self.get_canvas_width_height()[1] - y if self.flipy() else y  # y from the bottom, as the angle
            drawn.append((s, float(prop.get_size_in_points()), corners @ rotation.T + [x, up]))
        return original(self, gc, x, y, s, prop, angle, ismath, mtext)

    canvas = FigureCanvasAgg(fig) if not isinstance(fig.canvas, FigureCanvasAgg) else fig.canvas
    RendererAgg.draw_text = recording  # type: ignore[method-assign]
    try:
        canvas.draw()
    finally:
        RendererAgg.draw_text = original  # type: ignore[method-assign]
    return drawn


def _overlap(a: np.ndarray, b: np.ndarray, slack: float = 1.0) -> bool:
    """Whether two convex quadrilaterals (corners in order) overlap by more than ``slack`` pixels along
    every separating direction (the separating-axis test: edges' normals of both)."""
    for quad in (a, b):
        for edge in np.diff(np.vstack([quad, quad[:1]]), axis=0):
            normal = np.array([-edge[1], edge[0]])
            length = np.hypot(*normal)
            if length == 0:
                continue
            pa, pb = a @ normal / length, b @ normal / length
            if min(pa.max(), pb.max()) - max(pa.min(), pb.min()) <= slack:
                return False
    return True


def illegible(fig: plt.Figure, min_points: float = MIN_POINTS) -> list[str]:
    """What in ``fig`` a reader cannot read at its print size, among the texts it draws: each below
    ``min_points``, and each pair whose boxes overlap (tick labels crowding each other, a label over
    its neighbour's) by more than a pixel."""
    texts = _drawn_texts(fig)
    problems = [f"{s!r} at {size:.1f} pt" for s, size, _ in texts if size < min_points - 1e-9]
    for i, (s, _, box) in enumerate(texts):
        problems += [f"{s!r} overlaps {t!r}" for t, _, other in texts[i + 1 :] if _overlap(box, other)]
    return problems


def _check_legible(fig: plt.Figure) -> None:
    problems = illegible(fig)
    if problems:
        shown = "; ".join(problems[:8]) + (f"; and {len(problems) - 8} more" if len(problems) > 8 else "")
        raise ValueError(
            f"the figure is not legible at its print size (at least {MIN_POINTS:g} pt, no overlap): {shown}"
        )


def save_figure(
    fig: plt.Figure, stem: str, directory: str | Path, formats: Iterable[str] = FORMATS, dpi: int = 200
) -> list[Path]:
    """Write ``fig`` as ``<directory>/<stem>.<format>`` for each format, atomically; returns the paths.

    No dates in the metadata and a fixed SVG hash salt: the same figure gives the same bytes. A
    figure that is not legible at its print size (:func:`illegible`) is refused: ValueError.
    """
    with plt.rc_context(_RC):
        _check_legible(fig)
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
            ax.annotate("n/a", (x, 0), xytext=(0, 2), textcoords="offset points", ha="center", rotation=90, fontsize=8)
        elif height == 0:
            ax.plot([bar.get_x(), bar.get_x() + bar.get_width()], [0, 0], color="black", linewidth=2.0)
            ax.annotate("0", (x, 0), xytext=(0, 2), textcoords="offset points", ha="center", fontsize=8)
