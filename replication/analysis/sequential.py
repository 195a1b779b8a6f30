"""Group-sequential looks for the deciding study (issue 42): a study that may stop early, at declared
seed counts, spends its one-sided alpha over its looks by the Lan–DeMets spending function of
O'Brien–Fleming type, so that the chance of a false rejection at any look stays alpha.

:func:`obrien_fleming_spending` is the spending function; :func:`boundaries` turns it into one
critical z per look, from the joint normal law of the looks' statistics (corr(z_i, z_j) =
sqrt(t_i / t_j) for information fractions t_i ≤ t_j); :func:`nominal_alphas` gives each look's
one-sided p threshold, which a test's p-value is held to. Published values pin them (gsDesign's
``sfLDOF``, rpact's ``asOF``: 2.963 and 1.969 at two equal looks, 3.710, 2.511 and 1.993 at three;
O'Brien and Fleming's own 1979 constants, 2.797 and 1.977, are a different rule).
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy import optimize, stats

__all__ = [
    "DECISIONS",
    "EQUIVALENT",
    "INFERIOR",
    "OPEN",
    "SUPERIOR",
    "DesignPower",
    "LookTests",
    "PrimariesDesign",
    "SequentialOutcome",
    "boundaries",
    "design_power",
    "look_decisions",
    "look_tests",
    "nominal_alphas",
    "obrien_fleming_spending",
    "primaries_design_power",
    "sequential_decisions",
    "stop_with_control",
]


def obrien_fleming_spending(t: float | np.ndarray, alpha: float = 0.025) -> np.ndarray:
    """Lan and DeMets (1983), O'Brien–Fleming type: the one-sided alpha spent by information fraction
    ``t`` ∈ (0, 1], α(t) = 2 − 2 Φ(z_{1−α/2} / √t); α(1) = alpha."""
    t = np.asarray(t, dtype=np.float64)
    if np.any((t <= 0) | (t > 1)):
        raise ValueError(f"information fractions must lie in (0, 1], got {t}")
    if not 0 < alpha < 0.5:
        raise ValueError(f"a one-sided alpha lies in (0, 0.5), got {alpha}")
    return 2.0 - 2.0 * stats.norm.cdf(stats.norm.ppf(1.0 - alpha / 2.0) / np.sqrt(t))


_PRECISE = {"seed": 0, "abseps": 1e-7, "releps": 1e-7, "maxpts": 100_000}


def _check_fractions(fractions: Sequence[float]) -> np.ndarray:
    t = np.asarray(fractions, dtype=np.float64)
    if t.ndim != 1 or len(t) == 0 or np.any(np.diff(t) <= 0) or t[-1] != 1.0 or t[0] <= 0:
        raise ValueError(f"looks need increasing information fractions ending at 1, got {list(fractions)}")
    return t


def _excess(ck: float, joint: Any, before: list[float], none_before: float, increment: float) -> float:
    """P(no rejection at the looks before, z_k ≥ ck) less the alpha look k may spend."""
    return none_before - float(joint.cdf(np.array([*before, ck]))) - increment


def boundaries(fractions: Sequence[float], alpha: float = 0.025) -> np.ndarray:
    """The critical z of each look at the information ``fractions`` (increasing, the last 1): look k
    rejects when z_k ≥ c_k, having not rejected before, with probability α(t_k) − α(t_{k−1}) under the
    null (:func:`obrien_fleming_spending`). Remembered per fractions and alpha: each is seconds of
    numerical integration, and the same number every time."""
    return np.array(_boundaries(tuple(_check_fractions(fractions).tolist()), float(alpha)))


@functools.lru_cache(maxsize=64)
def _boundaries(fractions: tuple[float, ...], alpha: float) -> tuple[float, ...]:
    t = np.array(fractions)
    spent = obrien_fleming_spending(t, alpha)
    c: list[float] = []
    for k in range(len(t)):
        if k == 0:
            c.append(float(stats.norm.isf(spent[0])))
            continue
        corr = np.sqrt(np.minimum.outer(t[: k + 1], t[: k + 1]) / np.maximum.outer(t[: k + 1], t[: k + 1]))
        # scipy integrates the normal law by quasi-Monte Carlo: seeded, and fine, so that a boundary is
        # the same number every time
        earlier = stats.multivariate_normal(mean=np.zeros(k), cov=corr[:k, :k], **_PRECISE)
        joint = stats.multivariate_normal(mean=np.zeros(k + 1), cov=corr, **_PRECISE)
        none_before = float(earlier.cdf(np.array(c)))  # P(no rejection at the looks before)
        increment = float(spent[k] - spent[k - 1])
        c.append(float(optimize.brentq(_excess, 0.0, 10.0, args=(joint, c, none_before, increment), xtol=1e-7)))
    return tuple(c)


def nominal_alphas(fractions: Sequence[float], alpha: float = 0.025) -> np.ndarray:
    """Each look's one-sided p threshold: 1 − Φ(c_k) for the :func:`boundaries` c_k."""
    return stats.norm.sf(boundaries(fractions, alpha))


OPEN, SUPERIOR, EQUIVALENT, INFERIOR = 0, 1, 2, 3
"""A primary's state at a look (:func:`look_decisions`): not yet decided, or decided better than the
reference, within ± its margin of it, or worse."""

DECISIONS = {OPEN: "open", SUPERIOR: "superior", EQUIVALENT: "equivalent", INFERIOR: "inferior"}
"""Each state's name, as the readings write it."""


@dataclass(frozen=True)
class LookTests:
    """The one-sided signed-rank p-values one look holds to its threshold (:func:`look_tests`), one
    per row of paired differences (better direction positive): of d > 0 (superiority), of d < 0
    (inferiority), and the larger of TOST's two, d + margin > 0 and d − margin < 0 (equivalence)."""

    superiority: np.ndarray
    inferiority: np.ndarray
    equivalence: np.ndarray


def look_tests(differences: ArrayLike, margin: float, decimals: int | None = None) -> LookTests:
    """The tests of one look on each row of ``differences`` (better direction positive), each by
    :func:`_signed_rank` (the plans' tie rule); ``decimals`` rounds the differences, and the shifted
    ones again, so that differences equal in exact arithmetic tie."""
    d = np.atleast_2d(np.asarray(differences, dtype=np.float64))

    def rounded(x: np.ndarray) -> np.ndarray:
        return x if decimals is None else np.round(x, decimals)

    return LookTests(
        _signed_rank(rounded(d), "greater"),
        _signed_rank(rounded(d), "less"),
        np.maximum(_signed_rank(rounded(d + margin), "greater"), _signed_rank(rounded(d - margin), "less")),
    )


def look_decisions(differences: ArrayLike, margin: float, threshold: float, decimals: int | None = None) -> np.ndarray:
    """Each row's decision at one look, from its paired differences (better direction positive) and
    their :func:`look_tests`: superior when the one-sided test of d > 0 has p ≤ ``threshold``;
    inferior when that of d < 0 has; else equivalent when both one-sided tests against ± ``margin``
    (TOST) have; else open. One function for the plan's simulated studies and for the study's own
    looks."""
    tests = look_tests(differences, margin, decimals)
    decided = np.full(len(tests.superiority), OPEN)
    decided[tests.equivalence <= threshold] = EQUIVALENT
    decided[tests.inferiority <= threshold] = INFERIOR
    decided[tests.superiority <= threshold] = SUPERIOR
    return decided


@dataclass(frozen=True)
class SequentialOutcome:
    """What a group-sequential study of one or more primaries decides: each primary's decision (rows:
    studies, columns: primaries; :data:`DECISIONS`) and the look that decided it (0, 1, …; −1 while
    open), and the look at which each study stopped."""

    decisions: np.ndarray
    stopped: np.ndarray
    decided_at: np.ndarray


def sequential_decisions(
    differences: ArrayLike,
    margins: Sequence[float],
    looks: Sequence[int],
    alpha: float,
    decimals: int | None = None,
    read: int | None = None,
) -> SequentialOutcome:
    """The group-sequential rule on paired differences ``differences`` (studies × seeds × primaries,
    each primary's better direction positive; seeds in training order): at each look (seeds per arm)
    each primary still open is decided by :func:`look_decisions` at that look's :func:`nominal_alphas`
    of ``alpha``; a decided primary stays decided; a study stops at the first look at which every
    primary is decided, or at the last, where an undecided one stays open (inconclusive). ``read``
    reads only the first looks of the plan (a study under way: its thresholds stay the plan's); a
    study still running after them is reported as stopped at the last look read."""
    d = np.asarray(differences, dtype=np.float64)
    if d.ndim != 3 or d.shape[2] != len(margins):
        raise ValueError(f"differences are studies × seeds × primaries ({len(margins)}), got shape {d.shape}")
    planned = _check_looks(looks)
    read = len(planned) if read is None else read
    if not 1 <= read <= len(planned):
        raise ValueError(f"read 1 to {len(planned)} looks of {list(looks)}, got {read}")
    nominal = nominal_alphas(planned / planned[-1], alpha)[:read]
    n = planned[:read]
    if d.shape[1] < n[-1]:
        raise ValueError(f"the last look needs {n[-1]} seeds, got {d.shape[1]}")
    if not all(m > 0 for m in margins):
        raise ValueError(f"an equivalence margin is positive, got {list(margins)}")
    decisions = np.full(d.shape[::2], OPEN)
    decided_at = np.full(d.shape[::2], -1)
    stopped = np.full(len(d), len(n) - 1)
    running = np.ones(len(d), dtype=bool)
    for k, (seeds, threshold) in enumerate(zip(n, nominal, strict=True)):
        for j, margin in enumerate(margins):
            undecided = running & (decisions[:, j] == OPEN)
            if undecided.any():
                decisions[undecided, j] = look_decisions(d[undecided, :seeds, j], margin, threshold, decimals)
                decided_at[undecided & (decisions[:, j] != OPEN), j] = k
        done = running & (decisions != OPEN).all(axis=1)
        stopped[done] = k
        running &= ~done
    return SequentialOutcome(decisions, stopped, decided_at)


def _check_looks(looks: Sequence[int]) -> np.ndarray:
    n = np.asarray(looks, dtype=int)
    if n.ndim != 1 or len(n) == 0 or n[0] < 2 or np.any(np.diff(n) <= 0):
        raise ValueError(f"looks are increasing seed counts of at least 2, got {list(looks)}")
    return n


@dataclass(frozen=True)
class DesignPower:
    """What a group-sequential study does, by simulation (:func:`design_power`): the share of
    simulated studies that declare superiority, and equivalence, at any look; the mean seeds per arm
    it trains before it stops; and the share that stop at each look (the last look takes the rest)."""

    superiority: float
    equivalence: float
    expected_seeds: float
    stopped_at: tuple[float, ...]


def _draws(
    values: np.ndarray,
    effects: np.ndarray,
    n_simulations: int,
    seeds: int,
    seed: int,
    other: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Both arms of simulated paired studies (studies × seeds × endpoints each): each arm's seeds
    drawn with replacement from the pilot's per-seed rows ``values`` (seeds × endpoints, each a seed's
    endpoints together, so that they keep their correlation), the two arms independently, the first
    shifted by ``effects``. ``other``: the first arm's own rows instead (another algorithm's spread),
    moved to the pilot's means first, so that ``effects`` stays the true difference."""
    rng = np.random.default_rng(seed)
    first = values if other is None else other - other.mean(axis=0) + values.mean(axis=0)
    x = first[rng.integers(0, len(first), size=(n_simulations, seeds))] + effects
    y = values[rng.integers(0, len(values), size=(n_simulations, seeds))]
    return x, y


def _pilot_values(base: ArrayLike) -> np.ndarray:
    values = np.asarray(base, dtype=np.float64)
    values = values[:, None] if values.ndim == 1 else values
    if values.ndim != 2 or len(values) < 2 or not np.isfinite(values).all():
        raise ValueError(f"the base needs at least 2 finite per-seed values, got shape {values.shape}")
    return values


def design_power(
    base: ArrayLike,
    effect: float,
    margin: float,
    looks: Sequence[int],
    alpha: float = 0.025,
    n_simulations: int = 20_000,
    seed: int = 0,
) -> DesignPower:
    """A group-sequential comparison on one endpoint (higher is better), simulated on a pilot's
    per-seed values ``base`` of the reference arm: each simulated study draws each arm's seeds with
    replacement from ``base``, independently (the pilot has one arm, so the pairs' correlation is
    taken as none, which widens the differences), the other arm shifted by ``effect``. At each look
    (seeds per arm, increasing) the paired differences are decided by :func:`sequential_decisions`
    (the one-sided signed-rank tests for superiority and inferiority, and TOST against ±``margin``,
    each held to the look's :func:`nominal_alphas`, O'Brien–Fleming spending of ``alpha`` over the
    looks); the study stops at the first look that decides. A look can stop the study only if its
    seeds can reach its threshold: the exact test's smallest one-sided p is 2⁻ⁿ at n seeds, so an
    early look's few seeds must be chosen against its small nominal alpha."""
    values, n = _pilot_values(base), _check_looks(looks)
    if values.shape[1] != 1:
        raise ValueError(
            f"design_power reads one endpoint; got {values.shape[1]} (primaries_design_power reads several)"
        )
    x, y = _draws(values, np.array([effect]), n_simulations, n[-1], seed)
    outcome = sequential_decisions(x - y, [margin], looks, alpha)
    decided = outcome.decisions[:, 0]
    stopped_at = tuple(float(np.mean(outcome.stopped == k)) for k in range(len(n)))
    return DesignPower(
        float(np.mean(decided == SUPERIOR)),
        float(np.mean(decided == EQUIVALENT)),
        float(n[outcome.stopped].mean()),
        stopped_at,
    )


@dataclass(frozen=True)
class PrimariesDesign:
    """A group-sequential study of several primaries at one true effect, by simulation
    (:func:`primaries_design_power`): per primary, the share of simulated studies that declared it
    superior, equivalent and inferior; the share that declared every primary superior (equivalent);
    the mean seeds per arm trained; the share stopping at each look."""

    superiority: tuple[float, ...]
    equivalence: tuple[float, ...]
    inferiority: tuple[float, ...]
    all_superior: float
    all_equivalent: float
    expected_seeds: float
    stopped_at: tuple[float, ...]
    control_detected: float | None = None
    """With a positive control: the share of simulated studies that detected it (declared the
    compared arm superior to its handicapped self on the control's primary)."""


def primaries_design_power(
    base: ArrayLike,
    effects: Sequence[float],
    margins: Sequence[float],
    looks: Sequence[int],
    alpha: float,
    n_simulations: int = 20_000,
    seed: int = 0,
    decimals: int | None = None,
    other: ArrayLike | None = None,
    control: float | None = None,
    control_primary: int = 0,
    ceiling: Sequence[float | None] | None = None,
) -> PrimariesDesign:
    """:func:`design_power` for several primaries (``base``: the pilot's seeds × primaries, each in
    its better direction, so that higher is better): seeds drawn jointly, each primary shifted by its
    ``effects`` entry and held to ``alpha`` (the caller divides a family's alpha among the primaries),
    the study stopping once every primary is decided (:func:`sequential_decisions`). ``other``: the
    compared arm's own per-seed rows, where its spread may differ from the pilot's (a sensitivity).

    ``control``: a positive control planted at this effect on primary ``control_primary`` (the
    compared arm's own seeds against a handicapped copy drawn from the pilot's rows, on the same
    simulated seeds), read by the same rule; the study then stops only once that primary of the
    control is decided too (:func:`stop_with_control`).

    ``ceiling``: per primary the largest value it can take (1 for a share; None for none): the shifted
    arm's draws are clipped there, so that an effect cannot carry a seed past what the endpoint allows
    (the realised mean effect then falls short of ``effects`` near the ceiling)."""
    values, n = _pilot_values(base), _check_looks(looks)
    spread = None if other is None else _pilot_values(other)
    if spread is not None and spread.shape[1] != values.shape[1]:
        raise ValueError(f"the other arm's rows have {spread.shape[1]} primaries, the base {values.shape[1]}")
    if not len(effects) == len(margins) == values.shape[1]:
        raise ValueError(
            f"one effect and one margin per primary ({values.shape[1]}), got {len(effects)} and {len(margins)}"
        )
    x, y = _draws(values, np.asarray(effects, dtype=np.float64), n_simulations, n[-1], seed, spread)
    if ceiling is not None:
        if len(ceiling) != values.shape[1]:
            raise ValueError(f"one ceiling per primary ({values.shape[1]}), got {len(ceiling)}")
        x = np.minimum(x, np.array([np.inf if c is None else c for c in ceiling], dtype=np.float64))
    outcome = sequential_decisions(x - y, margins, looks, alpha, decimals)
    stopped, detected = outcome.stopped, None
    if control is not None:
        j = control_primary
        handicapped = values[np.random.default_rng([seed, 1]).integers(0, len(values), size=(n_simulations, n[-1]))]
        planted = (y[..., j] - (handicapped[..., j] - control))[..., None]  # compared arm over its handicap
        checked = sequential_decisions(planted, [margins[j]], looks, alpha, decimals)
        stopped = stop_with_control(outcome, checked.decided_at[:, 0], len(n))
        detected = float(np.mean(checked.decisions[:, 0] == SUPERIOR))
    superior, equivalent, inferior = (
        tuple(float(v) for v in np.mean(outcome.decisions == code, axis=0)) for code in (SUPERIOR, EQUIVALENT, INFERIOR)
    )
    return PrimariesDesign(
        superior,
        equivalent,
        inferior,
        all_superior=float(np.mean((outcome.decisions == SUPERIOR).all(axis=1))),
        all_equivalent=float(np.mean((outcome.decisions == EQUIVALENT).all(axis=1))),
        expected_seeds=float(n[stopped].mean()),
        stopped_at=tuple(float(np.mean(stopped == k)) for k in range(len(n))),
        control_detected=detected,
    )


def stop_with_control(outcome: SequentialOutcome, control_decided_at: ArrayLike, looks: int) -> np.ndarray:
    """The look (0-based) at which each study stops when its positive control is part of the rule:
    the later of the comparison's stop with every primary decided and the look that decided the
    control's primary (``control_decided_at``, −1 while open), the last look where either stays open.
    The control must be read at the thresholds the comparison is, until it is decided, so that a
    comparison that decides early cannot leave its control unread."""
    decided = (outcome.decisions != OPEN).all(axis=1)
    control = np.asarray(control_decided_at)
    last = looks - 1
    return np.where(decided & (control >= 0), np.maximum(outcome.stopped, control), last)


def _signed_rank(differences: np.ndarray, alternative: str) -> np.ndarray:
    """The one-sided Wilcoxon signed-rank p of each row (the exact law up to 50 seeds, as the plans'
    power simulations; a row of zeros rejects nothing). Zero differences are dropped; scipy's exact
    law ignores ties among the others (rounded shares tie often), so its p is approximate there."""
    method = "exact" if differences.shape[1] <= 50 else "asymptotic"
    with np.errstate(invalid="ignore"):
        p = stats.wilcoxon(differences, alternative=alternative, axis=1, method=method).pvalue
    return np.nan_to_num(p, nan=1.0)
