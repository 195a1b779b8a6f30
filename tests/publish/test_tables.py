"""The tables: exported for papers, shown in notebooks."""

from __future__ import annotations

import math
from html.parser import HTMLParser

import pandas as pd

from replication.publish.tables import CSV_FLOAT_FORMAT, export_table, rounded_table, rounded_text


def _frame() -> pd.DataFrame:
    return pd.DataFrame(
        {"algorithm": ["td3", "atrtd3", "ddpg"], "late_success": [0.66449, -0.00004, math.nan], "seeds": [20, 20, 19]}
    ).set_index("algorithm")


class _Cells(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.cells: list[str] = []
        self.tables = 0
        self._in_cell = False

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self.tables += tag == "table"
        self._in_cell = tag in ("td", "th")
        if self._in_cell:
            self.cells.append("")

    def handle_endtag(self, tag: str) -> None:
        self._in_cell = self._in_cell and tag not in ("td", "th")

    def handle_data(self, data: str) -> None:
        if self._in_cell:
            self.cells[-1] += data.strip()


def test_rounded_text_rounds_and_shows_negative_zero_as_zero() -> None:
    text = rounded_text(_frame(), 3)
    assert "0.664" in text and "0.000" in text
    assert "-0.000" not in text and "0.66449" not in text


def test_a_rounded_table_is_an_html_table_of_the_rounded_values_and_its_text_is_rounded_text() -> None:
    table = rounded_table(_frame(), 2)
    cells = _Cells()
    cells.feed(table._repr_html_())
    assert cells.tables == 1
    assert ["td3", "0.66", "20"] == cells.cells[cells.cells.index("td3") : cells.cells.index("td3") + 3]
    assert ["atrtd3", "0.00", "20"] == cells.cells[cells.cells.index("atrtd3") : cells.cells.index("atrtd3") + 3]
    assert "NaN" in cells.cells  # missing stays visibly missing, not 0
    assert repr(table) == rounded_text(_frame(), 2)


def test_export_table_writes_csv_at_nine_significant_digits_and_latex(tmp_path) -> None:
    frame = pd.DataFrame({"x": [2038.2514321, 1 / 3]}, index=pd.Index(["a", "b"], name="k"))
    csv, tex = export_table(frame, "t", tmp_path, float_format="%.1f")
    assert csv.read_text() == f"k,x\na,{CSV_FLOAT_FORMAT % 2038.2514321}\nb,{CSV_FLOAT_FORMAT % (1 / 3)}\n"
    assert "2038.25143" in csv.read_text()
    assert "2038.3" in tex.read_text() and "\\toprule" in tex.read_text()
    assert pd.read_csv(csv, index_col="k")["x"].tolist() == [2038.25143, 0.333333333]


def test_scientific_tables_keep_small_variances_visible() -> None:
    frame = pd.DataFrame({"variance": [3.2e-6, 1.25e-4]}, index=["base", "elbow"])
    assert rounded_text(frame, 2).split()[-1] == "0.00"  # what fixed decimals would show
    cells = _Cells()
    cells.feed(rounded_table(frame, 2, scientific=True)._repr_html_())
    assert ["base", "3.20e-06", "elbow", "1.25e-04"] == [c for c in cells.cells if c not in ("", "variance")]
