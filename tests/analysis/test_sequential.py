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
