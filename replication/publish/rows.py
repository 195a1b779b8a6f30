"""Typed rows of the exported tables: a confirmatory test (notebook 13's ``*_tests.csv``) by name,
never by position, and the words for its sides, which every block of a study reads."""

from __future__ import annotations

import math
from dataclasses import dataclass

import pandas as pd

from replication.analysis.confirmatory import endpoint_label
from replication.common.names import ALGORITHM_LABELS
from replication.publish.templates import endpoint_value

__all__ = ["ATRTD3", "NOUNS", "TD3", "Test", "side_label"]

ATRTD3, TD3 = "comparison/atrtd3", "comparison/td3"
"""The two sides of the comparison in a tests table."""

NOUNS = {"restricted_episodes_to_50": "speed", "late_success": "the late share", "early_success": "speed"}
"""The primaries' short names in the answer."""


def side_label(side: str) -> str:
    """One side of a confirmatory test in words: "comparison/atrtd3" → "ATRTD3";
    "positive_control/td3" → "positive control (TD3)"."""
    arm, algorithm = side.split("/")
    label = ALGORITHM_LABELS.get(algorithm, algorithm)
    return label if arm == "comparison" else f"{arm.replace('_', ' ')} ({label})"


@dataclass(frozen=True)
class Test:
    """One pre-registered test, a row of a tests table (notebook 13's export), by name."""

    family: str
    endpoint: str
    x: str
    y: str
    seeds: int
    mean: float
    """The mean per-seed difference x − y, with its 95% BCa interval ``low`` … ``high``."""
    low: float
    high: float
    p: float
    """The two-sided signed-rank p, raw; ``p_adjusted`` after the family's correction."""
    p_adjusted: float
    p_superiority: float
    """The one-sided superiority p after Holm (NaN where the plan has none); raw: ``p_superiority_raw``."""
    tost_p: float
    margin: float
    iqm_x: float
    iqm_y: float
    verdict: str
    p_superiority_raw: float = math.nan
    p_x_better: float = math.nan
    """The probability of improvement: P(x's seed beats y's)."""
    streams_agreeing: float = math.nan
    """The share of other bootstrap streams whose interval holds or excludes zero as this one (NaN: not run)."""
    interval_end_shift: float = math.nan
    """The most an interval's end moves over the other streams."""

    @classmethod
    def of(cls, row: pd.Series) -> Test:
        return cls(
            str(row["family"]),
            str(row["endpoint"]),
            str(row["x"]),
            str(row["y"]),
            int(row["seeds"]),
            float(row["mean_difference"]),
            float(row["low"]),
            float(row["high"]),
            float(row["p"]),
            float(row["p_adjusted"]),
            float(row.get("p_superiority_adjusted", math.nan)),
            float(row["tost_p"]),
            float(row["margin"]),
            float(row["iqm_x"]),
            float(row["iqm_y"]),
            str(row["verdict"]),
            float(row.get("p_superiority", math.nan)),
            float(row.get("p_x_better", math.nan)),
            float(row.get("streams_agreeing", math.nan)),
            float(row.get("interval_end_shift", math.nan)),
        )

    @property
    def word(self) -> str:
        """The verdict's first word: better, worse, equivalent or inconclusive."""
        return self.verdict.split(" ")[0]

    @property
    def label(self) -> str:
        return endpoint_label(self.endpoint)

    @property
    def sides(self) -> str:
        """x − y in words: "ATRTD3 − TD3", "positive control (TD3) − TD3"."""
        return f"{side_label(self.x)} − {side_label(self.y)}"

    @property
    def versus(self) -> str:
        """The side it is compared with, in words: "TD3", "RTD3"."""
        return side_label(self.y)

    @property
    def title(self) -> str:
        """The test's row label: "primary: ATRTD3 − TD3"; a control's sides name it already
        ("positive control (TD3) − TD3")."""
        return self.sides if self.family.endswith("control") else f"{self.family.replace('_', ' ')}: {self.sides}"

    @property
    def holds_zero(self) -> bool:
        return self.low <= 0 <= self.high

    @property
    def noun(self) -> str:
        return NOUNS.get(self.endpoint, self.label)

    @property
    def shown(self) -> str:
        """The mean difference and its interval in the endpoint's unit: "-447 [-1095, -9]"."""
        mean, low, high = (endpoint_value(v, self.endpoint, "+") for v in (self.mean, self.low, self.high))
        return f"{mean} [{low}, {high}]"
