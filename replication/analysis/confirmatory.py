"""The confirmatory study's statistics (issue 22): paired estimands on per-seed values, equivalence,
and the power analysis that sizes the study from earlier per-seed data.

Every comparison pairs runs by seed (a seed fixes the target, the initial weights and the warm-up
data for every algorithm), so the unit is the per-seed difference d_i = x_i − y_i:

- :func:`paired_test`: the Wilcoxon signed-rank test of d (exact for small n, scipy's), two-sided;
- :func:`paired_interval`: the mean of d with a paired bootstrap interval (BCa, scipy's);
- :func:`equivalence`: TOST, two one-sided t-tests against ±margin: "no effect as large as the
  margin" when both reject;
- :func:`holm` and :func:`benjamini_hochberg`: the corrections over the primary and the secondary
  comparisons;
- :func:`power` and :func:`seeds_for_power`: how often the paired test detects a shift of the per-seed
  differences' distribution by the smallest effect of interest, resampling seeds from earlier data
  (Colas et al. 2018's pilot → power → sample size);
- :func:`primaries_power` and :func:`seeds_for_primaries_power`: the same for a study of several primary
  endpoints, each tested one-sided under Holm, seeds drawn jointly so that the endpoints keep their
  correlation;
- :func:`power_erratum`: the first study's stated power recomputed, with many more simulations and on
  the study's own spread;
- :func:`planned_tests`, :func:`confirmatory_tests` and :func:`control_outcomes`: every test the
  pre-registration names, decided as it says (:func:`verdict_words`), and whether the controls did
  what they are for.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike
from scipy import stats

from replication.analysis.evidence import MEASURES, episodes_to_share
from replication.domain.metrics import EARLY_FRACTION, LATE_FRACTION, late_window
from replication.experiments.preregistration import ENDPOINTS, TIE_DECIMALS, TIES, Endpoint, Preregistration

if TYPE_CHECKING:
    import pandas as pd

__all__ = [
    "DESCRIBED_ENDPOINTS",
    "ERRATUM_MORE",
    "ERRATUM_OWN",
    "ERRATUM_STATED",
    "LOG_ENDPOINTS",
    "STABILITY_STREAMS",
    "Equivalence",
    "StudyRuns",
    "Test",
    "basis_differences",
    "benjamini_hochberg",
    "bonferroni",
    "confirmatory_tests",
    "control_detections",
    "control_outcomes",
    "endpoint_value",
    "equivalence",
    "first_committed",
    "greedy_value",
    "holm",
    "holm_rejections",
    "load_confirmatory_runs",
    "log_endpoint_value",
    "paired_differences",
    "paired_interval",
    "paired_test",
    "per_seed_endpoints",
    "plan_power",
    "planned_tests",
    "power",
    "power_differences",
    "power_erratum",
    "power_error",
    "primaries_power",
    "primary_effects",
    "seeds_for_power",
    "seeds_for_primaries_power",
    "study_endpoints",
    "verdict_words",
]


LOG_ENDPOINTS = {
    "late_score": ("average_score", "mean"),
    "late_final_distance": ("final_distance", "mean"),
    "late_distance_variance": ("final_distance", "variance"),
}
"""The endpoints read from a run's log beyond its Case-1 outcomes: the column and the late window's
statistic (the variance with ddof 0, as Fig. 9's, :func:`replication.analysis.paper.late_summary`)."""


def endpoint_value(name: str, success: Any, fraction: float = LATE_FRACTION) -> float:
    """Endpoint ``name`` (:data:`~replication.experiments.preregistration.ENDPOINTS`) of one run from
    its per-episode Case-1 outcomes (``success``, in order): the late-window share, the first half's
    share, or the restricted episodes to a rolling share (the horizon, the run's length, where the
    share is never reached)."""
    success = np.asarray(success, dtype=np.float64)
    if name == "late_success":
        return float(late_window(success, fraction).mean())
    if name == "early_success":
        return float(success[: max(1, round(EARLY_FRACTION * len(success)))].mean())
    if name in ENDPOINTS and name.startswith("restricted_episodes_to_"):
        share = int(name.rsplit("_", 1)[1]) / 100
        return float(min(episodes_to_share(success, share), len(success)))
    if name == "collapsed":
        from replication.domain.metrics import collapse

        return float(collapse(success).collapsed)
    if name == "greedy_success":
        raise ValueError(
            "greedy_success reads a run's evaluation log: greedy_value, or per_seed_endpoints(evaluations=)"
        )
    if name in LOG_ENDPOINTS:
        raise ValueError(f"{name} reads the run's {LOG_ENDPOINTS[name][0]} column: log_endpoint_value")
    raise ValueError(f"unknown endpoint {name!r}; expected one of {list(ENDPOINTS)}")


def log_endpoint_value(name: str, log: pd.DataFrame, fraction: float = LATE_FRACTION) -> float:
    """Endpoint ``name`` of one run from its episode log (in episode order): one of
    :data:`LOG_ENDPOINTS` from its column, any other from its ``success`` column (:func:`endpoint_value`)."""
    if name not in LOG_ENDPOINTS:
        return endpoint_value(name, log["success"].to_numpy(), fraction)
    column, statistic = LOG_ENDPOINTS[name]
    late = late_window(log[column].to_numpy(dtype=np.float64), fraction)
    return float(np.mean(late) if statistic == "mean" else np.var(late))


def endpoint_label(name: str) -> str:
    """Endpoint ``name`` in words: the readings study's label of the same measure
    (:data:`~replication.analysis.evidence.MEASURES`), a restricted time saying so."""
    if name == "late_success":
        return MEASURES["late_success"].label
    if name in ENDPOINTS and name.startswith("restricted_episodes_to_"):
        return f"{MEASURES[name.removeprefix('restricted_')].label} (the horizon where never)"
    if name == "early_success":
        return f"Case-1 share over the first {EARLY_FRACTION:.0%} of training"
    if name == "greedy_success":
        return "late greedy-evaluation Case-1 share (held-out targets, no noise)"
    if name == "collapsed":
        return "collapse rate (runs ending > 0.2 below their best 500-episode window)"
    if name in LOG_ENDPOINTS:
        column, statistic = LOG_ENDPOINTS[name]
        return f"late-window {statistic} of the {column.replace('_', ' ')}"
    raise ValueError(f"unknown endpoint {name!r}; expected one of {list(ENDPOINTS)}")


def greedy_value(evaluation: pd.DataFrame, episodes: int, fraction: float = LATE_FRACTION) -> float:
    """``greedy_success`` of one run of ``episodes`` training episodes from its evaluation log
    (:data:`~replication.experiments.runs.EVAL_COLUMNS`): the Case-1 share of the evaluation episodes
    of the evaluations run once the late window had begun (at least ``episodes`` − its width
    training episodes done: from 4,500 of 5,000, ten evaluations of ten targets each)."""
    start = int(late_window(np.arange(episodes), fraction)[0])  # training episodes done when the window begins
    late = evaluation[evaluation["episodes"] >= start]
    if late.empty:
        raise ValueError(f"no evaluation in the late window (from episode {start}); was eval_every 0?")
    return float(late["success"].mean())


def per_seed_endpoints(
    logs: pd.DataFrame, endpoints: Sequence[str], by: Sequence[str], evaluations: pd.DataFrame | None = None
) -> pd.DataFrame:
    """One row per run (index ``by``, e.g. arm, algorithm, group) and one column per endpoint, from the
    runs' episode logs stacked in ``logs`` (each with its ``success`` column, in episode order), and
    for ``greedy_success`` their evaluation logs stacked in ``evaluations`` (:func:`greedy_value`)."""
    import pandas as pd

    if "greedy_success" in endpoints and evaluations is None:
        raise ValueError("greedy_success needs the runs' evaluation logs (evaluations=)")
    greedy = dict(iter(evaluations.groupby(list(by), sort=True))) if evaluations is not None else {}

    def value(endpoint: str, key: tuple, log: pd.DataFrame) -> float:
        if endpoint != "greedy_success":
            return log_endpoint_value(endpoint, log)
        if key not in greedy:
            raise ValueError(f"run {key} has no evaluation log")
        return greedy_value(greedy[key], len(log))

    rows = {key: {e: value(e, key, log) for e in endpoints} for key, log in logs.groupby(list(by), sort=True)}
    table = pd.DataFrame.from_dict(rows, orient="index")
    table.index = pd.MultiIndex.from_tuples(table.index, names=list(by))
    return table


DESCRIBED_ENDPOINTS = ("restricted_episodes_to_50", "late_success", "collapsed")
"""The endpoints every study's per-seed export holds beside its plan's own, so that both studies'
arms can be described alike (the first plan has no speed primary and no collapse rate). Ours."""


def study_endpoints(plan: Preregistration, runs: StudyRuns) -> pd.DataFrame:
    """Per complete run of ``runs`` (index arm, algorithm, group): the plan's endpoints, primary and
    secondary, and :data:`DESCRIBED_ENDPOINTS` (:func:`per_seed_endpoints`)."""
    planned = [e.name for e in (*plan.endpoints, *plan.secondary_endpoints)]
    endpoints = list(dict.fromkeys([*planned, *DESCRIBED_ENDPOINTS]))
    return per_seed_endpoints(runs.logs, endpoints, ["arm", "algorithm", "group"], runs.evaluations)


def paired_differences(values: pd.Series, x: tuple, y: tuple) -> np.ndarray:
    """The per-seed differences x − y of one endpoint (``values`` indexed by (…, algorithm, group)):
    ``x`` and ``y`` select the index levels before the group; seeds pair by group."""
    a, b = values.loc[x], values.loc[y]
    if not a.index.equals(b.index):
        raise ValueError(f"{x} and {y} do not share their seeds: {list(a.index)} vs {list(b.index)}")
    return (a - b).to_numpy(dtype=np.float64)


def _differences(x: ArrayLike, y: ArrayLike) -> np.ndarray:
    a, b = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
    if a.shape != b.shape or a.ndim != 1 or len(a) < 2:
        raise ValueError(f"paired values need two equally long lists of at least 2 seeds, got {a.shape} and {b.shape}")
    if not (np.isfinite(a).all() and np.isfinite(b).all()):
        raise ValueError("paired values must be finite (a censored time needs a censored-data method)")
    return a - b


def paired_test(x: ArrayLike, y: ArrayLike, alternative: str = "two-sided", ties: str = "floating-point") -> float:
    """The p-value of the Wilcoxon signed-rank test of x − y (per seed), two-sided or one-sided
    (``alternative`` "greater" or "less", as scipy's); 1.0 when every difference is 0 (nothing to rank).
    ``ties`` (:data:`~replication.experiments.preregistration.TIES`): "rounded" rounds the differences to
    :data:`~replication.experiments.preregistration.TIE_DECIMALS` decimals first, so that differences
    equal in exact arithmetic tie."""
    d = _differences(x, y)
    if ties == "rounded":
        d = np.round(d, TIE_DECIMALS)
    elif ties != "floating-point":
        raise ValueError(f"unknown tie method {ties!r}; expected one of {list(TIES)}")
    if not np.any(d):
        return 1.0
    return float(stats.wilcoxon(d, zero_method="wilcox", alternative=alternative).pvalue)


def paired_interval(
    x: ArrayLike, y: ArrayLike, confidence: float = 0.95, n_resamples: int = 10_000, seed: int = 0
) -> tuple[float, float, float]:
    """(mean of x − y, low, high): the mean per-seed difference and its paired bootstrap interval
    (BCa; percentile where every difference is equal, BCa being undefined there)."""
    d = _differences(x, y)
    if np.all(d == d[0]):
        return float(d[0]), float(d[0]), float(d[0])
    result = stats.bootstrap(
        (d,), np.mean, confidence_level=confidence, n_resamples=n_resamples, method="BCa", random_state=seed
    )
    return float(d.mean()), float(result.confidence_interval.low), float(result.confidence_interval.high)


@dataclass(frozen=True)
class Equivalence:
    """TOST of the mean per-seed difference against ±``margin``."""

    margin: float
    p_lower: float
    """p of H0: mean ≤ −margin (against mean > −margin)."""
    p_upper: float
    """p of H0: mean ≥ +margin (against mean < +margin)."""

    @property
    def p(self) -> float:
        """TOST's p-value: the larger of the two one-sided ones."""
        return max(self.p_lower, self.p_upper)

    def equivalent(self, alpha: float = 0.05) -> bool:
        """Whether both one-sided tests reject at ``alpha``: no effect as large as the margin."""
        return self.p < alpha


def equivalence(x: ArrayLike, y: ArrayLike, margin: float) -> Equivalence:
    """Two one-sided t-tests (Schuirmann's TOST) of the per-seed differences x − y against ±margin."""
    if not margin > 0:
        raise ValueError(f"an equivalence margin must be positive, got {margin}")
    d = _differences(x, y)
    if np.all(d == d[0]):  # no spread: the tests are decided by the value itself
        inside = -margin < d[0] < margin
        return Equivalence(margin, 0.0 if inside else 1.0, 0.0 if inside else 1.0)
    lower = stats.ttest_1samp(d, -margin, alternative="greater").pvalue
    upper = stats.ttest_1samp(d, margin, alternative="less").pvalue
    return Equivalence(margin, float(lower), float(upper))


def holm(p_values: Sequence[float]) -> list[float]:
    """Holm's step-down adjusted p-values (family-wise error over the primary comparisons)."""
    p = np.asarray(p_values, dtype=np.float64)
    order = np.argsort(p, kind="stable")
    adjusted = np.maximum.accumulate((len(p) - np.arange(len(p))) * p[order])
    out = np.empty_like(p)
    out[order] = np.minimum(adjusted, 1.0)
    return out.tolist()


def bonferroni(p_values: Sequence[float]) -> list[float]:
    """Bonferroni's adjusted p-values, each times the family's size, at most 1 (a sequential plan's
    primaries, each of which spends its share of alpha)."""
    p = np.asarray(p_values, dtype=np.float64)
    return np.minimum(len(p) * p, 1.0).tolist()


def benjamini_hochberg(p_values: Sequence[float]) -> list[float]:
    """Benjamini–Hochberg adjusted p-values (false discovery rate over the secondary comparisons)."""
    return stats.false_discovery_control(np.asarray(p_values, dtype=np.float64), method="bh").tolist()


def power(
    differences: ArrayLike, effect: float, n_seeds: int, alpha: float = 0.05, n_simulations: int = 2000, seed: int = 0
) -> float:
    """The share of simulated studies of ``n_seeds`` seeds in which :func:`paired_test` rejects at
    ``alpha``, when the per-seed differences are drawn (with replacement) from ``differences``
    (earlier data) centred and shifted to mean ``effect``: the observed spread, the effect of interest."""
    d = np.asarray(differences, dtype=np.float64)
    if d.ndim != 1 or len(d) < 2 or not np.isfinite(d).all():
        raise ValueError(f"power needs at least 2 finite per-seed differences, got {d.shape}")
    if n_seeds < 2:
        raise ValueError(f"a study needs at least 2 seeds, got {n_seeds}")
    rng = np.random.default_rng(seed)
    shifted = d - d.mean() + effect
    draws = shifted[rng.integers(0, len(d), size=(n_simulations, n_seeds))]
    # resampled seeds repeat, so a draw has ties, where scipy's "auto" falls back to a permutation test
    # (slow over thousands of draws): the exact null distribution (n ≤ 50) or the normal one stands in
    method = "exact" if n_seeds <= 50 else "asymptotic"
    with np.errstate(invalid="ignore"):  # a draw of zeros has no p-value (0/0): not rejected
        p = stats.wilcoxon(draws, alternative="two-sided", axis=1, method=method).pvalue
    return float(np.mean(np.nan_to_num(p, nan=1.0) < alpha))


def seeds_for_power(
    differences: ArrayLike,
    effect: float,
    target: float = 0.8,
    alpha: float = 0.05,
    candidates: Sequence[int] = (10, 20, 30, 40, 50, 60, 80, 100),
    n_simulations: int = 2000,
    seed: int = 0,
) -> tuple[int | None, dict[int, float]]:
    """The smallest of ``candidates`` whose :func:`power` reaches ``target`` (None if none does), and the
    power of every candidate tried (in order, up to the first that reaches it)."""
    tried: dict[int, float] = {}
    for n in candidates:
        tried[n] = power(differences, effect, n, alpha, n_simulations, seed)
        if tried[n] >= target:
            return n, tried
    return None, tried


def holm_rejections(p_values: ArrayLike, alpha: float = 0.05) -> np.ndarray:
    """Which hypotheses Holm's step-down procedure rejects at family-wise ``alpha``, row by row of
    ``p_values`` (studies × hypotheses): the i-th smallest p-value rejects when it and every smaller
    one lie below alpha / (k − j) (j = 0, 1, …); the same decisions as :func:`holm`'s adjusted p < alpha."""
    p = np.atleast_2d(np.asarray(p_values, dtype=np.float64))
    k = p.shape[1]
    order = np.argsort(p, axis=1, kind="stable")
    ordered = np.take_along_axis(p, order, axis=1)
    passing = np.logical_and.accumulate(ordered < alpha / (k - np.arange(k)), axis=1)
    rejected = np.empty_like(passing)
    np.put_along_axis(rejected, order, passing, axis=1)
    return rejected


def primaries_power(
    differences: dict[str, ArrayLike],
    effects: dict[str, float],
    n_seeds: int,
    alpha: float = 0.05,
    n_simulations: int = 20_000,
    seed: int = 0,
    ties: str | None = None,
) -> dict[str, float]:
    """The power of a study with several primary endpoints: the share of ``n_simulations`` simulated
    studies of ``n_seeds`` seeds in which each endpoint's one-sided Wilcoxon signed-rank test rejects
    under Holm at ``alpha`` (and under ``"all"``, the share in which every one does). A simulated study
    draws ``n_seeds`` seeds with replacement from the earlier per-seed ``differences`` (one array per
    endpoint, seeds in the same order, drawn jointly so that the endpoints keep their correlation),
    each centred and shifted by its smallest effect ``effects[name]``, signed in its better direction
    (positive: higher is better; negative: lower is), which the one-sided test takes as its alternative.
    With ``ties`` (:data:`~replication.experiments.preregistration.TIES`) each simulated study is
    tested as :func:`paired_test` tests a plan's (differences rounded for "rounded", scipy's default
    method); without, by the exact distribution up to 50 seeds (ties broken as they fall)."""
    names = list(differences)
    if set(effects) != set(names):
        raise ValueError(f"effects {sorted(effects)} must name the endpoints of differences {sorted(names)}")
    d = [np.asarray(differences[name], dtype=np.float64) for name in names]
    if any(a.ndim != 1 or len(a) != len(d[0]) or len(a) < 2 or not np.isfinite(a).all() for a in d):
        raise ValueError(f"every endpoint needs the same ≥ 2 finite per-seed differences, got {[a.shape for a in d]}")
    if any(effects[name] == 0 for name in names):
        raise ValueError(f"a one-sided test needs a nonzero effect for each endpoint, got {effects}")
    if n_seeds < 2:
        raise ValueError(f"a study needs at least 2 seeds, got {n_seeds}")
    draws = np.random.default_rng(seed).integers(0, len(d[0]), size=(n_simulations, n_seeds))
    method = "auto" if ties is not None else "exact" if n_seeds <= 50 else "asymptotic"
    if ties is not None and ties not in TIES:
        raise ValueError(f"unknown tie method {ties!r}; expected one of {list(TIES)}")
    p = np.empty((n_simulations, len(names)))
    for j, (name, a) in enumerate(zip(names, d, strict=True)):
        shifted = (a - a.mean() + effects[name])[draws]
        if ties == "rounded":
            shifted = np.round(shifted, TIE_DECIMALS)
        alternative = "greater" if effects[name] > 0 else "less"
        with np.errstate(invalid="ignore"):  # a draw of zeros has no p-value (0/0): not rejected
            p[:, j] = np.nan_to_num(
                stats.wilcoxon(shifted, alternative=alternative, axis=1, method=method).pvalue, nan=1.0
            )
    rejected = holm_rejections(p, alpha)
    return {
        **{name: float(rejected[:, j].mean()) for j, name in enumerate(names)},
        "all": float(rejected.all(axis=1).mean()),
    }


def seeds_for_primaries_power(
    differences: dict[str, ArrayLike],
    effects: dict[str, float],
    target: float = 0.8,
    alpha: float = 0.05,
    candidates: Sequence[int] = range(20, 101, 2),
    n_simulations: int = 20_000,
    seed: int = 0,
    ties: str | None = None,
) -> tuple[int | None, dict[int, dict[str, float]]]:
    """The smallest of ``candidates`` at which every primary endpoint's :func:`primaries_power`
    reaches ``target`` (None if none does), and the powers of every candidate tried, in order, up to it."""
    tried: dict[int, dict[str, float]] = {}
    for n in candidates:
        tried[n] = primaries_power(differences, effects, n, alpha, n_simulations, seed, ties)
        if all(tried[n][name] >= target for name in differences):
            return n, tried
    return None, tried


def power_error(power_value: float, n_simulations: int) -> float:
    """The Monte-Carlo standard error of a :func:`power` estimate: sqrt(p (1 − p) / simulations)."""
    return float(np.sqrt(power_value * (1.0 - power_value) / n_simulations))


def power_differences(plan: Preregistration, values: pd.DataFrame, level: str) -> np.ndarray:
    """The per-seed differences of the pair and endpoint that ``plan``'s power analysis names, from
    :func:`per_seed_endpoints` ``values`` whose first index level is ``level``: the basis study's
    setting (``plan.power["basis"]["setting"]``), or the study's own ``comparison`` arm."""
    basis = plan.power["basis"]
    a, b = basis["pair"]
    return paired_differences(values[basis["endpoint"]], (level, a), (level, b))


def basis_differences(plan: Preregistration, values: pd.DataFrame) -> dict[str, np.ndarray]:
    """The per-seed differences that a plan with several primaries powers itself on
    (``plan.power["basis"]``: its ``pair`` on each of its ``endpoints``, in the basis study's arm
    ``setting``), from that study's :func:`per_seed_endpoints` ``values`` (index arm, algorithm, group)."""
    basis = plan.power["basis"]
    (a, b), arm = basis["pair"], basis["setting"]
    return {name: paired_differences(values[name], (arm, a), (arm, b)) for name in basis["endpoints"]}


def primary_effects(plan: Preregistration) -> dict[str, float]:
    """Each primary's smallest effect of interest, signed in its better direction (what
    :func:`primaries_power` shifts the differences by)."""
    return {e.name: e.smallest_effect if e.higher_is_better else -e.smallest_effect for e in plan.endpoints}


def plan_power(
    plan: Preregistration, differences: dict[str, ArrayLike]
) -> tuple[int | None, dict[int, dict[str, float]]]:
    """A plan's power table recomputed from its basis ``differences`` (:func:`basis_differences`): the
    smallest of its table's seed counts at which every primary reaches its target, and the powers of
    each count tried, as :func:`seeds_for_primaries_power` gives them with the plan's α, simulations,
    seed and tie method."""
    stated = plan.power
    return seeds_for_primaries_power(
        differences,
        primary_effects(plan),
        float(stated["target"]),
        plan.alpha,
        sorted(stated["table"]),
        int(stated["simulations"]),
        int(stated["seed"]),
        plan.ties,
    )


ERRATUM_STATED = "stated in the plan (its basis)"
ERRATUM_MORE = "its basis"
ERRATUM_OWN = "the study's own per-seed differences"
"""The ``basis`` of :func:`power_erratum`'s rows: the plan's power, the same with more simulated
studies, and on the study's own spread."""

ERRATUM_SIMULATIONS = 200_000
"""Simulated studies per row of :func:`power_erratum` (its Monte-Carlo error is then below 0.0012)."""


def power_erratum(
    plan: Preregistration,
    basis: ArrayLike,
    own: ArrayLike,
    n_simulations: int = ERRATUM_SIMULATIONS,
) -> pd.DataFrame:
    """The power a study's pre-registration states, beside the same simulation with ``n_simulations``
    studies, on its basis (``basis``: the per-seed differences it was computed from) and on the
    study's own per-seed differences (``own``), at the study's seeds and smallest effect. One row
    each (``basis``, ``simulations``, ``seeds``, ``power``, ``mc_error``): what the plan said, what
    more draws say, and what the study's spread says it had."""
    import pandas as pd

    seeds = len(plan.seeds)
    effect = next(e.smallest_effect for e in plan.endpoints if e.name == plan.power["basis"]["endpoint"])
    stated, planned = float(plan.power["table"][seeds]), int(plan.power["simulations"])
    rows = [(ERRATUM_STATED, basis, planned, stated)]
    for label, differences in ((ERRATUM_MORE, basis), (ERRATUM_OWN, own)):
        value = power(differences, effect, seeds, plan.alpha, n_simulations, int(plan.power["seed"]))
        rows.append((label, differences, n_simulations, value))
    return pd.DataFrame(
        [
            {
                "basis": label,
                "sd": float(np.std(np.asarray(differences, dtype=np.float64), ddof=1)),
                "simulations": n,
                "seeds": seeds,
                "effect": effect,
                "power": value,
                "mc_error": power_error(value, n),
            }
            for label, differences, n, value in rows
        ]
    )


@dataclass(frozen=True)
class Test:
    """One pre-registered test: ``x`` vs ``y`` (each an (arm, algorithm) pair) on ``endpoint``, in
    ``family`` ("primary", "secondary", or a control's arm)."""

    family: str
    endpoint: Endpoint
    x: tuple[str, str]
    y: tuple[str, str]


def planned_tests(plan: Preregistration) -> list[Test]:
    """Every test the pre-registration names, in its order: the primary comparison on each primary
    endpoint; the secondary comparisons on every endpoint and the primary comparison on the secondary
    endpoints; each control against the comparison's run of its algorithm, on the primary endpoints."""
    arm = "comparison"
    tests = [Test("primary", e, (arm, plan.primary[0]), (arm, plan.primary[1])) for e in plan.endpoints]
    every = (*plan.endpoints, *plan.secondary_endpoints)
    tests += [Test("secondary", e, (arm, a), (arm, b)) for a, b in plan.secondary for e in every]
    tests += [Test("secondary", e, (arm, plan.primary[0]), (arm, plan.primary[1])) for e in plan.secondary_endpoints]
    for name, control in plan.controls.items():
        tests += [Test(name, e, (name, control.algorithm), (arm, control.algorithm)) for e in plan.endpoints]
    return tests


def paired_by_position(values: pd.Series, x: tuple, y: tuple) -> tuple[np.ndarray, np.ndarray]:
    """x's and y's values in seed order, paired by position (a control on other seeds pairs its
    first seed with the comparison's first)."""
    values = values.sort_index()  # a lexsorted index: selecting by a key's prefix stays fast and quiet
    a, b = values.loc[x], values.loc[y]
    if len(a) != len(b):
        raise ValueError(f"{x} has {len(a)} seeds and {y} {len(b)}: they cannot pair")
    return a.to_numpy(dtype=np.float64), b.to_numpy(dtype=np.float64)


def verdict_words(
    endpoint: Endpoint, mean: float, p: float, tost_p: float, alpha: float, superiority_p: float | None = None
) -> str:
    """The pre-registered decision in words: better or worse (the corrected test rejects, the mean
    difference's sign and the endpoint's direction say which; a mean of exactly 0 points neither way),
    equivalent within the margin (TOST rejects), or inconclusive at this size (neither: never "no
    difference"). With a one-sided superiority test (its corrected ``superiority_p``), "better" is its
    rejection alone, and the two-sided test can say only "worse"."""
    way = np.sign(mean) if endpoint.higher_is_better else -np.sign(mean)  # +1 better, −1 worse, 0 neither
    if superiority_p is not None:
        if superiority_p < alpha:
            return "better"
        if p < alpha and way < 0:
            return "worse"
    elif p < alpha and way != 0:
        return "better" if way > 0 else "worse"
    if tost_p < alpha:
        return f"equivalent within ±{endpoint.margin:g}"
    return "inconclusive"


STABILITY_STREAMS = 20
"""Other bootstrap streams each interval is recomputed over (both plans' stability decision: "each
interval and verdict recomputed over 20 other bootstrap streams")."""


def confirmatory_tests(plan: Preregistration, values: pd.DataFrame, streams: int = STABILITY_STREAMS) -> pd.DataFrame:
    """The pre-registered tests (:func:`planned_tests`) on per-seed endpoint ``values`` (index arm,
    algorithm, group; one column per endpoint), one row each: the seeds, the mean paired difference
    x − y with its BCa interval, the Wilcoxon p and its correction within the family (Holm for the
    primary, Benjamini–Hochberg for the secondary, none for a control), TOST's p against the margin,
    P(x > y) over seed pairs, both IQMs, the verdict (:func:`verdict_words`), how far the interval's
    ends move over ``streams`` other bootstrap streams and the share of those streams whose interval
    holds zero where this one does, or excludes it where this one does (the tests themselves draw
    nothing: their verdicts agree in every stream)."""
    import pandas as pd

    from replication.analysis.stats import iqm, probability_of_improvement

    rows = []
    for test in planned_tests(plan):
        x, y = paired_by_position(values[test.endpoint.name], test.x, test.y)
        mean, low, high = paired_interval(x, y, n_resamples=plan.resamples, seed=0)
        others = [paired_interval(x, y, n_resamples=plan.resamples, seed=s)[1:] for s in range(1, streams + 1)]
        spread = (
            max((abs(lo - low) for lo, _ in others), default=0.0),
            max((abs(hi - high) for _, hi in others), default=0.0),
        )
        holds_zero = low <= 0 <= high
        agreeing = [(lo <= 0 <= hi) == holds_zero for lo, hi in others]
        rows.append(
            {
                "family": test.family,
                "endpoint": test.endpoint.name,
                "x": "/".join(test.x),
                "y": "/".join(test.y),
                "seeds": len(x),
                "mean_difference": mean,
                "low": low,
                "high": high,
                "interval_end_shift": max(spread),
                "streams_agreeing": float(np.mean(agreeing)) if agreeing else float("nan"),
                "p": paired_test(x, y, ties=plan.ties),
                **(
                    {"p_superiority": paired_test(x, y, _better(test.endpoint), plan.ties)}
                    if plan.superiority and test.family == "primary"
                    else {}
                ),
                "tost_p": equivalence(x, y, test.endpoint.margin).p,
                "margin": test.endpoint.margin,
                "p_x_better": probability_of_improvement(x, y)
                if test.endpoint.higher_is_better
                else probability_of_improvement(-x, -y),
                "iqm_x": iqm(x),
                "iqm_y": iqm(y),
            }
        )
    table = pd.DataFrame(rows)
    table["p_adjusted"] = table["p"]
    for family, correct in (("primary", plan.primary_correction), ("secondary", plan.secondary_correction)):
        where = table["family"] == family
        if where.any():
            adjust = {"holm": holm, "bonferroni": bonferroni, "benjamini-hochberg": benjamini_hochberg}[correct]
            table.loc[where, "p_adjusted"] = adjust(table.loc[where, "p"].tolist())
    if plan.superiority:  # Holm over the primaries' one-sided tests; the other families have none
        primary = table["family"] == "primary"
        table["p_superiority_adjusted"] = float("nan")
        table.loc[primary, "p_superiority_adjusted"] = holm(table.loc[primary, "p_superiority"].tolist())
    endpoints = {e.name: e for e in (*plan.endpoints, *plan.secondary_endpoints)}
    table["verdict"] = [
        verdict_words(
            endpoints[r.endpoint],
            r.mean_difference,
            r.p_adjusted,
            r.tost_p,
            plan.alpha,
            r.p_superiority_adjusted if plan.superiority and r.family == "primary" else None,
        )
        for r in table.itertuples()
    ]
    return table


def _better(endpoint: Endpoint) -> str:
    """The one-sided alternative toward ``endpoint``'s better direction (scipy's words)."""
    return "greater" if endpoint.higher_is_better else "less"


def control_detections(plan: Preregistration, tests: pd.DataFrame) -> dict[str, dict[str, bool]]:
    """Whether each control was detected on each primary endpoint it is judged on: its test rejects at
    α and, for the positive one, its mean difference points the expected way (+1 better, −1 worse, by
    the endpoint's direction; for a share, the difference's own sign)."""
    detections = {}
    better = {e.name: 1.0 if e.higher_is_better else -1.0 for e in plan.endpoints}
    for name, control in plan.controls.items():
        rows = tests[tests["family"] == name]
        detected = rows["p_adjusted"] < plan.alpha
        if control.expected_sign:
            way = np.sign(rows["mean_difference"]) * rows["endpoint"].map(better)
            detected &= way == control.expected_sign
        detections[name] = {str(e): bool(d) for e, d in zip(rows["endpoint"], detected, strict=True)}
    return detections


def control_outcomes(plan: Preregistration, tests: pd.DataFrame) -> dict[str, bool]:
    """Whether each control did what it is for (:func:`control_detections`): the positive one detected
    on every primary endpoint, the negative one on none."""
    return {
        name: all(found.values()) if plan.controls[name].expected_sign else not any(found.values())
        for name, found in control_detections(plan, tests).items()
    }


@dataclass(frozen=True)
class StudyRuns:
    """The confirmatory study's runs as committed: the complete ones' episode logs (columns arm,
    algorithm, group and the log's), how many the plan has, and every deviation from the plan found
    in the runs' manifests (said, never silently dropped)."""

    logs: pd.DataFrame
    planned: int
    complete: int
    deviations: tuple[str, ...]
    evaluations: pd.DataFrame | None = None
    """The complete runs' evaluation logs (columns arm, algorithm, group and the log's), where they have them."""
    waiting: str = ""
    """Why the study cannot begin yet (its constants are not all tuned), or "" when it can."""

    @property
    def done(self) -> bool:
        """Whether every planned run is complete: the analysis reads no result before (no interim look)."""
        return self.complete == self.planned


def first_committed(path: Path) -> str | None:
    """When ``path`` was first committed (ISO 8601), from git; None without git or history."""
    import subprocess

    try:
        done = subprocess.run(
            ["git", "log", "--diff-filter=A", "--format=%cI", "--", path.name],
            cwd=path.parent,
            capture_output=True,
            text=True,
            timeout=60,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    dates = done.stdout.split()
    return dates[-1] if done.returncode == 0 and dates else None


def load_confirmatory_runs(plan: Preregistration, preregistration: Path, root: Path | None = None) -> StudyRuns:
    """The study's complete runs under ``root`` (default: the plan's ``runs_dir``), with the deviations
    their manifests show: a run trained from an uncommitted tree (``--allow-dirty``), or started before
    the pre-registration ``preregistration`` was first committed. None, and why it is ``waiting``,
    while a constant the plan names is not tuned yet."""
    import json
    from datetime import datetime

    import pandas as pd

    from replication.experiments.preregistration import confirmatory_specs, last_look
    from replication.experiments.runs import read_log

    try:
        specs = confirmatory_specs(replace(plan, runs_dir=root) if root is not None else plan, look=last_look(plan))
    except ValueError as err:  # a constant it names is not tuned yet: no run can exist
        empty = pd.DataFrame(columns=["arm", "algorithm", "group", "success"])
        return StudyRuns(empty, plan.planned_runs, 0, (), None, str(err))
    registered = first_committed(Path(preregistration).resolve())
    logs, evaluations, deviations = [], [], []
    for spec in specs:
        manifest_path = spec.path(".manifest.json")
        if not manifest_path.exists():
            continue
        manifest = json.loads(manifest_path.read_text())
        if manifest.get("status") != "complete":
            continue
        arm = spec.directory.parts[-3]
        keys = {"arm": arm, "algorithm": spec.algorithm, "group": spec.group}
        logs.append(read_log(spec.path(".csv")).assign(**keys))
        if spec.path(".eval.csv").exists():
            evaluations.append(pd.read_csv(spec.path(".eval.csv")).assign(**keys))
        if manifest.get("git_dirty") or any(s.get("git_dirty") for s in manifest.get("sessions", [])):
            deviations.append(f"{spec.name} was trained from an uncommitted tree (--allow-dirty)")
        started = manifest.get("started")
        if registered and started and datetime.fromisoformat(started) < datetime.fromisoformat(registered):
            deviations.append(
                f"{spec.name} started ({started}) before the pre-registration was committed ({registered})"
            )
    frame = (
        pd.concat(logs, ignore_index=True) if logs else pd.DataFrame(columns=["arm", "algorithm", "group", "success"])
    )
    evaluated = pd.concat(evaluations, ignore_index=True) if evaluations else None
    return StudyRuns(frame, len(specs), len(logs), tuple(deviations), evaluated)
