"""The studies' answers in words, computed from their tables: the readings study (notebook 10,
:mod:`replication.analysis.evidence`), the pilot and the held-out comparison (notebooks 11 and 12,
:mod:`replication.analysis.pilot`). No number here is typed by hand."""

from __future__ import annotations

import re

import pandas as pd

from replication.analysis.confirmatory import ERRATUM_MORE, ERRATUM_OWN
from replication.analysis.evidence import COMPARISON_STATUS, MEASURES, STUDY_CLAIMS, comparison_status
from replication.analysis.pilot import LEARNED, LEARNED_SEEDS
from replication.common.names import ALGORITHM_NAMES
from replication.experiments.preregistration import Control, Preregistration
from replication.experiments.readings import READINGS
from replication.publish.rows import Test
from replication.publish.templates import render

__all__ = [
    "claims_text",
    "confirmatory_answer",
    "controls_text",
    "held_out_text",
    "noise_text",
    "peer_text",
    "pilot_text",
    "power_words",
    "summary_text",
]


def _tally(rows: pd.DataFrame, verdicts: tuple[str, ...]) -> str:
    counts = rows["verdict"].str.removesuffix(" (one seed)").value_counts()
    return ", ".join(f"{counts.get(v, 0)} {v}" for v in verdicts)


def summary_text(evidence: pd.DataFrame, medians: pd.DataFrame | None = None) -> str:
    """What the study shows, in words computed from ``evidence``
    (:func:`~replication.analysis.evidence.evidence_table`) and the study's per-reading medians
    (``summary.md.j2``): tallies over the comparisons that can go either way, the readings of the paper
    apart from ATRTD3's controls (ablations), the rows left out named with why
    (:func:`~replication.analysis.evidence.comparison_status`), "not shown different" never read as
    "no difference", and the evidence against ATRTD3 in the paper-like reading stated."""
    status = comparison_status(evidence, medians if medians is not None else pd.DataFrame())
    counted = evidence[status == "counted"]
    controls = counted["reading"].map(lambda r: READINGS[r].algorithms == ("atrtd3",) if r in READINGS else False)
    paper_verdicts = ("reproduced", "not reproduced", "inconclusive", "inconclusive (baseline near 0)")
    ours_verdicts = ("ATRTD3 better", "ATRTD3 worse", "no difference shown")
    parts = []
    for label, rows in (
        ("readings of the paper", counted[~controls]),
        ("ATRTD3's controls (ablations)", counted[controls]),
    ):
        claims, ours = rows[rows["paper (%)"].notna()], rows[rows["paper (%)"].isna()]
        low, high = (int(rows["seeds"].min()), int(rows["seeds"].max())) if len(rows) else (0, 0)
        parts.append(
            {
                "label": label,
                "readings": rows["reading"].nunique(),
                "seeds": f"{low}–{high}" if low != high else str(low),
                "claims": len(claims),
                "claim_tally": _tally(claims, paper_verdicts),
                "ours": len(ours),
                "ours_tally": _tally(ours, ours_verdicts),
            }
        )
    left = []
    for kind in ("same runs", "cannot reject", "floor"):
        rows = evidence[status == kind]
        if len(rows):
            where = ", ".join(sorted({f"{r.reading} vs {r.versus.upper()}" for r in rows.itertuples()}))
            left.append(f"{len(rows)} that {COMPARISON_STATUS[kind]} ({where})")
    against = evidence[(evidence["reading"] == "paper_like") & (evidence["poi_high"] < 0.5) & (status == "counted")]
    return render(
        "summary",
        parts=parts,
        left=left,
        comparisons=len(counted[counted["paper (%)"].isna()]),
        against=against.to_dict("records"),
    ).rstrip("\n")


def claims_text(evidence: pd.DataFrame, shown: tuple[str, ...] = ("base", "paper_like"), versus: str = "td3") -> str:
    """Per claim, what holds under which reading, in words computed from ``evidence`` (``claims.md.j2``):
    how many reading × baseline comparisons gave each verdict, where the claim (or ATRTD3's advantage)
    holds, and ATRTD3's probability of improvement over ``versus`` with its 95% interval over seeds in
    the ``shown`` readings."""
    good = {"reproduced", "ATRTD3 better"}
    claims = []
    for claim, rows in evidence.groupby("claim", sort=False):
        verdicts = rows["verdict"].str.removesuffix(" (one seed)")
        column, kind, bound = STUDY_CLAIMS[claim]
        paper = bound is not None
        claims.append(
            {
                "claim": claim,
                "what": f"paper: {kind.replace('_', ' ')} {bound}%" if paper else f"ours: {MEASURES[column].label}",
                "counts": [f"{n} {v}" for v, n in verdicts.value_counts().items()],
                "comparisons": len(rows),
                "readings": rows["reading"].nunique(),
                "holds_word": "reproduced" if paper else "ATRTD3 better",
                "where": [f"{r.reading} vs {r.versus.upper()}" for r in rows[verdicts.isin(good)].itertuples()],
                "intervals": rows[(rows["versus"] == versus) & rows["reading"].isin(shown)].to_dict("records"),
            }
        )
    return render("claims", claims=claims, versus=versus).rstrip("\n")


def peer_text(peer: pd.DataFrame) -> str:
    """What the peer comparison (:func:`~replication.analysis.evidence.peer_table`) shows, per reading
    and version of our TD3, in words computed from it (``peer.md.j2``): on which measures ours is
    better or worse than SB3's TD3."""
    groups = peer.groupby(["reading", "ours"], sort=False) if len(peer) else []
    rows = [
        {
            "reading": reading,
            "ours": ours,
            "better": _measures_with(group, "our TD3 better"),
            "worse": _measures_with(group, "our TD3 worse"),
            "same": int((group["verdict"] == "no difference shown").sum()),
            "measures": len(group),
        }
        for (reading, ours), group in groups
    ]
    return render("peer", rows=rows).rstrip("\n")


def _measures_with(rows: pd.DataFrame, verdict: str) -> str:
    """How many of ``rows`` have ``verdict``, and which measures: "2 (a; b)", or "0"."""
    measures = rows.loc[rows["verdict"] == verdict, "measure"].tolist()
    return f"{len(measures)} ({'; '.join(measures)})" if measures else "0"


def controls_text(controls: pd.DataFrame) -> str:
    """What ATRTD3's controls show, in words computed from :func:`~replication.analysis.evidence.control_table`
    (``controls.md.j2``)."""
    counts = controls["verdict"].value_counts()
    better = controls[controls["verdict"] == "full ATRTD3 better"]
    return render(
        "controls",
        controls=controls["control"].nunique(),
        measures=controls["measure"].nunique(),
        comparisons=len(controls),
        low=controls["seeds"].min(),
        high=controls["seeds"].max(),
        better=counts.get("full ATRTD3 better", 0),
        where=[f"{r.control}: {r.measure}" for r in better.itertuples()],
        worse=counts.get("full ATRTD3 worse", 0),
        same=counts.get("no difference shown", 0),
    ).rstrip("\n")


def pilot_text(summary: pd.DataFrame, contrasts: pd.DataFrame) -> str:
    """The pilot's answer in words (``pilot.md.j2``), computed from
    :func:`~replication.analysis.pilot.pilot_summary` and :func:`~replication.analysis.pilot.pilot_contrasts`."""
    ours = summary[summary["algorithm"] == "td3"]
    primary = contrasts[contrasts["measure"] == MEASURES["late_success"].label] if len(contrasts) else contrasts
    return render(
        "pilot",
        ours=ours.to_dict("records"),
        learning=ours[ours["learns"]].to_dict("records"),
        best=ours.loc[ours["late_success_median"].idxmax()].to_dict(),
        primary=primary.to_dict("records"),
        learned=LEARNED,
        learned_seeds=LEARNED_SEEDS,
    ).rstrip("\n")


def held_out_text(summary: pd.DataFrame, contrasts: pd.DataFrame) -> str:
    """The held-out comparison's answer in words (``held_out.md.j2``), from
    :func:`~replication.analysis.pilot.pilot_summary` and :func:`~replication.analysis.pilot.held_out_contrasts`
    of its runs: what tuning bought each algorithm, and how ATRTD3 compares, tuned and at the defaults,
    on the training episodes (the endpoint) and on the greedy evaluations (no exploration noise)."""
    by_measure = {
        column: contrasts[contrasts["measure"] == MEASURES[column].label].set_index("contrast")
        for column in ("late_success", "eval_success")
    }
    primary = by_measure["late_success"]
    cells = summary.set_index(["setting", "algorithm"])
    algorithms = [
        (
            algorithm,
            [(s, cells.loc[(s, algorithm)]) for s in ("tuned", "defaults") if (s, algorithm) in cells.index],
            primary.loc[label].to_dict() if (label := f"{algorithm}: tuned vs defaults") in primary.index else None,
        )
        for algorithm in ALGORITHM_NAMES
    ]
    where = {"late_success": "training episodes (the endpoint)", "eval_success": "greedy evaluations (no noise)"}
    shown = [
        (label, where[column], row.to_dict())
        for column, rows in by_measure.items()
        for label, row in rows.iterrows()
        if "atrtd3 vs" in str(label) or "td3 vs ddpg" in str(label)
    ]
    return render("held_out", algorithms=algorithms, contrasts=shown).rstrip("\n")


def noise_text(constants: pd.DataFrame) -> str:
    """What the searches did to the exploration noise (:func:`~replication.experiments.tuning.constants_table`),
    which the endpoint's training episodes carry: a confound of the tuned comparison, said in words
    (``noise.md.j2``)."""
    rows = constants.xs("agent.exploration_noise", level="setting")
    rates = constants.xs("agent.actor_lr", level="setting").index
    return render(
        "noise",
        default=float(rows["default"].iloc[0]),
        lowered=list(rows["tuned"].items()),
        unsearched=[a.upper() for a in ALGORITHM_NAMES if a not in rows.index],
        default_rates=[a.upper() for a in ALGORITHM_NAMES if a not in rates],
    ).rstrip("\n")


CORRECTIONS = {"holm": "Holm", "benjamini-hochberg": "Benjamini–Hochberg"}
"""The multiple-comparison corrections' names as the answer writes them."""

CONFIRMATORY_HEADLINES = {
    "better": "Confirmed: ATRTD3 beats TD3",
    "worse": "Contradicted: ATRTD3 trails TD3",
    "equivalent": "Not confirmed: ATRTD3 and TD3 are equivalent within ±{margin:g}",
    "inconclusive": (
        "Not confirmed: ATRTD3 is not shown to beat TD3 (inconclusive: neither a difference nor an equivalence "
        "within ±{margin:g})"
    ),
}
"""The answer's first words for each pre-registered verdict of the primary test, said of the paper's
claim that ATRTD3 improves on TD3 (``margin``: the test's equivalence margin)."""

SECONDARY_VERBS = {
    "better": "beats",
    "worse": "trails",
    "equivalent": "matches within ±{margin:g}",
    "inconclusive": "is neither shown to differ from nor to match",
}
"""How the answer says each secondary verdict of ATRTD3 against an algorithm."""

CONSTANTS_SAID = {
    "defaults": "each at its default constants",
    "tuned": "each at its own tuned constants",
    "tuned_td3_base": "both on TD3's tuned learning rates and noise",
    "second_round": "both on TD3's retuned learning rates and noise, ATRTD3's constants searched on them",
    "third_round": "each at its own third-round best, on the deciding base",
    "deciding": "each at its third-round best, or its defaults where they scored higher on held-out seeds",
}
"""How the answer names each set of constants (:data:`~replication.experiments.constants.CONSTANTS`) that the
pre-registration may name."""


def _control(control: Control, test: Test, passed: bool) -> dict[str, object]:
    """One control's outcome for ``confirmatory_answer.md.j2``: its kind, its description without the
    reason in brackets, and its test."""
    what = re.sub(r"\s*\([^)]*\)$", "", control.why)
    expected = "worse" if control.expected_sign < 0 else "better"
    return {"positive": bool(control.expected_sign), "what": what, "passed": passed, "test": test, "expected": expected}


def power_words(plan: Preregistration, erratum: pd.DataFrame | None) -> dict[str, float]:
    """The study's power at its smallest effect of interest as planned and, where ``erratum``
    (:func:`~replication.analysis.confirmatory.power_erratum`) recomputed it, with more simulated
    studies (``more``, with their count) and on the study's own spread (``own``)."""
    powers = {"stated": float(plan.power["table"][len(plan.seeds)])}
    if erratum is not None:
        by_basis = erratum.set_index("basis")
        powers |= {
            "more": float(by_basis.loc[ERRATUM_MORE, "power"]),
            "simulations": int(by_basis.loc[ERRATUM_MORE, "simulations"]),
            "own": float(by_basis.loc[ERRATUM_OWN, "power"]),
        }
    return powers


def confirmatory_answer(plan: Preregistration, tests: pd.DataFrame, erratum: pd.DataFrame | None = None) -> str:
    """The first confirmatory page's verdict (``confirmatory_answer.md.j2``), from the study: the
    primary verdict with its effect, interval, p-values, power (:func:`power_words`) and margin; the
    secondary verdicts, one verb per verdict; each control's outcome and what it means for the verdicts."""
    from replication.analysis.confirmatory import control_outcomes

    endpoint = plan.endpoints[0]
    shown = [Test.of(r) for _, r in tests.iterrows()]
    primary = next(t for t in shown if t.family == "primary")
    by_verb: dict[str, list[Test]] = {}  # "beats RTD3 (…) and DDPG (…)": one verb per verdict, in order
    for t in shown:
        if t.family == "secondary" and t.endpoint == endpoint.name:
            by_verb.setdefault(SECONDARY_VERBS[t.word].format(margin=t.margin), []).append(t)
    controls = [
        _control(plan.controls[name], next(t for t in shown if t.family == name), passed)
        for name, passed in control_outcomes(plan, tests).items()
    ]
    return render(
        "confirmatory_answer",
        headline=CONFIRMATORY_HEADLINES[primary.word].format(margin=endpoint.margin),
        plan=plan,
        endpoint=endpoint,
        primary=primary,
        power=power_words(plan, erratum),
        corrections=CORRECTIONS,
        constants=CONSTANTS_SAID[plan.constants],
        by_verb=by_verb,
        controls=controls,
    ).rstrip("\n")
