"""Actor and critics of a batch of independent seeds (TD3 architecture: ReLU MLPs, tanh-bounded actor).

Every parameter carries a leading *seed* dimension: seed s's networks are slice s of each tensor, and
a batch of S seeds is evaluated with batched matrix products (``torch.baddbmm``) in one call. The
per-seed maths is that of one network; no statistic is shared across the seed dimension. A single
seed is the batch of one.

Layout: layer j of the actor holds ``weight`` (S, fan_out, fan_in) — row i is neuron i, as in
:class:`torch.nn.Linear` and in the paper's Alg. 1–2 — and ``bias`` (S, 1, fan_out). The critics of
seed s are members s·n … s·n + n − 1 of tensors (S·n, fan_out, fan_in), n = 1 (DDPG) or 2.

Weights are drawn from each seed's own generator with the scheme of :class:`torch.nn.Linear`
(U(−1/√fan_in, 1/√fan_in) for weights and biases), in a fixed order: actor layers, then critic 1,
then critic 2. One seed thus gives every algorithm the same initial actor and critic 1 (§4.5).
"""

from __future__ import annotations

from collections.abc import Sequence
from itertools import pairwise

import torch
from torch import nn

__all__ = ["Actor", "Critics", "linear_parameters", "reset_adam_moments", "stacked_linear"]


def linear_parameters(fan_in: int, fan_out: int, generator: torch.Generator) -> tuple[torch.Tensor, torch.Tensor]:
    """(weight (fan_out, fan_in), bias (fan_out,)) drawn as nn.Linear's default initialisation draws them."""
    bound = fan_in**-0.5
    weight = (torch.rand(fan_out, fan_in, generator=generator) * 2 - 1) * bound
    bias = (torch.rand(fan_out, generator=generator) * 2 - 1) * bound
    return weight, bias


def stacked_linear(x: torch.Tensor, weight: torch.Tensor, bias: torch.Tensor) -> torch.Tensor:
    """x (M, rows, in) @ weight (M, out, in)ᵀ + bias (M, 1, out) for M independent layers.

    With M = 1 and a vector-shaped product (one output or one row), torch hands the product to a
    matrix-vector kernel whose summation order differs from the batched one (measured: the last
    bits of a critic's Q value). Such a product is evaluated as a batch of two equal members, so
    that a seed's numbers do not depend on how many seeds share its batch.
    """
    if weight.shape[0] == 1 and (weight.shape[1] == 1 or x.shape[1] == 1):
        pair = torch.baddbmm(bias.expand(2, -1, -1), x.expand(2, -1, -1), weight.expand(2, -1, -1).mT)
        return pair[:1]
    return torch.baddbmm(bias, x, weight.mT)


def _stacked(drawn: Sequence[Sequence[tuple[torch.Tensor, torch.Tensor]]]) -> tuple[nn.ParameterList, nn.ParameterList]:
    """Parameters of layer j stacked over members: drawn[member][layer] = (weight, bias)."""
    layers = range(len(drawn[0]))
    weights = nn.ParameterList([nn.Parameter(torch.stack([m[j][0] for m in drawn])) for j in layers])
    biases = nn.ParameterList([nn.Parameter(torch.stack([m[j][1][None] for m in drawn])) for j in layers])
    return weights, biases


class Actor(nn.Module):
    """π_φ(s) = max_action · tanh(MLP(s)) for each seed; layers fc1 … fc{L+1}."""

    def __init__(
        self,
        obs_dim: int,
        act_dim: int,
        hidden: tuple[int, ...],
        max_action: float,
        generators: Sequence[torch.Generator],
    ) -> None:
        super().__init__()
        sizes = (obs_dim, *hidden, act_dim)
        self.weights, self.biases = _stacked(
            [[linear_parameters(a, b, g) for a, b in pairwise(sizes)] for g in generators]
        )
        self.names = tuple(f"fc{i}" for i in range(1, len(sizes)))
        self.max_action = float(max_action)

    def weight(self, name: str) -> nn.Parameter:
        """The stacked weight (S, fan_out, fan_in) of layer ``name`` ("fc1" …)."""
        return self.weights[self.names.index(name)]

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        """Actions (S, rows, act_dim) for observations (S, rows, obs_dim)."""
        x = obs
        last = len(self.weights) - 1
        for j, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            x = stacked_linear(x, w, b)
            x = torch.relu(x) if j < last else x
        return self.max_action * torch.tanh(x)


class Critics(nn.Module):
    """n independent Q networks Q_θi(s, a) per seed, all evaluated in one batched matmul per layer."""

    def __init__(
        self, n: int, obs_dim: int, act_dim: int, hidden: tuple[int, ...], generators: Sequence[torch.Generator]
    ) -> None:
        super().__init__()
        sizes = (obs_dim + act_dim, *hidden, 1)
        drawn = [[linear_parameters(a, b, g) for a, b in pairwise(sizes)] for g in generators for _ in range(n)]
        self.weights, self.biases = _stacked(drawn)
        self.n, self.seeds = n, len(generators)

    def forward(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """All critics: Q values (S, n, rows, 1) for observations (S, rows, ·) and actions (S, rows, ·)."""
        x = torch.cat([obs, action], dim=-1)
        x = x[:, None].expand(-1, self.n, -1, -1).reshape(self.seeds * self.n, *x.shape[1:])
        last = len(self.weights) - 1
        for j, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            x = stacked_linear(x, w, b)
            if j < last:
                x = torch.relu_(x)  # in place: ReLU's backward needs only its output
        return x.view(self.seeds, self.n, *x.shape[1:])

    def q1(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """Q_θ1(s, a) (S, rows, 1) of each seed, with the critics' parameters held constant: the
        actor's objective (Alg. A1 l. 26) differentiates through the action only."""
        x = torch.cat([obs, action], dim=-1)
        last = len(self.weights) - 1
        for j, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            x = stacked_linear(x, w.detach()[:: self.n], b.detach()[:: self.n])
            if j < last:
                x = torch.relu_(x)
        return x

    def member(self, seed: int, i: int) -> list[torch.Tensor]:
        """The parameters of critic i of seed ``seed`` (views), layer by layer: weight, bias, weight, bias, …"""
        k = seed * self.n + i
        return [t[k] for pair in zip(self.weights, self.biases, strict=True) for t in pair]


def reset_adam_moments(optimizer: torch.optim.Optimizer, parameters: Sequence[torch.Tensor], member: int) -> None:
    """Zero Adam's first and second moments of member ``member`` (index along dim 0) of stacked
    ``parameters``: a critic drawn afresh starts without the old one's gradient history."""
    for p in parameters:
        for moment in optimizer.state.get(p, {}).values():
            if torch.is_tensor(moment) and moment.shape == p.shape:  # exp_avg, exp_avg_sq (not the step count)
                moment[member] = 0
