"""The paper's weight mechanisms as pure functions of tensors and an explicit generator.

None modifies its inputs; each returns new tensors. ``generator`` is a :class:`torch.Generator`,
and every call draws the same number of random values whatever the outcome, so that random streams
stay aligned between runs.
"""

from __future__ import annotations

import torch

__all__ = [
    "amnesia",
    "q_value_utilization",
    "rebirth_due",
    "sham_tetanic_stimulation",
    "tetanic_stimulation",
]


def tetanic_stimulation(
    weight_before: torch.Tensor, weight_after: torch.Tensor, top_t: int, kappa: float, generator: torch.Generator
) -> torch.Tensor:
    """Algorithm 1 (tetanic stimulation), applied to the weights after an actor update.

    ΔW = W_after − W_before (l. 5); the ``top_t`` entries with the largest (signed) ΔW, the most
    strengthened (l. 6; if fewer than T entries grew, some weakened ones are among them, as the
    pseudo-code has it); each, with probability κ (l. 8), is multiplied by (1 + U(0, 0.01)) if positive
    (l. 10), else by (1 − U(0, 0.01)) (l. 12). Either way a stimulated entry w moves up by r·|w|,
    r ~ U(0, 0.01): positive weights grow in magnitude, negative ones shrink towards 0.
    """
    if weight_before.shape != weight_after.shape:
        raise ValueError(
            f"weight shapes differ: {tuple(weight_before.shape)} before, {tuple(weight_after.shape)} after"
        )
    if not 0 <= top_t <= weight_after.numel():
        raise ValueError(
            f"top_t must be in [0, {weight_after.numel()}] for a weight of shape {tuple(weight_after.shape)}, "
            f"got {top_t}"
        )
    chosen = torch.topk((weight_after - weight_before).detach().flatten(), top_t).indices
    return _stimulate(weight_after, chosen, kappa, generator)


def sham_tetanic_stimulation(
    weight_after: torch.Tensor, top_t: int, kappa: float, generator: torch.Generator
) -> torch.Tensor:
    """A sham control of Algorithm 1 (ours): the same perturbation as :func:`tetanic_stimulation`
    (each of ``top_t`` entries, with probability κ, w ← w + r·|w|, r ~ U(0, 0.01)), on ``top_t``
    entries drawn uniformly without replacement instead of the most strengthened ones. It separates
    the effect of the selection from that of perturbing the weights at all."""
    if not 0 <= top_t <= weight_after.numel():
        raise ValueError(f"top_t must be in [0, {weight_after.numel()}], got {top_t}")
    chosen = torch.randperm(weight_after.numel(), generator=generator)[:top_t]
    return _stimulate(weight_after, chosen, kappa, generator)


def _stimulate(weight: torch.Tensor, chosen: torch.Tensor, kappa: float, generator: torch.Generator) -> torch.Tensor:
    """Alg. 1 l. 7–13 on the entries ``chosen`` of ``weight`` (a new tensor)."""
    flat = weight.detach().flatten().clone()
    stimulate = torch.rand(len(chosen), generator=generator, dtype=flat.dtype) < kappa
    r = 0.01 * torch.rand(len(chosen), generator=generator, dtype=flat.dtype)
    w = flat[chosen]
    flat[chosen] = torch.where(stimulate, torch.where(w > 0, (1 + r) * w, (1 - r) * w), w)
    return flat.view_as(weight)


def amnesia(weight: torch.Tensor, threshold: float, k: float, generator: torch.Generator) -> torch.Tensor:
    """Algorithm 2 (amnesia): for each neuron i (row i of the weight matrix), with probability τ
    (``threshold``; l. 4–5), row i ← row i × (1 − k·U(0, 1)) (l. 6), one factor per row."""
    rows = weight.shape[0]
    forget = torch.rand(rows, generator=generator, dtype=weight.dtype) < threshold
    factor = 1 - k * torch.rand(rows, generator=generator, dtype=weight.dtype)
    scale = torch.where(forget, factor, torch.ones_like(factor))
    return weight.detach() * scale.view(rows, *([1] * (weight.dim() - 1)))


def q_value_utilization(target_q: torch.Tensor) -> torch.Tensor:
    """Q-value utilization ratio of each target critic (RTD3; Alg. A1 l. 16), our interpretation.

    ``target_q`` (..., n_critics, batch, 1) are the target critics' values in the clipped double-Q
    target (any leading dimensions, e.g. seeds); critic i's ratio is the share of the mini-batch in
    which it gives the minimum, ties split evenly. Returns (..., n_critics); the ratios sum to 1.
    """
    values = target_q.detach().flatten(start_dim=-2)
    is_min = (values == values.min(dim=-2, keepdim=True).values).to(values.dtype)
    return (is_min / is_min.sum(dim=-2, keepdim=True)).mean(dim=-1)


def rebirth_due(
    mean_utilization: torch.Tensor, updates_since_reset: int, window: int, threshold: float
) -> torch.Tensor:
    """Which target critics are to be reborn (Alg. A1 l. 17–22): once a full ``window`` of updates has
    passed since the last reset, those whose mean utilization ratio is below ``threshold`` (Mini_utilization)."""
    if updates_since_reset < window:
        return torch.zeros_like(mean_utilization, dtype=torch.bool)
    return mean_utilization < threshold
