"""The algorithms' names and labels: the one table by which every layer names them."""

from __future__ import annotations

__all__ = ["ALGORITHM_LABELS", "ALGORITHM_NAMES", "BASELINES"]

ALGORITHM_NAMES = ("ddpg", "td3", "rtd3", "atrtd3")
"""The four algorithms, in the order the paper introduces them (the keys of
``replication.domain.agents.algorithms.ALGORITHMS``; a test holds them equal)."""

ALGORITHM_LABELS = {"ddpg": "DDPG", "td3": "TD3", "rtd3": "RTD3", "atrtd3": "ATRTD3"}
"""How figures and words name each algorithm."""

BASELINES = ("ddpg", "td3", "rtd3")
"""The algorithms ATRTD3 is compared with."""
