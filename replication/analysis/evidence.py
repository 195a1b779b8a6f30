"""Does ATRTD3 help? The readings study's evidence, with seeds as the unit (issue 11).

Every run (reading × algorithm × seed) is reduced to one number per measure (:func:`seed_table`);
every comparison of ATRTD3 with a baseline is paired by seed (the algorithms share each seed's
initial model) and its 95% interval comes from a bootstrap over seeds (:func:`compare`). Beside
the paper's percentage form (here the change of the seed means, the robust form of it) stand the
median of per-seed changes, the absolute difference and the probability of improvement of
Agarwal et al. (2021). Convergence speed and the evaluation episodes are ours: the paper states
its headline ("convergence speed and precision") but defines no measure of either.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

from replication.analysis.claims import claimed
from replication.analysis.stats import bootstrap_interval, iqm, probability_of_improvement, verdict
from replication.common.names import ALGORITHM_NAMES, BASELINES
from replication.domain.metrics import (
    LATE_FRACTION,
    improvement,
    joint_stability,
    joint_velocity_statistics,
    late_window,
    rolling_successes,
    skill_level,
)
from replication.experiments.readings import PEER, PEER_READINGS, READINGS, TRAINED_READINGS, peer_specs, study_specs
from replication.experiments.runs import RunSpec, read_log

__all__ = [
    "COMPARISON_STATUS",
    "MEASURES",
    "ROLLING_WINDOW",
    "STUDY_CLAIMS",
    "VERDICT_CODES",
    "Measure",
    "compare",
    "comparison_status",
    "control_table",
    "episodes_to_share",
    "evidence_table",
    "load_study_runs",
    "peer_table",
    "seed_table",
    "verdict_grid",
]

ROLLING_WINDOW = 100
"""Episodes of the rolling Case-1 share that convergence speed is read from (ours)."""

EVAL_LAST = 5
"""The evaluations (the last ones of a run) averaged into its evaluation measures (ours)."""


def episodes_to_share(success: ArrayLike, share: float, window: int = ROLLING_WINDOW) -> float:
    """Convergence speed (ours): the episode at which the Case-1 share over the last ``window``
    episodes first reaches ``share``; +inf when it never does (censored at the run's length).
    Only full windows count, so the earliest possible value is ``window``."""
    success = np.asarray(success, dtype=np.float64)
    if success.ndim != 1:
        raise ValueError(f"episodes_to_share needs one run's successes, got shape {success.shape}")
    if not 0 < share <= 1:
        raise ValueError(f"share must be in (0, 1], got {share!r}")
    counts = rolling_successes(success, window)  # episodes window … n; none in a run shorter than it
    reached = np.flatnonzero(counts >= share * window - 1e-9)
    return float(reached[0] + window) if reached.size else float("inf")


def _run_measures(log: pd.DataFrame, evaluations: pd.DataFrame | None, fraction: float) -> dict[str, float]:
    late = late_window(log, fraction)
    joints = joint_velocity_statistics(late)
    row = {
        "late_score": float(late["average_score"].mean()),
        "late_final_distance": float(late["final_distance"].mean()),
        "late_final_distance_variance": float(late["final_distance"].var(ddof=0)),
        "late_success": float(late["success"].mean()),
        "skill_level": skill_level(joints),
        "joint_stability": joint_stability(joints),
        "episodes_to_50": episodes_to_share(log["success"], 0.5),
        "episodes_to_90": episodes_to_share(log["success"], 0.9),
        "success_auc": float(log["success"].mean()),
        "distance_auc": float(log["final_distance"].mean()),
        "rebirths": float(log["rebirths"].sum()),
    }
    if evaluations is not None and len(evaluations):
        last = evaluations[evaluations["env_steps"].isin(sorted(evaluations["env_steps"].unique())[-EVAL_LAST:])]
        row["eval_success"] = float(last["success"].mean())
        row["eval_final_distance"] = float(last["final_distance"].mean())
    return row


def load_study_runs(
    root: str | Path = "data/studies", readings: Iterable[str] | None = None, seeds: list[int] | None = None
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The study's episode logs and evaluation logs (two long frames with reading, algorithm and
    group columns), of every complete run of ``readings`` (default: the trained ones,
    :data:`~replication.experiments.readings.TRAINED_READINGS`) under ``root``.

    A run not trained yet is left out (:func:`seed_table` counts the seeds each comparison has)."""
    names = list(readings or TRAINED_READINGS)
    specs = study_specs(names, seeds, root) + peer_specs([r for r in PEER_READINGS if r in names], seeds, root)
    return load_complete_runs(specs, "reading", f"no complete study run under {root}; train them with: replicate study")


def load_complete_runs(specs: Iterable[RunSpec], label: str, missing: str) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The episode logs and evaluation logs of those of ``specs`` that are complete (two long frames
    with ``label`` (each spec's study), algorithm and group columns); ValueError ``missing`` if none is."""
    logs, evaluations = [], []
    for spec in specs:
        if not spec.path(".csv").exists():
            continue
        keys = {label: spec.study, "algorithm": spec.algorithm, "group": spec.group}
        logs.append(read_log(spec.path(".csv")).assign(**keys))
        if spec.path(".eval.csv").exists():
            evaluations.append(pd.read_csv(spec.path(".eval.csv")).assign(**keys))
    if not logs:
        raise ValueError(missing)
    frame = pd.concat(logs, ignore_index=True)
    return frame, pd.concat(evaluations, ignore_index=True) if evaluations else frame.iloc[:0]


def seed_table(
    logs: pd.DataFrame, evaluations: pd.DataFrame | None = None, fraction: float = LATE_FRACTION
) -> pd.DataFrame:
    """One row per run (index reading, algorithm, group), one column per measure of :data:`MEASURES`."""
    keys = ["reading", "algorithm", "group"]
    evals = dict(iter(evaluations.groupby(keys))) if evaluations is not None and len(evaluations) else {}
    rows = []
    for key, log in logs.groupby(keys, sort=False):
        rows.append({**dict(zip(keys, key, strict=True)), **_run_measures(log, evals.get(key), fraction)})
    order = {name: i for i, name in enumerate(READINGS)} | {name: i for i, name in enumerate(ALGORITHM_NAMES)}
    table = pd.DataFrame(rows).set_index(keys)
    return table.sort_index(key=lambda level: level.map(order) if level.name != "group" else level)


@dataclass(frozen=True)
class Measure:
    """A per-seed measure: its column in :func:`seed_table`, its direction, and how it reads."""

    column: str
    higher_is_better: bool
    label: str


MEASURES = {
    m.column: m
    for m in (
        Measure("late_score", True, "late-window mean average score"),
        Measure("late_final_distance_variance", False, "late-window variance of the final distance"),
        Measure("late_final_distance", False, "late-window mean final distance (m)"),
        Measure("late_success", True, "late-window Case-1 share"),
        Measure("skill_level", False, "Σ|mean ω| over the late window (rad/s)"),
        Measure("joint_stability", False, "Σ var ω over the late window"),
        Measure("episodes_to_50", False, "episodes to a rolling Case-1 share of 50%"),
        Measure("episodes_to_90", False, "episodes to a rolling Case-1 share of 90%"),
        Measure("success_auc", True, "Case-1 share over all training episodes (area under the curve)"),
        Measure("distance_auc", False, "mean final distance over all training episodes (m)"),
        Measure("eval_success", True, "Case-1 share of the last evaluations"),
        Measure("eval_final_distance", False, "final distance of the last evaluations (m)"),
    )
}
"""The measures the study compares, by seed-table column."""


def compare(
    ours: ArrayLike, other: ArrayLike, higher_is_better: bool, n_resamples: int = 2000, seed: int = 0
) -> dict[str, Any]:
    """ATRTD3 against one baseline on one measure, paired by seed (``ours[i]`` and ``other[i]`` are the
    same seed). Intervals: percentile bootstrap over seeds, resampled jointly.

    - ``percent``: the paper's relative change, of the seed means (:func:`~replication.domain.metrics.improvement`);
      ``near_zero``: the baseline's own interval for its mean contains 0, so the percentage is
      ill-defined (reported, never a verdict);
    - ``median_percent``: the median of per-seed relative changes;
    - ``difference``: mean of ours − other (absolute, in the measure's unit);
    - ``poi``: P(ATRTD3 better than the baseline) of Agarwal et al., over the two sets of seeds;
    - ``iqm_ours`` / ``iqm_other``: interquartile means.

    Censored values (+inf: never reached) take part in ``poi`` and ``median_percent`` only.
    """
    x, y = np.asarray(ours, dtype=np.float64), np.asarray(other, dtype=np.float64)
    if x.shape != y.shape or x.ndim != 1 or len(x) == 0:
        raise ValueError(f"compare needs two equally long lists of per-seed values, got {x.shape} and {y.shape}")
    sign = 1.0 if higher_is_better else -1.0
    finite = bool(np.isfinite(x).all() and np.isfinite(y).all())

    def interval(samples: list[np.ndarray], statistic: Any) -> tuple[float, float]:
        return bootstrap_interval(samples, statistic, n_resamples, seed=seed, vectorized=True)

    def percent(a: np.ndarray, b: np.ndarray, axis: int = -1) -> Any:
        return improvement(a.mean(axis=axis), b.mean(axis=axis), higher_is_better)

    def better(a: np.ndarray, b: np.ndarray, axis: int = -1) -> Any:  # P(X > Y), every resample at once
        a, b = sign * np.moveaxis(a, axis, -1)[..., :, None], sign * np.moveaxis(b, axis, -1)[..., None, :]
        return ((a > b) + 0.5 * (a == b)).mean(axis=(-2, -1))

    out: dict[str, Any] = {
        "seeds": len(x),
        "censored_ours": int(np.isinf(x).sum()),
        "censored_other": int(np.isinf(y).sum()),
    }
    out["iqm_ours"], out["iqm_other"] = (iqm(x), iqm(y)) if finite else (np.nan, np.nan)
    with np.errstate(invalid="ignore"):  # inf − inf of two censored seeds
        out["median_percent"] = float(np.median(improvement(x, y, higher_is_better)))
    out["poi"] = probability_of_improvement(sign * x, sign * y)
    out["poi_low"], out["poi_high"] = interval([x, y], better)
    if finite:
        out["percent"] = float(percent(x, y))
        out["percent_low"], out["percent_high"] = interval([x, y], percent)
        out["difference"] = float((x - y).mean())
        out["difference_low"], out["difference_high"] = interval([x - y], np.mean)
        low, high = interval([y], np.mean)
        out["near_zero"] = bool(low <= 0 <= high)
    else:
        out.update(percent=np.nan, percent_low=np.nan, percent_high=np.nan, near_zero=False)
        out.update(difference=np.nan, difference_low=np.nan, difference_high=np.nan)
    return out


STUDY_CLAIMS: dict[str, tuple[str, str, float | None]] = {
    "score_improvement": ("late_score", "at_least", claimed("score_improvement")),
    "stability_improvement": ("late_final_distance_variance", "at_least", claimed("stability_improvement")),
    "stability_improvement (reading 2)": ("late_final_distance", "at_least", claimed("stability_improvement")),
    "skill_level_improvement": ("skill_level", "more_than", claimed("skill_level_improvement")),
    "joint_stability_improvement": ("joint_stability", "more_than", claimed("joint_stability_improvement")),
    "convergence to 50%": ("episodes_to_50", "better", None),
    "convergence to 90%": ("episodes_to_90", "better", None),
    "learning over the run": ("success_auc", "better", None),
    "late success": ("late_success", "better", None),
    "evaluation success": ("eval_success", "better", None),
    "evaluation precision": ("eval_final_distance", "better", None),
}
"""What the study asks of ATRTD3 against each baseline: the paper's percentage claims (measure, kind,
claimed %; readings of :mod:`replication.analysis.paper`' claims report), and the paper's headline
("convergence speed and precision") as measures of ours with kind "better": is ATRTD3 better?"""


def _verdict(kind: str, claimed: float | None, row: dict[str, Any]) -> str:
    if kind == "better":  # the probability of improvement decides: 0.5 is no difference
        if row["poi_low"] > 0.5:
            return "ATRTD3 better"
        return "ATRTD3 worse" if row["poi_high"] < 0.5 else "no difference shown"
    if row["near_zero"] or not np.isfinite(row["percent_low"]):
        return "inconclusive (baseline near 0)"
    assert claimed is not None
    return verdict(kind, claimed, row["percent_low"], row["percent_high"])


def _baseline_runs(seeds: pd.DataFrame, reading: str, algorithm: str) -> pd.DataFrame | None:
    """``algorithm``'s runs (index group) in ``reading``, or in the base reading when ``reading`` changes
    nothing ``algorithm`` uses and does not train it (:meth:`Reading.borrows`: the same runs); None if neither."""
    for source in (reading, "base") if READINGS[reading].borrows(algorithm) else (reading,):
        key = (source, algorithm)
        if key in seeds.index.droplevel("group"):
            return seeds.xs(key, level=("reading", "algorithm"))
    return None


def control_table(seeds: pd.DataFrame, n_resamples: int = 2000, seed: int = 0) -> pd.DataFrame:
    """ATRTD3 of the base reading against each ATRTD3-only reading (a mechanism off, or the sham), paired
    by seed, on every measure: ``poi`` is P(the full ATRTD3 better than the control), so 0.5 means
    the mechanism makes no difference."""
    rows = []
    base = seeds.xs(("base", "atrtd3"), level=("reading", "algorithm"))
    for reading, spec in READINGS.items():
        if spec.algorithms != ("atrtd3",) or (reading, "atrtd3") not in seeds.index.droplevel("group"):
            continue
        control = seeds.xs((reading, "atrtd3"), level=("reading", "algorithm"))
        for measure, row in _every_measure(base, control, n_resamples, seed):
            verdict_text = _verdict("better", None, row).replace("ATRTD3", "full ATRTD3")
            rows.append({"control": reading, "measure": measure.label, **row, "verdict": verdict_text})
    return pd.DataFrame(rows)


def _every_measure(
    ours: pd.DataFrame, other: pd.DataFrame, n_resamples: int, seed: int
) -> Iterator[tuple[Measure, dict[str, Any]]]:
    """:func:`compare` of two seed tables (index group) on every measure both have, paired by seed."""
    paired = pd.merge(ours, other, left_index=True, right_index=True, suffixes=("_ours", "_other"))
    for column, measure in MEASURES.items():
        if f"{column}_ours" in paired and f"{column}_other" in paired:
            mine, theirs = paired[f"{column}_ours"], paired[f"{column}_other"]
            yield measure, compare(mine, theirs, measure.higher_is_better, n_resamples, seed)


def peer_table(seeds: pd.DataFrame, n_resamples: int = 2000, seed: int = 0) -> pd.DataFrame:
    """Our TD3 against Stable-Baselines3's (:mod:`replication.experiments.peer`) in each reading the peer trained
    in, paired by seed, on every measure: ours as the study trains it, and in the base reading also
    ours without the reward rewrite (the ``no_rewrite`` reading: what SB3 learns from). ``poi`` is
    P(our TD3 better than SB3's)."""
    rows: list[dict[str, Any]] = []
    trained = seeds.index.droplevel("group")
    for reading in [r for r in READINGS if (r, PEER) in trained]:
        theirs = seeds.xs((reading, PEER), level=("reading", "algorithm"))
        ours_runs = [("no_rewrite", "ours, no rewrite")] if reading == "base" else []
        for own, label in [*ours_runs, (reading, "ours, with the rewrite")]:
            if (own, "td3") not in trained:
                continue
            ours = seeds.xs((own, "td3"), level=("reading", "algorithm"))
            for measure, row in _every_measure(ours, theirs, n_resamples, seed):
                verdict_text = _verdict("better", None, row).replace("ATRTD3", "our TD3")
                keys = {"reading": reading, "ours": label, "measure": measure.label}
                rows.append({**keys, **row, "verdict": verdict_text})
    return pd.DataFrame(rows)


def evidence_table(
    seeds: pd.DataFrame, readings: Iterable[str] | None = None, n_resamples: int = 2000, seed: int = 0
) -> pd.DataFrame:
    """Every claim of :data:`STUDY_CLAIMS` × reading × baseline: the effect with its intervals and a
    verdict. Only the seeds that both algorithms have are compared. A reading that changes only the
    agent takes the baselines it does not train from the base reading (the same runs)."""
    rows = []
    names = [r for r in (readings or READINGS) if r in seeds.index.get_level_values("reading")]
    for reading in names:
        runs = seeds.xs(reading, level="reading")
        if "atrtd3" not in set(runs.index.get_level_values("algorithm")):
            continue
        for versus in BASELINES:
            other = _baseline_runs(seeds, reading, versus)
            if other is None:
                continue
            paired = pd.merge(
                runs.xs("atrtd3", level="algorithm"),
                other,
                left_index=True,
                right_index=True,
                suffixes=("_ours", "_other"),
            )
            for claim, (column, kind, bound) in STUDY_CLAIMS.items():
                if f"{column}_ours" not in paired:
                    continue
                measure = MEASURES[column]
                row = compare(
                    paired[f"{column}_ours"], paired[f"{column}_other"], measure.higher_is_better, n_resamples, seed
                )
                rows.append(
                    {
                        "claim": claim,
                        "reading": reading,
                        "versus": versus,
                        "measure": measure.label,
                        "paper (%)": bound,
                        **row,
                        "verdict": _verdict(kind, bound, row) + (" (one seed)" if len(paired) == 1 else ""),
                    }
                )
    if not rows:
        raise ValueError(
            "no reading has complete runs of ATRTD3 and a baseline to compare; train them: replicate study"
        )
    return pd.DataFrame(rows)


VERDICT_CODES = {
    "reproduced": "R",
    "not reproduced": "N",
    "inconclusive": "?",
    "inconclusive (baseline near 0)": "0",
    "ATRTD3 better": "+",
    "ATRTD3 worse": "-",
    "no difference shown": "=",
}
"""One character per verdict, for :func:`verdict_grid`."""


def verdict_grid(evidence: pd.DataFrame) -> pd.DataFrame:
    """Claims × readings, each cell the verdicts against DDPG, TD3 and RTD3 in that order, one
    character each (:data:`~replication.analysis.evidence.VERDICT_CODES`; "·" where the reading has no such
    comparison)."""

    def cell(rows: pd.DataFrame) -> str:
        by = dict(zip(rows["versus"], rows["verdict"], strict=True))
        return "".join(VERDICT_CODES.get(by[b].removesuffix(" (one seed)"), "?") if b in by else "·" for b in BASELINES)

    grid = evidence.groupby(["claim", "reading"], sort=False)[["versus", "verdict"]].apply(cell).unstack("reading")
    claims = list(dict.fromkeys(evidence["claim"]))
    readings = list(dict.fromkeys(evidence["reading"]))
    return grid.loc[claims, readings]


COMPARISON_STATUS = {
    "counted": "can go either way",
    "same runs": "compare the same runs on both sides (ATRTD3 with both mechanisms off is RTD3)",
    "cannot reject": "have both sides censored in every seed, which the measure cannot tell apart",
    "floor": "lie in a floor reading, where every algorithm's median late-window Case-1 share is 0",
}
"""What :func:`comparison_status` says of each row of the evidence table."""


def comparison_status(evidence: pd.DataFrame, medians: pd.DataFrame) -> pd.Series:
    """For each row of :func:`evidence_table`, whether it counts in a tally (:data:`COMPARISON_STATUS`):
    rows comparing identical runs (a reading and baseline whose every measure ties in every seed: P(ATRTD3
    better) exactly 0.5, every paired difference 0), rows whose measure is censored on both sides in every
    seed, and rows of floor readings (``medians``: the study's per-reading, per-algorithm medians, with
    ``late_success``) are named and left out."""
    floor = medians.groupby(level="reading")["late_success"].max().eq(0).to_dict() if len(medians) else {}
    point = evidence["poi_low"].eq(0.5) & evidence["poi_high"].eq(0.5)
    censored = evidence["censored_ours"].eq(evidence["seeds"]) & evidence["censored_other"].eq(evidence["seeds"])
    zero = evidence["difference_low"].fillna(0).eq(0) & evidence["difference_high"].fillna(0).eq(0)
    # the same runs tie on every measure (continuous ones too), not on one measure at its ceiling
    tie = (point & (zero | censored)).groupby([evidence["reading"], evidence["versus"]]).transform("all")
    status = pd.Series("counted", index=evidence.index)
    status[evidence["reading"].map(floor).eq(True)] = "floor"
    status[censored] = "cannot reject"
    status[tie] = "same runs"
    return status
