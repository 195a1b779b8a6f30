"""The README's result tables, written from the exported tables (no hand-copied number).

Each table sits between ``<!-- results:NAME -->`` and ``<!-- /results:NAME -->`` in README.md and is
rewritten from its source by ``replicate readme``; ``replicate readme --check`` (and a test) fails
when the README and the data disagree.
"""

from __future__ import annotations

import functools
import json
import re
import subprocess
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import pandas as pd

from replication.analysis.confirmatory import endpoint_label
from replication.analysis.evidence import VERDICT_CODES
from replication.experiments.preregistration import Preregistration
from replication.experiments.profiles import override_words
from replication.experiments.readings import PILOT, READINGS
from replication.publish.second_study import endpoint_value, read_studies, second_reading, two_studies_answer
from replication.publish.study_words import (
    answer_text,
    claims_text,
    confirmatory_answer,
    controls_text,
    held_out_text,
    noise_text,
    peer_text,
    pilot_text,
    side_label,
    summary_text,
)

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


def _number(value: float, digits: int = 1) -> str:
    return f"{value:.{digits}f}".replace("-", "−")


def _claims(path: Path) -> str:
    """The claims report (notebook 08) of one profile: paper, reproduced, 95% interval, verdict."""
    report = pd.read_csv(path)
    lines = ["| claim (paper) | paper | reproduced | 95% CI | verdict |", "|---|---|---|---|---|"]
    for row in report.to_dict("records"):
        interval = f"[{_number(row['95% CI low'])}, {_number(row['95% CI high'])}]"
        undefined = "cross zero" in str(row["notes"])
        verdict = row["verdict"] + (
            " (the reference values cross zero: the relative change is undefined)" if undefined else ""
        )
        lines.append(
            f"| {CLAIM_LABELS[row['claim']]} | {_number(row['paper (%)'], 2)}% | {_number(row['reproduced (%)'])}% "
            f"| {interval} | {verdict} |"
        )
    return "\n".join(lines) + "\n"


def _study(path: Path, readings: tuple[str, ...] = ("base", "paper_like")) -> str:
    """The readings study (notebook 10) in its two main readings: per claim and baseline, ATRTD3's
    probability of improvement with its interval over seeds, the paper's percentage form beside it."""
    table = pd.read_csv(path)
    table = table[table["reading"].isin(readings)]
    lines = [
        "| claim | reading | versus | seeds | P(ATRTD3 better) [95% CI] | change of seed means, % [95% CI] | verdict |",
        "|---|---|---|---|---|---|---|",
    ]
    for v in table.to_dict("records"):
        poi = f"{v['poi']:.2f} [{v['poi_low']:.2f}, {v['poi_high']:.2f}]"
        if v["verdict"] == "inconclusive (baseline near 0)":  # a ratio to a mean near 0: no stable value
            percent = "undefined (baseline near 0)"
        elif pd.notna(v["percent"]):
            percent = f"{_number(v['percent'])} [{_number(v['percent_low'])}, {_number(v['percent_high'])}]"
        else:
            percent = "—"
        lines.append(
            f"| {v['claim']} | {v['reading']} | {v['versus'].upper()} | {v['seeds']} | {poi} | {percent} "
            f"| {v['verdict']} |"
        )
    lines += [
        "",
        "Where the baseline's own 95% interval for its seed mean contains 0, the change in % is a ratio to a "
        "mean that may be 0: it has no stable value (its bootstrap interval need not even contain the "
        "estimate), so none is shown and the claim is inconclusive; P(ATRTD3 better) still is defined.",
    ]
    return "\n".join(lines) + "\n"


GRID_COLUMNS = 4
"""Readings per table of the verdict grid: a claim column and four readings fit the docs' column."""


def _verdict_grid(path: Path) -> str:
    """Claims × readings, the verdicts against DDPG, TD3, RTD3 as one character each: one table per
    :data:`GRID_COLUMNS` readings, so that none is wider than the page."""
    grid = pd.read_csv(path, index_col=0, keep_default_na=False)
    tables = []
    for start in range(0, len(grid.columns), GRID_COLUMNS):
        part = grid.iloc[:, start : start + GRID_COLUMNS]
        lines = ["| claim | " + " | ".join(part.columns) + " |", "|---" * (len(part.columns) + 1) + "|"]
        lines += [f"| {claim} | " + " | ".join(f"`{c}`" for c in row) + " |" for claim, row in part.iterrows()]
        tables.append("\n".join(lines))
    legend = ", ".join(f"`{code}` {name}" for name, code in VERDICT_CODES.items())
    return "\n\n".join(tables) + f"\n\nAgainst DDPG, TD3, RTD3 in that order: {legend}; `·` no such comparison.\n"


def _readings(_: Path) -> str:
    """The readings of the study, from :data:`replication.experiments.readings.READINGS` (the code, not a copy)."""
    lines = [
        "| reading | overrides of the `study` profile | algorithms | seeds | what it asks |",
        "|---|---|---|---|---|",
    ]
    for name, reading in READINGS.items():
        overrides = ", ".join(f"`{o}`" for o in override_words(reading.overrides)) or "(none)"
        algorithms = ", ".join(a.upper() for a in reading.algorithms)
        lines.append(f"| {name} | {overrides} | {algorithms} | {reading.seeds} | {reading.doc} |")
    return "\n".join(lines) + "\n"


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
    lines = ["| reading | our TD3 | measure | seeds | P(our TD3 better) [95% CI] | verdict |", "|---" * 6 + "|"]
    for v in table[table["measure"].isin(PEER_MEASURES)].to_dict("records"):
        lines.append(
            f"| {v['reading']} | {v['ours']} | {v['measure']} | {v['seeds']} | {v['poi']:.2f} [{v['poi_low']:.2f}, "
            f"{v['poi_high']:.2f}] | {v['verdict']} |"
        )
    return "\n".join(lines) + "\n"


def _peer_words(path: Path) -> str:
    """The peer comparison in words (notebook 10's), from its exported table."""
    return peer_text(pd.read_csv(path)) + "\n"


def _pilot(path: Path) -> str:
    """The pilot (notebook 11): per setting, TD3's late-window Case-1 share over seeds, and SB3's."""
    table = pd.read_csv(path)
    lines = [
        "| setting | algorithm | seeds | late share, median [quartiles] | seeds ≥ 0.8 | share at 1,500 "
        "| greedy, last evaluations | what it changes |",
        "|---" * 8 + "|",
    ]
    for v in table.to_dict("records"):
        name = "SB3's TD3" if v["algorithm"] == "sb3_td3" else v["algorithm"].upper()
        lines.append(
            f"| {v['setting']} | {name} | {v['seeds']} | {v['late_success_median']:.2f} [{v['late_success_q25']:.2f}, "
            f"{v['late_success_q75']:.2f}] | {v['seeds_learned']} | {v['success_at_1500_median']:.2f} "
            f"| {v['eval_success_median']:.2f} | {PILOT[v['setting']].doc} |"
        )
    return "\n".join(lines) + "\n"


def _base_pilot(path: Path) -> str:
    """The base pilot of the deciding study (notebook 11's exports)."""
    from replication.publish.base_pilot import read_base_pilot

    return read_base_pilot(path)


def _pilot_words(path: Path) -> str:
    """The pilot's answer in words (notebook 11's), from its exported tables."""
    contrasts = path.with_name("pilot_contrasts.csv")
    return pilot_text(pd.read_csv(path), pd.read_csv(contrasts) if contrasts.exists() else pd.DataFrame()) + "\n"


def _tuning(path: Path) -> str:
    """The equal-budget tuning (notebook 12): each algorithm's trials, its best value on the tuning
    seeds and its tuned constants beside the defaults."""
    budget = pd.read_csv(path)
    constants = pd.read_csv(path.with_name("tuning_constants.csv"))
    lines = [
        "| algorithm | trials × seeds | best value (tuning seeds) | tuned constants (default → tuned) |",
        "|---" * 4 + "|",
    ]
    for v in budget.to_dict("records"):
        mine = constants[constants["algorithm"] == v["algorithm"]]
        values = ", ".join(
            f"{r['setting'].split('.')[-1]} {r['default']:.3g} → {r['tuned']:.3g}" for _, r in mine.iterrows()
        )
        lines.append(
            f"| {v['algorithm'].upper()} | {v['complete trials']} × {v['seeds per trial']} | {v['best value']:.2f} "
            f"| {values} |"
        )
    return "\n".join(lines) + "\n"


def _tuning_second(root: Path) -> str:
    """The second tuning round, from its database: each search's complete trials (of the round's
    budget), its best value and trial on the round's seeds, and its trial 0 (the first round's best)
    beside its best."""
    from replication.experiments.tuning import SECOND, TUNING_SETTING, open_study

    lines = [
        "| algorithm | complete trials × seeds | trial 0 (first-round best) | best (trial) | trial 0 → best |",
        "|---" * 5 + "|",
    ]
    for algorithm in SECOND.spaces:
        try:
            study = open_study(root / "tuning.sqlite3", algorithm, TUNING_SETTING, SECOND)
        except ValueError:
            lines.append(f"| {algorithm.upper()} | 0 of {SECOND.trials} × {len(SECOND.seeds)} | | | not begun |")
            continue
        done = [t for t in study.trials if t.state.name == "COMPLETE"]
        first = next((t for t in done if t.number == 0), None)
        best = max(done, key=lambda t: (t.value, -t.number)) if done else None
        settings = (
            ", ".join(
                f"{name.split('.')[-1]} {first.params[name]:.3g} → {best.params[name]:.3g}" for name in best.params
            )
            if first and best
            else ""
        )
        lines.append(
            f"| {algorithm.upper()} | {len(done)} of {SECOND.trials} × {len(SECOND.seeds)} | "
            f"{f'{first.value:.3f}' if first else ''} | "
            f"{f'{best.value:.3f} ({best.number})' if best else ''} | {settings} |"
        )
    return "\n".join(lines) + "\n"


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
    """The answer, from the strongest evidence committed: both confirmatory studies', the second
    deciding (:func:`~replication.publish.second_study.two_studies_answer`), once notebook 13 has
    exported the second's tests (it does only when every planned run is in); the first's alone
    (:func:`~replication.publish.study_words.answer_text`) before; the held-out comparison's before
    either."""
    from replication.experiments.preregistration import load_preregistration

    plan_path = _plan_path(path)
    plan = load_preregistration(plan_path) if plan_path.exists() else None
    tests_path = path.with_name("confirmatory_tests.csv")
    tests = pd.read_csv(tests_path) if tests_path.exists() else None
    erratum = _erratum(path)
    if plan is not None and tests is not None and path.with_name("confirmatory_second_tests.csv").exists():
        return two_studies_answer(read_studies(path.parents[1]))
    contrasts = pd.read_csv(path.with_name("held_out_contrasts.csv"))
    return answer_text(pd.read_csv(path), contrasts, plan, tests, erratum) + "\n"


def answer(root: Path) -> str:
    """The answer that ``replicate readme`` writes into the README and the docs' front page, from the
    tables committed under ``root``."""
    return _answer(Path(root) / TABLES["answer"][0])


def _test_label(family: str, x: str, y: str) -> str:
    """A test's row label: "primary: ATRTD3 − TD3"; a control's sides name it already
    ("positive control (TD3) − TD3")."""
    sides = f"{side_label(x)} − {side_label(y)}"
    return sides if family.endswith("control") else f"{family.replace('_', ' ')}: {sides}"


def _tests_table(rows: pd.DataFrame) -> list[str]:
    """Confirmatory tests (notebook 13's export), one row each: the per-seed difference x − y with its
    interval, both IQMs, the corrected one-sided p where the plan has a superiority test, the
    corrected Wilcoxon p, TOST's p and the verdict."""
    one_sided = "p_superiority_adjusted" in rows.columns and bool(rows["p_superiority_adjusted"].notna().any())
    extra = ("one-sided p (corrected) | ", "---|") if one_sided else ("", "")
    lines = [
        f"| test: x − y | seeds | mean difference [95% BCa CI] | IQM x / y | {extra[0]}Wilcoxon p (corrected) "
        "| TOST p (margin) | verdict |",
        f"|---|---|---|---|{extra[1]}---|---|---|",
    ]
    for r in rows.itertuples():
        e = r.endpoint
        low, mean, high = (endpoint_value(v, e, "+") for v in (r.low, r.mean_difference, r.high))
        superiority = ""
        if one_sided:
            superiority = "– | " if pd.isna(r.p_superiority_adjusted) else f"{r.p_superiority_adjusted:.2g} | "
        lines.append(
            f"| {_test_label(r.family, r.x, r.y)} | {r.seeds} | {mean} [{low}, "
            f"{high}] | {endpoint_value(r.iqm_x, e)} / {endpoint_value(r.iqm_y, e)} | {superiority}{r.p_adjusted:.2g} "
            f"| {r.tost_p:.2g} (±{r.margin:g}) | {r.verdict} |"
        )
    return lines


def _confirmatory_result(path: Path) -> str:
    """The confirmatory study's result for its docs page: the answer's verdict lines, then every
    pre-registered test, endpoint by endpoint, from notebook 13's export and the plan."""
    from replication.experiments.preregistration import load_preregistration

    plan = load_preregistration(_plan_path(path))
    tests = pd.read_csv(path)
    lines = [confirmatory_answer(plan, tests, _erratum(path))]  # the verdict lines
    for endpoint, rows in tests.groupby("endpoint", sort=False):
        lines += ["", f"On the {endpoint_label(str(endpoint))}:", "", *_tests_table(rows)]
    return "\n".join(lines) + "\n"


def _second_result(path: Path) -> str:
    """The second study's result for its docs page, from notebook 13's export ``path``: until it
    exists (every planned run in), how many runs are complete and that nothing is read before (no
    interim look); then the verdicts in the plan's words (with the deviations its runs' manifests
    show) and every pre-registered test, endpoint by endpoint."""
    import json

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
        manifests = [s.path(".manifest.json") for s in specs]
        complete = sum(m.exists() and json.loads(m.read_text()).get("status") == "complete" for m in manifests)
        return confirmatory_text(len(specs), complete, None, {}, (), "The study", command) + "\n"
    tests = pd.read_csv(path)
    runs = load_confirmatory_runs(plan, plan_path, plan_path.parent)
    lines = [confirmatory_text(runs.planned, runs.complete, tests, control_outcomes(plan, tests), runs.deviations)]
    for endpoint, rows in tests.groupby("endpoint", sort=False):
        lines += ["", f"On the {endpoint_label(str(endpoint))}:", "", *_tests_table(rows)]
    return "\n".join(lines) + "\n"


def _second_reading(path: Path) -> str:
    """What the second study shows and what it could not see
    (:func:`~replication.publish.second_study.second_reading`), from the tables beside ``path``."""
    return second_reading(read_studies(path.parents[1]))


def _erratum_rows(erratum: pd.DataFrame | None) -> list[tuple[str, str]]:
    """The plan table's erratum rows: its power recomputed (notebook 13), with the Monte-Carlo error."""
    if erratum is None:
        return []
    return [
        (
            f"erratum: the power, recomputed on {r.basis}",
            f"{r.power:.2f} ± {r.mc_error:.3f} at {r.seeds} seeds ({r.simulations:,} simulated studies; "
            f"per-seed SD {r.sd:.3f})",
        )
        for r in erratum.iloc[1:].itertuples()
    ]


def _preregistration(path: Path) -> str:
    """The first confirmatory study's pre-registration, rendered: every decision, from the committed
    file, with the erratum to its power."""
    return _plan_table(path, _erratum_rows(_erratum(path.parents[1] / "tables" / "confirmatory_tests.csv")))


def _second_preregistration(path: Path) -> str:
    """The second confirmatory study's pre-registration, rendered as the first's."""
    return _plan_table(path, [])


def _calibration(root: Path) -> str:
    """The positive control's calibration (exploratory), from its runs: each handicap against TD3's
    base on both primaries, and the power at the second plan's seeds."""
    from replication.analysis.calibration import calibration_table, load_calibration
    from replication.analysis.confirmatory import endpoint_label
    from replication.experiments.preregistration import load_preregistration

    plan = load_preregistration(root.parent / "confirmatory_second" / "preregistration.yaml")
    table = calibration_table(load_calibration(root), len(plan.seeds))
    lines = [
        f"| learning rates moved (log space, tuned → defaults) | endpoint | seeds worse | mean difference | SD | "
        f"power at {len(plan.seeds)} seeds |",
        "|---|---|---|---|---|---|",
    ]
    for r in table.itertuples():
        digits = 3 if r.endpoint == "late_success" else 0
        lines.append(
            f"| {r.fraction:.0%} | {endpoint_label(r.endpoint)} | {r.seeds_worse} of {r.seeds} | "
            f"{r.mean_difference:+.{digits}f} | {r.sd:.{digits}f} | {r.power:.2f} ± {r.mc_error:.3f} |"
        )
    return "\n".join(lines) + "\n"


def _paper_width(pilot: Path) -> str:
    """What the second study would cost at the TD3 reference's 256-256 width, from the manifests: the
    core-minutes of a seed-run in the pilot at both widths (equal batches, one machine) and in the first
    study's batches, and the study's and its tuning round's runs at that price."""
    from statistics import median

    from replication.experiments.preregistration import load_preregistration
    from replication.experiments.tuning import SECOND
    from replication.experiments.verify import committed_runs

    def cost(folder: Path) -> tuple[float, int, int]:
        runs = committed_runs(folder)
        minutes = [m for r in runs if (m := r.core_minutes) is not None]
        return median(minutes), len(minutes), max(r.batch_size for r in runs)

    plan = load_preregistration(pilot.parent / "confirmatory_second" / "preregistration.yaml")
    narrow, wide = cost(pilot / "td3_64_scaled"), cost(pilot / "td3_256")
    study = cost(pilot.parent / "confirmatory" / "comparison")
    rows = [
        ("the pilot, `td3_64_scaled` (64-64)", narrow),
        ("the pilot, `td3_256` (256-256)", wide),
        ("the first confirmatory study's comparison (64-64)", study),
    ]
    lines = ["| runs | core-minutes a seed-run (median) | runs timed | seeds a batch |", "|---|---|---|---|"]
    lines += [f"| {name} | {m:.1f} | {n} | {b} |" for name, (m, n, b) in rows]
    ratio = wide[0] / narrow[0]
    tuning = len(SECOND.spaces) * SECOND.trials * len(SECOND.seeds)
    runs = plan.planned_runs + tuning
    low, high = runs * study[0] * ratio / 60, runs * wide[0] / 60
    return (
        "\n".join(lines)
        + f"\n\nIn equal batches a 256-256 seed-run costs {ratio:.1f} times a 64-64 one. The second study at that "
        f"width is its {plan.planned_runs} runs and a tuning round at that width ({tuning} runs: both algorithms' "
        f"{SECOND.trials} trials × {len(SECOND.seeds)} seeds): {runs} seed-runs, about {high:,.0f} core-hours at the "
        f"pilot's price, or {low:,.0f} if large batches save as much at 256-256 as at 64-64 (an extrapolation).\n"
    )


def _alpha_words(plan: Preregistration) -> str:
    """The plan's α, its tests' sides and its corrections."""
    sides = (
        "; one-sided superiority tests of the primaries, beside two-sided ones" if plan.superiority else " two-sided"
    )
    corrections = (
        f"{plan.primary_correction} over the primary tests, {plan.secondary_correction} over the secondary ones"
    )
    return f"{plan.alpha:g}{sides}; {corrections}"


def _power_words(plan: Preregistration) -> str:
    """The plan's stated power at its seed count: one number, or one per primary."""
    stated, n = plan.power["table"][len(plan.seeds)], len(plan.seeds)
    values = ", ".join(f"{k} {v:.2f}" for k, v in stated.items()) if isinstance(stated, dict) else f"{stated:.2f}"
    return f"{values} at {n} seeds (target {plan.power['target']:g}; {plan.power['simulations']} simulated studies)"


def _plan_table(path: Path, erratum: list[tuple[str, str]]) -> str:
    """A pre-registration as a two-column table: every decision, from the committed file."""
    from replication.experiments.preregistration import load_preregistration

    plan = load_preregistration(path)
    seeds = f"{plan.seeds[0]}–{plan.seeds[-1]} ({len(plan.seeds)} per arm)"
    endpoints = lambda es: "; ".join(  # noqa: E731
        f"{e.name} (smallest effect {e.smallest_effect:g}, equivalence margin ±{e.margin:g}, "
        f"{'higher' if e.higher_is_better else 'lower'} is better)"
        for e in es
    )
    rows = [
        ("question", plan.question),
        ("setting", f"`{plan.setting}`, constants `{plan.constants}`"),
        ("seeds", seeds),
        ("primary comparison", f"{plan.primary[0]} vs {plan.primary[1]}, on {endpoints(plan.endpoints)}"),
        (
            "secondary",
            (", ".join(f"{a} vs {b}" for a, b in plan.secondary) or f"{plan.primary[0]} vs {plan.primary[1]}")
            + f"; endpoints {endpoints(plan.secondary_endpoints)}",
        ),
        ("α and corrections", _alpha_words(plan)),
        *((("ties", f"{plan.ties} (decision: ties)"),) if plan.ties != "floating-point" else ()),
        ("power", _power_words(plan)),
        *erratum,
        *(
            (name.replace("_", " "), f"{c.why}; seeds from {plan.seeds[0] + c.seed_offset}")
            for name, c in plan.controls.items()
        ),
        *((f"decision: {k}", v) for k, v in plan.decisions.items()),
        ("output", f"`{plan.runs_dir}`"),
    ]
    lines = ["| | |", "|---|---|", *(f"| {k} | {v} |" for k, v in rows)]
    return "\n".join(lines) + "\n"


def _interpretations(_: Path) -> str:
    """Every configuration field whose docstring marks it as our interpretation, with its default and
    its docstring, from the code (:func:`~replication.publish.configs.config_frame`)."""
    from replication.domain.agents.config import AgentConfig
    from replication.domain.env.config import EnvConfig
    from replication.experiments.runs import RunConfig
    from replication.publish.configs import config_frame

    lines = ["| field | default | what it is, and why |", "|---|---|---|"]
    for prefix, config in (("env", EnvConfig()), ("agent", AgentConfig()), ("run", RunConfig(episodes=1200))):
        frame = config_frame(config)
        for row in frame[frame["source"] == "interpretation"].reset_index().itertuples():
            what = str(row.description).replace("|", "\\|")
            lines.append(f"| `{prefix}.{row.field}` | `{row.value}` | {what} |")
    return "\n".join(lines) + "\n"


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
    lines = ["| data | runs | runs with a session on an uncommitted tree | sessions at a commit not in the history |"]
    lines.append("|---|---|---|---|")
    lines += [f"| `data/{name}` | {n} | {dirty} | {lost} |" for name, (n, dirty, lost) in folders.items()]
    return "\n".join(lines) + "\n"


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
    where = {
        "portable": "on any x86-64 CPU with AVX2",
        "native": "on the CPU kind that trained them, with its kernels",
        "SB3 (peer)": "not promised (Stable-Baselines3's own training)",
    }
    lines = ["| data | runs | kernels | trained on | bytes repeat |", "|---|---|---|---|---|"]
    for folder, kinds in folders.items():
        for (mode, cpu), n in kinds.items():
            lines.append(f"| `data/{folder}` | {n} | {mode} | {cpu} | {where[mode]} |")
    return "\n".join(lines) + "\n"


def _diagnosis(root: Path) -> str:
    """The diagnosis of ATRTD3's late collapse (exploratory), from its runs under ``root``: per seed,
    each arm's late-window Case-1 share (a collapse marked) and the plastic layer's weight norm at the
    end; the arms whose runs are not all in are left out, and said so."""
    from replication.analysis.diagnosis import diagnosis_outcomes, final_diagnostics
    from replication.experiments.diagnosis import DIAGNOSIS_ARMS, DIAGNOSIS_SEEDS
    from replication.experiments.runs import run_file_name

    seeds = [*DIAGNOSIS_SEEDS["collapsed"], *DIAGNOSIS_SEEDS["kept"]]
    done = [
        a
        for a in DIAGNOSIS_ARMS
        if all((root / a / "study" / f"group{g}" / run_file_name("atrtd3", ".csv")).exists() for g in seeds)
    ]
    if not done:
        raise FileNotFoundError(0, "no diagnosis arm is complete", str(root))
    outcomes, finals = diagnosis_outcomes(root, done, seeds), final_diagnostics(root, done, seeds)
    kind = {g: k for k, group in DIAGNOSIS_SEEDS.items() for g in group}
    header = "| seed (in the study) | " + " | ".join(f"`{a}`" for a in done) + " |"
    rule = "|---|" + "---|" * len(done)
    shares, norms = (
        ["Late-window Case-1 share:", "", header, rule],
        ["Plastic layer's weight norm at the end:", "", header, rule],
    )
    for g in seeds:
        share = [f"{outcomes.loc[(a, g), 'late_success']:.2f}" for a in done]
        marked = [
            f"{v} (collapsed)" if outcomes.loc[(a, g), "collapsed"] else v for a, v in zip(done, share, strict=True)
        ]
        shares.append(f"| {g} ({kind[g]}) | " + " | ".join(marked) + " |")
        norms.append(
            f"| {g} ({kind[g]}) | " + " | ".join(f"{finals.loc[(a, g), 'plastic_norm_last']:,.0f}" for a in done) + " |"
        )
    lines = [*shares, "", *norms]
    missing = [a for a in DIAGNOSIS_ARMS if a not in done]
    note = f"\n\nNot yet trained in full: {', '.join(f'`{a}`' for a in missing)}." if missing else ""
    first = finals["plastic_norm_first"]
    return (
        "\n".join(lines)
        + f"\n\nAt the first record every arm's norm is {first.min():.1f}–{first.max():.1f}.{note}"
        + _collapses_beside(root.parent / "tables")
        + "\n"
    )


def _collapses_beside(tables: Path) -> str:
    """Each confirmatory study's collapses per arm of its comparison (notebook 13's per-seed exports
    in ``tables``), so that ATRTD3's are read beside TD3's, which has no plasticity at all."""
    said = []
    for study, stem in (("first", "confirmatory_endpoints"), ("second", "confirmatory_second_endpoints")):
        path = tables / f"{stem}.csv"
        if not path.exists():
            continue
        comparison = pd.read_csv(path).query("arm == 'comparison'").groupby("algorithm")["collapsed"]
        counts = comparison.sum().astype(int).to_dict()
        n = comparison.size()
        said.append(f"{study}: ATRTD3 {counts['atrtd3']} of {n['atrtd3']}, TD3 {counts['td3']} of {n['td3']}")
    return (
        "\n\nSeeds that collapsed (the same definition) in each confirmatory study's comparison, "
        + "; ".join(said)
        + " (TD3 has no plasticity at all)."
        if said
        else ""
    )


TABLES: dict[str, tuple[str, Callable[[Path], str]]] = {
    "interpretations": ("replication/domain/agents/config.py", _interpretations),
    "preregistration": ("data/confirmatory/preregistration.yaml", _preregistration),
    "preregistration-second": ("data/confirmatory_second/preregistration.yaml", _second_preregistration),
    "calibration": ("data/calibration", _calibration),
    "paper-width": ("data/pilot", _paper_width),
    "provenance": ("data", _provenance),
    "reproducibility": ("data", _reproducibility),
    "diagnosis": ("data/diagnosis", _diagnosis),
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
    "tuning": ("data/tables/tuning_budget.csv", _tuning),
    "tuning-second": ("data/tuning", _tuning_second),
    "held-out-words": ("data/tables/held_out_summary.csv", _held_out_words),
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
