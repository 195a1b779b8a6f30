"""Statistical inference on the paper's indexes: bootstrap intervals and plain verdicts on its claims.

The per-episode and late-window indexes themselves are in :mod:`replication.domain.metrics`.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Hashable, Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike
from scipy.stats import DegenerateDataWarning, bootstrap, trim_mean

__all__ = [
    "CLAIM_KINDS",
    "EQUALS_TOLERANCE",
    "bootstrap_interval",
    "discordance_equivalence",
    "episode_bootstrap",
    "iqm",
    "mcnemar_exact",
    "probability_of_improvement",
    "verdict",
    "verdict_rule",
]


def bootstrap_interval(
    samples: Sequence[np.ndarray],
    statistic: Callable[..., float],
    n_resamples: int = 2000,
    confidence: float = 0.95,
    seed: int = 0,
    vectorized: bool = False,
) -> tuple[float, float]:
    """Percentile bootstrap interval of ``statistic(*resampled)`` (scipy.stats.bootstrap, paired resampling).

    ``samples`` is a sequence of equally long arrays resampled together (e.g. the groups, or the
    seeds of two algorithms). ``vectorized``: ``statistic`` takes an ``axis`` keyword and reduces
    along it (much faster; scipy passes all resamples at once).
    """
    data = tuple(np.asarray(s, dtype=np.float64) for s in samples)
    if len(data[0]) < 2 or all(np.all(d == d[0]) for d in data):  # nothing to resample
        value = float(statistic(*data, axis=-1) if vectorized else statistic(*data))
        return value, value
    # All resamples alike (e.g. one side censored throughout): the percentile interval is that value.
    # Infinite resampled statistics (censored measures) make scipy's standard error invalid (inf − inf),
    # which the percentile interval does not use. Neither warning may reach a notebook's stderr.
    with warnings.catch_warnings(), np.errstate(invalid="ignore"):
        warnings.simplefilter("ignore", DegenerateDataWarning)
        result = bootstrap(
            data,
            statistic,
            n_resamples=n_resamples,
            confidence_level=confidence,
            method="percentile",
            paired=True,
            vectorized=vectorized,
            rng=np.random.default_rng(seed),
        )
    return float(result.confidence_interval.low), float(result.confidence_interval.high)


def iqm(values: ArrayLike) -> float:
    """Interquartile mean (Agarwal et al., NeurIPS 2021; rliable's ``aggregate_iqm``): the mean of the
    middle 50% of the values, ``scipy.stats.trim_mean(values, 0.25)``."""
    return float(trim_mean(np.asarray(values, dtype=np.float64), 0.25, axis=None))


def probability_of_improvement(x: ArrayLike, y: ArrayLike) -> float:
    """P(X > Y) of Agarwal et al. (rliable's ``probability_of_improvement`` for one task): the share of
    pairs (x_i, y_j) with x_i > y_j, ties counting one half; the Mann–Whitney U statistic / (n·m).
    Higher is better; ±inf values (e.g. a threshold never reached) compare as numbers do."""
    x, y = np.asarray(x, dtype=np.float64)[:, None], np.asarray(y, dtype=np.float64)[None, :]
    if x.size == 0 or y.size == 0:
        raise ValueError("probability_of_improvement needs at least one value on each side")
    return float(((x > y) + 0.5 * (x == y)).mean())


def episode_bootstrap(
    runs: Mapping[Hashable, np.ndarray],
    statistic: Callable[[dict[Hashable, np.ndarray]], float],
    n_resamples: int,
    seed: int = 0,
) -> tuple[tuple[float, float], int]:
    """Percentile 95% interval of ``statistic(resampled runs)``, resampling the rows (episodes) of each
    run's array with replacement, one draw per run per replicate.

    Returns the interval and how many replicates were not finite (a resample whose reference variance
    is 0 has no relative change); those are left out of the interval.
    """
    rng = np.random.default_rng(seed)
    values = []
    for _ in range(n_resamples):
        resampled = {key: rows[rng.integers(0, len(rows), len(rows))] for key, rows in runs.items()}
        values.append(statistic(resampled))
    array = np.asarray(values, dtype=np.float64)
    finite = array[np.isfinite(array)]
    if finite.size == 0:
        return (float("nan"), float("nan")), n_resamples
    low, high = np.percentile(finite, [2.5, 97.5])
    return (float(low), float(high)), int(n_resamples - finite.size)


EQUALS_TOLERANCE = 5.0
"""Percentage points within which a reproduced interval must lie to confirm an "equals" claim (ours)."""

CLAIM_KINDS = ("at_least", "more_than", "equals")
"""How a claim of the paper is phrased: "at least X", "more than X", or "X" (equals)."""


def verdict_rule() -> str:
    """:func:`verdict`'s rule in words (the claims report prints it, so that text and code agree)."""
    return (
        'A claim "at least X" or "more than X" is *reproduced* when the whole 95% interval reaches X, *not '
        'reproduced* when it lies wholly below X, *inconclusive* otherwise. A claim "equals X" is *not '
        f"reproduced* when the interval excludes X, *reproduced* when it lies within ±{EQUALS_TOLERANCE:g} "
        "percentage points of X, *inconclusive* when it contains X but is wider. An interval with an undefined "
        "bound is inconclusive."
    )


def verdict(kind: str, claimed: float, low: float, high: float) -> str:
    """Plain verdict on a claim given our interval [low, high] (NaN bounds: inconclusive).

    "at_least" / "more_than": reproduced when the whole interval reaches the claimed value, not
    reproduced when it lies wholly below it, inconclusive otherwise. "equals": not reproduced when the
    interval excludes the claimed value; reproduced when it lies within ±EQUALS_TOLERANCE points of
    it; inconclusive when it contains the value but is wider than that.
    """
    if kind not in CLAIM_KINDS:
        raise ValueError(f"unknown claim kind {kind!r}; expected one of {list(CLAIM_KINDS)}")
    if not (np.isfinite(low) and np.isfinite(high)):
        return "inconclusive"
    if kind in ("at_least", "more_than"):
        if low >= claimed:
            return "reproduced"
        return "not reproduced" if high < claimed else "inconclusive"
    if not low <= claimed <= high:
        return "not reproduced"
    return "reproduced" if claimed - EQUALS_TOLERANCE <= low and high <= claimed + EQUALS_TOLERANCE else "inconclusive"


def discordance_equivalence(discordant: int, pairs: int, margin: float) -> float:
    """An exact, conservative equivalence p for paired binary outcomes (a collapse, say): the
    one-sided binomial p of H0 "the discordance rate is at least ``margin``", from ``discordant`` of
    ``pairs`` seeds where exactly one side has the outcome (scipy.stats.binomtest). The difference of
    the two rates is at most the discordance rate, so rejecting H0 bounds it within ±``margin``; a
    t-test of the 0/1 differences would call no discordant pair "equivalent" at any size."""
    from scipy.stats import binomtest

    if not 0 <= discordant <= pairs or pairs < 1 or not 0 < margin < 1:
        raise ValueError(
            f"need 0 <= discordant <= pairs, pairs >= 1, margin in (0, 1); got {discordant}, {pairs}, {margin}"
        )
    return float(binomtest(discordant, pairs, margin, alternative="less").pvalue)


def mcnemar_exact(only_x: int, only_y: int) -> float:
    """McNemar's exact test of paired binary outcomes (a collapse, say): the two-sided binomial p of
    the discordant pairs, ``only_x`` seeds where only x has the outcome against ``only_y`` where only y
    has (scipy.stats.binomtest at 1/2); 1.0 with no discordant pair."""
    from scipy.stats import binomtest

    if only_x < 0 or only_y < 0:
        raise ValueError(f"discordant pairs are counts, got {only_x} and {only_y}")
    return float(binomtest(only_x, only_x + only_y).pvalue) if only_x + only_y else 1.0
