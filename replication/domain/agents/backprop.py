"""The hand-written backward of TD3's two losses: the gradients that autograd computes for the
reference update (:meth:`~replication.domain.agents.core.TD3.step_critics` and
:meth:`~replication.domain.agents.core.TD3.update_actor` with ``hand_written_backward`` off),
bitwise, without autograd's graph.

It keeps each layer's input from the forward pass and calls the same products and reductions that
autograd's backward calls on them (``tests/domain/test_networks_backward.py`` checks every layer, the
actor's padded tanh and whole updates of the four algorithms), without the graph, the zero-filled
gradients of slices or the accumulation passes: about 14% faster on the quick grid. It is on by
default (``AgentConfig.hand_written_backward``); the committed runs were trained with it, and with
autograd before it, with the same numbers.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence

import torch

from replication.domain.agents.networks import Actor, Critics, StackedMLP, stacked_matmul

__all__ = ["actor_gradients", "critic_gradients", "mlp_backward", "padded_tanh_backward", "q1_action_gradient"]


@torch.no_grad()
def critic_gradients(critics: Critics, obs: torch.Tensor, action: torch.Tensor, y: torch.Tensor) -> None:
    """∇θ of the critic loss Σ_i mean_batch (Q_θi(s, a) − y)² (Alg. A1 l. 23), per seed, into
    ``critics.flat.grad``: its gradient at Q is 2(Q − y)/N."""
    q, inputs = critics.forward_saving(obs, action)
    grad = (q - y[:, None]).mul_(2).mul_(_mean_gradient(q.shape[2]))
    mlp_backward(critics, inputs, grad.view(-1, *grad.shape[2:]))


@torch.no_grad()
def actor_gradients(actor: Actor, critics: Critics, obs: torch.Tensor) -> None:
    """∇φ of the actor loss −mean_batch Q_θ1(s, π_φ(s)) (l. 26), the critics held constant, per seed,
    into ``actor.flat.grad``: its gradient at Q_θ1 is −1/N, carried back through the action."""
    action, (inputs, padded) = actor.forward_saving(obs)
    grad_q = torch.full((*action.shape[:2], 1), -_mean_gradient(action.shape[1]))
    grad_action = q1_action_gradient(critics, obs, action, grad_q)
    mlp_backward(actor, inputs, padded_tanh_backward(grad_action * actor.max_action, padded))


def q1_action_gradient(critics: Critics, obs: torch.Tensor, action: torch.Tensor, grad: torch.Tensor) -> torch.Tensor:
    """∂L/∂a (S, rows, act_dim) of a loss whose gradient at Q_θ1(s, a) (S, rows, 1) is ``grad``, the
    critics held constant (the backward of :meth:`~replication.domain.agents.networks.Critics.q1`)."""
    _, inputs = critics.run_saving(critics.critic_input(obs, action), every=critics.n)
    grad_input = mlp_backward(critics, inputs, grad, parameters=False, every=critics.n)
    assert grad_input is not None
    grad_action = grad_input[..., obs.shape[-1] :]
    return grad_action if critics.action_scale == 1.0 else grad_action * critics.action_scale


@torch.no_grad()
def mlp_backward(
    module: StackedMLP, inputs: Sequence[torch.Tensor], grad: torch.Tensor, parameters: bool = True, every: int = 1
) -> torch.Tensor | None:
    """Backpropagation through the MLPs of :meth:`~replication.domain.agents.networks.StackedMLP.run_saving` (its
    ``inputs``, same
    ``every``) from ``grad``, the loss's gradient at their output (M, rows, out).

    With ``parameters``, writes the weights' and biases' gradients into ``module.flat.grad`` (the
    layer's gradient, not added to one there: the loss is the one that the optimiser steps);
    otherwise returns the gradient at the input (M, rows, in), with the parameters held constant.
    """
    if parameters:
        if every != 1:
            raise ValueError("parameter gradients are of all members (every=1)")
        if module.flat.grad is None:
            module.flat.grad = torch.zeros_like(module.flat)
        grads = module.gradient_views()
    weights = [w for w, _ in module.layers(every)]
    for j in reversed(range(module.depth)):
        if parameters:
            grads[2 * j].copy_(stacked_matmul(grad.mT, inputs[j]))  # ∂L/∂W = gradᵀ · input
            grads[2 * j + 1].copy_(grad.sum(dim=1, keepdim=True))
            if j == 0:
                return None
        grad = stacked_matmul(grad, weights[j])
        if j > 0:
            # ReLU's backward (inputs[j] is the ReLU's output), in place: 0 where the output is 0
            torch.ops.aten.threshold_backward.grad_input(grad, inputs[j], 0, grad_input=grad)
    return grad


def padded_tanh_backward(grad: torch.Tensor, padded_output: torch.Tensor) -> torch.Tensor:
    """The gradient of :func:`~replication.domain.agents.networks.padded_tanh` at its input, from the
    gradient at its output and the padded tanh values ``padded_output``, computed on the padded length
    as autograd computes it."""
    n = grad.numel()
    padded_grad = torch.zeros_like(padded_output)
    padded_grad[:n] = grad.reshape(-1)
    return torch.ops.aten.tanh_backward(padded_grad, padded_output)[:n].view_as(grad)


@functools.cache
def _mean_gradient(n: int) -> float:
    """∂ mean(x) / ∂x_i = 1/n, rounded to float32 as autograd's backward of a mean over n elements rounds it."""
    return (torch.ones(()) / n).item()
