"""The base pilot's reading (notebook 11, docs/pilot.md): its acceptance, its horizon and the spread
of its candidate endpoints, typed here and worded in ``templates/base_pilot.md.j2``."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from replication.analysis.base_pilot import (
    CANDIDATE_ENDPOINTS,
    CANDIDATES,
    LEVEL_RISE,
    MAX_COLLAPSES,
    MIN_MEDIAN_GREEDY,
    BaseVerdict,
    accepted_base,
    base_verdict,
    endpoint_spread,
    levelling_horizon,
    window_rises,
)
from replication.experiments.readings import BASES
from replication.publish.templates import render

__all__ = [
    "ENDPOINT_LABELS",
    "BaseReading",
    "base_reading",
    "base_readings",
    "base_text",
    "read_base_pilot",
    "read_readings",
]

ENDPOINT_LABELS = {
    "late_success": "late-window Case-1 share",
    "greedy_success": "late greedy-evaluation Case-1 share",
    "episodes_to_50": "episodes to a rolling 50% share",
    "log_episodes_to_50": "log of those episodes",
    "early_success": "Case-1 share over the first half",
}
"""The candidate endpoints (:func:`~replication.analysis.base_pilot.base_pilot_endpoints`) in words."""


@dataclass(frozen=True)
class BaseReading:
    """What the base pilot shows: its verdict, TD3's curve by window (``medians``), the horizon it
    gives, each candidate endpoint's mean and SD over seeds, and the paper's smaller late-stage claim
    (a relative gain, ``paper_late_claim``) as a difference in the late share on this base."""

    setting: str
    verdict: BaseVerdict
    medians: pd.Series
    horizon: int
    levelled: bool
    means: pd.Series
    spread: pd.Series
    paper_late_claim: float

    @property
    def doc(self) -> str:
        """What the base is, in words (:data:`~replication.experiments.readings.BASES`)."""
        return BASES[self.setting].doc

    @property
    def paper_late_effect(self) -> float:
        return self.paper_late_claim * float(self.means["late_success"])

    @property
    def rise_after(self) -> float:
        """How much the median rose from the horizon to the longest window measured."""
        return float(self.medians.iloc[-1] - self.medians[self.horizon])

    @property
    def rises(self) -> pd.Series:
        """Each window's median less the median 1,000 episodes before, as the horizon's rule reads it."""
        return window_rises(self.medians)


def base_reading(endpoints: pd.DataFrame, medians: pd.Series, setting: str = "td3_256") -> BaseReading:
    """The reading of one candidate base, ``setting``, from its per-seed endpoints and its window medians."""
    from replication.analysis.claims import PAPER_LATE_CLAIM, claimed

    horizon, levelled = levelling_horizon(medians)
    columns = list(CANDIDATE_ENDPOINTS)
    return BaseReading(
        setting,
        base_verdict(endpoints),
        medians,
        horizon,
        levelled,
        endpoints[columns].mean(),
        endpoint_spread(endpoints),
        claimed(PAPER_LATE_CLAIM) / 100,
    )


def base_text(readings: Sequence[BaseReading]) -> str:
    """The base pilot's readings in words and small tables (Markdown), one candidate after another in
    the order they were tried, then which base the deciding study takes, or which is tried next."""
    tried = [r.setting for r in readings]
    accepted = accepted_base({r.setting: r.verdict for r in readings})
    untried = [c for c in CANDIDATES if c not in tried]
    return render(
        "base_pilot",
        readings=readings,
        accepted=accepted,
        next=untried[0] if untried and accepted is None else None,
        docs={name: BASES[name].doc for name in CANDIDATES},
        max_collapses=MAX_COLLAPSES,
        min_greedy=MIN_MEDIAN_GREEDY,
        rise=LEVEL_RISE,
        labels=ENDPOINT_LABELS,
    )


def base_readings(endpoints: pd.DataFrame, windows: pd.DataFrame) -> list[BaseReading]:
    """Each candidate's reading, in the order tried, from notebook 11's exports: per-seed endpoints
    and window medians, each with a ``setting`` column."""
    read = set(endpoints["setting"])
    return [
        base_reading(
            endpoints[endpoints["setting"] == c].drop(columns="setting"),
            windows[windows["setting"] == c]["median_success"],
            c,
        )
        for c in CANDIDATES
        if c in read
    ]


def read_readings(path: Path) -> list[BaseReading]:
    """Each candidate's reading from notebook 11's exports: ``base_pilot_endpoints.csv`` (``path``) and
    ``base_pilot_windows.csv`` beside it."""
    endpoints = pd.read_csv(path, index_col="group")
    windows = pd.read_csv(path.with_name("base_pilot_windows.csv"), index_col="episode")
    return base_readings(endpoints, windows)


def read_base_pilot(path: Path) -> str:
    """The docs block from notebook 11's exports (:func:`read_readings`)."""
    return base_text(read_readings(path))
