"""The deciding study's design (issue 42 item 3): its margins, its speed endpoint and its size, from
the base pilot's per-seed spread, before its pre-registration is written.

- The late share's margin is the paper's smaller late-stage claim (:data:`LATE_CLAIM`, 15.90%) of
  TD3's mean late share in the base pilot.
- The speed endpoint is the candidate less noisy against a 25% improvement (:data:`SPEED_MARGIN`, ours):
  the first half's Case-1 share (25% of TD3's, over its SD), or the time to a rolling 50% share (a
  25% shorter time, log(1/0.75), over its log SD) (:func:`speed_noise`).
- The study is group-sequential (:data:`LOOK_FRACTIONS`), each primary spending
  :data:`FAMILY_ALPHA` / 2, one-sided (Bonferroni over the two), by O'Brien–Fleming-type spending
  (:mod:`replication.analysis.sequential`); :func:`design_table` simulates it on the pilot's seeds at
  each candidate size, with a true effect of each margin (superiority) and of none (equivalence), and
  :func:`planned_seeds` takes the smallest size that reaches :data:`POWER_TARGET` on every primary,
  both ways, and on the positive control's detection under both true effects.

The positive control is part of the rule: the study stops only once its late share is decided too,
read at the comparison's thresholds (:func:`~replication.analysis.sequential.stop_with_control`), so
that a comparison decided early, as a true effect of the margins makes likely, cannot leave its
control read on too few seeds; :func:`design_table` gives its power (``control_at_margin``,
``control_at_none``) and the seeds it costs. :func:`sequential_reading` reads the study at its
complete looks by the same rule.

The pilot has one arm (TD3), so both simulated arms resample its seeds independently: the pairing
of the study (a seed shares targets, initial weights and warm-up data across its algorithms) should
narrow the differences (unless the two arms' results are negatively correlated over seeds), so the
power is, if anything, understated. Every number here is ours
unless it is the paper's 15.90%.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

from replication.analysis.claims import PAPER_LATE_CLAIM, claimed, claims_table
from replication.analysis.confirmatory import (
    benjamini_hochberg,
    endpoint_label,
    equivalence,
    paired_interval,
    paired_test,
    verdict_words,
)
from replication.analysis.sequential import (
    DECISIONS,
    OPEN,
    PrimariesDesign,
    look_tests,
    nominal_alphas,
    primaries_design_power,
    sequential_decisions,
    stop_with_control,
)
from replication.analysis.stats import bootstrap_interval, discordance_equivalence, mcnemar_exact, verdict
from replication.domain.metrics import improvement
from replication.experiments.preregistration import TIE_DECIMALS, Preregistration

__all__ = [
    "CANDIDATE_SEEDS",
    "COLLAPSE_MARGIN",
    "FAMILY_ALPHA",
    "FIG9_CLAIMS",
    "LATE_CLAIM",
    "LOOK_FRACTIONS",
    "POWER_TARGET",
    "SECONDARY_CLAIMS",
    "SIMULATIONS",
    "SPEED_CANDIDATES",
    "SPEED_MARGIN",
    "ClaimReading",
    "SequentialReading",
    "check_looks",
    "claim_reading",
    "complete_looks",
    "design_table",
    "fig9_readings",
    "gain_reachable",
    "look_pairs",
    "look_table",
    "looks_for",
    "margins",
    "planned_seeds",
    "power_rows",
    "secondary_margins",
    "secondary_tests",
    "sequential_reading",
    "speed_endpoint",
    "speed_noise",
]

LATE_CLAIM = claimed(PAPER_LATE_CLAIM) / 100
"""The paper's smaller late-stage claim, as a fraction (:data:`~replication.analysis.claims.PAPER_LATE_CLAIM`,
Fig. 11: stability improved by more than 15.90%). The late share's margin is this share of TD3's mean
late share on the deciding base."""

SPEED_MARGIN = 0.25
"""The speed margin, relative: 25% of TD3's first-half share, or a 25% shorter time to 50%. Ours (the
paper claims faster convergence but gives no number for it)."""

SPEED_CANDIDATES = ("early_success", "restricted_episodes_to_50")
"""The speed endpoints the base pilot measured (the first half's share; the time to a rolling 50%)."""

FAMILY_ALPHA = 0.025
"""One-sided alpha of the primaries' family, divided equally between the two (0.0125 each): each
primary's superiority, inferiority and each side of its equivalence test are held to it."""

LOOK_FRACTIONS = (0.5, 0.75, 1.0)
"""The looks, as fractions of the largest seed count: three, the first at half. Ours."""

CANDIDATE_SEEDS = tuple(range(24, 41, 4))
"""The largest seed counts per arm simulated (multiples of 4, so that every look is whole), from the
smallest whose first look can decide at all (at 20, the first look's 10 seeds give at best
p = 2⁻¹⁰ = 0.001, above its nominal 0.0004: :func:`check_looks`). Can, not will: at 24 the first look
decides only when all 12 differences share a sign; :func:`design_table` gives the share of simulated
studies that stop at each look."""

POWER_TARGET = 0.8
"""The power each primary must reach both ways: superiority at its margin, equivalence at none."""

SIMULATIONS = 20_000
"""Simulated studies per size and true effect (the issue asks at least 20,000)."""


def gain_reachable(level: float, margin: float, ceiling: float = 1.0) -> bool:
    """Whether a mean gain of ``margin`` over a mean ``level`` stays below the endpoint's ``ceiling``
    (1 for a share). Where not, no true effect of the margin can exist there, and an equivalence
    against it says in effect only "not worse by more than the margin". Ours: a sharp cut."""
    return level + margin < ceiling


def margins(endpoints: pd.DataFrame, speed: str = "early_success") -> dict[str, float]:
    """Each primary's margin on the deciding base, from TD3's per-seed base-pilot endpoints
    (:func:`~replication.analysis.base_pilot.base_pilot_endpoints`): the late share's
    :data:`LATE_CLAIM` of its mean, and the early share's :data:`SPEED_MARGIN` of its mean."""
    if speed != "early_success":
        raise ValueError(
            f"the deciding study's design reads the first half's share as its speed; {speed!r} would need "
            "a log-time endpoint that no plan has (speed_noise says which is less noisy)"
        )
    return {
        "late_success": LATE_CLAIM * float(endpoints["late_success"].mean()),
        "early_success": SPEED_MARGIN * float(endpoints["early_success"].mean()),
    }


COLLAPSE_MARGIN = 0.2
"""The collapse rate's margin: a fifth of the seeds, as in both earlier plans. Ours."""

SECONDARY_CLAIMS = {
    "greedy_success": PAPER_LATE_CLAIM,
    "late_final_distance": PAPER_LATE_CLAIM,
    "late_score": "score_improvement",
    "late_distance_variance": "stability_improvement",
}
"""The claim whose percentage of TD3's base-pilot mean sets each continuous secondary's margin: the
paper's Fig. 9 claims for the two endpoints they are read on (:data:`FIG9_CLAIMS`: average score
+49.89%, stability +89.27%), so that equivalence there says "no improvement as large as the paper's";
the smaller late-stage claim (15.90%), as for the late share, for the two the paper gives no number for.
Ours."""


def secondary_margins(endpoints: pd.DataFrame) -> dict[str, float]:
    """Each secondary's margin on the deciding base, from TD3's per-seed base-pilot endpoints
    (:func:`~replication.analysis.base_pilot.base_pilot_endpoints`): its :data:`SECONDARY_CLAIMS`
    claim's percentage of TD3's mean there (of its magnitude: a mean score may be negative), and
    :data:`COLLAPSE_MARGIN` for the collapse rate."""
    relative = {
        name: claimed(claim) / 100 * abs(float(endpoints[name].mean())) for name, claim in SECONDARY_CLAIMS.items()
    }
    return relative | {"collapsed": COLLAPSE_MARGIN}


def speed_noise(endpoints: pd.DataFrame) -> dict[str, float]:
    """Each speed candidate's SD over seeds in units of a :data:`SPEED_MARGIN` improvement (lower is
    less noisy): the first half's share's SD over 25% of its mean; the log time to 50%'s SD over
    log(1/0.75)."""
    early = endpoints["early_success"]
    log_time = np.log(endpoints["episodes_to_50"].astype(np.float64))
    return {
        "early_success": float(early.std(ddof=1) / (SPEED_MARGIN * early.mean())),
        "restricted_episodes_to_50": float(log_time.std(ddof=1) / -math.log(1 - SPEED_MARGIN)),
    }


def speed_endpoint(endpoints: pd.DataFrame) -> str:
    """The speed candidate that :func:`speed_noise` finds less noisy (the first listed of two equal)."""
    noise = speed_noise(endpoints)
    return min(SPEED_CANDIDATES, key=lambda name: noise[name])


def looks_for(seeds: int, fractions: Sequence[float] = LOOK_FRACTIONS) -> tuple[int, ...]:
    """The seeds per arm at each look of a study of ``seeds`` at most: each fraction's share, rounded."""
    looks = tuple(round(f * seeds) for f in fractions)
    if looks[-1] != seeds or any(b <= a for a, b in itertools.pairwise(looks)):
        raise ValueError(f"the looks {looks} of {seeds} seeds at {list(fractions)} must increase to {seeds}")
    return looks


def check_looks(looks: Sequence[int], alpha: float) -> None:
    """ValueError unless every look can decide: the exact signed-rank test's smallest one-sided p at n
    seeds is 2⁻ⁿ, which must reach the look's nominal alpha
    (:func:`~replication.analysis.sequential.nominal_alphas`)."""
    nominal = nominal_alphas([n / looks[-1] for n in looks], alpha)
    for n, threshold in zip(looks, nominal, strict=True):
        if 2.0**-n > threshold:
            raise ValueError(
                f"the look at {n} seeds can never decide: the exact signed-rank test's smallest p there "
                f"is 2^-{n} = {2.0**-n:.2g}, above its nominal alpha {threshold:.2g}"
            )


def design_table(
    endpoints: pd.DataFrame,
    margin: dict[str, float],
    seeds: Sequence[int] = CANDIDATE_SEEDS,
    simulations: int = SIMULATIONS,
    seed: int = 0,
    decimals: int | None = 9,
    other: pd.DataFrame | None = None,
    ceiling: Sequence[float | None] | None = None,
) -> pd.DataFrame:
    """The group-sequential design at each largest seed count of ``seeds`` (one row each): its looks,
    each primary's power to be declared superior with a true effect of its margin and equivalent with
    none, both primaries together, the positive control's power to be detected when planted at the
    first primary's margin (the smallest effect of interest), and the mean seeds per arm trained and
    the share stopping at each look under each, the control being part of the stopping rule
    (:func:`~replication.analysis.sequential.stop_with_control`). Primaries are the keys of
    ``margin`` (columns of ``endpoints``, higher better), resampled jointly; the same simulation seed
    at every size, the equivalence scenario on the next. ``other``: the compared arm's own per-seed
    endpoints, where its spread may differ from TD3's (a sensitivity). ``ceiling``: per primary the
    largest value the compared arm's shifted draws may take (1 for a share), another sensitivity: the
    declared design shifts them unclipped."""
    names = list(margin)
    base = endpoints[names].to_numpy(dtype=np.float64)
    spread = None if other is None else other[names].to_numpy(dtype=np.float64)
    alpha = FAMILY_ALPHA / len(names)
    margins_, planted = list(margin.values()), margin[names[0]]

    def simulated(effects: list[float], looks: tuple[int, ...], seed_: int) -> PrimariesDesign:
        return primaries_design_power(
            base, effects, margins_, looks, alpha, simulations, seed_, decimals, spread, planted, ceiling=ceiling
        )

    rows = []
    for n in seeds:
        looks = looks_for(n)
        check_looks(looks, alpha)
        effect, none = simulated(margins_, looks, seed), simulated([0.0] * len(names), looks, seed + 1)
        row: dict[str, object] = {"seeds": n, "looks": looks}
        for j, name in enumerate(names):
            row[f"{name}_superiority"] = effect.superiority[j]
            row[f"{name}_equivalence"] = none.equivalence[j]
        row |= {
            "all_superiority": effect.all_superior,
            "all_equivalence": none.all_equivalent,
            "control_at_margin": effect.control_detected,
            "control_at_none": none.control_detected,
            "expected_seeds_at_margin": effect.expected_seeds,
            "expected_seeds_at_none": none.expected_seeds,
            "stopped_at_margin": effect.stopped_at,
            "stopped_at_none": none.stopped_at,
        }
        rows.append(row)
    return pd.DataFrame(rows).set_index("seeds")


def planned_seeds(table: pd.DataFrame, target: float = POWER_TARGET) -> int:
    """The smallest seed count of ``table`` (:func:`design_table`) at which every primary's
    superiority and equivalence power reach ``target``, and the positive control's power to be
    detected under both (where the table has it; both primaries together is reported, not the
    criterion); ValueError when none does."""
    criteria = [
        c
        for c in table.columns
        if (c.endswith(("_superiority", "_equivalence")) and not c.startswith("all_")) or c.startswith("control_at_")
    ]
    enough = table.index[(table[criteria] >= target).all(axis=1)]
    if len(enough) == 0:
        raise ValueError(
            f"no seed count of {list(table.index)} reaches power {target} on every primary, both ways, and on "
            "the positive control"
        )
    return int(min(enough))


def power_rows(table: pd.DataFrame, seeds: Sequence[int] | None = None) -> dict[int, dict[str, dict[str, float]]]:
    """The rows of :func:`design_table` (``seeds`` of them, default all) as a sequential plan's power
    table states them: per primary its superiority and equivalence, ``all`` (every primary together),
    and ``positive_control`` (its detection at the margins and at none)."""
    primaries = [c.removesuffix("_superiority") for c in table.columns if c.endswith("_superiority")]
    rows = {}
    for n in table.index if seeds is None else seeds:
        row = table.loc[n]
        control = {"at_margin": float(row["control_at_margin"]), "at_none": float(row["control_at_none"])}
        rows[int(n)] = {
            name: {"superiority": float(row[f"{name}_superiority"]), "equivalence": float(row[f"{name}_equivalence"])}
            for name in primaries
        } | {"positive_control": control}
    return rows


@dataclass(frozen=True)
class SequentialReading:
    """A group-sequential study read at its looks so far (:func:`sequential_reading`): how many looks
    are complete and how many seeds per arm they hold; per primary, the comparison's decision
    (:data:`~replication.analysis.sequential.DECISIONS`) and the look that made it (None while open);
    the positive control's decision per primary at the same looks (the compared algorithm against its
    handicapped self: "superior" is the control detected); and the look at which the study stopped
    (every primary and the control's late share decided, or the plan's last look read), None while it
    goes on."""

    looks_read: int
    seeds: int
    decisions: dict[str, str]
    decided_at: dict[str, int | None]
    control: dict[str, str]
    stopped_at: int | None

    @property
    def stopped(self) -> bool:
        return self.stopped_at is not None

    @property
    def beyond_stop(self) -> int:
        """Looks trained after the one the study stopped at (a deviation: the plan trains none)."""
        return self.looks_read - self.stopped_at if self.stopped_at is not None else 0


def complete_looks(plan: Preregistration, values: pd.DataFrame) -> int:
    """How many of a sequential plan's looks have every arm's runs in ``values`` (index arm,
    algorithm, group) with a value for every primary, each look's seeds being the plan's first ones."""
    if plan.looks is None:
        raise ValueError("the plan has no looks: it reads its seeds once (confirmatory_tests)")
    arms = {("comparison", a) for a in plan.algorithms} | {(arm, c.algorithm) for arm, c in plan.controls.items()}
    offsets = {"comparison": 0} | {arm: c.seed_offset for arm, c in plan.controls.items()}
    present = set(values.dropna(subset=[e.name for e in plan.endpoints]).index)
    read = 0
    for n in plan.looks.seeds:
        needed = {(arm, a, s + offsets[arm]) for arm, a in arms for s in plan.seeds[:n]}
        if not needed <= present:
            break
        read += 1
    return read


def look_pairs(
    plan: Preregistration, values: pd.Series, x: tuple[str, str], y: tuple[str, str], seeds: int
) -> tuple[np.ndarray, np.ndarray]:
    """One endpoint's values of sides ``x`` and ``y`` ((arm, algorithm), index arm, algorithm, group)
    on the plan's first ``seeds`` seeds of each (an arm's own seed offset applied), paired by
    position; runs of later seeds are left out, so that an arm ahead of another pairs all the same."""
    offsets = {"comparison": 0} | {arm: c.seed_offset for arm, c in plan.controls.items()}

    def side(key: tuple[str, str]) -> np.ndarray:
        wanted = [s + offsets[key[0]] for s in plan.seeds[:seeds]]
        chosen = values.loc[key].reindex(wanted)
        if chosen.isna().any():
            missing = [int(g) for g in chosen.index[chosen.isna()]]
            raise ValueError(f"{'/'.join(key)} has no value of {values.name} for seeds {missing}")
        return chosen.to_numpy(dtype=np.float64)

    return side(x), side(y)


def _oriented(plan: Preregistration, values: pd.DataFrame, x: tuple, y: tuple, n: int) -> np.ndarray:
    """Seeds × primaries of x − y over the first ``n`` seeds, each primary's better direction positive."""
    columns = []
    for endpoint in plan.endpoints:
        a, b = look_pairs(plan, values[endpoint.name], x, y, n)
        columns.append(a - b if endpoint.higher_is_better else b - a)
    return np.stack(columns, axis=1)


def sequential_reading(plan: Preregistration, values: pd.DataFrame) -> SequentialReading:
    """The plan's group-sequential rule (:func:`~replication.analysis.sequential.sequential_decisions`)
    on its complete looks: the comparison's primaries (x − y of the plan's primary pair), and the
    positive control's (the compared algorithm against its handicap, paired by position), each at the
    plan's per-look thresholds, ties as the plan says. The study stops at the first look at which
    every primary of the comparison and the control's first primary (the late share, the one its
    handicap was calibrated on) are decided (:func:`~replication.analysis.sequential.stop_with_control`),
    or at its last look. ValueError before the first look is complete."""
    read = complete_looks(plan, values)
    looks = plan.looks
    assert looks is not None  # complete_looks refuses a plan without
    check_looks(looks.seeds, looks.alpha_per_primary)
    if plan.controls["positive_control"].expected_sign != -1:
        raise ValueError("the reading takes the positive control to lower its algorithm's primaries (expected_sign -1)")
    if read == 0:
        raise ValueError(f"no look is complete yet: the first needs {looks.seeds[0]} seeds of every arm")
    n = looks.seeds[read - 1]
    margins = [e.margin for e in plan.endpoints]
    decimals = TIE_DECIMALS if plan.ties == "rounded" else None
    names = [e.name for e in plan.endpoints]
    x, y = plan.primary
    handicapped = plan.controls["positive_control"].algorithm
    compared = _oriented(plan, values, ("comparison", x), ("comparison", y), n)[None]
    planted = _oriented(plan, values, ("comparison", handicapped), ("positive_control", handicapped), n)[None]

    def rule(differences: np.ndarray, looks_read: int) -> Any:
        return sequential_decisions(differences, margins, looks.seeds, looks.alpha_per_primary, decimals, looks_read)

    comparison, control = rule(compared, read), rule(planted, read)
    decided = bool((comparison.decisions[0] != OPEN).all()) and control.decided_at[0, 0] >= 0
    last = read == len(looks.seeds)
    stopped_at = int(stop_with_control(comparison, control.decided_at[:, 0], read)[0]) + 1 if decided or last else None
    control = rule(planted, stopped_at or read)  # the control as read up to the stop
    return SequentialReading(
        read,
        n,
        {name: DECISIONS[int(c)] for name, c in zip(names, comparison.decisions[0], strict=True)},
        {name: (int(k) + 1 if k >= 0 else None) for name, k in zip(names, comparison.decided_at[0], strict=True)},
        {name: DECISIONS[int(c)] for name, c in zip(names, control.decisions[0], strict=True)},
        stopped_at,
    )


def look_table(plan: Preregistration, values: pd.DataFrame) -> pd.DataFrame:
    """The plan's tests at each complete look, as :func:`sequential_reading` holds them: one row per
    look, pair and primary, with the look's seeds per arm and its nominal one-sided threshold; the pair
    (the comparison, x − y of the plan's primary pair; the positive control, the compared algorithm
    over its handicap); the mean difference x − y; the one-sided p-values of superiority, inferiority
    and equivalence (:func:`~replication.analysis.sequential.look_tests`, each primary's better
    direction positive); and the primary's standing decision after that look, by the plan's rule (a
    primary decided at an earlier look keeps its decision; its later p-values are shown, not used; a
    look trained past the study's stop, a deviation, keeps the stopping look's decisions)."""
    reading = sequential_reading(plan, values)  # refuses a plan without looks, or before the first is complete
    read = reading.looks_read
    looks = plan.looks
    assert looks is not None
    decimals = TIE_DECIMALS if plan.ties == "rounded" else None
    thresholds = nominal_alphas([n / looks.seeds[-1] for n in looks.seeds], looks.alpha_per_primary)
    margins = [e.margin for e in plan.endpoints]
    handicapped = plan.controls["positive_control"].algorithm
    x, y = plan.primary
    pairs = {
        "comparison": (("comparison", x), ("comparison", y)),
        "positive_control": (("comparison", handicapped), ("positive_control", handicapped)),
    }
    last = reading.stopped_at or read
    rows = []
    for pair, (first, second) in pairs.items():
        oriented = _oriented(plan, values, first, second, looks.seeds[read - 1])
        for k, seeds in enumerate(looks.seeds[:read]):
            standing = sequential_decisions(
                oriented[None], margins, looks.seeds, looks.alpha_per_primary, decimals, min(k + 1, last)
            )
            for j, endpoint in enumerate(plan.endpoints):
                tests = look_tests(oriented[:seeds, j], endpoint.margin, decimals)
                sign = 1.0 if endpoint.higher_is_better else -1.0
                rows.append(
                    {
                        "look": k + 1,
                        "seeds": seeds,
                        "threshold": float(thresholds[k]),
                        "pair": pair,
                        "x": "/".join(first),
                        "y": "/".join(second),
                        "endpoint": endpoint.name,
                        "mean_difference": sign * float(oriented[:seeds, j].mean()),
                        "p_superiority": float(tests.superiority[0]),
                        "p_inferiority": float(tests.inferiority[0]),
                        "p_equivalence": float(tests.equivalence[0]),
                        "decision": DECISIONS[int(standing.decisions[0, j])],
                    }
                )
    return pd.DataFrame(rows).sort_values("look", kind="stable", ignore_index=True)  # look by look


FIG9_CLAIMS = {"late_score": "score_improvement", "late_distance_variance": "stability_improvement"}
"""The paper's Fig. 9 claims the deciding study tests as secondaries: the endpoint each is read on
(its "stability" as the variance of the final distance, our reading 1) and its claim's id."""


@dataclass(frozen=True)
class ClaimReading:
    """A paper's relative claim read on paired seeds: ATRTD3's improvement of its mean over TD3's (%),
    its 95% bootstrap interval over seeds, the claimed value and the verdict
    (:func:`~replication.analysis.stats.verdict`); inconclusive where TD3's values cross zero, where
    a relative change is undefined."""

    claim: str
    claimed: float
    value: float
    low: float
    high: float
    verdict: str
    ill_conditioned: bool


def claim_reading(
    x: ArrayLike, y: ArrayLike, claim: str, higher_is_better: bool, n_resamples: int = 10_000, seed: int = 0
) -> ClaimReading:
    """Claim ``claim`` (an id of the paper's claims registry) on per-seed values ``x`` (ATRTD3) and
    ``y`` (TD3), paired by position: ATRTD3's relative improvement of its mean over seeds on TD3's
    (:func:`~replication.domain.metrics.improvement` of the two means, as
    :func:`replication.analysis.evidence.compare` reads a study's seeds; a mean of per-seed ratios
    would let one seed with a small TD3 value dominate), and its percentile bootstrap interval
    resampling seed pairs. Our reading of a claim the paper makes per group."""
    a, b = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
    if a.shape != b.shape or a.ndim != 1 or len(a) < 2:
        raise ValueError(f"paired values need two equally long lists of at least 2 seeds, got {a.shape} and {b.shape}")

    def of_means(xs: np.ndarray, ys: np.ndarray, axis: int = -1) -> Any:
        return improvement(np.mean(xs, axis=axis), np.mean(ys, axis=axis), higher_is_better)

    value = float(of_means(a, b))
    ill_conditioned = bool(b.min() <= 0 <= b.max())
    low, high = bootstrap_interval([a, b], of_means, n_resamples, seed=seed, vectorized=True)
    table = claims_table()
    kind, claimed_value = str(table.loc[claim, "kind"]), float(table.loc[claim, "value"])
    said = "inconclusive" if ill_conditioned else verdict(kind, claimed_value, low, high)
    return ClaimReading(claim, claimed_value, value, low, high, said, ill_conditioned)


def secondary_tests(plan: Preregistration, values: pd.DataFrame, seeds: int) -> pd.DataFrame:
    """The plan's secondaries of ATRTD3 − TD3 (its primary pair), read once on its first ``seeds``
    seeds (the look the study stopped at), each as a fixed-sample test: one row per secondary
    endpoint with its label, the mean paired difference and its BCa interval, the two-sided p
    (Wilcoxon's signed-rank test; for the collapse rate, McNemar's exact test of the seeds where only
    one of the two collapsed, which it also counts), Benjamini–Hochberg over the secondaries, each
    decided at the plan's alpha (two-sided: stricter than the primaries' one-sided family), the
    equivalence p against the margin (TOST; for the collapse rate the exact bound of its discordant
    seeds, :func:`~replication.analysis.stats.discordance_equivalence`), and the verdict
    (:func:`~replication.analysis.confirmatory.verdict_words`).
    Not adjusted for the sequential stop, which the primaries and the control choose: they describe
    the seeds the study trained."""
    x, y = (("comparison", a) for a in plan.primary)
    missing = [e.name for e in plan.secondary_endpoints if e.name not in values.columns]
    if missing:
        raise ValueError(f"the per-seed endpoints have no column for the plan's secondaries {missing}")
    rows = []
    for endpoint in plan.secondary_endpoints:
        a, b = look_pairs(plan, values[endpoint.name], x, y, seeds)
        mean, low, high = paired_interval(a, b, n_resamples=plan.resamples)
        row: dict[str, object] = {"endpoint": endpoint.name, "label": endpoint_label(endpoint.name), "seeds": seeds}
        if endpoint.name == "collapsed":
            only_x, only_y = int(((a == 1) & (b == 0)).sum()), int(((a == 0) & (b == 1)).sum())
            within = discordance_equivalence(only_x + only_y, seeds, endpoint.margin)
            row |= {"only_atrtd3": only_x, "only_td3": only_y, "p": mcnemar_exact(only_x, only_y)}
        else:
            row["p"] = paired_test(a, b, ties=plan.ties)
            within = equivalence(a, b, endpoint.margin).p
        row |= {"mean_difference": mean, "low": low, "high": high}
        rows.append(row | {"margin": endpoint.margin, "tost_p": within})
    table = pd.DataFrame(rows)
    if table.empty:
        return table
    table["p_adjusted"] = benjamini_hochberg(table["p"].tolist())
    table["verdict"] = [
        verdict_words(endpoint, row.mean_difference, row.p_adjusted, row.tost_p, plan.alpha)
        for endpoint, row in zip(plan.secondary_endpoints, table.itertuples(), strict=True)
    ]
    return table.set_index("endpoint")


def fig9_readings(plan: Preregistration, values: pd.DataFrame, seeds: int) -> list[ClaimReading]:
    """The paper's Fig. 9 claims (:data:`FIG9_CLAIMS`) on the plan's first ``seeds`` seeds of ATRTD3
    and TD3 (:func:`claim_reading`), each where the plan names its endpoint as a secondary."""
    x, y = (("comparison", a) for a in plan.primary)
    direction = {e.name: e.higher_is_better for e in plan.secondary_endpoints}
    readings = []
    for name, claim in FIG9_CLAIMS.items():
        if name in direction:
            a, b = look_pairs(plan, values[name], x, y, seeds)
            readings.append(claim_reading(a, b, claim, direction[name], plan.resamples))
    return readings
