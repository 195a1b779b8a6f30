"""The paper's claims, in one registry: ``data/paper/claims.csv`` (id, artefact, kind, value, the
statement quoted from the paper), checked against the paper's text (``tests/analysis/test_paper_data.py``).
Every number of the paper that the package compares with comes from here (tested: no other module
or notebook writes one)."""

from __future__ import annotations

from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["CLAIMS_CSV", "PAPER_LATE_CLAIM", "claimed", "claims_table"]

PAPER_LATE_CLAIM = "joint_stability_improvement"
"""The paper's smaller late-stage claim (Fig. 11: stability "improved by more than 15.90%"), read as a
relative gain in the late-window share over TD3's level: the smallest effect the paper's own numbers
stand for on this base. Our reading."""

CLAIMS_CSV = Path(__file__).resolve().parents[2] / "data" / "paper" / "claims.csv"


@cache
def _table() -> pd.DataFrame:
    import pandas as pd

    return pd.read_csv(CLAIMS_CSV).set_index("id")


def claims_table() -> pd.DataFrame:
    """Every claim (index id; artefact, kind, value in %, statement), a copy."""
    return _table().copy()


def claimed(claim_id: str) -> float:
    """The percentage the paper states for ``claim_id`` (e.g. ``"score_improvement"``: 49.89)."""
    table = _table()
    if claim_id not in table.index:
        raise ValueError(f"unknown claim {claim_id!r}; expected one of {list(table.index)}")
    return float(table.loc[claim_id, "value"])
