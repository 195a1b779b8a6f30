"""Alg. 1 (tetanic stimulation), Alg. 2 (amnesia) and the rebirth statistic, property by property."""

import numpy as np
import pytest
import torch
from scipy import stats

from replication.domain.agents.plasticity import (
    amnesia,
    q_value_utilization,
    rebirth_due,
    sham_tetanic_stimulation,
    tetanic_stimulation,
)


def _weights(shape=(64, 32), seed=0):
    g = torch.Generator().manual_seed(seed)
    before = torch.randn(shape, generator=g)
    after = before + 0.01 * torch.randn(shape, generator=g)
    return before, after


def test_tetanic_stimulation_changes_only_the_top_t_by_the_stated_factor():
    before, after = _weights()
    before_copy, after_copy = before.clone(), after.clone()
    top_t = 100
    out = tetanic_stimulation(before, after, top_t, kappa=1.0, generator=torch.Generator().manual_seed(1))
    torch.testing.assert_close(before, before_copy, rtol=0, atol=0)  # inputs untouched
    torch.testing.assert_close(after, after_copy, rtol=0, atol=0)
    delta = (after - before).flatten().numpy()
    top = set(np.argsort(-delta)[:top_t].tolist())  # the T largest ΔW, by numpy
    changed = set(torch.nonzero((out != after).flatten()).flatten().tolist())
    assert changed == top  # κ = 1: all of them, and nothing else
    w, new = after.flatten()[list(top)], out.flatten()[list(top)]
    step = (new - w) / w.abs()  # w·(1 + r) for w > 0, w·(1 − r) for w < 0: both move up by r·|w|
    assert torch.all(step > 0) and torch.all(step <= 0.01 + 1e-6)
    ratio = new / w
    assert torch.all(torch.where(w > 0, ratio >= 1, ratio <= 1))


def test_sham_stimulation_perturbs_t_uniform_entries_by_the_same_factor():
    _, after = _weights((16, 8))
    counts = np.zeros(after.numel())
    generator = torch.Generator().manual_seed(3)
    for _ in range(2000):
        out = sham_tetanic_stimulation(after, 10, kappa=1.0, generator=generator)
        changed = (out != after).flatten()
        assert changed.sum() <= 10  # κ = 1: T entries (one may round to itself when r ≈ 0)
        w, new = after.flatten()[changed], out.flatten()[changed]
        step = (new - w) / w.abs()
        assert torch.all(step > 0) and torch.all(step <= 0.01 + 1e-6)  # Alg. 1's factor, as in the real one
        counts += changed.numpy()
    assert counts.sum() >= 0.999 * 2000 * 10  # distinct entries, nearly all visibly moved
    # every entry equally likely (T / 128 per call): a chi-square test of uniformity
    assert stats.chisquare(counts).pvalue > 1e-3
    # the real selection is concentrated on the most strengthened entries; the sham ignores ΔW
    before = after - torch.linspace(-1, 1, after.numel()).view_as(after)
    real = tetanic_stimulation(before, after, 10, 1.0, torch.Generator().manual_seed(0))
    assert set(torch.nonzero((real != after).flatten()).flatten().tolist()) == set(range(118, 128))


def test_tetanic_stimulation_probability_kappa():
    before, after = _weights((200, 100))
    top_t, kappa = 10_000, 0.3
    out = tetanic_stimulation(before, after, top_t, kappa, torch.Generator().manual_seed(2))
    share = (out != after).sum().item() / top_t
    assert abs(share - kappa) < 4 * np.sqrt(kappa * (1 - kappa) / top_t)


def test_tetanic_stimulation_with_kappa_zero_or_no_entries_changes_nothing():
    before, after = _weights()
    assert torch.equal(tetanic_stimulation(before, after, 500, 0.0, torch.Generator().manual_seed(0)), after)
    assert torch.equal(tetanic_stimulation(before, after, 0, 1.0, torch.Generator().manual_seed(0)), after)


def test_tetanic_stimulation_rejects_bad_arguments():
    before, after = _weights((4, 4))
    with pytest.raises(ValueError, match=r"top_t must be in \[0, 16\].*got 17"):
        tetanic_stimulation(before, after, 17, 0.5, torch.Generator())
    with pytest.raises(ValueError, match="shapes differ"):
        tetanic_stimulation(before[:2], after, 1, 0.5, torch.Generator())


def test_amnesia_scales_each_chosen_row_by_one_factor_in_the_stated_range():
    weight = torch.randn(2000, 16, generator=torch.Generator().manual_seed(3))
    copy = weight.clone()
    k, threshold = 0.2, 0.25
    out = amnesia(weight, threshold, k, torch.Generator().manual_seed(4))
    torch.testing.assert_close(weight, copy, rtol=0, atol=0)
    ratio = out / weight
    factor = ratio[:, 0]
    torch.testing.assert_close(ratio, factor[:, None].expand_as(ratio))  # one factor per row (neuron)
    assert torch.all((factor >= 1 - k - 1e-6) & (factor <= 1 + 1e-6))
    forgotten = (factor != 1).float().mean().item()
    assert abs(forgotten - threshold) < 4 * np.sqrt(threshold * (1 - threshold) / 2000)


def test_amnesia_extremes():
    weight = torch.randn(3000, 4, generator=torch.Generator().manual_seed(5))
    assert torch.equal(amnesia(weight, 0.0, 0.5, torch.Generator().manual_seed(0)), weight)
    factor = (amnesia(weight, 1.0, 0.5, torch.Generator().manual_seed(0)) / weight)[:, 0]
    assert torch.all(factor < 1)  # every row, scaled by 1 − 0.5·U(0, 1): mean 0.75
    assert abs(factor.mean().item() - 0.75) < 0.02


def test_q_value_utilization_by_hand():
    q = torch.tensor([[1.0, 2.0, 3.0, 5.0], [2.0, 1.0, 3.0, 4.0]])  # critic 1 min at 0; critic 2 at 1, 3; tie at 2
    torch.testing.assert_close(q_value_utilization(q[..., None]), torch.tensor([1.5 / 4, 2.5 / 4]))
    assert q_value_utilization(torch.randn(2, 256, 1)).sum().item() == pytest.approx(1.0)


def test_rebirth_due_only_after_a_full_window_and_below_threshold():
    low = torch.tensor([0.05, 0.95])
    assert not rebirth_due(low, 99, 100, 0.2).any()  # window not full yet
    torch.testing.assert_close(rebirth_due(low, 100, 100, 0.2), torch.tensor([True, False]))
    assert not rebirth_due(torch.tensor([0.45, 0.55]), 100, 100, 0.2).any()


@pytest.mark.parametrize(("selection", "expected"), [("top_delta", "real"), ("random", "sham")])
def test_atrtd3_stimulates_by_the_selection_its_config_names(monkeypatch, selection, expected):
    """The sham reading reaches the sham stimulation, the default the real one (Alg. 1), every actor update."""
    from replication.domain.agents import AgentConfig, algorithms
    from replication.domain.agents.algorithms import make_agent

    calls = []
    monkeypatch.setattr(algorithms, "tetanic_stimulation", lambda before, after, *a: calls.append("real") or after)
    monkeypatch.setattr(algorithms, "sham_tetanic_stimulation", lambda after, *a: calls.append("sham") or after)
    config = AgentConfig(
        hidden_sizes=(8, 8), batch_size=4, warmup_steps=30, tetanic_top_t=4, tetanic_selection=selection
    )
    agent = make_agent("atrtd3", 9, 3, 0.5, config, seeds=[1, 2])
    rng = np.random.default_rng(0)
    for step in range(10):
        obs = rng.normal(size=(2, 9)).astype(np.float32)
        agent.buffer.stage(obs, agent.random_action(), rng.normal(size=2), obs, np.zeros(2, dtype=bool))
        if step % 5 == 4:
            for k in range(2):
                agent.buffer.end_episode(k)
    for _ in range(4):
        agent.update()
    assert calls == [expected] * 2 * 2  # two actor updates (d = 2) × two seeds


def _copy(generator):
    copy = torch.Generator()
    copy.set_state(generator.get_state())
    return copy


def test_the_mechanisms_draw_in_the_weights_own_precision_on_the_stream_they_are_given():
    """Alg. 1 and 2 by numbers on float64 weights: their draws are float64 draws from ``generator``
    (a float32 draw is another number), so the same stream gives the same result, and another none."""
    g = torch.Generator().manual_seed(7)
    before = torch.randn(6, 5, generator=g, dtype=torch.float64)
    after = before + 0.1 * torch.randn(6, 5, generator=g, dtype=torch.float64)
    stream = torch.Generator().manual_seed(11)
    reference = _copy(stream)
    out = amnesia(after, 0.5, 0.3, stream)
    forget = torch.rand(6, generator=reference, dtype=torch.float64) < 0.5
    factor = 1 - 0.3 * torch.rand(6, generator=reference, dtype=torch.float64)
    assert out.dtype == torch.float64 and forget.any()
    assert torch.equal(out, after * torch.where(forget, factor, torch.ones(6, dtype=torch.float64))[:, None])
    for stimulation, args in ((tetanic_stimulation, (before, after)), (sham_tetanic_stimulation, (after,))):
        stream = torch.Generator().manual_seed(12)
        reference = _copy(stream)
        out = stimulation(*args, 8, 0.7, stream)
        if stimulation is tetanic_stimulation:
            chosen = torch.topk((after - before).flatten(), 8).indices
        else:
            chosen = torch.randperm(30, generator=reference)[:8]
        stimulate = torch.rand(8, generator=reference, dtype=torch.float64) < 0.7
        r = 0.01 * torch.rand(8, generator=reference, dtype=torch.float64)
        expected = after.flatten().clone()
        w = expected[chosen]
        expected[chosen] = torch.where(stimulate, torch.where(w > 0, (1 + r) * w, (1 - r) * w), w)
        assert out.dtype == torch.float64 and stimulate.any()
        assert torch.equal(out, expected.view_as(after)), stimulation.__name__


def test_the_sham_takes_every_t_from_none_to_all_and_nothing_beyond():
    _, after = _weights((4, 3))
    g = torch.Generator().manual_seed(0)
    assert torch.equal(sham_tetanic_stimulation(after, 0, 1.0, g), after)  # T = 0: nothing chosen
    assert (sham_tetanic_stimulation(after, 12, 1.0, g) != after).sum() >= 11  # T = all 12 entries
    for bad in (-1, 13):
        with pytest.raises(ValueError, match=r"top_t must be in \[0, 12\]"):
            sham_tetanic_stimulation(after, bad, 1.0, g)


def test_the_rebirth_statistic_keeps_the_values_precision_and_its_test_is_strict():
    """A ratio in the values' own dtype; rebirth when the mean ratio is below the threshold, not at it
    (Alg. A1 l. 17: "less than Mini_utilization"), and a mask of booleans either way."""
    ratios = q_value_utilization(torch.randn(2, 16, 1, dtype=torch.float64))
    assert ratios.dtype == torch.float64
    at = torch.tensor([0.25, 0.2499])
    assert rebirth_due(at, 10, 10, 0.25).tolist() == [False, True]
    assert rebirth_due(at, 9, 10, 0.25).dtype == torch.bool and rebirth_due(at, 10, 10, 0.25).dtype == torch.bool


def test_tetanic_stimulation_at_kappa_equal_to_the_draw_leaves_the_weight():
    """Alg. 1 l. 8 stimulates when the draw is below κ (P = κ for a draw in [0, 1)): with κ set to the
    stream's next draw exactly, the entry stays; one float32 step above it, the entry moves."""
    weight = torch.tensor([[0.5, -0.25]])
    before = weight - torch.tensor([[0.1, 0.0]])  # entry 0 strengthened most
    draw = float(torch.rand(1, generator=torch.Generator().manual_seed(3))[0])
    stays = tetanic_stimulation(before, weight, 1, draw, torch.Generator().manual_seed(3))
    assert torch.equal(stays, weight)
    above = float(np.nextafter(np.float32(draw), np.float32(1)))
    moves = tetanic_stimulation(before, weight, 1, above, torch.Generator().manual_seed(3))
    assert moves[0, 0] > weight[0, 0] and moves[0, 1] == weight[0, 1]


def test_amnesia_at_a_threshold_equal_to_the_draw_keeps_the_row():
    """Alg. 2 l. 4–5 forgets a row when its draw is below τ_a: with τ_a set to the stream's next draw
    exactly, the row stays; one float32 step above it, the row shrinks."""
    weight = torch.tensor([[0.5, -0.25]])
    draw = float(torch.rand(1, generator=torch.Generator().manual_seed(5))[0])
    assert torch.equal(amnesia(weight, draw, 0.5, torch.Generator().manual_seed(5)), weight)
    above = float(np.nextafter(np.float32(draw), np.float32(1)))
    shrunk = amnesia(weight, above, 0.5, torch.Generator().manual_seed(5))
    assert torch.all(shrunk.abs() < weight.abs())
