"""Property-based tests (hypothesis): the paper's mechanisms and the task's equations on any valid input.

Alg. 1 (tetanic stimulation) and Alg. 2 (amnesia) on any weight shape and any T, κ, τ, k: only the
chosen entries or rows change, each by at most the stated factor, inputs are untouched, and the
random stream advances by the same amount whatever the outcome. Eq. 4–8 on random finite inputs:
finite outputs and the equations' identities.
"""

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from replication.domain.agents.plasticity import amnesia, tetanic_stimulation
from replication.domain.env.task import (
    integrate_joints,
    joint_velocity_reward,
    rewrite_episode_rewards,
    step_by_step_reward,
)

pytestmark = pytest.mark.filterwarnings("ignore::hypothesis.errors.NonInteractiveExampleWarning")
PROPERTY = settings(max_examples=60, deadline=None)

shapes = st.lists(st.integers(1, 12), min_size=1, max_size=3).map(tuple)
unit = st.floats(0.0, 1.0)
seeds = st.integers(0, 2**31 - 1)
finite = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False, allow_subnormal=False)


def _tensor(seed: int, shape: tuple[int, ...], scale: float = 1.0) -> torch.Tensor:
    return scale * torch.randn(shape, generator=torch.Generator().manual_seed(seed), dtype=torch.float32)


@st.composite
def tetanic_inputs(draw):
    shape = draw(shapes)
    before = _tensor(draw(seeds), shape)
    after = before + _tensor(draw(seeds), shape, 0.01)
    top_t = draw(st.integers(0, before.numel()))
    return before, after, top_t, draw(unit), draw(seeds)


@PROPERTY
@given(tetanic_inputs())
def test_tetanic_stimulation_changes_only_top_t_entries_each_upward_by_at_most_one_percent(inputs):
    before, after, top_t, kappa, seed = inputs
    before_copy, after_copy = before.clone(), after.clone()
    out = tetanic_stimulation(before, after, top_t, kappa, torch.Generator().manual_seed(seed))
    assert torch.equal(before, before_copy) and torch.equal(after, after_copy)  # inputs untouched
    assert out.shape == after.shape and out.dtype == after.dtype
    changed = torch.nonzero((out != after).flatten()).flatten()
    assert len(changed) <= top_t
    if top_t:
        # every changed entry is among the T largest ΔW (ties at the T-th value included)
        delta = (after - before).flatten()
        threshold = torch.topk(delta, top_t).values.min()
        assert torch.all(delta[changed] >= threshold)
    w, new = after.flatten()[changed], out.flatten()[changed]
    assert torch.all(new >= w)  # Alg. 1 l. 10/12: w(1 + r) if w > 0, w(1 − r) if w < 0 both move up by r|w|
    assert torch.all(new - w <= 0.01 * w.abs() * (1 + 1e-6))
    if kappa == 0:
        assert len(changed) == 0


@PROPERTY
@given(tetanic_inputs(), tetanic_inputs())
def test_tetanic_stimulation_draws_the_same_randoms_whatever_the_outcome(first, second):
    """Two calls with the same T on different weights and κ leave one seeded generator in the same state."""
    before, after, top_t, kappa, seed = first
    top_t = min(top_t, second[1].numel())
    states = []
    for b, a, k in ((before, after, kappa), (second[0], second[1], second[3])):
        generator = torch.Generator().manual_seed(seed)
        tetanic_stimulation(b, a, min(top_t, a.numel()), k, generator)
        states.append(generator.get_state())
    assert torch.equal(states[0], states[1])


@st.composite
def amnesia_inputs(draw):
    weight = _tensor(draw(seeds), draw(shapes))
    return weight, draw(unit), draw(unit), draw(seeds)


@PROPERTY
@given(amnesia_inputs())
def test_amnesia_scales_whole_rows_by_one_factor_in_one_minus_k_to_one(inputs):
    weight, threshold, k, seed = inputs
    copy = weight.clone()
    out = amnesia(weight, threshold, k, torch.Generator().manual_seed(seed))
    assert torch.equal(weight, copy)
    assert out.shape == weight.shape
    rows = weight.reshape(weight.shape[0], -1)
    scaled = out.reshape(weight.shape[0], -1)
    for row, new in zip(rows, scaled, strict=True):
        unchanged = torch.equal(row, new)
        if unchanged:
            continue
        nonzero = row != 0
        factor = new[nonzero] / row[nonzero]
        assert torch.allclose(factor, factor[0].expand_as(factor), rtol=1e-5, atol=0)  # one factor per row
        assert 1 - k - 1e-6 <= factor[0].item() <= 1 + 1e-6
    if threshold == 0 or k == 0:
        assert torch.equal(out, weight)


@PROPERTY
@given(amnesia_inputs(), unit)
def test_amnesia_draws_the_same_randoms_whatever_the_outcome(inputs, other_threshold):
    weight, threshold, k, seed = inputs
    states = []
    for tau in (threshold, other_threshold):
        generator = torch.Generator().manual_seed(seed)
        amnesia(weight, tau, k, generator)
        states.append(generator.get_state())
    assert torch.equal(states[0], states[1])


joints = arrays(np.float64, st.tuples(st.integers(1, 5), st.just(3)), elements=finite)


@PROPERTY
@given(joints, joints, joints, st.floats(1e-3, 1.0))
def test_integrate_joints_is_constant_acceleration_motion(theta, omega, acceleration, dt):
    """Eq. 4–6: ω' = ω + ω̇t, θ' = θ + ωt + ½ω̇t², hence θ' − θ = ½(ω + ω')t; inputs untouched."""
    n = min(len(theta), len(omega), len(acceleration))
    theta, omega, acceleration = theta[:n], omega[:n], acceleration[:n]
    copies = theta.copy(), omega.copy(), acceleration.copy()
    new_theta, new_omega = integrate_joints(theta, omega, acceleration, dt)
    for a, b in zip((theta, omega, acceleration), copies, strict=True):
        np.testing.assert_array_equal(a, b)
    assert np.isfinite(new_theta).all() and np.isfinite(new_omega).all()
    np.testing.assert_allclose(new_omega - omega, acceleration * dt, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(new_theta - theta, 0.5 * (omega + new_omega) * dt, rtol=1e-9, atol=1e-7)


distances = st.floats(0.0, 10.0)


@PROPERTY
@given(distances, distances, st.floats(0.0, 100.0))
def test_step_by_step_reward_is_minus_distance_plus_weighted_progress(distance, previous, weight):
    reward = step_by_step_reward(distance, previous, weight)
    assert np.isfinite(reward)
    assert reward == pytest.approx(-distance + weight * (previous - distance), rel=1e-12, abs=1e-12)
    assert step_by_step_reward(distance, previous, 0.0) == -distance
    if previous >= distance:  # progress never costs
        assert reward >= -distance - 1e-12


weights3 = st.tuples(st.floats(1e-3, 10.0), st.floats(1e-3, 10.0), st.floats(1e-3, 10.0))


@PROPERTY
@given(arrays(np.float64, 3, elements=finite), st.integers(1, 20), weights3)
def test_joint_velocity_reward_eq7(final_omega, steps, weights):
    """Eq. 7: R = −Σ λ_i |ω_i| / T_stop: non-positive, zero only at rest, blind to the signs of ω, ∝ 1/T_stop."""
    reward = joint_velocity_reward(final_omega, steps, weights)
    assert np.isfinite(reward) and reward <= 0
    assert reward == pytest.approx(-np.dot(np.abs(final_omega), weights) / steps, rel=1e-12, abs=1e-300)
    assert joint_velocity_reward(-final_omega, steps, weights) == reward  # only magnitudes count
    assert reward * steps == pytest.approx(joint_velocity_reward(final_omega, 1, weights), rel=1e-12, abs=1e-300)
    assert (reward == 0) == bool(np.all(final_omega == 0))


@PROPERTY
@given(arrays(np.float64, st.integers(1, 20), elements=finite), finite, st.floats(0.0, 10.0))
def test_rewrite_adds_lambda5_times_r_joint_vel_to_every_transition(rewards, r_joint_vel, weight):
    """Eq. 8 / Alg. A1 l. 9: r' = λ4·r_step + λ5·R_joint_vel for every transition of the episode."""
    copy = rewards.copy()
    rewritten = rewrite_episode_rewards(rewards, r_joint_vel, weight)
    np.testing.assert_array_equal(rewards, copy)
    assert rewritten.shape == rewards.shape and np.isfinite(rewritten).all()
    np.testing.assert_allclose(rewritten - rewards, weight * r_joint_vel, rtol=1e-9, atol=1e-9)
