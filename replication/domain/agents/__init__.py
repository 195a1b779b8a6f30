"""DDPG, TD3, RTD3 and ATRTD3 on one off-policy core (paper §3, Alg. 1, 2, A1).

- ``config.py`` — every hyperparameter (:class:`AgentConfig`);
- ``networks.py`` — actor and twin critics; ``replay.py`` — replay buffer with episode staging;
- ``plasticity.py`` — the paper's mechanisms as pure functions (Alg. 1, Alg. 2, the rebirth statistic);
- ``core.py`` — the TD3 core; ``algorithms.py`` — DDPG, RTD3, ATRTD3 as small subclasses, and
  :func:`~replication.domain.agents.algorithms.make_agent`.

This top level imports only the configuration, so that configurations can be built, hashed and read
(by the experiment grid and the analysis) without importing torch.
"""

from __future__ import annotations

from replication.domain.agents.config import AgentConfig

__all__ = ["AgentConfig"]
