"""The second confirmatory study in words, computed from its tests table
(:func:`~replication.analysis.confirmatory.confirmatory_tests`, notebook 13's export): its verdicts on
its two primaries (speed and the late share, under Holm, each decided by a one-sided superiority
test), its controls, and the package's answer from both studies, the second deciding where its
design is better and the first beside it. No number here is typed by hand."""

from __future__ import annotations

import re
from dataclasses import dataclass

import pandas as pd

from replication.analysis.confirmatory import endpoint_label
from replication.domain.metrics import LATE_FRACTION
from replication.experiments.preregistration import Endpoint, Preregistration
from replication.publish.study_words import CONSTANTS_SAID, CORRECTIONS, signed

__all__ = [
    "PLAIN_ENDPOINTS",
    "PlainEndpoint",
    "claim_headline",
    "controls_words",
    "endpoint_value",
    "two_studies_answer",
]


@dataclass(frozen=True)
class PlainEndpoint:
    """How the answer says one endpoint to a reader who is not a statistician: its short name, the
    sentence of ATRTD3's mean difference from TD3 (``{size}``, ``{way}``, ``{low}``, ``{high}``, in
    ``unit`` after multiplying by ``scale``), the two ways it can go (better, worse) and the sentence
    that rules out its smallest effect (``{amount}``)."""

    noun: str
    sentence: str
    ways: tuple[str, str]
    ruled_out: str
    scale: float
    unit: str

    def amount(self, value: float, sign: bool = False) -> str:
        """``value`` (in the endpoint's own unit) in the answer's: "750 episodes", "+15 points"."""
        return f"{_number(self.scale * value, sign)} {self.unit}"


PLAIN_ENDPOINTS = {
    "restricted_episodes_to_50": PlainEndpoint(
        "speed",
        "ATRTD3 reached a rolling 50% Case-1 share {size} episodes {way} than TD3 on average over seeds (95% interval "
        "{low} to {high} episodes; a run that never did counting at the horizon)",
        ("sooner", "later"),
        "A speed-up of {amount} or more is ruled out.",
        1.0,
        "episodes",
    ),
    "late_success": PlainEndpoint(
        "the late share",
        f"over the last {100 * LATE_FRACTION:.0f}% of training ATRTD3 reached the target and stopped in {{size}} "
        "percentage points {way} of its episodes (95% interval {low} to {high} points)",
        ("more", "fewer"),
        "A gain of {amount} or more is ruled out.",
        100.0,
        "points",
    ),
}
"""The primaries that the answer can say in plain words (the second plan's two)."""


def _number(value: float, sign: bool = False) -> str:
    """A number as the plain answer says it: whole, with thousands separated, or to one decimal where
    it is below one (a difference of half a point is not nothing)."""
    spec = "+" if sign else ""
    return f"{value:{spec},.0f}" if abs(value) >= 1 or value == 0 else f"{value:{spec}.1f}"


def endpoint_value(value: float, endpoint: str, sign: str = "") -> str:
    """A value of ``endpoint`` as the answers and tables show it: a count of episodes at no decimal, a
    share (or a rate) at two (:func:`~replication.publish.study_words.signed` with ``sign`` "+")."""
    if endpoint.startswith("restricted_episodes_to_"):
        return f"{value:{sign}.0f}"
    return signed(value) if sign else f"{value:.2f}"


def _shown(row: pd.Series) -> str:
    """A test's mean difference and its interval, in its endpoint's unit: "-447 [-1095, -9]"."""
    mean, low, high = (endpoint_value(row[k], str(row["endpoint"]), "+") for k in ("mean_difference", "low", "high"))
    return f"{mean} [{low}, {high}]"


def _verdict(row: pd.Series) -> str:
    """The verdict's first word: better, worse, equivalent or inconclusive."""
    return str(row["verdict"]).split(" ")[0]


def _plain(name: str) -> PlainEndpoint:
    if name not in PLAIN_ENDPOINTS:
        raise ValueError(f"no plain words for the primary endpoint {name!r}; expected one of {list(PLAIN_ENDPOINTS)}")
    return PLAIN_ENDPOINTS[name]


def _count(n: int) -> str:
    return {1: "one", 2: "two", 3: "three"}.get(n, str(n))


def _nouns(names: list[str]) -> str:
    return " and ".join(_plain(n).noun for n in names)


def claim_headline(verdicts: dict[str, str]) -> str:
    """The answer's first sentence from the primaries' verdicts (endpoint → better, worse, equivalent,
    inconclusive), said of the paper's claim that ATRTD3 improves on TD3: beaten on every primary, on
    some only (and worse on others, if so), worse on some, equivalent on all, or not shown better."""
    better = [e for e, v in verdicts.items() if v == "better"]
    worse = [e for e, v in verdicts.items() if v == "worse"]
    if len(better) == len(verdicts):
        return "ATRTD3 beat TD3."
    if better and worse:
        return f"ATRTD3 beat TD3 on {_nouns(better)} and did worse on {_nouns(worse)}."
    if better:
        return f"ATRTD3 beat TD3 on {_nouns(better)} only."
    if worse:
        return f"ATRTD3 did worse than TD3 on {_nouns(worse)}."
    if all(v == "equivalent" for v in verdicts.values()):
        return "ATRTD3 was not shown to beat TD3, and any difference is smaller than the pre-registered margins."
    return "ATRTD3 was not shown to beat TD3."


def _endpoint(plan: Preregistration, row: pd.Series) -> Endpoint:
    """The plan's primary endpoint that a tests row is of."""
    return next(e for e in plan.endpoints if e.name == row["endpoint"])


def _primary_sentence(plan: Preregistration, row: pd.Series) -> str:
    """One primary in plain words: ATRTD3's mean difference from TD3, its interval, and whether the
    pre-registered test found it beyond chance."""
    endpoint = _endpoint(plan, row)
    words = _plain(endpoint.name)
    difference, low, high = (float(row[k]) for k in ("mean_difference", "low", "high"))
    better_way = (difference > 0) == endpoint.higher_is_better
    said = words.sentence.format(
        size=_number(abs(words.scale * difference)),
        way=words.ways[0 if better_way else 1],
        low=_number(words.scale * low, sign=True),
        high=_number(words.scale * high, sign=True),
    )
    holm = CORRECTIONS[plan.primary_correction]
    verdict = _verdict(row)
    if verdict == "better":
        judged = f"beyond chance (one-sided p {row['p_superiority_adjusted']:.2g}, {holm}-corrected)"
    elif verdict == "worse":
        judged = f"the wrong way, beyond chance (two-sided p {row['p_adjusted']:.2g}, {holm}-corrected)"
    elif verdict == "equivalent":
        judged = f"within {words.amount(endpoint.margin)} either way (TOST p {row['tost_p']:.2g})"
    else:
        judged = f"not beyond chance (one-sided p {row['p_superiority_adjusted']:.2g}, {holm}-corrected)"
    return f"{said}: {judged}"


def _ruled_out(plan: Preregistration, row: pd.Series) -> str:
    """The sentence that rules out the smallest effect of interest, where the interval does ("" if not)."""
    endpoint = _endpoint(plan, row)
    excluded = (
        row["high"] < endpoint.smallest_effect if endpoint.higher_is_better else row["low"] > -endpoint.smallest_effect
    )
    if _verdict(row) == "better" or not excluded:
        return ""
    words = _plain(endpoint.name)
    return words.ruled_out.format(amount=words.amount(endpoint.smallest_effect))


def controls_words(plan: Preregistration, tests: pd.DataFrame) -> str:
    """Each control's outcome (:func:`~replication.analysis.confirmatory.control_outcomes`) with its
    difference from the comparison on every endpoint it is judged on, and what a failure means: for
    the positive control, on which primaries it went undetected
    (:func:`~replication.analysis.confirmatory.control_detections`)."""
    from replication.analysis.confirmatory import control_detections, control_outcomes

    said, detections = [], control_detections(plan, tests)
    for name, passed in control_outcomes(plan, tests).items():
        control, rows = plan.controls[name], tests[tests["family"] == name]
        what = re.sub(r"\s*\([^)]*\)$", "", control.why)  # its description, without the reason in brackets
        shown = "; ".join(f"{_plain(str(r['endpoint'])).noun} {_shown(r)} ({r['verdict']})" for _, r in rows.iterrows())
        if control.expected_sign and passed:
            said.append(f"the positive control ({what}) was detected on every primary: {shown}")
        elif control.expected_sign:
            found = [e for e, d in detections[name].items() if d]
            missed = [e for e, d in detections[name].items() if not d]
            where = f"detected on {_nouns(found)} but not on {_nouns(missed)}" if found else "detected on no primary"
            said.append(
                f"the positive control ({what}) failed, {where} ({shown}), so on {_nouns(missed)} no planted "
                "effect vouches for the tests' sensitivity"
            )
        elif passed:
            said.append(f"the negative control ({what}) was not detected: {shown}")
        else:
            said.append(f"the negative control WAS detected, a false alarm ({what}): {shown}")
    return "; ".join(said)


def _power(plan: Preregistration) -> str:
    row = plan.power["table"][len(plan.seeds)]
    return " and ".join(f"{row[e.name]:.2f} on {_plain(e.name).noun}" for e in plan.endpoints)


def two_studies_answer(
    second: Preregistration,
    second_tests: pd.DataFrame,
    first: Preregistration,
    first_tests: pd.DataFrame,
    first_erratum: pd.DataFrame | None,
) -> str:
    """The answer from both confirmatory studies, for any reader, the second deciding: its verdict on
    each primary in plain words (:func:`claim_headline`), what its intervals rule out, its power as
    planned and its controls (:func:`controls_words`); a table of ATRTD3 − TD3 in both studies; and
    the first study beside it (its primary's verdict, with its power recomputed on its own spread
    where ``first_erratum``, :func:`~replication.analysis.confirmatory.power_erratum`, has it)."""
    comparison = second_tests[(second_tests["x"] == "comparison/atrtd3") & (second_tests["y"] == "comparison/td3")]
    primaries = comparison[comparison["family"] == "primary"]
    verdicts = {str(r["endpoint"]): _verdict(r) for _, r in primaries.iterrows()}
    clauses = [_primary_sentence(second, r) for _, r in primaries.iterrows()]
    ruled_out = [s for s in (_ruled_out(second, r) for _, r in primaries.iterrows()) if s]
    effects = " and ".join(_plain(e.name).amount(e.smallest_effect) for e in second.endpoints)
    paragraph = [
        f"**{claim_headline(verdicts)}** In a second pre-registered study ({len(second.seeds)} seeds per algorithm, "
        f"{CONSTANTS_SAID[second.constants]}), decided on its {_count(len(clauses))} primaries: "
        + "; and ".join(clauses)
        + ".",
        *ruled_out,
        f"It was planned to detect effects of {effects} with power {_power(second)}, on the first study's "
        "own per-seed spread.",
    ]
    lines = [
        " ".join(paragraph),
        "",
        "| study | ATRTD3 − TD3 on | difference [95% CI] | verdict |",
        "|---|---|---|---|",
    ]
    for label, tests in (("second", comparison), ("first", first_tests)):
        rows = tests[(tests["x"] == "comparison/atrtd3") & (tests["y"] == "comparison/td3")]
        for _, r in rows.iterrows():
            lines.append(
                f"| {label}, {r['family']} | {endpoint_label(str(r['endpoint']))} | {_shown(r)} "
                f"| {str(r['verdict']).split(' (')[0]} |"
            )
    first_primary = first_tests[first_tests["family"] == "primary"].iloc[0]
    power = ""
    if first_erratum is not None:  # its rows: as planned, with more simulations, on the study's own spread
        more, own = (float(first_erratum.iloc[i]["power"]) for i in (1, 2))
        power = f" ({more:.2f} recomputed with more simulations, about {own:.2f} on its own spread, by its erratum)"
    planned = first.power["table"][len(first.seeds)]
    lines += [
        "",
        f"Controls of the second study: {controls_words(second, second_tests)}.",
        "",
        f"The first pre-registered study ({len(first.seeds)} seeds per algorithm, {CONSTANTS_SAID[first.constants]}, "
        f"ATRTD3's constants searched at the default learning rates and noise) was {_verdict(first_primary)} on its "
        f"one primary, the {endpoint_label(str(first_primary['endpoint']))}, at a power of {planned:.2f} as "
        f"planned{power}. "
        "The second decides where its design is better: both primaries powered on the first's own spread, a "
        "positive control calibrated first, ATRTD3's constants searched on TD3's retuned ones.",
    ]
    return "\n".join(lines)
