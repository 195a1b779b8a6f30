"""What an agent's networks look like while it trains: the quantities that can tell why a run falls
late in training (the late collapse of ATRTD3 seeds in the confirmatory study).

Observation only: :func:`agent_diagnostics` reads the networks and the replay buffer, draws no
random number and writes no tensor, so a run logged with diagnostics gives the same bytes as one
without (``tests/domain/test_diagnostics.py``).
"""

from __future__ import annotations

from typing import Any

import torch

from replication.domain.agents.core import TD3
from replication.domain.agents.replay import ReplayBuffer

__all__ = ["DIAGNOSTIC_COLUMNS", "PROBE_STATES", "SATURATED", "agent_diagnostics", "recent_observations"]

PROBE_STATES = 256
"""How many of each seed's most recent stored observations the policy and critic are probed on."""

SATURATED = 0.99
"""An action component is saturated at ``|a| ≥ SATURATED × max_action`` (tanh's flat end)."""

DIAGNOSTIC_COLUMNS = {
    "update": "gradient updates so far",
    "env_steps": "environment steps so far",
    "episodes": "training episodes the seed had finished",
    "plastic_norm": "Frobenius norm of the actor's plastic layers' weights (agent.plastic_layers), together",
    "actor_norm": "Frobenius norm of all the actor's weights",
    "q_mean": "mean of critic 1's Q(s, π(s)) over the probe states",
    "q_abs_max": "largest |Q(s, π(s))| of critic 1 over the probe states",
    "saturation": "share of the policy's action components at |a| ≥ 0.99 max_action on the probe states",
    "amnesia_changed": "actor weights that amnesia has changed so far (Alg. 2; ATRTD3)",
    "tetanic_changed": "actor weights that tetanic stimulation has changed so far (Alg. 1; ATRTD3)",
    "rebirths": "target-critic rebirths so far (RTD3, ATRTD3)",
}
"""The diagnostics log's columns (one row per seed and record)."""


def recent_observations(buffer: ReplayBuffer, n: int = PROBE_STATES) -> torch.Tensor:
    """Each seed's last ``n`` stored observations (S, n', obs_dim), oldest first, with n' the smallest
    of ``n`` and every seed's buffer size; read in storage order, wrapping around a full buffer."""
    rows = int(min(n, buffer.sizes.min()))
    index = torch.stack(
        [
            (torch.arange(int(position) - rows, int(position)) % int(size))
            for position, size in zip(buffer.positions, buffer.sizes, strict=True)
        ]
    )
    return buffer.storage[torch.arange(buffer.seeds)[:, None], index][..., : buffer.obs_dim]


def agent_diagnostics(agent: TD3, probe: int = PROBE_STATES) -> list[dict[str, Any]]:
    """One record per seed of ``agent`` (:data:`DIAGNOSTIC_COLUMNS` less the counts of the loop)."""
    seeds = len(agent.seeds)
    with torch.no_grad():
        plastic = torch.zeros(seeds)
        for name in agent.config.plastic_layers:
            plastic += agent.actor.layer_weight(name).pow(2).sum(dim=(1, 2))
        actor = sum(w.pow(2).sum(dim=(1, 2)) for w, _ in agent.actor.layers())
        obs = recent_observations(agent.buffer, probe)
        if obs.shape[1]:
            action = agent.actor(obs)
            q = agent.critics.q1(obs, action)[..., 0]
            q_mean, q_abs_max = q.mean(dim=1), q.abs().amax(dim=1)
            saturation = (action.abs() >= SATURATED * agent.max_action).float().mean(dim=(1, 2))
        else:
            q_mean = q_abs_max = saturation = torch.full((seeds,), float("nan"))
    changes = getattr(agent, "plasticity_changes", None)
    rebirths = getattr(agent, "rebirths", None)
    return [
        {
            "plastic_norm": float(plastic[k].sqrt()),
            "actor_norm": float(torch.as_tensor(actor)[k].sqrt()),
            "q_mean": float(q_mean[k]),
            "q_abs_max": float(q_abs_max[k]),
            "saturation": float(saturation[k]),
            "amnesia_changed": int(changes[k, 0]) if changes is not None else 0,
            "tetanic_changed": int(changes[k, 1]) if changes is not None else 0,
            "rebirths": len(rebirths[k]) if rebirths is not None else 0,
        }
        for k in range(seeds)
    ]
