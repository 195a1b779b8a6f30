"""replication.analysis.stats pinned by numbers (the mutants that survived the suite, docs/mutation.md):
each interval is scipy's or numpy's on the same draws, each verdict's boundary on the side its rule
says, and the guards do what their docstrings say."""

import warnings

import numpy as np
import pytest
from scipy import stats as scipy_stats

from replication.analysis.stats import (
    EQUALS_TOLERANCE,
    bootstrap_interval,
    episode_bootstrap,
    iqm,
    probability_of_improvement,
    verdict,
    verdict_rule,
)

RNG = np.random.default_rng(7)
X, Y = RNG.normal(0.5, 0.2, 12), RNG.normal(0.4, 0.2, 12)


def _difference(x, y):
    return float(np.mean(x) - np.mean(y))


def test_the_bootstrap_interval_is_scipys_percentile_interval_with_its_defaults_and_seed():
    """Paired, percentile, 2,000 resamples, seed 0: the same draws as scipy's own call."""
    expected = scipy_stats.bootstrap(
        (X, Y), _difference, n_resamples=2000, confidence_level=0.95, method="percentile", paired=True,
        vectorized=False, rng=np.random.default_rng(0),
    ).confidence_interval  # fmt: skip
    assert bootstrap_interval([X, Y], _difference) == (expected.low, expected.high)
    narrow = scipy_stats.bootstrap(
        (X, Y), _difference, n_resamples=300, confidence_level=0.8, method="percentile", paired=True,
        vectorized=False, rng=np.random.default_rng(5),
    ).confidence_interval  # fmt: skip
    assert bootstrap_interval([X, Y], _difference, n_resamples=300, confidence=0.8, seed=5) == (narrow.low, narrow.high)


def test_the_bootstrap_interval_computes_in_float64_whatever_the_input():
    x32, y32 = X.astype(np.float32), Y.astype(np.float32)
    as64 = bootstrap_interval([x32.astype(np.float64), y32.astype(np.float64)], _difference, n_resamples=200)
    assert bootstrap_interval([x32, y32], _difference, n_resamples=200) == as64


def test_a_statistic_with_an_axis_keyword_is_vectorized_only_when_asked():
    """Not vectorized: the statistic sees one resample at a time, even if it takes ``axis`` (which
    scipy would otherwise read as vectorized)."""

    def ignores_axis(x, y, axis=None):
        return float(np.mean(x) - np.mean(y))

    plain = bootstrap_interval([X, Y], _difference, n_resamples=200)
    assert bootstrap_interval([X, Y], ignores_axis, n_resamples=200, vectorized=False) == plain


def test_two_seeds_are_resampled_and_a_constant_sample_is_its_statistic_computed_once():
    low, high = bootstrap_interval([np.array([0.0, 1.0])], np.mean, n_resamples=200)
    assert low == 0.0 and high == 1.0  # two different values: the resamples span them
    calls = []

    def counted(x):
        calls.append(1)
        return float(np.mean(x))

    assert bootstrap_interval([np.full(6, 0.25)], counted) == (0.25, 0.25) and len(calls) == 1
    assert bootstrap_interval([np.array([0.3])], counted) == (0.3, 0.3) and len(calls) == 2


def test_the_shortcut_passes_axis_to_a_vectorized_statistic_and_not_to_a_plain_one():
    def vectorized(x, *, axis):
        return np.mean(x, axis=axis)

    def plain(x):
        return float(np.mean(x))

    assert bootstrap_interval([np.full(4, 2.0)], vectorized, vectorized=True) == (2.0, 2.0)
    assert bootstrap_interval([np.full(4, 2.0)], plain, vectorized=False) == (2.0, 2.0)


def test_only_scipys_degenerate_data_warning_is_silenced():
    def warns(x):
        warnings.warn("the statistic's own warning", UserWarning, stacklevel=1)
        return float(np.mean(x))

    with pytest.warns(UserWarning, match="the statistic's own warning"):
        bootstrap_interval([X], warns, n_resamples=20)


def test_iqm_is_over_every_value_in_float64():
    grid = np.arange(1.0, 13.0).reshape(3, 4)
    assert iqm(grid) == iqm(grid.ravel()) == scipy_stats.trim_mean(grid.ravel(), 0.25)
    values = np.array([0.1, 0.7, 0.2, 0.3, 0.9, 0.4, 0.6, 0.8], dtype=np.float32)
    assert iqm(values) == scipy_stats.trim_mean(values.astype(np.float64), 0.25)


def test_probability_of_improvement_reads_numbers_and_needs_both_sides():
    assert probability_of_improvement(["10", "2"], ["9"]) == 0.5  # as numbers, not as text ("10" < "9")
    assert probability_of_improvement([2.0], ["10"]) == 0.0
    for x, y in (([], [1.0]), ([1.0], [])):
        with pytest.raises(ValueError, match="needs at least one value on each side"):
            probability_of_improvement(x, y)


def test_the_episode_bootstrap_is_numpys_percentile_of_its_own_draws():
    continuous = np.random.default_rng(3).uniform(0, 1, 50)  # no tied percentiles
    runs = {"a": np.array([100.0, 0.0, 0.0, 0.0]), "b": continuous}

    def statistic(resampled):
        return float(resampled["a"].max() + resampled["b"].mean())

    rng, values = np.random.default_rng(0), []
    for _ in range(400):
        values.append(statistic({k: r[rng.integers(0, len(r), len(r))] for k, r in runs.items()}))
    expected = tuple(float(v) for v in np.percentile(values, [2.5, 97.5]))
    assert episode_bootstrap(runs, statistic, 400) == (expected, 0) == episode_bootstrap(runs, statistic, 400, seed=0)
    assert expected[1] > 100  # the first row is drawn too


def test_the_episode_bootstrap_counts_the_replicates_that_are_not_finite():
    runs = {"a": np.array([0.0, 1.0, 2.0])}
    draws = iter(range(10))

    def statistic(resampled):  # every third replicate has no value
        return np.inf if next(draws) % 3 == 0 else float(resampled["a"].mean())

    (low, high), dropped = episode_bootstrap(runs, statistic, 10)
    assert dropped == 4 and np.isfinite(low) and np.isfinite(high)
    assert episode_bootstrap(runs, lambda r: 0.5, 1) == ((0.5, 0.5), 0)  # one finite replicate is its interval
    nan = episode_bootstrap(runs, lambda r: np.nan, 3)
    assert np.isnan(nan[0][0]) and nan[1] == 3


def test_each_verdict_boundary_falls_on_the_side_its_rule_says():
    assert verdict_rule().startswith('A claim "at least X" or "more than X" is *reproduced* when the whole 95%')
    assert verdict("at_least", 50.0, 50.0, 60.0) == "reproduced"  # the interval reaches X at its low end
    assert verdict("at_least", 50.0, 40.0, 50.0) == "inconclusive"  # it touches X: not wholly below
    assert verdict("equals", 50.0, 50.0, 53.0) == "reproduced"  # X at either end is inside
    assert verdict("equals", 50.0, 47.0, 50.0) == "reproduced"
    t = EQUALS_TOLERANCE
    assert verdict("equals", 50.0, 50.0 - t, 50.0 + t) == "reproduced"  # exactly the tolerance, both sides
    assert verdict("equals", 50.0, 46.0, 50.0 + t + 1) == "inconclusive"  # too wide on one side is too wide
    assert verdict("equals", 50.0, 50.0 - t - 1, 54.0) == "inconclusive"


def test_mcnemars_exact_test_is_the_binomial_of_the_discordant_pairs():
    from replication.analysis.stats import mcnemar_exact

    # 8 pairs where only x collapsed, 1 where only y did: 2 * P(X >= 8 | n=9, 1/2) = 2 * 10/512
    assert mcnemar_exact(8, 1) == pytest.approx(20 / 512)
    assert mcnemar_exact(1, 8) == mcnemar_exact(8, 1) and mcnemar_exact(0, 0) == 1.0
    assert mcnemar_exact(3, 3) == 1.0
    with pytest.raises(ValueError, match="discordant pairs are counts"):
        mcnemar_exact(-1, 2)


def test_the_collapse_rates_equivalence_bounds_the_discordant_seeds_exactly():
    from replication.analysis.stats import discordance_equivalence

    # no seed where only one arm collapsed: P(0 discordant | 14 seeds, rate 0.2) = 0.8^14, above 0.025
    assert discordance_equivalence(0, 14, 0.2) == pytest.approx(0.8**14) and 0.8**14 > 0.025
    assert discordance_equivalence(0, 28, 0.2) == pytest.approx(0.8**28)  # 28 seeds: equivalent
    # 2 of 28: P(X <= 2) = 0.8^28 + 28 0.2 0.8^27 + 378 0.2^2 0.8^26
    assert discordance_equivalence(2, 28, 0.2) == pytest.approx(0.8**28 + 28 * 0.2 * 0.8**27 + 378 * 0.04 * 0.8**26)
    with pytest.raises(ValueError, match="need 0 <= discordant <= pairs"):
        discordance_equivalence(15, 14, 0.2)
