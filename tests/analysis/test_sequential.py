"""Group-sequential looks (issue 42): the Lan–DeMets O'Brien–Fleming spending function and its
boundaries, against values published by gsDesign (sfLDOF) and rpact (asOF), and by simulation."""

import numpy as np
import pytest
from scipy import stats

from replication.analysis.sequential import boundaries, nominal_alphas, obrien_fleming_spending


def test_the_spending_function_spends_all_of_alpha_at_the_end_and_little_early():
    assert obrien_fleming_spending(1.0, 0.025) == pytest.approx(0.025)
    assert obrien_fleming_spending(0.5, 0.025) == pytest.approx(0.0015253, abs=1e-6)  # 2 − 2Φ(2.2414/√0.5)
    spent = obrien_fleming_spending(np.linspace(0.1, 1, 10))
    assert np.all(np.diff(spent) > 0)
    for bad in (0.0, 1.2):
        with pytest.raises(ValueError, match="information fractions must lie in"):
            obrien_fleming_spending(bad)


@pytest.mark.parametrize(
    "fractions, published",
    [
        ([1.0], [1.960]),
        ([0.5, 1.0], [2.963, 1.969]),  # gsDesign gsDesign(k=2, test.type=1, sfu=sfLDOF); rpact asOF
        ([1 / 3, 2 / 3, 1.0], [3.710, 2.511, 1.993]),
    ],
)
def test_the_boundaries_are_the_published_ones(fractions, published):
    assert boundaries(fractions, 0.025) == pytest.approx(published, abs=5e-4)


def test_under_the_null_the_looks_reject_alpha_of_the_time_in_all():
    """Simulated: z at each look from one running sum of independent normals (information ∝ seeds)."""
    fractions = [0.5, 0.75, 1.0]
    c = boundaries(fractions)
    rng = np.random.default_rng(0)
    n = 40
    steps = rng.standard_normal((200_000, n))
    sums = np.cumsum(steps, axis=1)
    looks = [int(f * n) for f in fractions]
    z = np.stack([sums[:, k - 1] / np.sqrt(k) for k in looks], axis=1)
    rejected = (z >= c).any(axis=1).mean()
    assert rejected == pytest.approx(0.025, abs=0.0015)
    first = (z[:, 0] >= c[0]).mean()
    assert first == pytest.approx(obrien_fleming_spending(0.5), abs=0.0004)
    assert nominal_alphas(fractions) == pytest.approx(stats.norm.sf(c))
    with pytest.raises(ValueError, match="increasing information fractions ending at 1"):
        boundaries([0.5, 0.9])


BASE = np.linspace(0.65, 0.9, 16)  # a pilot's per-seed late shares, spread like the 256-256 pilot's


def test_one_look_is_the_fixed_sample_signed_rank_test_on_the_same_draws():
    from replication.analysis.sequential import design_power

    result = design_power(BASE, 0.05, 0.1, (20,), n_simulations=4000, seed=3)
    rng = np.random.default_rng(3)
    x = BASE[rng.integers(0, 16, size=(4000, 20))] + 0.05
    y = BASE[rng.integers(0, 16, size=(4000, 20))]
    p = stats.wilcoxon(x - y, alternative="greater", axis=1, method="exact").pvalue
    superior = p <= 0.025
    assert result.superiority == pytest.approx(superior.mean())
    assert result.expected_seeds == 20 and result.stopped_at == (1.0,)


def test_the_looks_keep_both_errors_within_alpha_and_stop_early_on_a_large_effect():
    from replication.analysis.sequential import design_power

    looks = (10, 15, 20)
    null = design_power(BASE, 0.0, 0.1, looks, n_simulations=20_000)
    se = np.sqrt(0.025 * 0.975 / 20_000)
    assert null.superiority <= 0.025 + 3 * se  # no effect: superiority declared at most alpha of the time
    at_margin = design_power(BASE, 0.1, 0.1, looks, n_simulations=20_000)
    assert at_margin.equivalence <= 0.025 + 3 * se  # a difference as large as the margin: equivalence rarely
    large = design_power(BASE, 0.5, 0.1, looks, n_simulations=2000)
    assert large.superiority == 1.0 and large.expected_seeds == 10 and large.stopped_at[0] == 1.0
    assert sum(null.stopped_at) == pytest.approx(1.0) and 10 <= null.expected_seeds <= 20
    # the exact test's smallest p at 8 seeds is 2⁻⁸ = 0.0039, above the first look's 0.0015: it never stops there
    assert design_power(BASE, 0.5, 0.1, (8, 16), n_simulations=500).stopped_at[0] == 0.0
    for bad, message in (((1, 4), "at least 2"), ((8, 8), "increasing"), ((), "increasing")):
        with pytest.raises(ValueError, match=message):
            design_power(BASE, 0.0, 0.1, bad)
    with pytest.raises(ValueError, match="margin is positive"):
        design_power(BASE, 0.0, 0.0, looks)


def test_a_look_decides_superior_inferior_equivalent_or_open_by_the_signed_rank_tests():
    from replication.analysis.sequential import EQUIVALENT, INFERIOR, OPEN, SUPERIOR, look_decisions

    rng = np.random.default_rng(0)
    small = rng.normal(0.0, 0.01, size=20)  # within ±0.1 of nothing, by much
    rows = np.stack([0.3 + small, -0.3 + small, small, rng.normal(0.0, 0.3, size=20)])
    assert list(look_decisions(rows, 0.1, 0.025)) == [SUPERIOR, INFERIOR, EQUIVALENT, OPEN]
    # the same rows one at a time, and the TOST's two sides by scipy directly
    assert [look_decisions(r, 0.1, 0.025)[0] for r in rows] == [SUPERIOR, INFERIOR, EQUIVALENT, OPEN]
    upper = stats.wilcoxon(rows[2] - 0.1, alternative="less", method="exact").pvalue
    lower = stats.wilcoxon(rows[2] + 0.1, alternative="greater", method="exact").pvalue
    assert max(upper, lower) <= 0.025
    # at 4 seeds the exact test's smallest one-sided p is 1/16: nothing is decided at 0.025
    assert look_decisions(rows[:, :4], 0.1, 0.025).tolist() == [OPEN] * 4


def test_a_looks_tests_are_scipys_one_sided_signed_rank_tests_and_its_decision_holds_them_to_the_threshold():
    from replication.analysis.sequential import EQUIVALENT, INFERIOR, OPEN, SUPERIOR, look_decisions, look_tests

    rng = np.random.default_rng(3)
    rows = rng.normal(0.02, 0.05, size=(40, 14))
    tests = look_tests(rows, 0.05)
    for r, sup, inf, eq in zip(rows, tests.superiority, tests.inferiority, tests.equivalence, strict=True):
        assert sup == pytest.approx(stats.wilcoxon(r, alternative="greater", method="exact").pvalue)
        assert inf == pytest.approx(stats.wilcoxon(r, alternative="less", method="exact").pvalue)
        tost = max(
            stats.wilcoxon(r + 0.05, alternative="greater", method="exact").pvalue,
            stats.wilcoxon(r - 0.05, alternative="less", method="exact").pvalue,
        )
        assert eq == pytest.approx(tost)
    for threshold in (0.001, 0.01, 0.05):
        expected = np.where(
            tests.superiority <= threshold,
            SUPERIOR,
            np.where(
                tests.inferiority <= threshold, INFERIOR, np.where(tests.equivalence <= threshold, EQUIVALENT, OPEN)
            ),
        )
        assert look_decisions(rows, 0.05, threshold).tolist() == expected.tolist()
    assert len(set(look_decisions(rows, 0.05, 0.05).tolist())) > 1  # the draws reach more than one decision


def test_zero_differences_are_dropped_and_tied_ones_keep_the_exact_law():
    """The plans' tie rule (decision: ties): zeros dropped, then the exact law of the remaining count,
    on mid-ranks where they tie. scipy's default would switch to the normal law at a zero: on 14
    seeds, one of them zero and 13 better, its p (0.00074) would miss the deciding study's first-look
    threshold (0.00041), which the exact law's 2⁻¹³ (0.00012) reaches."""
    from replication.analysis.sequential import OPEN, SUPERIOR, look_decisions

    d = np.array([0.0, *np.arange(1, 14) / 500])
    assert stats.wilcoxon(d, alternative="greater").pvalue > 0.00041  # scipy's default
    assert look_decisions(d, 0.1, 0.00041)[0] == SUPERIOR
    assert look_decisions(d, 0.01, 2.0**-13)[0] == SUPERIOR and look_decisions(d, 0.01, 0.99 * 2.0**-13)[0] == OPEN
    tied = np.array([0.0, 0.002, 0.002, -0.004, *np.arange(3, 13) / 500])
    p = stats.wilcoxon(tied[tied != 0], alternative="greater", method="exact").pvalue
    assert 2.0**-13 < p < 0.01
    assert look_decisions(tied, 0.01, p)[0] == SUPERIOR and look_decisions(tied, 0.01, 0.999 * p)[0] == OPEN


def test_a_decided_primary_stays_decided_and_a_study_stops_when_every_primary_is():
    from replication.analysis.sequential import EQUIVALENT, OPEN, SUPERIOR, sequential_decisions

    rng = np.random.default_rng(1)
    n = 30
    first = np.full(n, 0.5) + rng.normal(0, 0.01, n)
    first[15:] = -0.5  # superior by the first look's 15 seeds; the rest would undo it
    noisy = rng.normal(0.0, 0.5, n)  # never decided
    both = np.stack([first, noisy], axis=1)[None]
    outcome = sequential_decisions(both, [0.1, 0.1], (15, 30), 0.025)
    assert outcome.decisions.tolist() == [[SUPERIOR, OPEN]] and outcome.stopped.tolist() == [1]
    alone = sequential_decisions(both[:, :, :1], [0.1], (15, 30), 0.025)
    assert alone.decisions.tolist() == [[SUPERIOR]] and alone.stopped.tolist() == [0]
    tiny = rng.normal(0.0, 0.001, (1, n, 2))
    assert sequential_decisions(tiny, [0.1, 0.1], (15, 30), 0.025).decisions.tolist() == [[EQUIVALENT] * 2]
    with pytest.raises(ValueError, match="studies × seeds × primaries"):
        sequential_decisions(both, [0.1], (15, 30), 0.025)
    with pytest.raises(ValueError, match="the last look needs 40 seeds"):
        sequential_decisions(both, [0.1, 0.1], (15, 40), 0.025)


PAIRS = np.stack([BASE, BASE[::-1] * 0.5], axis=1)  # two endpoints per seed, negatively correlated


def test_several_primaries_keep_each_error_within_its_alpha_and_one_primary_is_design_power():
    from replication.analysis.sequential import design_power, primaries_design_power

    looks = (10, 15, 20)
    one = primaries_design_power(BASE, [0.05], [0.1], looks, 0.025, n_simulations=3000, seed=5)
    same = design_power(BASE, 0.05, 0.1, looks, n_simulations=3000, seed=5)
    assert (one.superiority[0], one.equivalence[0], one.expected_seeds) == (
        same.superiority,
        same.equivalence,
        same.expected_seeds,
    )
    null = primaries_design_power(PAIRS, [0.0, 0.0], [0.1, 0.05], looks, 0.0125, n_simulations=20_000)
    se = np.sqrt(0.0125 * 0.9875 / 20_000)
    assert max(null.superiority) <= 0.0125 + 3 * se and max(null.inferiority) <= 0.0125 + 3 * se
    assert null.all_equivalent <= min(null.equivalence)
    at_margins = primaries_design_power(PAIRS, [0.1, 0.05], [0.1, 0.05], looks, 0.0125, n_simulations=20_000)
    assert max(at_margins.equivalence) <= 0.0125 + 3 * se  # as large as the margins: equivalence rarely
    assert at_margins.all_superior <= min(at_margins.superiority) and sum(at_margins.stopped_at) == pytest.approx(1)
    with pytest.raises(ValueError, match="one effect and one margin per primary"):
        primaries_design_power(PAIRS, [0.1], [0.1, 0.05], looks, 0.0125)


def test_a_wider_compared_arm_costs_power_and_the_pilots_own_spread_changes_nothing():
    from replication.analysis.sequential import primaries_design_power

    looks = (10, 15, 20)
    same = primaries_design_power(PAIRS, [0.0, 0.0], [0.1, 0.05], looks, 0.0125, 3000, 2, decimals=9)
    again = primaries_design_power(PAIRS, [0.0, 0.0], [0.1, 0.05], looks, 0.0125, 3000, 2, 9, other=PAIRS + 5.0)
    assert again == same  # moved to the pilot's means (up to rounding): only the spread counts
    wider = PAIRS.mean(axis=0) + 2.0 * (PAIRS - PAIRS.mean(axis=0))
    less = primaries_design_power(PAIRS, [0.0, 0.0], [0.1, 0.05], looks, 0.0125, 3000, 2, 9, other=wider)
    assert less.equivalence[0] < same.equivalence[0] and less.equivalence[1] < same.equivalence[1]
    with pytest.raises(ValueError, match="the other arm's rows have 1 primaries"):
        primaries_design_power(PAIRS, [0.0, 0.0], [0.1, 0.05], looks, 0.0125, 100, other=BASE)


def test_a_planted_control_in_the_rule_is_read_until_decided_and_only_delays_the_stop():
    from replication.analysis.sequential import (
        OPEN,
        SUPERIOR,
        SequentialOutcome,
        primaries_design_power,
        stop_with_control,
    )

    # per study: the comparison's stop (look index) and whether it decided every primary; the control's look
    outcome = SequentialOutcome(
        decisions=np.array([[SUPERIOR], [SUPERIOR], [SUPERIOR], [OPEN]]),
        stopped=np.array([0, 1, 0, 2]),
        decided_at=np.array([[0], [1], [0], [-1]]),
    )
    assert stop_with_control(outcome, [1, 0, -1, 0], looks=3).tolist() == [1, 1, 2, 2]
    looks = (10, 15, 20)
    plain = primaries_design_power(PAIRS, [0.1, 0.05], [0.1, 0.05], looks, 0.0125, 4000, seed=3)
    checked = primaries_design_power(PAIRS, [0.1, 0.05], [0.1, 0.05], looks, 0.0125, 4000, seed=3, control=0.1)
    assert plain.control_detected is None and 0.5 < checked.control_detected < 1  # planted at the margin
    assert (checked.superiority, checked.equivalence) == (plain.superiority, plain.equivalence)  # the same draws
    assert checked.expected_seeds > plain.expected_seeds  # a comparison decided first waits for its control
    big = primaries_design_power(PAIRS, [0.1, 0.05], [0.1, 0.05], looks, 0.0125, 4000, seed=3, control=0.3)
    assert big.control_detected > checked.control_detected
    # detection at the margin matches the comparison's own power there: the same rule on the same spread
    assert checked.control_detected == pytest.approx(plain.superiority[0], abs=0.05)


def test_a_ceiling_clips_the_shifted_arm_so_that_an_effect_near_it_is_seen_less_often():
    from replication.analysis.sequential import primaries_design_power

    rng = np.random.default_rng(4)
    high = rng.uniform(0.7, 0.99, size=(16, 1))  # shares near 1: a gain of 0.08 passes the ceiling often
    looks, args = (14, 21, 28), {"n_simulations": 4000, "seed": 2, "decimals": 9}
    free = primaries_design_power(high, [0.08], [0.1], looks, 0.0125, **args)
    far = primaries_design_power(high, [0.08], [0.1], looks, 0.0125, ceiling=[10.0], **args)
    capped = primaries_design_power(high, [0.08], [0.1], looks, 0.0125, ceiling=[1.0], **args)
    assert far == free  # a ceiling nothing reaches changes nothing
    assert capped.superiority[0] < free.superiority[0] - 0.08  # the realised effect falls short of 0.08
    with pytest.raises(ValueError, match=r"one ceiling per primary \(1\), got 2"):
        primaries_design_power(high, [0.1], [0.1], looks, 0.0125, ceiling=[1.0, None], **args)
