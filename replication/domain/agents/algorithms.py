"""DDPG, RTD3 and ATRTD3 as small differences from the TD3 core.

What each adds, in the paper's words:

- DDPG: one critic, no target-policy smoothing, the actor updated every step (TD3 without its three changes).
- RTD3: a target critic whose Q-value utilization ratio falls below Mini_utilization is reborn (Alg. A1 l. 16–22).
- ATRTD3: RTD3 + amnesia before each action (Alg. 2, Alg. A1 l. 6) + tetanic stimulation after each
  actor update (Alg. 1, Alg. A1 l. 27).

Each works on a batch of seeds, each seed with its own statistics and random streams.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import torch

from replication.domain.agents.config import AgentConfig
from replication.domain.agents.core import TD3
from replication.domain.agents.networks import linear_parameters, reset_adam_moments
from replication.domain.agents.plasticity import (
    amnesia,
    q_value_utilization,
    rebirth_due,
    sham_tetanic_stimulation,
    tetanic_stimulation,
)
from replication.domain.agents.replay import Batch

__all__ = ["ALGORITHMS", "ATRTD3", "DDPG", "RTD3", "make_agent"]  # TD3 is documented where it lives, in core


class DDPG(TD3):
    """Lillicrap et al. 2015 as a special case of TD3 (as in Stable-Baselines3)."""

    name = "ddpg"
    n_critics = 1
    smoothing = False
    policy_delay = 1


class RTD3(TD3):
    """TD3 with the rebirth of under-used target critics (Hou et al., Electronics 2021)."""

    name = "rtd3"

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        seeds = len(self.seeds)
        self.utilization = torch.zeros(seeds, self.config.rebirth_window, self.n_critics)
        self.since_rebirth = np.zeros(seeds, dtype=np.int64)
        self.rebirths: list[list[tuple[int, int]]] = [[] for _ in range(seeds)]
        """Per seed, (update, critic) of every rebirth; update counts from 1, the update in which it happened."""

    def on_target_values(self, target_q: torch.Tensor) -> None:
        window = self.config.rebirth_window
        ratios = q_value_utilization(target_q)  # (S, n_critics)
        for k in range(len(self.seeds)):
            self.utilization[k, self.since_rebirth[k] % window] = ratios[k]
            self.since_rebirth[k] += 1
            mean = self.utilization[k, : min(int(self.since_rebirth[k]), window)].mean(dim=0)
            due = rebirth_due(mean, int(self.since_rebirth[k]), window, self.config.rebirth_threshold)
            if due.any():
                for i in due.nonzero().flatten().tolist():
                    self.rebirth(k, i)
                    self.rebirths[k].append((self.updates + 1, i))
                self.since_rebirth[k] = 0  # statistics reset: K updates pass before the next rebirth

    def rebirth(self, k: int, i: int) -> None:
        """Rebirth of target critic i of seed number k (Alg. A1 l. 18/21), by the configured variant."""
        member = k * self.n_critics + i
        with torch.no_grad():
            if self.config.rebirth_variant == "reinitialize":
                for j in range(self.critics.depth):
                    w, b = self.critics.weight(j), self.critics.bias(j)
                    fan_out, fan_in = w.shape[1:]
                    weight, bias = linear_parameters(fan_in, fan_out, self.generators[k]["rebirth"])
                    w[member] = weight
                    b[member] = bias[None]
                reset_adam_moments(self.critic_optimizer, self.critics, member)
            for target, online in zip(self.critics_target.member(k, i), self.critics.member(k, i), strict=True):
                target.copy_(online)

    def seed_state(self, k: int) -> dict[str, Any]:
        rebirth = {
            "utilization": self.utilization[k].clone(),
            "since": int(self.since_rebirth[k]),
            "events": list(self.rebirths[k]),
        }
        return {**super().seed_state(k), "rebirth": rebirth}

    def load_seed_states(self, states: Sequence[dict[str, Any]]) -> None:
        super().load_seed_states(states)
        for k, state in enumerate(states):
            self.utilization[k] = state["rebirth"]["utilization"]
            self.since_rebirth[k] = state["rebirth"]["since"]
            self.rebirths[k] = [(int(u), int(i)) for u, i in state["rebirth"]["events"]]


class ATRTD3(RTD3):
    """RTD3 with amnesia and tetanic stimulation of the actor's plastic layers (this paper, §3)."""

    name = "atrtd3"

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.plasticity_changes = np.zeros((len(self.seeds), 2), dtype=np.int64)
        """Per seed, the actor weights that amnesia (column 0) and tetanic stimulation (1) have changed so
        far, counted while :attr:`~replication.domain.agents.core.TD3.diagnosing`."""

    def plastic_weights(self) -> list[torch.Tensor]:
        """The weights (S, fan_out, fan_in) that amnesia and tetanic stimulation act on (views)."""
        return [self.actor.layer_weight(name) for name in self.config.plastic_layers]

    def before_action(self) -> None:
        """Amnesia (Alg. 2), once per environment step before the action is chosen (Alg. A1 l. 6).

        Called by ``act(explore=True)``, so it runs on the steps where the policy acts: after warm-up
        (during warm-up the actions are uniform random and the actor is not used)."""
        cfg = self.config
        with torch.no_grad():
            for weight in self.plastic_weights():
                for k, generator in enumerate(self.streams("plasticity")):
                    self._change(k, 0, weight, amnesia(weight[k], cfg.amnesia_threshold, cfg.amnesia_k, generator))

    def update_actor(self, batch: Batch) -> None:
        """The policy gradient step, then tetanic stimulation of what it strengthened most (Alg. 1; Alg. A1 l. 27)."""
        before = [w.detach().clone() for w in self.plastic_weights()]
        super().update_actor(batch)
        cfg = self.config
        with torch.no_grad():
            for weight, old in zip(self.plastic_weights(), before, strict=True):
                for k, generator in enumerate(self.streams("plasticity")):
                    if cfg.tetanic_selection == "random":  # the sham control: no selection
                        new = sham_tetanic_stimulation(weight[k], cfg.tetanic_top_t, cfg.tetanic_kappa, generator)
                    else:
                        new = tetanic_stimulation(old[k], weight[k], cfg.tetanic_top_t, cfg.tetanic_kappa, generator)
                    self._change(k, 1, weight, new)

    def _change(self, k: int, mechanism: int, weight: torch.Tensor, new: torch.Tensor) -> None:
        """Seed ``k``'s part of ``weight`` becomes ``new``, counted in :attr:`plasticity_changes` while diagnosing."""
        if self.diagnosing:
            self.plasticity_changes[k, mechanism] += int((new != weight[k]).sum())
        weight[k] = new

    def seed_state(self, k: int) -> dict[str, Any]:
        return {**super().seed_state(k), "plasticity_changes": self.plasticity_changes[k].tolist()}

    def load_seed_states(self, states: Sequence[dict[str, Any]]) -> None:
        super().load_seed_states(states)
        for k, state in enumerate(states):  # checkpoints from before the counts resume from zero
            self.plasticity_changes[k] = state.get("plasticity_changes", [0, 0])


ALGORITHMS: dict[str, type[TD3]] = {cls.name: cls for cls in (DDPG, TD3, RTD3, ATRTD3)}
"""The four algorithms by name, in the order the paper introduces them (``common.names.ALGORITHM_NAMES``)."""


def make_agent(
    name: str,
    obs_dim: int,
    act_dim: int,
    max_action: float,
    config: AgentConfig | None = None,
    seeds: Sequence[int] = (0,),
) -> TD3:
    """The agent called ``name`` ("ddpg", "td3", "rtd3", "atrtd3") for a batch of ``seeds``, checked
    against the problem's sizes.

    One seed gives all four the same initial actor and critics (DDPG takes critic 1; §4.5).
    """
    if name not in ALGORITHMS:
        raise ValueError(f"unknown algorithm {name!r}; expected one of {list(ALGORITHMS)}")
    config = config if config is not None else AgentConfig()
    for dim, label in ((obs_dim, "obs_dim"), (act_dim, "act_dim")):
        if not (isinstance(dim, int) and dim >= 1):
            raise ValueError(f"{label} must be a positive integer, got {dim!r}")
    if not max_action > 0:
        raise ValueError(f"max_action must be positive, got {max_action!r}")
    seeds = list(seeds)
    if not seeds or not all(isinstance(s, (int, np.integer)) and not isinstance(s, bool) for s in seeds):
        raise ValueError(f"seeds must be a non-empty list of integers, got {seeds!r}")
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"seeds must be distinct (a batch trains each once), got {seeds}")
    sizes = (obs_dim, *config.hidden_sizes, act_dim)
    for layer in config.plastic_layers:
        j = config.actor_layer_names.index(layer)
        entries = sizes[j] * sizes[j + 1]
        if config.tetanic_top_t > entries:
            raise ValueError(
                f"tetanic_top_t={config.tetanic_top_t} exceeds the {entries} weights of actor layer {layer} "
                f"({sizes[j + 1]}×{sizes[j]})"
            )
    return ALGORITHMS[name](obs_dim, act_dim, max_action, config, seeds)
