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

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy import optimize, stats

__all__ = ["DesignPower", "boundaries", "design_power", "nominal_alphas", "obrien_fleming_spending"]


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
    null (:func:`obrien_fleming_spending`)."""
    t = _check_fractions(fractions)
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
    return np.array(c)


def nominal_alphas(fractions: Sequence[float], alpha: float = 0.025) -> np.ndarray:
    """Each look's one-sided p threshold: 1 − Φ(c_k) for the :func:`boundaries` c_k."""
    return stats.norm.sf(boundaries(fractions, alpha))


@dataclass(frozen=True)
class DesignPower:
    """What a group-sequential study does, by simulation (:func:`design_power`): the share of
    simulated studies that declare superiority, and equivalence, at any look; the mean seeds per arm
    it trains before it stops; and the share that stop at each look (the last look takes the rest)."""

    superiority: float
    equivalence: float
    expected_seeds: float
    stopped_at: tuple[float, ...]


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
    (seeds per arm, increasing) the paired differences are tested by the one-sided signed-rank test
    for superiority and by its two one-sided tests against ±``margin`` for equivalence, each held to
    the look's :func:`nominal_alphas` (O'Brien–Fleming spending of ``alpha`` over the looks); the
    study stops at the first look where either is declared. A look can stop the study only if its
    seeds can reach its threshold: the exact test's smallest one-sided p is 2⁻ⁿ at n seeds, so an
    early look's few seeds must be chosen against its small nominal alpha."""
    values = np.asarray(base, dtype=np.float64)
    if values.ndim != 1 or len(values) < 2 or not np.isfinite(values).all():
        raise ValueError(f"the base needs at least 2 finite per-seed values, got shape {values.shape}")
    n = np.asarray(looks, dtype=int)
    if n.ndim != 1 or len(n) == 0 or n[0] < 2 or np.any(np.diff(n) <= 0):
        raise ValueError(f"looks are increasing seed counts of at least 2, got {list(looks)}")
    if not margin > 0:
        raise ValueError(f"an equivalence margin is positive, got {margin}")
    nominal = nominal_alphas(n / n[-1], alpha)
    rng = np.random.default_rng(seed)
    x = values[rng.integers(0, len(values), size=(n_simulations, n[-1]))] + effect
    y = values[rng.integers(0, len(values), size=(n_simulations, n[-1]))]
    d = x - y
    open_ = np.ones(n_simulations, dtype=bool)
    superior = np.zeros(n_simulations, dtype=bool)
    equivalent = np.zeros(n_simulations, dtype=bool)
    stop = np.full(n_simulations, len(n) - 1)
    for k, (seeds, threshold) in enumerate(zip(n, nominal, strict=True)):
        first = d[:, :seeds]
        p_better = _signed_rank(first, "greater")
        p_tost = np.maximum(_signed_rank(first + margin, "greater"), _signed_rank(first - margin, "less"))
        better_here, same_here = open_ & (p_better <= threshold), open_ & (p_tost <= threshold)
        superior |= better_here
        equivalent |= same_here & ~better_here
        stopping = better_here | same_here
        stop[stopping] = k
        open_ &= ~stopping
    stopped_at = tuple(float(np.mean(stop == k)) for k in range(len(n)))
    return DesignPower(float(superior.mean()), float(equivalent.mean()), float(n[stop].mean()), stopped_at)


def _signed_rank(differences: np.ndarray, alternative: str) -> np.ndarray:
    """The one-sided Wilcoxon signed-rank p of each row (the exact law up to 50 seeds, as the plans'
    power simulations; a row of zeros rejects nothing)."""
    method = "exact" if differences.shape[1] <= 50 else "asymptotic"
    with np.errstate(invalid="ignore"):
        p = stats.wilcoxon(differences, alternative=alternative, axis=1, method=method).pvalue
    return np.nan_to_num(p, nan=1.0)
