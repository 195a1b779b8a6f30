"""DDPG, TD3, RTD3 and ATRTD3 on one off-policy core (paper §3, Alg. 1, 2, A1)."""

from __future__ import annotations

from replication.agents.algorithms import ATRTD3, DDPG, RTD3, TD3
from replication.agents.config import AgentConfig

__all__ = ["ALGORITHMS", "AgentConfig", "DDPG", "TD3", "RTD3", "ATRTD3", "make_agent"]

ALGORITHMS: dict[str, type[TD3]] = {cls.name: cls for cls in (DDPG, TD3, RTD3, ATRTD3)}
"""The four algorithms by name, in the order the paper introduces them."""


def make_agent(name: str, obs_dim: int, act_dim: int, max_action: float, config: AgentConfig | None = None, seed: int = 0) -> TD3:
    """The agent called ``name`` ("ddpg", "td3", "rtd3", "atrtd3"), checked against the problem's sizes.

    One ``seed`` gives all four the same initial actor and critics (DDPG takes critic 1; §4.5).
    """
    if name not in ALGORITHMS:
        raise ValueError(f"unknown algorithm {name!r}; expected one of {list(ALGORITHMS)}")
    config = config if config is not None else AgentConfig()
    for dim, label in ((obs_dim, "obs_dim"), (act_dim, "act_dim")):
        if not (isinstance(dim, int) and dim >= 1):
            raise ValueError(f"{label} must be a positive integer, got {dim!r}")
    if not max_action > 0:
        raise ValueError(f"max_action must be positive, got {max_action!r}")
    sizes = (obs_dim, *config.hidden_sizes, act_dim)
    for layer in config.plastic_layers:
        j = config.actor_layer_names.index(layer)
        entries = sizes[j] * sizes[j + 1]
        if config.tetanic_top_t > entries:
            raise ValueError(f"tetanic_top_t={config.tetanic_top_t} exceeds the {entries} weights of actor layer {layer} ({sizes[j + 1]}×{sizes[j]})")
    return ALGORITHMS[name](obs_dim, act_dim, max_action, config, seed)
