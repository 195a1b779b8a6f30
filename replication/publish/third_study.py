"""The deciding (third) study read from its committed plan and its per-seed endpoints (notebook 13's
export): a typed result (:class:`ThirdStudy`) and its block on the deciding study's page, from the
template ``third_result.md.j2``.

The words are written before the study's runs (issue 42): each decision the plan's rule can reach
(:data:`~replication.analysis.sequential.DECISIONS`) has its sentence, the positive control's
detection qualifies them, and a study still under way says which look it waits for. Nothing here
decides: :func:`~replication.analysis.deciding.sequential_reading` does."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

import pandas as pd

from replication.analysis.claims import PAPER_LATE_CLAIM, claimed
from replication.analysis.confirmatory import endpoint_label, paired_interval
from replication.analysis.deciding import (
    ClaimReading,
    SequentialReading,
    complete_looks,
    fig9_readings,
    gain_reachable,
    look_pairs,
    look_table,
    secondary_tests,
    sequential_reading,
)
from replication.experiments.preregistration import Preregistration, confirmatory_specs, load_preregistration
from replication.publish.base_pilot import BaseReading
from replication.publish.rows import NOUNS
from replication.publish.second_study import SecondStudy, claim_headline
from replication.publish.study_words import CONSTANTS_SAID
from replication.publish.templates import render

__all__ = [
    "DECISION_WORDS",
    "THIRD_PLAN",
    "Estimate",
    "Secondary",
    "ThirdStudy",
    "going_sentence",
    "read_third_study",
    "third_text",
    "three_studies_answer",
]

THIRD_PLAN = Path("confirmatory_third") / "preregistration.yaml"
"""Where the deciding study's plan lies, under ``data/``."""


@dataclass(frozen=True)
class Estimate:
    """One primary's paired mean difference x − y over the seeds read, with its 95% BCa interval
    (descriptive: an interval after a sequential stop is not adjusted for it), and its margin."""

    endpoint: str
    label: str
    mean: float
    low: float
    high: float
    margin: float


@dataclass(frozen=True)
class Secondary(Estimate):
    """One secondary of ATRTD3 − TD3 at the stopping look (:func:`~replication.analysis.deciding.secondary_tests`):
    its estimate, its Benjamini–Hochberg-adjusted p, its verdict and, for the collapse rate, the seeds
    where only ATRTD3 and only TD3 collapsed."""

    p_adjusted: float
    verdict: str
    discordant: tuple[int, int] | None = None


@dataclass(frozen=True)
class ThirdStudy:
    """The deciding study as far as it has gone: its plan, the runs of the look it waits for (complete
    of planned), and, once a look is complete, the sequential reading with the estimates of the
    comparison and of the positive control at the seeds read, and each look's tests."""

    plan: Preregistration
    plan_path: str
    """The plan's path, which ``replicate confirm --preregistration`` trains."""
    complete: int
    planned: int
    waiting_look: int | None
    reading: SequentialReading | None
    comparison: tuple[Estimate, ...] = ()
    control: tuple[Estimate, ...] = ()
    secondaries: tuple[Secondary, ...] = ()
    """Read once the study has stopped, on the stopping look's seeds."""
    claims: tuple[ClaimReading, ...] = ()
    """The paper's Fig. 9 claims, read with the secondaries."""
    td3_late_mean: float | None = None
    """TD3's mean late share over the seeds read (None before a look is read)."""
    looks_tests: pd.DataFrame | None = field(default=None, compare=False)
    """Each complete look's tests, p-values against the look's threshold and the standing decisions
    (:func:`~replication.analysis.deciding.look_table`; None before a look is read)."""

    @property
    def seeds_read(self) -> int:
        """Seeds per arm of the estimates: the stopping look's (a look trained past the stop changes
        nothing), else the last complete look's; 0 before a look is read."""
        if self.reading is None or self.plan.looks is None:
            return 0
        return self.plan.looks.seeds[(self.reading.stopped_at or self.reading.looks_read) - 1]

    @property
    def late_gain_reachable(self) -> bool:
        """Whether a mean late-share gain of the margin could happen at all: TD3's mean late share over
        the seeds read plus the margin stays below 1, the share's ceiling. Where not, an equivalence on
        the late share says in effect only that ATRTD3 is not worse by more than the margin: its upper
        side is bound mostly by the ceiling (a seed whose TD3 run is low may still gain more than the
        margin, but the mean cannot), as the second study's speed margin was by TD3's own time. A sharp
        cut of ours: near it, the upper side is already largely the ceiling's."""
        late = next(e for e in self.plan.endpoints if e.name == "late_success")
        return self.td3_late_mean is None or gain_reachable(self.td3_late_mean, late.margin)

    @property
    def control_detected(self) -> bool:
        """The positive control was detected on the late share (the endpoint its handicap was
        calibrated on): TD3 decided superior to its handicapped self there (once decided otherwise, it
        can no longer be: a decision stays)."""
        return self.reading is not None and self.reading.control.get("late_success") == "superior"


def _estimates(plan: Preregistration, values: pd.DataFrame, x: tuple, y: tuple, seeds: int) -> tuple[Estimate, ...]:
    rows = []
    for endpoint in plan.endpoints:
        a, b = look_pairs(plan, values[endpoint.name], x, y, seeds)
        mean, low, high = paired_interval(a, b, n_resamples=plan.resamples)
        rows.append(Estimate(endpoint.name, endpoint_label(endpoint.name), mean, low, high, endpoint.margin))
    return tuple(rows)


def _secondaries(plan: Preregistration, values: pd.DataFrame, seeds: int) -> tuple[Secondary, ...]:
    table = secondary_tests(plan, values, seeds)
    return tuple(
        Secondary(
            str(name),
            str(row["label"]),
            float(row["mean_difference"]),
            float(row["low"]),
            float(row["high"]),
            float(row["margin"]),
            float(row["p_adjusted"]),
            str(row["verdict"]),
            (int(row["only_atrtd3"]), int(row["only_td3"])) if name == "collapsed" else None,
        )
        for name, row in table.iterrows()
    )


def _look_runs(plan: Preregistration, look: int, runs_dir: Path) -> tuple[int, int]:
    """(complete, planned) runs of every arm up to ``look``, from their manifests."""
    specs = confirmatory_specs(replace(plan, runs_dir=runs_dir), look=look)
    return sum(s.recorded_complete for s in specs), len(specs)


def read_third_study(data: Path, endpoints: Path) -> ThirdStudy | None:
    """The deciding study from its plan under ``data`` (:data:`THIRD_PLAN`) and its exported per-seed
    endpoints ``endpoints`` (index arm, algorithm, group); None while there is no plan."""
    path = Path(data) / THIRD_PLAN
    if not path.exists():
        return None
    plan = load_preregistration(path)
    if plan.looks is None:
        raise ValueError(f"{path}: the deciding study's plan must have looks; this one reads its seeds once")
    if plan.primary != ("atrtd3", "td3") or [e.name for e in plan.endpoints] != ["late_success", "early_success"]:
        raise ValueError(
            f"{path}: the deciding study's words read ATRTD3 − TD3 on the late and the first half's shares, "
            f"got {list(plan.primary)} on {[e.name for e in plan.endpoints]}"
        )
    plan_path = (Path("data") / THIRD_PLAN).as_posix()
    values = (
        pd.read_csv(endpoints).set_index(["arm", "algorithm", "group"]).sort_index() if endpoints.exists() else None
    )
    read = values is not None and complete_looks(plan, values) > 0
    reading = sequential_reading(plan, values) if values is not None and read else None
    waiting = None if reading is not None and reading.stopped else (reading.looks_read + 1 if reading else 1)
    complete, planned = _look_runs(plan, waiting or len(plan.looks.seeds), path.parent)
    study = ThirdStudy(plan, plan_path, complete, planned, waiting, reading)
    if reading is None or values is None:
        return study
    x, y = plan.primary
    handicapped = plan.controls["positive_control"].algorithm
    seeds = study.seeds_read
    _, td3_late = look_pairs(plan, values["late_success"], ("comparison", x), ("comparison", y), seeds)
    study = replace(
        study,
        comparison=_estimates(plan, values, ("comparison", x), ("comparison", y), seeds),
        control=_estimates(plan, values, ("comparison", handicapped), ("positive_control", handicapped), seeds),
        td3_late_mean=float(td3_late.mean()),
        looks_tests=look_table(plan, values),
    )
    if not reading.stopped:
        return study
    return replace(
        study, secondaries=_secondaries(plan, values, seeds), claims=tuple(fig9_readings(plan, values, seeds))
    )


def third_text(study: ThirdStudy | None) -> str:
    """The deciding study's block (``third_result.md.j2``): that it has no plan yet; the runs of the
    look it waits for; or, look by look, what the plan's rule decided, with the estimates and the
    positive control."""
    if study is None:
        return render("third_result", study=None).rstrip("\n")
    return render(
        "third_result",
        study=study,
        plan=study.plan,
        reading=study.reading,
        constants=CONSTANTS_SAID[study.plan.constants],
        looks=study.plan.looks.seeds if study.plan.looks else (),
        labels={e.name: endpoint_label(e.name) for e in study.plan.endpoints},
    ).rstrip("\n")


def going_sentence(study: ThirdStudy) -> str:
    """The deciding study in one sentence while it goes on (``third_going.md.j2``), for the README's
    answer (:func:`~replication.publish.second_study.two_studies_answer`): the looks read and what its
    rule decided on each primary so far, with the estimates at the seeds read. ValueError before a
    look is read or once it stopped (then :func:`three_studies_answer` answers)."""
    if study.reading is None or study.reading.stopped:
        raise ValueError("the deciding study must have a look read and go on: once stopped, it answers")
    return render("third_going", study=study, nouns=NOUNS).rstrip("\n")


DECISION_WORDS = {"superior": "better", "inferior": "worse", "equivalent": "equivalent", "open": "inconclusive"}
"""A sequential decision (:data:`~replication.analysis.sequential.DECISIONS`) as the answer's verdict word."""


def three_studies_answer(study: ThirdStudy, earlier: SecondStudy, base: BaseReading) -> str:
    """The answer once the deciding study has stopped (``answer_three.md.j2``): the headline from its two
    primaries' decisions, an equivalence counting only where the positive control was detected on
    that primary, and on the late share only where a mean gain of its margin was within reach
    (:attr:`ThirdStudy.late_gain_reachable`); three plain sentences without p-values; the table of
    ATRTD3 − TD3 in all three studies with each pre-registered verdict; and what the two earlier
    studies (``earlier``, the second with its first) were beside this one, on the base the base pilot
    accepted (``base``). ValueError before it stopped."""
    reading = study.reading
    if reading is None or not reading.stopped:
        raise ValueError("the deciding study has not stopped yet: the answer waits for its stopping look")
    words = {e.endpoint: DECISION_WORDS[reading.decisions[e.endpoint]] for e in study.comparison}
    found = {e: reading.control[e] == "superior" for e in words}
    capped = words["late_success"] == "equivalent" and not study.late_gain_reachable
    headline = claim_headline(words, {e: found[e] and not (capped and e == "late_success") for e in words})
    return render(
        "answer_three",
        late_claim=claimed(PAPER_LATE_CLAIM),
        t=study,
        s=earlier,
        first=earlier.first,
        base=base,
        headline=headline,
        words=words,
        nouns={e: NOUNS[e] for e in words},
        capped=capped,
        found=[NOUNS[e] for e in words if found[e]],
        missed=[NOUNS[e] for e in words if not found[e]],
    )
