"""The studies' answers in words, computed from their tables: the readings study (notebook 10,
:mod:`replication.analysis.evidence`), the pilot and the held-out comparison (notebooks 11 and 12,
:mod:`replication.analysis.pilot`). No number here is typed by hand."""

from __future__ import annotations

import re

import pandas as pd

from replication.analysis.evidence import COMPARISON_STATUS, MEASURES, STUDY_CLAIMS, comparison_status
from replication.analysis.pilot import LEARNED, LEARNED_SEEDS
from replication.common.names import ALGORITHM_LABELS, ALGORITHM_NAMES
from replication.domain.metrics import LATE_FRACTION
from replication.experiments.preregistration import Control, Preregistration
from replication.experiments.readings import READINGS
from replication.publish.templates import render

__all__ = [
    "answer_text",
    "claims_text",
    "confirmatory_answer",
    "controls_text",
    "held_out_text",
    "noise_text",
    "peer_text",
    "pilot_text",
    "plain_answer",
    "power_words",
    "side_label",
    "signed",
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
        primary=[(row, _poi_word(pd.Series(row))) for row in primary.to_dict("records")],
        learned=LEARNED,
        learned_seeds=LEARNED_SEEDS,
    ).rstrip("\n")


def _poi_word(row: pd.Series) -> str:
    """The verdict of a paired contrast, by the interval of its mean difference (seed by seed)."""
    if row["difference_low"] > 0:
        return "the first is better"
    if row["difference_high"] < 0:
        return "the second is better"
    return f"no difference shown ({row['seeds']} seeds detect only large differences; not evidence of none)"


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
            _difference(primary.loc[label]) if (label := f"{algorithm}: tuned vs defaults") in primary.index else "",
        )
        for algorithm in ALGORITHM_NAMES
    ]
    where = {"late_success": "training episodes (the endpoint)", "eval_success": "greedy evaluations (no noise)"}
    shown = [
        (label, where[column], _difference(row))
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


def _difference(row: pd.Series) -> str:
    return (
        f"{row['difference']:+.2f} [{row['difference_low']:+.2f}, {row['difference_high']:+.2f}] "
        f"(P(first better) {row['poi']:.2f} [{row['poi_low']:.2f}, {row['poi_high']:.2f}]): {_poi_word(row)}"
    )


def answer_text(
    summary: pd.DataFrame,
    contrasts: pd.DataFrame,
    plan: Preregistration | None = None,
    tests: pd.DataFrame | None = None,
    erratum: pd.DataFrame | None = None,
) -> str:
    """The package's answer, from the strongest evidence committed: the pre-registered confirmatory
    study's tests (``tests``, :func:`~replication.analysis.confirmatory.confirmatory_tests`, exported
    only once every planned run is in) judged by its ``plan``, in plain words first
    (:func:`plain_answer`, with its power as recomputed in ``erratum``); until then the held-out
    comparison (:func:`held_out_text`'s tables), said to be exploratory. The question: does ATRTD3 beat
    the algorithms it builds on where they learn the paper-like task?"""
    primary = contrasts[contrasts["measure"] == MEASURES["late_success"].label].set_index("contrast")
    cells = summary.set_index(["setting", "algorithm"])
    td3, atrtd3 = cells.loc[("tuned", "td3")], cells.loc[("tuned", "atrtd3")]

    def compared(baseline: str) -> tuple[str, str]:
        row = primary.loc[f"tuned: atrtd3 vs {baseline}"]
        low, high = row["difference_low"], row["difference_high"]
        word = "better" if low > 0 else "worse" if high < 0 else "no difference shown (not evidence of none)"
        return f"{row['difference']:+.2f} [{low:+.2f}, {high:+.2f}]", word

    versus, word = compared("td3")
    seeds = int(primary.loc["tuned: atrtd3 vs td3", "seeds"])
    held_out = (
        f"at each algorithm's own tuned constants, ATRTD3 ends {atrtd3['late_success_median']:.2f} of its late "
        f"training episodes reached and stopped, tuned TD3 {td3['late_success_median']:.2f} (medians over "
        f"{seeds} held-out seeds); per seed, ATRTD3 − TD3 = {versus} (95% CI)"
    )
    if plan is not None and tests is not None:
        difference = float(primary.loc["tuned: atrtd3 vs td3", "difference"])
        return plain_answer(plan, tests, (versus, word, seeds, difference), erratum)
    headline = {"better": "ATRTD3 beats TD3", "worse": "ATRTD3 trails TD3"}.get(word, "No difference from TD3 shown")
    others = "; ".join(f"against {b.upper()} {d}, {w}" for b, (d, w) in ((b, compared(b)) for b in ("rtd3", "ddpg")))
    return "\n".join(
        [
            f"- **{headline} where the agents learn.** In the paper-like task {held_out}.",
            f"- ATRTD3 {others}.",
            "- Exploratory: ATRTD3 kept the default learning rates and noise there, which TD3's search changed. "
            "The pre-registered confirmatory study (ATRTD3 on TD3's tuned learning rates and noise"
            + (f", {len(plan.seeds)} seeds per arm" if plan is not None else "")
            + ", a positive and a negative control) decides; its runs are being trained.",
        ]
    )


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
}
"""How the answer names each set of constants (:data:`~replication.experiments.constants.CONSTANTS`) that the
pre-registration may name."""


def side_label(side: str) -> str:
    """One side of a confirmatory test in words: "comparison/atrtd3" → "ATRTD3";
    "positive_control/td3" → "positive control (TD3)"."""
    arm, algorithm = side.split("/")
    label = ALGORITHM_LABELS.get(algorithm, algorithm)
    return label if arm == "comparison" else f"{arm.replace('_', ' ')} ({label})"


def signed(value: float) -> str:
    """``value`` with its sign at two decimals, or at one significant digit where two decimals would
    round it to zero (an interval's end at +0.005 is not at 0)."""
    return f"{value:+.2f}" if round(value, 2) != 0 or value == 0 else f"{value:+.1g}"


def _shown(r: pd.Series) -> str:
    return f"{signed(r['mean_difference'])} [{signed(r['low'])}, {signed(r['high'])}]"


def _control_words(control: Control, row: pd.Series, passed: bool) -> str:
    """One control's outcome, with its difference from the comparison and what a failure means."""
    what = re.sub(r"\s*\([^)]*\)$", "", control.why)  # its description, without the reason in brackets
    if control.expected_sign:
        if passed:
            return f"the positive control ({what}) was detected: {_shown(row)}"
        expected = "worse" if control.expected_sign < 0 else "better"
        return (
            f"the positive control failed: {what} differed from it by {_shown(row)}, {row['verdict']} rather "
            f"than {expected}, so no planted effect vouches for the test's sensitivity"
        )
    if passed:
        return f"the negative control ({what}) was not detected: {_shown(row)}"
    return f"the negative control WAS detected, a false alarm ({what}): {_shown(row)}"


def confirmatory_answer(plan: Preregistration, tests: pd.DataFrame, erratum: pd.DataFrame | None = None) -> str:
    """The confirmatory page's verdict, from the study: the primary verdict with its effect, interval,
    p-values, power (:func:`power_words`) and margin; the secondary verdicts; each control's outcome and
    what it means for the verdicts."""
    from replication.analysis.confirmatory import control_outcomes

    (_, primary), *_ = tests[tests["family"] == "primary"].iterrows()
    endpoint = plan.endpoints[0]
    verdict = str(primary["verdict"])
    headline = CONFIRMATORY_HEADLINES[verdict.split(" ")[0]].format(margin=endpoint.margin)
    seeds = len(plan.seeds)
    side = "ATRTD3's" if primary["mean_difference"] > 0 else "TD3's"
    leaning = f"; the estimate is on {side} side" if verdict == "inconclusive" else ""
    if not verdict.startswith("better") and primary["high"] < endpoint.smallest_effect:
        leaning += "; the interval excludes a gain as large as the smallest effect of interest"
    first = (
        f"- **{headline}** (pre-registered, {seeds} seeds per arm, {power_words(plan, erratum)}, at "
        f"an effect of {endpoint.smallest_effect:g}): on the late-window share of training episodes reached and "
        f"stopped, ATRTD3 − TD3 = {_shown(primary)} (95% BCa CI; Wilcoxon p {primary['p_adjusted']:.2g}, "
        f"{CORRECTIONS[plan.primary_correction]}-corrected; TOST p {primary['tost_p']:.2g} at ±{endpoint.margin:g}"
        f"{leaning}), {CONSTANTS_SAID[plan.constants]}."
    )
    secondary = tests[(tests["family"] == "secondary") & (tests["endpoint"] == endpoint.name)]
    by_verb: dict[str, list[str]] = {}  # "beats RTD3 (…) and DDPG (…)": one verb per verdict, in order
    for _, r in secondary.iterrows():
        verb = SECONDARY_VERBS[str(r["verdict"]).split(" ")[0]].format(margin=r["margin"])
        by_verb.setdefault(verb, []).append(f"{side_label(r['y'])} ({_shown(r)})")
    others = "; ".join(f"{verb} {' and '.join(names)}" for verb, names in by_verb.items())
    outcomes = control_outcomes(plan, tests)
    checks = "; ".join(
        _control_words(plan.controls[name], tests[tests["family"] == name].iloc[0], passed)
        for name, passed in outcomes.items()
    )
    controls = checks[:1].upper() + checks[1:]
    return first + f"\n- ATRTD3 {others} ({CORRECTIONS[plan.secondary_correction]}-corrected). {controls}."


PLAIN_HEADLINES = {
    "better": "ATRTD3 beat TD3.",
    "worse": "ATRTD3 did worse than TD3.",
    "equivalent": "ATRTD3 was not shown to beat TD3, and any difference is smaller than the pre-registered margin.",
    "inconclusive": "ATRTD3 was not shown to beat TD3.",
}
"""The answer's first sentence for each pre-registered verdict of the primary test, for a reader who
is not a statistician."""

PLAIN_CHANCE = {
    "better": "Chance alone would rarely give a difference this large (p {p:.2g}).",
    "worse": "Chance alone would rarely give a difference this large (p {p:.2g}).",
    "equivalent": "Any difference is smaller than {points:.0f} points either way (TOST p {tost:.2g}).",
    "inconclusive": "Chance alone could give a difference this size (p {p:.2g}), so neither is shown better.",
}
"""How sure, in words, for each verdict of the primary test (``p``: its corrected Wilcoxon p-value;
``tost``: TOST's; ``points``: the equivalence margin in percentage points)."""


def _points(share: float) -> str:
    """A difference of shares in percentage points, to one decimal where it is below one point."""
    points = 100 * share
    return f"{points:+.0f}" if abs(points) >= 1 or points == 0 else f"{points:+.1f}"


def power_words(plan: Preregistration, erratum: pd.DataFrame | None) -> str:
    """The study's power at its smallest effect of interest as planned and, where ``erratum``
    (:func:`~replication.analysis.confirmatory.power_erratum`) recomputed it, as recomputed."""
    seeds = len(plan.seeds)
    stated = f"power {plan.power['table'][seeds]:.2f} as planned"
    if erratum is None:
        return stated
    more, own = erratum.iloc[1], erratum.iloc[2]
    return (
        f"{stated}; erratum: {more['power']:.2f} with {int(more['simulations']):,} simulated studies, "
        f"{own['power']:.2f} on the study's own spread"
    )


def plain_answer(
    plan: Preregistration,
    tests: pd.DataFrame,
    exploratory: tuple[str, str, int, float],
    erratum: pd.DataFrame | None,
) -> str:
    """The answer from the confirmatory study, for any reader: one paragraph (what was compared, what
    was found, how sure, how sensitive the study was), a compact table of ATRTD3 against each
    algorithm, the controls, and why the exploratory and the confirmatory estimates against TD3
    differ. ``exploratory``: the held-out comparison's ATRTD3 − TD3 (its shown interval, its word,
    its seeds and the difference itself); ``erratum``: the study's power recomputed, or None."""
    from replication.analysis.confirmatory import control_outcomes

    primary = tests[tests["family"] == "primary"].iloc[0]
    endpoint = plan.endpoints[0]
    verdict = str(primary["verdict"]).split(" ")[0]
    difference, low, high = (float(primary[k]) for k in ("mean_difference", "low", "high"))
    direction = "fewer" if difference < 0 else "more"
    sentences = [
        f"**{PLAIN_HEADLINES[verdict]}** In a pre-registered study ({len(plan.seeds)} seeds per algorithm, "
        f"{CONSTANTS_SAID[plan.constants]}), over the last {100 * LATE_FRACTION:.0f}% of training ATRTD3 reached "
        f"the target and stopped in {abs(100 * difference):.0f} percentage points {direction} of its episodes than "
        f"TD3, on average over seeds (95% interval {_points(low)} to {_points(high)} points).",
        PLAIN_CHANCE[verdict].format(p=primary["p_adjusted"], tost=primary["tost_p"], points=100 * endpoint.margin),
    ]
    if verdict != "better" and high < endpoint.smallest_effect:
        sentences.append(f"A gain of {100 * endpoint.smallest_effect:.0f} points or more is ruled out.")
    if erratum is not None:
        own, stated = float(erratum.iloc[2]["power"]), float(plan.power["table"][len(plan.seeds)])
        if own < plan.power["target"]:
            sentences.append(
                f"The study was less sensitive than planned: it would have detected a gain of "
                f"{100 * endpoint.smallest_effect:.0f} points about {100 * own:.0f}% of the time, not the "
                f"{100 * stated:.0f}% its plan stated, so smaller differences either way remain open."
            )
    lines = [
        " ".join(sentences),
        "",
        "| ATRTD3 against | difference in the late-window Case-1 share [95% CI] | verdict |",
        "|---|---|---|",
    ]
    for _, r in tests[(tests["endpoint"] == endpoint.name) & tests["family"].isin(["primary", "secondary"])].iterrows():
        role = "pre-registered, the primary test" if r["family"] == "primary" else "pre-registered"
        lines.append(f"| {side_label(r['y'])}, {role} | {_shown(r)} | {str(r['verdict']).split(' (')[0]} |")
    versus, word, held_out_seeds, held_out_difference = exploratory
    lines.append(
        f"| TD3, exploratory ({held_out_seeds} held-out seeds, each at its own tuned constants) | {versus} | {word} |"
    )
    outcomes = control_outcomes(plan, tests)
    checks = "; ".join(
        _control_words(plan.controls[name], tests[tests["family"] == name].iloc[0], passed)
        for name, passed in outcomes.items()
    )
    lines += [
        "",
        f"Controls: {checks}.",
        "",
        f"Why the two estimates against TD3 differ ({signed(held_out_difference)} exploratory, {signed(difference)} "
        "pre-registered): in the exploratory comparison ATRTD3 kept the default learning rates and noise that "
        "TD3's tuning had changed; in the pre-registered one both ran on TD3's tuned ones, so that they differ "
        "by ATRTD3's mechanisms alone.",
    ]
    return "\n".join(lines)
