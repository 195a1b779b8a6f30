"""Actor and critics (TD3 architecture: ReLU MLPs, tanh-bounded actor).

Weights are drawn from an explicit generator with the scheme of :class:`torch.nn.Linear`
(U(−1/√fan_in, 1/√fan_in) for weights and biases), in a fixed order: actor layers, then critic 1,
then critic 2. One seed thus gives every algorithm the same initial actor and critic 1 (§4.5).
"""

from __future__ import annotations

import itertools

import torch
from torch import nn

__all__ = ["Actor", "Critics", "linear_parameters", "reset_adam_moments"]


def linear_parameters(fan_in: int, fan_out: int, generator: torch.Generator) -> tuple[torch.Tensor, torch.Tensor]:
    """(weight (fan_out, fan_in), bias (fan_out,)) drawn as nn.Linear's default initialisation draws them."""
    bound = fan_in**-0.5
    weight = (torch.rand(fan_out, fan_in, generator=generator) * 2 - 1) * bound
    bias = (torch.rand(fan_out, generator=generator) * 2 - 1) * bound
    return weight, bias


class Actor(nn.Module):
    """π_φ(s) = max_action · tanh(MLP(s)); layers fc1 … fc{L+1}, fc_i.weight of shape (out, in): row i is neuron i."""

    def __init__(
        self, obs_dim: int, act_dim: int, hidden: tuple[int, ...], max_action: float, generator: torch.Generator
    ):
        super().__init__()
        sizes = (obs_dim, *hidden, act_dim)
        self.layers = nn.ModuleDict()
        for i, (fan_in, fan_out) in enumerate(itertools.pairwise(sizes), start=1):
            layer = nn.Linear(fan_in, fan_out)
            weight, bias = linear_parameters(fan_in, fan_out, generator)
            with torch.no_grad():
                layer.weight.copy_(weight)
                layer.bias.copy_(bias)
            self.layers[f"fc{i}"] = layer
        self.max_action = float(max_action)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        *hidden, last = self.layers.values()
        x = obs
        for layer in hidden:
            x = torch.relu(layer(x))
        return self.max_action * torch.tanh(last(x))


class Critics(nn.Module):
    """n independent Q networks Q_θi(s, a), stored as stacked weights and evaluated in one batched matmul.

    Layer j holds ``weights[j]`` of shape (n, fan_in, fan_out) and ``biases[j]`` of shape (n, 1, fan_out);
    member i is exactly a ReLU MLP with nn.Linear layers whose weights are ``weights[j][i].T``.
    """

    def __init__(self, n: int, obs_dim: int, act_dim: int, hidden: tuple[int, ...], generator: torch.Generator):
        super().__init__()
        sizes = (obs_dim + act_dim, *hidden, 1)
        drawn = [[linear_parameters(a, b, generator) for a, b in itertools.pairwise(sizes)] for _ in range(n)]
        self.weights = nn.ParameterList(
            [nn.Parameter(torch.stack([member[j][0].T for member in drawn])) for j in range(len(sizes) - 1)]
        )
        self.biases = nn.ParameterList(
            [nn.Parameter(torch.stack([member[j][1][None] for member in drawn])) for j in range(len(sizes) - 1)]
        )
        self.n = n

    def forward(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """All critics: Q values of shape (n, batch, 1)."""
        x = torch.cat([obs, action], dim=-1).expand(self.n, -1, -1)
        last = len(self.weights) - 1
        for j, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            x = torch.baddbmm(b, x, w)
            if j < last:
                x = torch.relu_(x)  # in place: ReLU's backward needs only its output
        return x

    def q1(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """Q_θ1(s, a) (batch, 1) with the critic's parameters held constant: the actor's objective
        (Alg. A1 l. 26) differentiates through the action only."""
        x = torch.cat([obs, action], dim=-1)
        last = len(self.weights) - 1
        for j, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            x = torch.addmm(b[0].detach(), x, w[0].detach())
            if j < last:
                x = torch.relu_(x)
        return x

    def member(self, i: int) -> list[torch.Tensor]:
        """The parameters of critic i (views), layer by layer: weight, bias, weight, bias, …"""
        return [t[i] for pair in zip(self.weights, self.biases, strict=True) for t in pair]


def reset_adam_moments(optimizer: torch.optim.Optimizer, parameters: list[torch.Tensor], member: int) -> None:
    """Zero Adam's first and second moments of member ``member`` (index along dim 0) of stacked
    ``parameters``: a critic drawn afresh starts without the old one's gradient history."""
    for p in parameters:
        for moment in optimizer.state.get(p, {}).values():
            if torch.is_tensor(moment) and moment.shape == p.shape:  # exp_avg, exp_avg_sq (not the step count)
                moment[member] = 0
