"""Actor and critics of a batch of independent seeds (TD3 architecture: ReLU MLPs, tanh-bounded actor).

Every layer carries a leading *seed* dimension: seed s's networks are slice s of each weight, and a
batch of S seeds is evaluated with batched matrix products (``torch.baddbmm``) in one call. The
per-seed maths is that of one network; no statistic is shared across the seed dimension. A single
seed is the batch of one.

Layout: layer j of the actor has a weight (S, fan_out, fan_in) — row i is neuron i, as in
:class:`torch.nn.Linear` and in the paper's Alg. 1–2 — and a bias (S, 1, fan_out). The critics of
seed s are members s·n … s·n + n − 1 of tensors (S·n, fan_out, fan_in), n = 1 (DDPG) or 2.

A seed's numbers must not depend on how many seeds share its batch (tests/domain/test_batched_agents.py).
Two kernels would make them depend on it here (torch 2.13, AVX-512):

- a matrix-vector-shaped product (one output) in a batch of one goes to another kernel than the
  batched one, with another summation order (``benchmarks/probe_batch_independence.py`` shows it):
  :func:`stacked_linear` evaluates it as a batch of two;
- fused Adam over a tensor whose length is not a multiple of :data:`ALIGN`: without padding, seeds
  trained together drift apart from the same seeds alone by 1e-9 after about 100 updates, and not
  with a plain (unfused) Adam. Found by elimination in the training loop; probes of the kernel alone
  on random data do not reproduce it, so its exact trigger is not pinned down. Each network keeps
  all its parameters in one flat tensor padded to a multiple of :data:`ALIGN` (its layers are views
  of it), which the optimiser steps as one tensor.

The actor's tanh also runs on a padded copy (:func:`padded_tanh`): its vectorised and scalar loops
agree on this machine, the padding is insurance for one where they do not.

Weights are drawn from each seed's own generator with the scheme of :class:`torch.nn.Linear`
(U(−1/√fan_in, 1/√fan_in) for weights and biases), in a fixed order: actor layers, then critic 1,
then critic 2. One seed thus gives every algorithm the same initial actor and critic 1 (§4.5).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from itertools import pairwise

import torch
import torch.nn.functional as F
from torch import nn

__all__ = [
    "ALIGN",
    "Actor",
    "Critics",
    "StackedMLP",
    "linear_parameters",
    "padded_tanh",
    "reset_adam_moments",
    "stacked_linear",
    "stacked_matmul",
]

ALIGN = 64
"""Elements to which flat parameter tensors and tanh's input are padded: a multiple of the widest
vectorised loop step (2 × 16 float32 lanes with AVX-512), so that no element falls in a scalar tail."""


def linear_parameters(fan_in: int, fan_out: int, generator: torch.Generator) -> tuple[torch.Tensor, torch.Tensor]:
    """(weight (fan_out, fan_in), bias (fan_out,)) drawn as nn.Linear's default initialisation draws them."""
    bound = fan_in**-0.5
    weight = (torch.rand(fan_out, fan_in, generator=generator) * 2 - 1) * bound
    bias = (torch.rand(fan_out, generator=generator) * 2 - 1) * bound
    return weight, bias


def stacked_linear(x: torch.Tensor, weight: torch.Tensor, bias: torch.Tensor) -> torch.Tensor:
    """x (M, rows, in) @ weight (M, out, in)ᵀ + bias (M, 1, out) for M independent layers.

    With M = 1 and a vector-shaped product (one output or one row), torch hands the product to a
    matrix-vector kernel whose summation order differs from the batched one. Such a product is
    evaluated as a batch of two equal members.
    """
    if weight.shape[0] == 1 and (weight.shape[1] == 1 or x.shape[1] == 1):
        pair = torch.baddbmm(bias.expand(2, -1, -1), x.expand(2, -1, -1), weight.expand(2, -1, -1).mT)
        return pair[:1]
    return torch.baddbmm(bias, x, weight.mT)


def stacked_matmul(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """a (M, rows, k) @ b (M, k, cols) for M independent products; a vector-shaped product (one row or
    one column) of a batch of one as a batch of two, as in :func:`stacked_linear`."""
    if a.shape[0] == 1 and (a.shape[1] == 1 or b.shape[2] == 1):
        return torch.bmm(a.expand(2, -1, -1), b.expand(2, -1, -1))[:1]
    return torch.bmm(a, b)


def padded_tanh(x: torch.Tensor) -> torch.Tensor:
    """tanh(x), computed (forward and backward) on a copy padded to a multiple of :data:`ALIGN` elements."""
    return torch.tanh(_padded(x))[: x.numel()].view_as(x)


def _padded(x: torch.Tensor) -> torch.Tensor:
    """x flattened and padded with zeros to a multiple of :data:`ALIGN` elements."""
    return F.pad(x.reshape(-1), (0, -x.numel() % ALIGN))


class StackedMLP(nn.Module):
    """M independent ReLU MLPs whose parameters live in one flat, padded tensor (``flat``).

    Members are drawn by ``drawn[member][layer] = (weight, bias)``. ``weight(j)`` (M, fan_out, fan_in)
    and ``bias(j)`` (M, 1, fan_out) are views of ``flat``, and their gradients views of ``flat.grad``,
    so that the optimiser steps the one flat tensor.

    :meth:`differentiable` runs them through autograd (the reference update); :meth:`run_saving`
    keeps each layer's input for the hand-written backward of :mod:`~replication.domain.agents.backprop`,
    which gives autograd's gradients bitwise without its graph.
    """

    def __init__(self, drawn: Sequence[Sequence[tuple[torch.Tensor, torch.Tensor]]]) -> None:
        super().__init__()
        self.members = len(drawn)
        self.shapes = [shape for w, b in drawn[0] for shape in ((self.members, *w.shape), (self.members, 1, b.numel()))]
        self.offsets = [0, *torch.tensor([math.prod(s) for s in self.shapes]).cumsum(0).tolist()]
        self.flat = nn.Parameter(torch.zeros(self.offsets[-1] + (-self.offsets[-1] % ALIGN)))
        self._views: dict[str, tuple[int, list[torch.Tensor]]] = {}
        with torch.no_grad():
            for j, t in enumerate(self.tensors()):
                t.copy_(torch.stack([m[j // 2][j % 2].reshape(t.shape[1:]) for m in drawn]))

    @property
    def depth(self) -> int:
        return len(self.shapes) // 2

    def views(self, flat: torch.Tensor) -> list[torch.Tensor]:
        """Layer-shaped views of any tensor of ``flat``'s layout (the parameters, their gradient, Adam's
        moments): weight, bias, weight, bias, … input to output."""
        return [flat[a:b].view(shape) for (a, b), shape in zip(pairwise(self.offsets), self.shapes, strict=False)]

    def tensors(self) -> list[torch.Tensor]:
        """Every layer's weight and bias, input to output (weight, bias, weight, bias, …): views of
        ``flat`` outside autograd (writing to them writes the parameters)."""
        return self._cached_views("parameters", self.flat)

    def gradient_views(self) -> list[torch.Tensor]:
        """:meth:`views` of ``flat.grad`` (made once for as long as that gradient tensor stays)."""
        assert self.flat.grad is not None
        return self._cached_views("gradients", self.flat.grad)

    def _cached_views(self, key: str, flat: torch.Tensor) -> list[torch.Tensor]:
        """:meth:`views` of ``flat`` outside autograd, made once for as long as ``flat`` (the parameters,
        their gradient) stays."""
        cached = self._views.get(key)
        if cached is None or cached[0] != flat.data_ptr():
            cached = self._views[key] = (flat.data_ptr(), self.views(flat.detach()))
        return cached[1]

    def weight(self, j: int) -> torch.Tensor:
        return self.tensors()[2 * j]

    def bias(self, j: int) -> torch.Tensor:
        return self.tensors()[2 * j + 1]

    def layers(self, every: int = 1) -> list[tuple[torch.Tensor, torch.Tensor]]:
        """(weight, bias) of each layer, of members 0, every, 2·every, …"""
        tensors = self.tensors() if every == 1 else [t[::every] for t in self.tensors()]
        return list(zip(tensors[::2], tensors[1::2], strict=True))

    def run(self, x: torch.Tensor, every: int = 1) -> torch.Tensor:
        """The MLPs of members 0, every, 2·every, … on x (members, rows, in); ReLU between layers."""
        return self.run_saving(x, every)[0]

    def run_saving(self, x: torch.Tensor, every: int = 1) -> tuple[torch.Tensor, list[torch.Tensor]]:
        """:meth:`run`, and the input of each layer (what
        :func:`~replication.domain.agents.backprop.mlp_backward` needs)."""
        inputs = []
        for j, (w, b) in enumerate(self.layers(every)):
            inputs.append(x)
            x = stacked_linear(x, w, b)
            if j < self.depth - 1:
                x = torch.relu_(x)  # in place: ReLU's backward needs only its output
        return x, inputs

    def differentiable(self, x: torch.Tensor, every: int = 1, constant: bool = False) -> torch.Tensor:
        """:meth:`run` through autograd: on differentiable views of ``flat`` (or, ``constant``, of a
        detached copy, so that only ``x`` gets a gradient). The reference update uses it."""
        tensors = self.views(self.flat.detach() if constant else self.flat)
        for j in range(self.depth):
            x = stacked_linear(x, tensors[2 * j][::every], tensors[2 * j + 1][::every])
            if j < self.depth - 1:
                x = torch.relu(x)
        return x


class Actor(StackedMLP):
    """π_φ(s) = max_action · tanh(MLP(s)) for each seed; layers fc1 … fc{L+1}."""

    def __init__(
        self,
        obs_dim: int,
        act_dim: int,
        hidden: tuple[int, ...],
        max_action: float,
        generators: Sequence[torch.Generator],
    ) -> None:
        sizes = (obs_dim, *hidden, act_dim)
        super().__init__([[linear_parameters(a, b, g) for a, b in pairwise(sizes)] for g in generators])
        self.names = tuple(f"fc{i}" for i in range(1, len(sizes)))
        self.max_action = float(max_action)

    def layer_weight(self, name: str) -> torch.Tensor:
        """The weight (S, fan_out, fan_in) of layer ``name`` ("fc1" …), a view of the flat parameters."""
        return self.weight(self.names.index(name))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        """Actions (S, rows, act_dim) for observations (S, rows, obs_dim)."""
        return self.max_action * padded_tanh(self.run(obs))

    def differentiable_forward(self, obs: torch.Tensor) -> torch.Tensor:
        """:meth:`forward` through autograd (the reference update)."""
        return self.max_action * padded_tanh(self.differentiable(obs))

    def forward_saving(self, obs: torch.Tensor) -> tuple[torch.Tensor, tuple[list[torch.Tensor], torch.Tensor]]:
        """Actions as :meth:`forward`, with the layers' inputs and the padded tanh values that the
        hand-written backward needs."""
        x, inputs = self.run_saving(obs)
        padded = torch.tanh(_padded(x))
        return self.max_action * padded[: x.numel()].view_as(x), (inputs, padded)


class Critics(StackedMLP):
    """n independent Q networks Q_θi(s, a) per seed, all evaluated in one batched matmul per layer."""

    def __init__(
        self,
        n: int,
        obs_dim: int,
        act_dim: int,
        hidden: tuple[int, ...],
        generators: Sequence[torch.Generator],
        action_scale: float = 1.0,
    ) -> None:
        sizes = (obs_dim + act_dim, *hidden, 1)
        super().__init__(
            [[linear_parameters(a, b, g) for a, b in pairwise(sizes)] for g in generators for _ in range(n)]
        )
        self.n, self.seeds = n, len(generators)
        self.action_scale = float(action_scale)
        """The critics see ``action × action_scale`` (1: the actions as they are; 1 / max_action: in [−1, 1])."""

    def critic_input(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """(s, a × action_scale), the input of every critic."""
        return torch.cat([obs, action if self.action_scale == 1.0 else action * self.action_scale], dim=-1)

    def forward(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """All critics: Q values (S, n, rows, 1) for observations (S, rows, ·) and actions (S, rows, ·)."""
        return self.forward_saving(obs, action)[0]

    def _every_critic(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """The input of every critic, one copy per member (S·n, rows, ·), members in seed-major order."""
        x = self.critic_input(obs, action)
        return x[:, None].expand(-1, self.n, -1, -1).reshape(self.seeds * self.n, *x.shape[1:])

    def differentiable_forward(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """:meth:`forward` through autograd (the reference update)."""
        x = self._every_critic(obs, action)
        return self.differentiable(x).view(self.seeds, self.n, *x.shape[1:-1], 1)

    def differentiable_q1(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """:meth:`q1` through autograd, the critics' parameters held constant: the actor's objective
        (Alg. A1 l. 26) differentiates through the action only."""
        return self.differentiable(self.critic_input(obs, action), every=self.n, constant=True)

    def forward_saving(self, obs: torch.Tensor, action: torch.Tensor) -> tuple[torch.Tensor, list[torch.Tensor]]:
        """:meth:`forward`, and the layers' inputs for the hand-written backward (members in seed-major
        order)."""
        x = self._every_critic(obs, action)
        q, inputs = self.run_saving(x)
        return q.view(self.seeds, self.n, *x.shape[1:-1], 1), inputs

    def q1(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """Q_θ1(s, a) (S, rows, 1) of each seed, with the critics' parameters held constant: the
        actor's objective (Alg. A1 l. 26) differentiates through the action only."""
        return self.run(self.critic_input(obs, action), every=self.n)

    def member(self, seed: int, i: int) -> list[torch.Tensor]:
        """The parameters of critic i of seed number ``seed`` (views), layer by layer."""
        k = seed * self.n + i
        return [t[k] for t in self.tensors()]


def reset_adam_moments(optimizer: torch.optim.Optimizer, module: StackedMLP, member: int) -> None:
    """Zero Adam's first and second moments of member ``member`` of ``module``: a critic drawn afresh
    starts without the old one's gradient history."""
    state = optimizer.state.get(module.flat, {})
    for key in ("exp_avg", "exp_avg_sq"):
        if key in state:
            for moment in module.views(state[key]):
                moment[member] = 0
