"""The README's result tables, written from the exported tables (no hand-copied number).

Each table sits between ``<!-- results:NAME -->`` and ``<!-- /results:NAME -->`` in README.md and is
rewritten from its source by ``replicate readme``; ``replicate readme --check`` (and a test) fails
when the README and the data disagree.
"""

from __future__ import annotations

import functools
import json
import math
import re
import subprocess
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import pandas as pd

from replication.analysis.confirmatory import ERRATUM_STATED, endpoint_label
from replication.analysis.evidence import VERDICT_CODES
from replication.experiments.profiles import override_words
from replication.experiments.readings import PILOT, READINGS
from replication.publish.base_pilot import BaseReading
from replication.publish.base_pilot import read_readings as base_readings_of
from replication.publish.rows import Test
from replication.publish.second_study import read_studies, second_reading, two_studies_answer
from replication.publish.study_words import (
    claims_text,
    confirmatory_answer,
    controls_text,
    held_out_text,
    noise_text,
    peer_text,
    pilot_text,
    summary_text,
)
from replication.publish.templates import render

__all__ = ["CLAIM_LABELS", "TABLES", "answer", "render_readme", "rewrite_pages"]

CLAIM_LABELS = {
    "score_improvement": "Fig. 9: average score, at least …",
    "stability_improvement": "Fig. 9: stability (final-distance variance), at least …",
    "stability_improvement (reading 2)": "the same, read as the mean final distance",
    "skill_level_improvement": "Fig. 11: skill level (Σ\\|mean ω\\|), more than …",
    "joint_stability_improvement": "Fig. 11: stability (Σ var ω), more than …",
    "td3_group2_stability": "Fig. 11: against TD3 in Group2, stability",
}
"""Short labels of the claims, in the README's tables."""

_BLOCK = re.compile(r"(<!-- results:(?P<name>[\w-]+) -->\n)(?P<body>.*?)(<!-- /results:(?P=name) -->)", re.S)


def _block(name: str, **context: object) -> str:
    """The block template ``blocks/NAME.md.j2`` filled with ``context``."""
    return render(f"blocks/{name}", **context)


def _claims(path: Path) -> str:
    """The claims report (notebook 08) of one profile: paper, reproduced, 95% interval, verdict."""
    return _block("claims", rows=pd.read_csv(path).to_dict("records"), labels=CLAIM_LABELS)


def _study(path: Path, readings: tuple[str, ...] = ("base", "paper_like")) -> str:
    """The readings study (notebook 10) in its two main readings: per claim and baseline, ATRTD3's
    probability of improvement with its interval over seeds, the paper's percentage form beside it."""
    table = pd.read_csv(path)
    return _block("study", rows=table[table["reading"].isin(readings)].to_dict("records"))


GRID_COLUMNS = 4
"""Readings per table of the verdict grid: a claim column and four readings fit the docs' column."""


def _verdict_grid(path: Path) -> str:
    """Claims × readings, the verdicts against DDPG, TD3, RTD3 as one character each: one table per
    :data:`GRID_COLUMNS` readings, so that none is wider than the page."""
    grid = pd.read_csv(path, index_col=0, keep_default_na=False)
    parts = [grid.iloc[:, start : start + GRID_COLUMNS] for start in range(0, len(grid.columns), GRID_COLUMNS)]
    parts_shown = [{"columns": list(part.columns), "rows": list(part.iterrows())} for part in parts]
    return _block("verdicts", parts=parts_shown, codes=VERDICT_CODES)


def _readings(_: Path) -> str:
    """The readings of the study, from :data:`replication.experiments.readings.READINGS` (the code, not a copy)."""
    return _block("readings", rows=[(n, r, override_words(r.overrides)) for n, r in READINGS.items()])


def _study_summary(path: Path) -> str:
    """The study's verdicts in words (notebook 10's), computed from its exported tables."""
    controls = path.with_name("robustness_controls.csv")
    medians = pd.read_csv(path.with_name("study_medians.csv")).set_index(["reading", "algorithm"])
    text = summary_text(pd.read_csv(path), medians)
    if controls.exists():
        text += "\n\n" + controls_text(pd.read_csv(controls))
    return text + "\n"


def _study_claims(path: Path) -> str:
    """Per claim, what holds under which reading (notebook 10's words), from its exported table."""
    return claims_text(pd.read_csv(path)) + "\n"


PEER_MEASURES = (
    "late-window Case-1 share",
    "episodes to a rolling Case-1 share of 90%",
    "Case-1 share over all training episodes (area under the curve)",
    "final distance of the last evaluations (m)",
)
"""The measures of the peer comparison shown in the README (notebook 10 has all of them)."""


def _peer(path: Path) -> str:
    """Our TD3 against Stable-Baselines3's in each reading the peer trained in (notebook 10)."""
    table = pd.read_csv(path)
    return _block("peer", rows=table[table["measure"].isin(PEER_MEASURES)].to_dict("records"))


def _peer_words(path: Path) -> str:
    """The peer comparison in words (notebook 10's), from its exported table."""
    return peer_text(pd.read_csv(path)) + "\n"


def _pilot(path: Path) -> str:
    """The pilot (notebook 11): per setting, TD3's late-window Case-1 share over seeds, and SB3's."""
    return _block("pilot", rows=pd.read_csv(path).to_dict("records"), docs={n: s.doc for n, s in PILOT.items()})


def _base_pilot(path: Path) -> str:
    """The base pilot of the deciding study (notebook 11's exports)."""
    from replication.publish.base_pilot import read_base_pilot

    return read_base_pilot(path)


def _deciding_design(path: Path) -> str:
    """The deciding study's design as declared before its plan (:mod:`replication.analysis.deciding`),
    on the accepted base's pilot endpoints (notebook 11's export)."""
    from fractions import Fraction

    from replication.analysis import deciding
    from replication.analysis.claims import claimed
    from replication.analysis.sequential import nominal_alphas
    from replication.experiments.calibration import DECIDING_CALIBRATION_SEEDS, DECIDING_FACTORS
    from replication.experiments.readings import DECIDING_BASE

    pilot = _deciding_pilot(path)
    alpha = deciding.FAMILY_ALPHA / 2
    return _block(
        "deciding_design",
        seeds=len(pilot),
        base=DECIDING_BASE,
        margins=deciding.margins(pilot),
        means=pilot[["late_success", "early_success", *deciding.SECONDARY_CLAIMS]].mean().to_dict(),
        secondary=deciding.secondary_margins(pilot),
        score_range=(float(pilot["late_score"].min()), float(pilot["late_score"].max())),
        secondary_claims={name: claimed(claim) for name, claim in deciding.SECONDARY_CLAIMS.items()},
        noise=deciding.speed_noise(pilot),
        late_claim=100 * deciding.LATE_CLAIM,
        speed_margin=100 * deciding.SPEED_MARGIN,
        looks=deciding.LOOK_FRACTIONS,
        fractions=", ".join(str(Fraction(f).limit_denominator(8)) for f in deciding.LOOK_FRACTIONS),
        alpha=alpha,
        family_alpha=deciding.FAMILY_ALPHA,
        nominal=", ".join(f"{a:.2g}" for a in nominal_alphas(deciding.LOOK_FRACTIONS, alpha)),
        candidates=", ".join(str(n) for n in deciding.CANDIDATE_SEEDS),
        candidates_first=deciding.CANDIDATE_SEEDS[0],
        target=deciding.POWER_TARGET,
        simulations=deciding.SIMULATIONS,
        factors=", ".join(f"{f:g}" for f in DECIDING_FACTORS),
        calibration_seeds=f"{DECIDING_CALIBRATION_SEEDS[0]}–{DECIDING_CALIBRATION_SEEDS[-1]}",
    )


def _third_result(path: Path) -> str:
    """The deciding study as far as it has gone (:mod:`replication.publish.third_study`), from its plan
    and notebook 13's export ``path`` of its per-seed endpoints."""
    from replication.publish.third_study import read_third_study, third_text

    return third_text(read_third_study(path.parents[1], path)) + "\n"


def _pilot_words(path: Path) -> str:
    """The pilot's answer in words (notebook 11's), from its exported tables."""
    contrasts = path.with_name("pilot_contrasts.csv")
    return pilot_text(pd.read_csv(path), pd.read_csv(contrasts) if contrasts.exists() else pd.DataFrame()) + "\n"


def _tuning(path: Path) -> str:
    """The equal-budget tuning (notebook 12): each algorithm's trials, its best value on the tuning
    seeds and its tuned constants beside the defaults."""
    budget = pd.read_csv(path)
    constants = pd.read_csv(path.with_name("tuning_constants.csv"))
    rows = [
        (v, constants[constants["algorithm"] == v["algorithm"]].to_dict("records")) for v in budget.to_dict("records")
    ]
    return _block("tuning", rows=rows)


def _tuning_round(root: Path, name: str, trial_zero: str) -> str:
    """A declared tuning round (:data:`~replication.experiments.tuning.ROUNDS`), from its database:
    each search's complete trials (of the round's budget), its best value and trial on the round's
    seeds, and its trial 0 (``trial_zero``: what it starts from) beside its best."""
    from replication.experiments.tuning import ROUNDS, open_study, setting_of

    tuning_round = ROUNDS[name]
    searches: list[dict[str, object]] = []
    for algorithm in tuning_round.spaces:
        try:
            study = open_study(root / "tuning.sqlite3", algorithm, setting_of(tuning_round), tuning_round)
        except ValueError:
            searches.append({"algorithm": algorithm, "done": None})
            continue
        done = [t for t in study.trials if t.state.name == "COMPLETE"]
        first = next((t for t in done if t.number == 0), None)
        best = max(done, key=lambda t: (t.value, -t.number)) if done else None
        searches.append({"algorithm": algorithm, "done": len(done), "first": first, "best": best})
    return _block(
        "tuning_round", searches=searches, trials=tuning_round.trials, seeds=len(tuning_round.seeds), zero=trial_zero
    )


def _tuning_second(root: Path) -> str:
    """The second tuning round, each search from its first-round best."""
    return _tuning_round(root, "second", "first-round best")


def _tuning_third(root: Path) -> str:
    """The third tuning round (the deciding study's base), each search from its defaults."""
    return _tuning_round(root, "third", "defaults")


def _held_out_third(root: Path) -> str:
    """The third round's winners on held-out seeds (:data:`~replication.experiments.readings.THIRD_HELD_OUT`),
    from its runs under ``root`` and the tuning database beside: per algorithm, its search's value at its
    best and at its defaults (trial 0), its objective on the held-out seeds at each, the shrinkage, and
    what the deciding study keeps (:func:`~replication.experiments.tuning.held_out_choice`); while runs
    are missing, how many are complete."""
    from replication.experiments.readings import THIRD_HELD_OUT, THIRD_HELD_OUT_SEEDS, distinct_runs, reading_specs
    from replication.experiments.tuning import THIRD, held_out_choice, open_study, setting_of

    runs = distinct_runs(reading_specs(THIRD_HELD_OUT, None, None, root, "held-out setting"))
    complete = sum(spec.recorded_complete for spec in runs)
    seeds = f"{THIRD_HELD_OUT_SEEDS[0]}–{THIRD_HELD_OUT_SEEDS[-1]}"
    if complete < len(runs):
        return _block("held_out_third", complete=complete, planned=len(runs), seeds=seeds, rows=None, ceiling=None)
    rows = []
    for algorithm, chosen in held_out_choice(root).items():
        study = open_study(root.parent / "tuning" / "tuning.sqlite3", algorithm, setting_of(THIRD), THIRD)
        done = [t for t in study.trials if t.state.name == "COMPLETE"]
        best = max(done, key=lambda t: (t.value, -t.number))
        zero = next(t for t in done if t.number == 0)
        scores = chosen["scores"]
        assert isinstance(scores, dict)
        rows.append(
            {
                "algorithm": algorithm,
                "best_trial": best.number,
                "search_best": best.value,
                "search_defaults": zero.value,
                "held_best": scores["third_round"],
                "held_defaults": scores["defaults"],
                "kept": chosen["kept"],
            }
        )
    td3 = next(r for r in rows if r["algorithm"] == "td3")
    return _block(
        "held_out_third",
        complete=complete,
        planned=len(runs),
        seeds=seeds,
        rows=rows,
        ceiling=_ceiling(kept_late_mean(root, str(td3["kept"])), root.parent / "tables" / "base_pilot_endpoints.csv"),
    )


def kept_late_mean(root: Path, kept: str) -> float:
    """TD3's mean late share on the held-out runs under ``root`` at its ``kept`` constants
    (``third_round`` or ``defaults``): the level the deciding study's TD3 starts from."""
    from replication.analysis.calibration import load_held_out_kept

    return float(load_held_out_kept("td3", root, kept)["late_success"].mean())


def _ceiling(td3_late: float, pilot: Path) -> dict[str, object]:
    """The late share's ceiling against the deciding margin (:func:`~replication.analysis.deciding.gain_reachable`):
    TD3's kept late mean, the margin (from the base pilot's export ``pilot``), whether a gain of it
    stays below 1, the paper's late-stage claim and the share it would need."""
    from replication.analysis import deciding
    from replication.analysis.claims import PAPER_LATE_CLAIM, claimed

    margin = deciding.margins(_deciding_pilot(pilot))["late_success"]
    claim = claimed(PAPER_LATE_CLAIM)
    return {
        "td3_late": td3_late,
        "margin": margin,
        "reachable": deciding.gain_reachable(td3_late, margin),
        "claim": claim,
        "needed": td3_late * (1 + claim / 100),
    }


def _deciding_pilot(path: Path) -> pd.DataFrame:
    """The base pilot's per-seed endpoints (notebook 11's export ``path``) on the accepted base, whose
    TD3 means set the deciding margins."""
    from replication.experiments.readings import DECIDING_BASE

    endpoints = pd.read_csv(path)
    return endpoints[endpoints["setting"] == DECIDING_BASE]


def _calibration_third(root: Path) -> str:
    """The deciding study's positive control calibrated (exploratory): per handicap of
    :data:`~replication.experiments.calibration.DECIDING_FACTORS`, its effect on both primaries against
    TD3's held-out runs at the deciding constants, and the factor the plan plants
    (:func:`~replication.analysis.calibration.chosen_factor`, nearest the late share's margin, from the
    base pilot's export beside ``root``); while the constants or runs (the handicaps' and their base's,
    TD3's held-out runs at the kept constants) are missing, how far it is."""
    from replication.analysis import deciding
    from replication.analysis.calibration import held_out_kept_specs, load_deciding_calibration
    from replication.experiments.calibration import deciding_calibration_specs
    from replication.experiments.constants import CONSTANTS

    margin = deciding.margins(_deciding_pilot(root.parent / "tables" / "base_pilot_endpoints.csv"))["late_success"]
    if "td3" not in CONSTANTS["deciding"]:
        return calibration_third_text(None, margin, complete=0, planned=0)
    specs = deciding_calibration_specs(CONSTANTS["deciding"]["td3"], root)
    specs += held_out_kept_specs("td3", root.parent / "held_out_third")  # the base the handicaps pair with
    complete = sum(spec.recorded_complete for spec in specs)
    if complete < len(specs):
        return calibration_third_text(None, margin, complete=complete, planned=len(specs))
    values = load_deciding_calibration(root, root.parent / "held_out_third")
    return calibration_third_text(values, margin, complete=complete, planned=len(specs))


def calibration_third_text(values: pd.DataFrame | None, margin: float, complete: int, planned: int) -> str:
    """The deciding calibration's block from its per-seed primaries ``values``
    (:func:`~replication.analysis.calibration.load_deciding_calibration`; None while runs are missing:
    ``complete`` of ``planned``, no plan of runs while the deciding constants are not chosen), and the
    late share's margin, the smallest effect of interest that the planted handicap should match."""
    from scipy import stats

    from replication.analysis.calibration import chosen_factor, deciding_calibration_table
    from replication.experiments.calibration import DECIDING_CALIBRATION_SEEDS, DECIDING_FACTORS

    seeds = f"{DECIDING_CALIBRATION_SEEDS[0]}–{DECIDING_CALIBRATION_SEEDS[-1]}"
    context: dict[str, object] = {"seeds": seeds, "factors": DECIDING_FACTORS, "margin": margin}
    if values is None:
        return _block("calibration_third", rows=None, complete=complete, planned=planned, **context)
    table = deciding_calibration_table(values)
    chosen = chosen_factor(table, margin)
    late = table.query("endpoint == 'late_success' and factor == @chosen").iloc[0]
    half_width = stats.t.ppf(0.975, late["seeds"] - 1) * late["sd"] / math.sqrt(late["seeds"])
    return _block(
        "calibration_third",
        rows=table.to_dict("records"),
        chosen=chosen,
        effect=float(late["mean_difference"]),
        half_width=float(half_width),
        **context,
    )


def _held_out_words(path: Path) -> str:
    """The held-out comparison in words (notebook 12's), from its exported tables."""
    constants = pd.read_csv(path.with_name("tuning_constants.csv")).set_index(["algorithm", "setting"])
    words = held_out_text(pd.read_csv(path), pd.read_csv(path.with_name("held_out_contrasts.csv")))
    return words + "\n\n" + noise_text(constants) + "\n"


def _plan_path(table: Path) -> Path:
    """The confirmatory pre-registration beside an exported table: data/tables → data/confirmatory."""
    return table.parents[1] / "confirmatory" / "preregistration.yaml"


def _second_plan_path(table: Path) -> Path:
    """The second pre-registration beside an exported table: data/tables → data/confirmatory_second."""
    return table.parents[1] / "confirmatory_second" / "preregistration.yaml"


def _erratum(table: Path) -> pd.DataFrame | None:
    """The confirmatory study's power recomputed (notebook 13's export beside ``table``), if exported."""
    path = table.with_name("confirmatory_power_erratum.csv")
    return pd.read_csv(path) if path.exists() else None


def _answer(path: Path) -> str:
    """The answer from the confirmatory studies, from notebook 13's exports: once the deciding study
    has stopped, from all three, the deciding one first
    (:func:`~replication.publish.third_study.three_studies_answer`); until then from the first two,
    the second deciding (:func:`~replication.publish.second_study.two_studies_answer`; its tests are
    exported only when every planned run is in), with the deciding study's looks read so far."""
    from replication.publish.third_study import going_sentence, read_third_study, three_studies_answer

    if not path.with_name("confirmatory_second_tests.csv").exists():
        raise FileNotFoundError(0, "the second study's tests are not exported", str(path))
    studies, base = read_studies(path.parents[1]), _deciding_base(path.with_name("base_pilot_endpoints.csv"))
    third = read_third_study(path.parents[1], path.with_name("confirmatory_third_endpoints.csv"))
    if third is not None and third.reading is not None and third.reading.stopped:
        if base is None:
            raise ValueError(
                "the deciding study has stopped, but no base of the base pilot is accepted: execute notebook 11"
            )
        return three_studies_answer(third, studies, base)
    going = going_sentence(third) if third is not None and third.reading is not None else ""
    return two_studies_answer(studies, base, going)


def _deciding_base(path: Path) -> BaseReading | None:
    """The reading of the base the base pilot accepted (notebook 11's exports at ``path``), or None."""
    if not path.exists():
        return None
    return next((r for r in base_readings_of(path) if r.verdict.accepted), None)


def answer(root: Path) -> str:
    """The answer that ``replicate readme`` writes into the README and the docs' front page, from the
    tables committed under ``root``."""
    return _answer(Path(root) / TABLES["answer"][0])


def _study_tests(tests: pd.DataFrame) -> str:
    """Every test of a tests table (notebook 13's export), endpoint by endpoint (``blocks/tests.md.j2``);
    a column of one-sided p-values where the endpoint has a superiority test (the second plan's primaries)."""
    endpoints = []
    for endpoint, rows in tests.groupby("endpoint", sort=False):
        shown = [Test.of(r) for _, r in rows.iterrows()]
        one_sided = any(not math.isnan(t.p_superiority) for t in shown)
        endpoints.append((str(endpoint), endpoint_label(str(endpoint)), shown, one_sided))
    return _block("tests", endpoints=endpoints)


def _confirmatory_result(path: Path) -> str:
    """The confirmatory study's result for its docs page: the answer's verdict lines, then every
    pre-registered test, endpoint by endpoint, from notebook 13's export and the plan."""
    from replication.experiments.preregistration import load_preregistration

    plan = load_preregistration(_plan_path(path))
    tests = pd.read_csv(path)
    return confirmatory_answer(plan, tests, _erratum(path)) + "\n\n" + _study_tests(tests)


def _second_result(path: Path) -> str:
    """The second study's result for its docs page, from notebook 13's export ``path``: until it
    exists (every planned run in), how many runs are complete and that nothing is read before (no
    interim look); then the verdicts in the plan's words (with the deviations its runs' manifests
    show) and every pre-registered test, endpoint by endpoint."""
    from replication.analysis.confirmatory import control_outcomes, load_confirmatory_runs
    from replication.experiments.preregistration import confirmatory_specs, load_preregistration
    from replication.publish.second_study import confirmatory_text

    plan_path = _second_plan_path(path)
    plan = load_preregistration(plan_path)
    command = f"replicate confirm --preregistration {plan_path.relative_to(path.parents[2])}"
    if not path.exists():
        try:
            specs = confirmatory_specs(replace(plan, runs_dir=plan_path.parent))
        except ValueError as err:  # a constant it names is not tuned yet
            return confirmatory_text(plan.planned_runs, 0, None, {}, (), "The study", command, str(err)) + "\n"
        complete = sum(s.recorded_complete for s in specs)
        return confirmatory_text(len(specs), complete, None, {}, (), "The study", command) + "\n"
    tests = pd.read_csv(path)
    runs = load_confirmatory_runs(plan, plan_path, plan_path.parent)
    verdicts = confirmatory_text(runs.planned, runs.complete, tests, control_outcomes(plan, tests), runs.deviations)
    return verdicts + "\n\n" + _study_tests(tests)


def _second_reading(path: Path) -> str:
    """What the second study shows and what it could not see
    (:func:`~replication.publish.second_study.second_reading`), from the tables beside ``path``."""
    return second_reading(read_studies(path.parents[1]))


def _preregistration(path: Path) -> str:
    """The first confirmatory study's pre-registration, rendered: every decision, from the committed
    file, with the erratum to its power (its rows recomputed, notebook 13's export)."""
    erratum = _erratum(path.parents[1] / "tables" / "confirmatory_tests.csv")
    recomputed = [] if erratum is None else erratum[erratum["basis"] != ERRATUM_STATED].to_dict("records")
    return _plan_table(path, recomputed)


def _later_preregistration(path: Path) -> str:
    """The second or the deciding study's pre-registration, rendered as the first's (no erratum)."""
    return _plan_table(path, [])


def _plan_table(path: Path, erratum: list[dict[str, object]]) -> str:
    """A pre-registration as a two-column table: every decision, from the committed file."""
    from replication.experiments.preregistration import load_preregistration

    return _block("plan", plan=load_preregistration(path), erratum=erratum)


def _calibration(root: Path) -> str:
    """The positive control's calibration (exploratory), from its runs: each handicap against TD3's
    base on both primaries, and the power at the second plan's seeds."""
    from replication.analysis.calibration import calibration_table, load_calibration
    from replication.experiments.preregistration import load_preregistration

    seeds = len(load_preregistration(root.parent / "confirmatory_second" / "preregistration.yaml").seeds)
    rows = list(calibration_table(load_calibration(root), seeds).itertuples())
    return _block("calibration", rows=rows, seeds=seeds)


def _paper_width(pilot: Path) -> str:
    """What the second study would cost at the TD3 reference's 256-256 width, from the manifests: the
    core-minutes of a seed-run in the pilot at both widths (equal batches, one machine) and in the first
    study's batches, and the study's and its tuning round's runs at that price."""
    from statistics import median

    from replication.experiments.preregistration import load_preregistration
    from replication.experiments.tuning import SECOND
    from replication.experiments.verify import committed_runs

    def cost(folder: Path) -> dict[str, float]:
        runs = committed_runs(folder)
        minutes = [m for r in runs if (m := r.core_minutes) is not None]
        return {"minutes": median(minutes), "runs": len(minutes), "batch": max(r.batch_size for r in runs)}

    plan = load_preregistration(pilot.parent / "confirmatory_second" / "preregistration.yaml")
    narrow, wide = cost(pilot / "td3_64_scaled"), cost(pilot / "td3_256")
    study = cost(pilot.parent / "confirmatory" / "comparison")
    costs = [
        ("the pilot, `td3_64_scaled` (64-64)", narrow),
        ("the pilot, `td3_256` (256-256)", wide),
        ("the first confirmatory study's comparison (64-64)", study),
    ]
    ratio = wide["minutes"] / narrow["minutes"]
    tuning = len(SECOND.spaces) * SECOND.trials * len(SECOND.seeds)
    runs = plan.planned_runs + tuning
    return _block(
        "paper_width",
        costs=costs,
        ratio=ratio,
        planned=plan.planned_runs,
        tuning=tuning,
        trials=SECOND.trials,
        seeds=len(SECOND.seeds),
        high=runs * wide["minutes"] / 60,
        low=runs * study["minutes"] * ratio / 60,
    )


def _interpretations(_: Path) -> str:
    """Every configuration field whose docstring marks it as our interpretation, with its default and
    its docstring, from the code (:func:`~replication.publish.configs.config_frame`)."""
    from replication.domain.agents.config import AgentConfig
    from replication.domain.env.config import EnvConfig
    from replication.experiments.runs import RunConfig
    from replication.publish.configs import config_frame

    rows = []
    for prefix, config in (("env", EnvConfig()), ("agent", AgentConfig()), ("run", RunConfig(episodes=1200))):
        frame = config_frame(config)
        rows += [(prefix, r) for r in frame[frame["source"] == "interpretation"].reset_index().itertuples()]
    return _block("interpretations", rows=rows)


def committed_manifests(data: Path) -> list[Path]:
    """The run manifests under ``data`` that git tracks, sorted: the committed runs, never a local
    run's (an ignored ``data/runs/smoke`` changes no committed table). Every manifest found where git
    tracks none (a copy of the data without its repository)."""
    from replication.common.files import tracked_by_git

    found = sorted(data.rglob("*.manifest.json"))
    return tracked_by_git(found) or found


def _provenance(data: Path) -> str:
    """What trained the committed runs, folder by folder, from their manifests: how many runs had a
    training session on an uncommitted tree (``git_dirty``), and how many sessions name a commit the
    repository's history does not hold. Said, since those runs cannot be retrained from their commit."""

    @functools.cache
    def in_history(commit: str) -> bool:
        found = subprocess.run(["git", "cat-file", "-e", f"{commit}^{{commit}}"], cwd=data, capture_output=True)
        return found.returncode == 0

    folders: dict[str, list[int]] = {}
    for path in committed_manifests(data):
        sessions = json.loads(path.read_text()).get("sessions", [])
        counts = folders.setdefault(path.relative_to(data).parts[0], [0, 0, 0])
        counts[0] += 1
        counts[1] += any(s.get("git_dirty") for s in sessions)
        counts[2] += sum(not in_history(s["git_commit"]) for s in sessions if s.get("git_commit"))
    return _block("provenance", folders=folders)


def _reproducibility(data: Path) -> str:
    """What reproduces byte for byte where, from the manifests: per data folder (a profile's grid under
    ``data/runs``, else a study's folder), its runs by kernel mode and by the CPU that trained them."""
    from replication.experiments.verify import cpu_words

    folders: dict[str, dict[tuple[str, str], int]] = {}
    for path in committed_manifests(data):
        manifest = json.loads(path.read_text())
        parts = path.relative_to(data).parts
        folder = "/".join(parts[:2] if parts[0] == "runs" else parts[:1])
        mode = "SB3 (peer)" if "peer" in manifest else manifest["config"].get("kernels", "native")
        kinds = folders.setdefault(folder, {})
        key = (mode, cpu_words(manifest.get("cpu", {})))
        kinds[key] = kinds.get(key, 0) + 1
    return _block("reproducibility", folders=folders)


def _diagnosis(root: Path) -> str:
    """The diagnosis of ATRTD3's late collapse (exploratory), from its runs under ``root``: per seed,
    each arm's late-window Case-1 share (a collapse marked) and the plastic layer's weight norm at the
    end; the arms whose runs are not all in are left out, and said so; then each confirmatory study's
    collapses (:func:`_collapses`)."""
    from replication.analysis.diagnosis import diagnosis_outcomes, diagnosis_path, final_diagnostics
    from replication.experiments.diagnosis import DIAGNOSES

    diagnosis = DIAGNOSES["first"]
    seeds = [(g, kind) for kind, group in diagnosis.seeds.items() for g in group]
    done = [a for a in diagnosis.arms if all(diagnosis_path(root, a, g).exists() for g in diagnosis.groups)]
    if not done:
        raise FileNotFoundError(0, "no diagnosis arm is complete", str(root))
    finals = final_diagnostics(root, done, diagnosis.groups)
    return _block(
        "diagnosis",
        arms=done,
        seeds=seeds,
        outcomes=diagnosis_outcomes(root, done, diagnosis.groups),
        finals=finals,
        first_low=finals["plastic_norm_first"].min(),
        first_high=finals["plastic_norm_first"].max(),
        missing=[a for a in diagnosis.arms if a not in done],
        collapses=_collapses(root.parent / "tables"),
    )


def _agent_differences(narrow: Path, wide: Path) -> list[tuple[str, str, str]]:
    """The agent settings (but the widths) in which two runs' manifests differ: (field, the first's
    value, the second's, as the page writes them), in field order: the 64-64 diagnosis and the
    deciding one differ in more than width."""
    first, second = (json.loads(path.read_text())["config"]["agent"] for path in (narrow, wide))

    def said(value: object) -> str:
        if value is None:
            return "unset"
        return f"{value:.2g}" if isinstance(value, float) else str(value)

    fields = sorted((set(first) | set(second)) - {"hidden_sizes"})
    return [(f, said(first.get(f)), said(second.get(f))) for f in fields if first.get(f) != second.get(f)]


def _diagnosis_third(root: Path) -> str:
    """The deciding study's weight norms (exploratory), from the full-arm runs under ``root``
    (``replicate diagnose --study third``): per seed of ``DIAGNOSES["third"]``, its late share and
    collapse, the plastic layer's weight norm at the first record and at the end, critic 1's largest
    |Q|, the last record's action saturation and counts, whether its episode and evaluation logs are
    the study's committed run's byte for byte, and the sessions each trained in; beside them, the
    first study's full arm at 64-64 (``data/diagnosis``, where complete). While no run is in, how to
    train them."""
    from replication.analysis.diagnosis import diagnosis_outcomes, diagnosis_path, final_diagnostics
    from replication.experiments.diagnosis import DIAGNOSES
    from replication.experiments.preregistration import confirmatory_specs, last_look, load_preregistration
    from replication.experiments.runs import RunSpec
    from replication.experiments.verify import run_digest

    diagnosis, data = DIAGNOSES["third"], root.parent
    plan_path = data / diagnosis.preregistration.relative_to("data")
    plan = load_preregistration(plan_path)
    study = {
        s.group: s
        for s in confirmatory_specs(replace(plan, runs_dir=plan_path.parent), ["comparison"], look=last_look(plan))
        if s.algorithm == "atrtd3"
    }
    done = [g for g in diagnosis.groups if diagnosis_path(root, "full", g).exists()]
    if not done:
        ready = all(study[g].recorded_complete for g in diagnosis.groups)
        return _block("diagnosis_third", seeds=diagnosis.groups, done=[], ready=ready)
    retrained = {g: replace(study[g], output=root / "full", study="full") for g in done}
    logs = (".csv", ".eval.csv")

    def sessions(spec: RunSpec) -> int | None:
        manifest = spec.path(".manifest.json")
        return len(json.loads(manifest.read_text())["sessions"]) if manifest.exists() else None

    pairs = {
        g: {
            "identical": run_digest(study[g], logs) == run_digest(retrained[g], logs)
            if study[g].path(".csv").exists()
            else None,
            "study_sessions": sessions(study[g]),
            "sessions": sessions(retrained[g]),
        }
        for g in done
    }
    first = DIAGNOSES["first"]
    narrow = data / first.output.relative_to("data")
    narrow_done = all(diagnosis_path(narrow, "full", g).exists() for g in first.groups)
    return _block(
        "diagnosis_third",
        unlike=_agent_differences(
            diagnosis_path(narrow, "full", first.groups[0], ".manifest.json"),
            retrained[done[0]].path(".manifest.json"),
        )
        if narrow_done
        else [],
        seeds=diagnosis.groups,
        done=done,
        outcomes=diagnosis_outcomes(root, ["full"], done),
        finals=final_diagnostics(root, ["full"], done),
        pairs=pairs,
        setting=plan.setting,
        narrow=final_diagnostics(narrow, ["full"], first.groups) if narrow_done else None,
        narrow_seeds=first.groups,
    )


def _collapses(tables: Path) -> list[tuple[str, dict[str, int], dict[str, int]]]:
    """Each confirmatory study's collapses per algorithm of its comparison, and its seeds (notebook
    13's per-seed exports in ``tables``), so that ATRTD3's are read beside TD3's, which has no
    plasticity at all."""
    found = []
    for study, stem in (("first", "confirmatory_endpoints"), ("second", "confirmatory_second_endpoints")):
        path = tables / f"{stem}.csv"
        if path.exists():
            comparison = pd.read_csv(path).query("arm == 'comparison'").groupby("algorithm")["collapsed"]
            found.append((study, comparison.sum().astype(int).to_dict(), comparison.size().to_dict()))
    return found


TABLES: dict[str, tuple[str, Callable[[Path], str]]] = {
    "interpretations": ("replication/domain/agents/config.py", _interpretations),
    "preregistration": ("data/confirmatory/preregistration.yaml", _preregistration),
    "preregistration-second": ("data/confirmatory_second/preregistration.yaml", _later_preregistration),
    "preregistration-third": ("data/confirmatory_third/preregistration.yaml", _later_preregistration),
    "calibration": ("data/calibration", _calibration),
    "paper-width": ("data/pilot", _paper_width),
    "provenance": ("data", _provenance),
    "reproducibility": ("data", _reproducibility),
    "diagnosis": ("data/diagnosis", _diagnosis),
    "diagnosis-third": ("data/diagnosis_third", _diagnosis_third),
    "answer": ("data/tables/held_out_summary.csv", _answer),
    "confirmatory": ("data/tables/confirmatory_tests.csv", _confirmatory_result),
    "confirmatory-second": ("data/tables/confirmatory_second_tests.csv", _second_result),
    "second-reading": ("data/tables/confirmatory_second_tests.csv", _second_reading),
    "readings": ("replication/experiments/readings.py", _readings),
    "claims-quick": ("data/tables/claims.csv", _claims),
    "claims-paper": ("results/paper/tables/claims.csv", _claims),
    "study": ("data/tables/robustness.csv", _study),
    "study-verdicts": ("data/tables/robustness_verdicts.csv", _verdict_grid),
    "study-summary": ("data/tables/robustness.csv", _study_summary),
    "study-claims": ("data/tables/robustness.csv", _study_claims),
    "study-peer": ("data/tables/robustness_peer.csv", _peer),
    "study-peer-words": ("data/tables/robustness_peer.csv", _peer_words),
    "pilot": ("data/tables/pilot_summary.csv", _pilot),
    "pilot-words": ("data/tables/pilot_summary.csv", _pilot_words),
    "base-pilot": ("data/tables/base_pilot_endpoints.csv", _base_pilot),
    "deciding-design": ("data/tables/base_pilot_endpoints.csv", _deciding_design),
    "third-result": ("data/tables/confirmatory_third_endpoints.csv", _third_result),
    "tuning": ("data/tables/tuning_budget.csv", _tuning),
    "tuning-second": ("data/tuning", _tuning_second),
    "tuning-third": ("data/tuning", _tuning_third),
    "held-out-words": ("data/tables/held_out_summary.csv", _held_out_words),
    "held-out-third": ("data/held_out_third", _held_out_third),
    "calibration-third": ("data/calibration_third", _calibration_third),
}
"""Each README table: its source (relative to the repository) and how it is written."""


def render_readme(text: str, root: Path) -> str:
    """``text`` (the README) with every results block rewritten from the data under ``root``."""

    def replace(match: re.Match[str]) -> str:
        name = match["name"]
        if name not in TABLES:
            raise ValueError(f"README block results:{name} has no table; expected one of {list(TABLES)}")
        source, write = TABLES[name]
        try:
            table = write(root / source)
        except FileNotFoundError as err:  # a notebook that exports it has not run
            raise ValueError(
                f"README block results:{name} reads {err.filename}, which does not exist: execute the notebook that "
                "exports it (replicate regenerate --only NAME)"
            ) from None
        return match[1] + "\n" + table + "\n" + match[4]

    return _BLOCK.sub(replace, text)


def rewrite_pages(readme: Path, check: bool = False) -> tuple[list[Path], list[Path]]:
    """Every results block of the README at ``readme`` and of the docs pages beside it
    (``docs/*.md``) rendered from the data (:func:`render_readme`): the pages and the stale ones,
    rewritten unless ``check``. ValueError if there is no README there."""
    from replication.common.files import atomic_write_text

    readme = Path(readme)
    if not readme.is_file():
        raise ValueError(f"no README at {str(readme)!r}; run from the repository root or pass --readme")
    root = readme.resolve().parent
    pages = [readme, *sorted((root / "docs").glob("*.md"))]  # the docs' pages carry results blocks too
    stale = []
    for page in pages:
        text = page.read_text()
        rendered = render_readme(text, root)
        if rendered != text:
            stale.append(page)
            if not check:
                atomic_write_text(page, rendered)
    return pages, stale
