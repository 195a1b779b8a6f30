"""The confirmatory studies read from their committed tables: typed results (every number by name,
never by position) and the blocks that the README and the second study's page show, from templates
(:mod:`replication.publish.templates`: ``answer.md.j2``, ``second_reading.md.j2``), and either
study's result in its pre-registered words (:func:`confirmatory_text`, ``confirmatory_result.md.j2``).

:func:`read_studies` gathers the numbers: each study's tests table and per-seed endpoints (notebook
13's exports), both pre-registrations, the tuning database and the runs' manifests. What they mean
in words is the templates' business; which claims a test supports is decided here, by named
properties (:attr:`SecondStudy.speed_informative`, :attr:`SecondStudy.late_vouched`, …), so that a
sentence never claims more than its test."""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING

import pandas as pd

from replication.analysis.claims import PAPER_LATE_CLAIM
from replication.analysis.confirmatory import endpoint_label
from replication.analysis.stats import mcnemar_exact
from replication.experiments.preregistration import Preregistration
from replication.publish.rows import ATRTD3, NOUNS, TD3, Test
from replication.publish.study_words import CONSTANTS_SAID
from replication.publish.templates import render

if TYPE_CHECKING:
    from replication.publish.base_pilot import BaseReading

__all__ = [
    "ATRTD3",
    "CONTROL_WORDS",
    "TD3",
    "ControlReading",
    "FirstStudy",
    "SecondStudy",
    "Test",
    "TuningReading",
    "claim_headline",
    "confirmatory_text",
    "read_studies",
    "second_reading",
    "second_study_of",
    "two_studies_answer",
]


def _tests(table: pd.DataFrame) -> dict[tuple[str, str, str, str], Test]:
    return {(t.family, t.endpoint, t.x, t.y): t for t in (Test.of(r) for _, r in table.iterrows())}


def _one(tests: dict[tuple[str, str, str, str], Test], family: str, endpoint: str, x: str = ATRTD3) -> Test:
    key = (family, endpoint, x, TD3)
    if key not in tests:
        raise ValueError(f"the tests table has no {family} test of {endpoint} ({x} − {TD3}); it has {sorted(tests)}")
    return tests[key]


@dataclass(frozen=True)
class ControlReading:
    """A control arm's tests on the primaries, and on which of them it was detected."""

    name: str
    what: str
    positive: bool
    tests: tuple[Test, ...]
    detected: tuple[bool, ...]
    """Per test: detected (a positive control's planted direction, or a negative control's false alarm)."""

    @property
    def passed(self) -> bool:
        """A positive control passes when detected on every primary, a negative one when on none."""
        return all(self.detected) if self.positive else not any(self.detected)

    @property
    def missed(self) -> tuple[str, ...]:
        """The primaries a positive control went undetected on."""
        return tuple(t.noun for t, d in zip(self.tests, self.detected, strict=True) if not d)

    @property
    def found(self) -> tuple[str, ...]:
        return tuple(t.noun for t, d in zip(self.tests, self.detected, strict=True) if d)


@dataclass(frozen=True)
class FirstStudy:
    """The first confirmatory study, as committed: its ATRTD3 − TD3 tests, its stated power and its
    erratum's, and the collapses of its two arms."""

    seeds: int
    constants: str
    primary: Test
    rows: tuple[Test, ...]
    planned_power: float
    power_recomputed: float | None
    """The plan's power with more simulations, and on the study's own per-seed spread (its erratum)."""
    power_own: float | None
    td3_collapses: int
    atrtd3_collapses: int


@dataclass(frozen=True)
class TuningReading:
    """The second tuning round against the second study: each search's best 4-seed value and the same
    endpoint's mean on the study's 42 seeds (the shrinkage of a winner picked on few seeds), and when
    ATRTD3's search ran against the plan's commit."""

    td3_best: float
    atrtd3_best: float
    td3_study: float
    atrtd3_study: float
    trials: int
    trials_after_plan: int
    search_end: str
    plan_registered: str
    first_run: str


@dataclass(frozen=True)
class SecondStudy:
    """The second confirmatory study's numbers, by name, and what they license."""

    seeds: int
    constants: str
    speed: Test
    late: Test
    greedy: Test
    collapse: Test
    controls: tuple[ControlReading, ...]
    power: tuple[tuple[str, float], ...]
    """The plan's power at its seeds, per primary (noun, power)."""
    td3_time_mean: float
    td3_time_median: float
    fastest: int
    """The fewest episodes in which a run can reach a rolling share (the window's length)."""
    slower: int
    """Seeds on which ATRTD3 took more episodes than TD3 to the rolling 50% share."""
    td3_late_mean: float
    paper_late_claim: float
    """The paper's smaller late-stage claim, as a fraction (0.159)."""
    td3_collapses: int
    atrtd3_collapses: int
    collapse_only: tuple[int, int]
    """Seeds where only ATRTD3 collapsed, and where only TD3 did."""
    collapse_sign_p: float
    """The exact two-sided binomial sign test of those discordant seeds."""
    tuning: TuningReading | None
    """None where the tuning database or the repository's history is not at hand."""
    first: FirstStudy

    @property
    def speed_informative(self) -> bool:
        """Whether the speed margin could be crossed: it is below TD3's own mean time to the share. When
        not, a speed-up as large as the margin was impossible by construction, and its equivalence
        verdict says nothing about speed."""
        return self.speed.margin < self.td3_time_mean

    @property
    def late_vouched(self) -> bool:
        """Whether the positive control was detected on the late share, vouching for its test's sensitivity."""
        positive = next(c for c in self.controls if c.positive)
        return "the late share" not in positive.missed

    @property
    def paper_late_effect(self) -> float:
        """The paper's late-stage claim on this base: that relative gain over TD3's mean late share."""
        return self.paper_late_claim * self.td3_late_mean

    @property
    def paper_effect_excluded(self) -> bool:
        return self.late.high < self.paper_late_effect

    @property
    def decided(self) -> tuple[str, ...]:
        """The primaries whose pre-registered test found a difference (better or worse), by noun."""
        return tuple(t.noun for t in (self.speed, self.late) if t.word in ("better", "worse"))

    @property
    def undecided(self) -> tuple[str, ...]:
        return tuple(t.noun for t in (self.speed, self.late) if t.word not in ("better", "worse"))

    @property
    def headline(self) -> str:
        return claim_headline(
            {t.endpoint: t.word for t in (self.speed, self.late)},
            {self.speed.endpoint: self.speed_informative, self.late.endpoint: self.late_vouched},
        )


def claim_headline(verdicts: dict[str, str], informative: dict[str, bool] | None = None) -> str:
    """The answer's first sentence from the primaries' verdicts (endpoint → better, worse, equivalent,
    inconclusive), said of the paper's claim that ATRTD3 improves on TD3: beaten on every primary, on
    some only (and worse on others), worse on some, equivalent on all, or not shown better. An
    equivalence counts only where ``informative`` says its test could have seen the margin."""
    unknown = [e for e in verdicts if e not in NOUNS]
    if unknown:
        raise ValueError(f"no plain words for the primary endpoint {unknown[0]!r}; expected one of {list(NOUNS)}")
    informative = informative or {}
    better = [NOUNS[e] for e, v in verdicts.items() if v == "better"]
    worse = [NOUNS[e] for e, v in verdicts.items() if v == "worse"]
    equivalent = all(v == "equivalent" and informative.get(e, True) for e, v in verdicts.items())
    return render(
        "headline", all_better=len(better) == len(verdicts), better=better, worse=worse, equivalent=equivalent
    ).rstrip("\n")


def _controls(plan: Preregistration, tests: pd.DataFrame) -> tuple[ControlReading, ...]:
    from replication.analysis.confirmatory import control_detections

    detections, typed = control_detections(plan, tests), _tests(tests)
    readings = []
    for name, control in plan.controls.items():
        rows = tuple(_one(typed, name, e.name, f"{name}/{control.algorithm}") for e in plan.endpoints)
        what = re.sub(r"\s*\([^)]*\)$", "", control.why)  # its description, without the reason in brackets
        detected = tuple(detections[name][t.endpoint] for t in rows)
        readings.append(ControlReading(name, what, bool(control.expected_sign), rows, detected))
    return tuple(readings)


def _arm(values: pd.DataFrame, side: str) -> pd.DataFrame:
    arm, algorithm = side.split("/")
    return values.xs((arm, algorithm), level=("arm", "algorithm"))


def _erratum_power(erratum: pd.DataFrame | None, basis: str) -> float | None:
    if erratum is None:
        return None
    rows = erratum[erratum["basis"] == basis]
    return float(rows["power"].iloc[0]) if len(rows) else None


def _first_study(
    plan: Preregistration, tests: pd.DataFrame, values: pd.DataFrame, erratum: pd.DataFrame | None
) -> FirstStudy:
    typed = _tests(tests)
    rows = tuple(t for t in typed.values() if (t.x, t.y) == (ATRTD3, TD3))
    return FirstStudy(
        len(plan.seeds),
        CONSTANTS_SAID[plan.constants],
        _one(typed, "primary", plan.endpoints[0].name),
        rows,
        float(plan.power["table"][len(plan.seeds)]),
        _erratum_power(erratum, "its basis"),
        _erratum_power(erratum, "the study's own per-seed differences"),
        int(_arm(values, TD3)["collapsed"].sum()),
        int(_arm(values, ATRTD3)["collapsed"].sum()),
    )


def _utc(moment: datetime) -> str:
    """A moment as the pages say it: "01:55 UTC on 2026-12-21" (Optuna stores naive UTC here)."""
    moment = moment if moment.tzinfo else moment.replace(tzinfo=UTC)
    return moment.astimezone(UTC).strftime("%H:%M UTC on %Y-%m-%d")


def _tuning(data: Path, atrtd3_late: float, td3_late: float) -> TuningReading | None:
    """The second tuning round beside the study, from the database and git; None where either is
    missing (a copy of the tables without the repository)."""
    from replication.analysis.confirmatory import first_committed
    from replication.experiments.tuning import SECOND, TUNING_SETTING, open_study

    storage = data / "tuning" / "tuning.sqlite3"
    registered = first_committed(data / "confirmatory_second" / "preregistration.yaml")
    if not storage.is_file() or registered is None:
        return None
    best, spans = {}, []
    for algorithm in ("td3", "atrtd3"):
        done = [t for t in open_study(storage, algorithm, TUNING_SETTING, SECOND).trials if t.state.name == "COMPLETE"]
        best[algorithm] = max(float(t.value or 0.0) for t in done)
        if algorithm == "atrtd3":  # a complete trial has both times
            spans = [(t.datetime_start.replace(tzinfo=UTC), t.datetime_complete) for t in done if t.datetime_start]
    at = datetime.fromisoformat(registered)
    manifests = sorted((data / "confirmatory_second").glob("*/study/group*/*.manifest.json"))
    first_run = min(datetime.fromisoformat(json.loads(m.read_text())["started"]) for m in manifests)
    return TuningReading(
        best["td3"],
        best["atrtd3"],
        td3_late,
        atrtd3_late,
        len(spans),
        sum(start > at for start, _ in spans),
        _utc(max(end for _, end in spans if end is not None)),
        _utc(at),
        _utc(first_run),
    )


def second_study_of(
    plan: Preregistration, tests: pd.DataFrame, values: pd.DataFrame, tuning: TuningReading | None, first: FirstStudy
) -> SecondStudy:
    """The second study's reading from its tests table, its per-seed endpoints ``values`` (index arm,
    algorithm, group) and the readings of its tuning and of the first study."""
    from replication.analysis.claims import claimed
    from replication.analysis.evidence import ROLLING_WINDOW

    typed = _tests(tests)
    atrtd3, td3 = _arm(values, ATRTD3), _arm(values, TD3)
    speed, late = (_one(typed, "primary", e.name) for e in plan.endpoints)
    times = td3["restricted_episodes_to_50"]
    collapsed = atrtd3["collapsed"] - td3["collapsed"]
    only = (int((collapsed > 0).sum()), int((collapsed < 0).sum()))
    power_row = plan.power["table"][len(plan.seeds)]
    return SecondStudy(
        len(plan.seeds),
        CONSTANTS_SAID[plan.constants],
        speed,
        late,
        _one(typed, "secondary", "greedy_success"),
        _one(typed, "secondary", "collapsed"),
        _controls(plan, tests),
        tuple((NOUNS[e.name], float(power_row[e.name])) for e in plan.endpoints),
        float(times.mean()),
        float(times.median()),
        ROLLING_WINDOW,
        int((atrtd3["restricted_episodes_to_50"] > times).sum()),
        float(td3["late_success"].mean()),
        claimed(PAPER_LATE_CLAIM) / 100,
        int(td3["collapsed"].sum()),
        int(atrtd3["collapsed"].sum()),
        only,
        mcnemar_exact(*only),
        tuning,
        first,
    )


def read_studies(data: Path, tables: Path | None = None) -> SecondStudy:
    """Both confirmatory studies from the committed files under ``data`` (the repository's ``data/``):
    their plans, their tests tables and per-seed endpoints (in ``tables``, default ``data/tables``:
    notebook 13's exports), the first's power erratum, the tuning database and the second study's
    run manifests."""
    from replication.experiments.preregistration import load_preregistration

    data = Path(data)
    tables = Path(tables) if tables is not None else data / "tables"
    second = load_preregistration(data / "confirmatory_second" / "preregistration.yaml")
    first = load_preregistration(data / "confirmatory" / "preregistration.yaml")
    index = ["arm", "algorithm", "group"]
    values = pd.read_csv(tables / "confirmatory_second_endpoints.csv", index_col=index)
    erratum_path = tables / "confirmatory_power_erratum.csv"
    erratum = pd.read_csv(erratum_path) if erratum_path.exists() else None
    first_study = _first_study(
        first,
        pd.read_csv(tables / "confirmatory_tests.csv"),
        pd.read_csv(tables / "confirmatory_endpoints.csv", index_col=index),
        erratum,
    )
    tuning = _tuning(
        data, float(_arm(values, ATRTD3)["late_success"].mean()), float(_arm(values, TD3)["late_success"].mean())
    )
    return second_study_of(second, pd.read_csv(tables / "confirmatory_second_tests.csv"), values, tuning, first_study)


def two_studies_answer(study: SecondStudy, deciding: BaseReading | None = None, going: str = "") -> str:
    """The answer from both confirmatory studies, for any reader (``answer.md.j2``): the headline, three
    plain sentences without p-values, the table of ATRTD3 − TD3 in both studies with its pre-registered
    verdicts (marked where a verdict says less than it seems), the controls and the first study; once
    the base pilot has accepted a base (``deciding``), that the study on it decides; and, while that
    study goes on past a look read, ``going``: what its rule has decided so far
    (:func:`~replication.publish.third_study.going_sentence`)."""
    return render("answer", s=study, first=study.first, deciding=deciding, going=going)


def second_reading(study: SecondStudy) -> str:
    """What the second study shows and what it could not see (``second_reading.md.j2``): each claim
    no stronger than its test, and the errata."""
    return render("second_reading", s=study, first=study.first, tuning=study.tuning)


CONTROL_WORDS = {
    "positive_control": (
        "detected, as it must be",
        "NOT detected on every endpoint it is judged on, though planted to be: where its verdict is not the "
        "planted direction, no planted effect vouches for the test's sensitivity",
    ),
    "negative_control": ("not detected, as it must not be", "detected: a false alarm"),
}
"""What a control's outcome means, passed or not (``confirmatory_result.md.j2``)."""


def confirmatory_text(
    planned: int,
    complete: int,
    tests: pd.DataFrame | None,
    controls: dict[str, bool],
    deviations: tuple[str, ...],
    study: str = "The confirmatory study",
    command: str = "replicate confirm",
    waiting: str = "",
) -> str:
    """The confirmatory study's answer in the pre-registered words
    (:func:`~replication.analysis.confirmatory.confirmatory_tests`, ``confirmatory_result.md.j2``): the
    primary verdict with its interval and p-values, the secondary ones, whether the controls did what
    they are for, and every deviation; or, until every run is in, how many are (and what the study
    waits for, if it cannot begin), and that nothing is read before (no interim look)."""
    context: dict[str, object] = dict(study=study, command=command, planned=planned, complete=complete)
    if tests is None or complete < planned:
        return render("confirmatory_result", waiting=waiting, **context).rstrip("\n")
    typed = [Test.of(r) for _, r in tests.iterrows()]
    shifts: list[tuple[str, float]] = []
    if tests["streams_agreeing"].notna().any():
        by_endpoint = tests.groupby("endpoint", sort=False)["interval_end_shift"].max()
        shifts = [(endpoint_label(str(e)), float(shift)) for e, shift in by_endpoint.items()]
    return render(
        "confirmatory_result",
        waiting=None,
        tests=typed,
        controls=controls,
        control_words=CONTROL_WORDS,
        shifts=shifts,
        unstable=[t for t in typed if t.streams_agreeing < 1],
        deviations=deviations,
        **context,
    ).rstrip("\n")
