"""Replay buffers of a batch of seeds, with episode staging: rewriting experience replay (Alg. A1 l. 8–10, Fig. 6).

An episode's transitions wait in its seed's staging area ("temporary store", l. 8); when that seed's
episode stops they get the rewrite of Eq. 7–8 (l. 9) and enter that seed's buffer (l. 10). Seeds'
episodes end at different steps, so their buffers fill at different rates: each seed has its own
size and ring position in one shared storage tensor (S, rows, width).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import torch

from replication.domain.env.task import rewrite_episode_rewards

__all__ = ["Batch", "ReplayBuffer"]


class Batch:
    """A sampled mini-batch of every seed: views (S, batch, ·) into one gathered tensor."""

    __slots__ = ("action", "next_obs", "not_done", "obs", "reward")

    def __init__(self, rows: torch.Tensor, obs_dim: int, act_dim: int) -> None:
        o, a = obs_dim, act_dim
        self.obs = rows[..., :o]
        self.action = rows[..., o : o + a]
        self.reward = rows[..., o + a : o + a + 1]
        self.next_obs = rows[..., o + a + 1 : 2 * o + a + 1]
        self.not_done = rows[..., 2 * o + a + 1 :]


class ReplayBuffer:
    """Per seed, a ring buffer of transitions (s, a, r, s', 1 − terminated), one float32 row each, sampled uniformly."""

    def __init__(self, seeds: int, obs_dim: int, act_dim: int, capacity: int) -> None:
        self.seeds, self.obs_dim, self.act_dim, self.capacity = seeds, obs_dim, act_dim, capacity
        self.width = 2 * obs_dim + act_dim + 2
        self.storage = torch.empty((seeds, 0, self.width))  # grows as needed, up to capacity rows per seed
        self.sizes = np.zeros(seeds, dtype=np.int64)
        self.positions = np.zeros(seeds, dtype=np.int64)
        self._staged: list[list[np.ndarray]] = [[] for _ in range(seeds)]

    def staged(self, seed: int) -> int:
        """Transitions of seed ``seed``'s running episode, not yet in its buffer."""
        return len(self._staged[seed])

    def stage(
        self, obs: np.ndarray, action: np.ndarray, reward: np.ndarray, next_obs: np.ndarray, terminated: np.ndarray
    ) -> None:
        """Hold one transition of every seed's running episode (Alg. A1 l. 8); arrays (S, ·) and (S,)."""
        rows = np.concatenate(
            [
                np.asarray(obs, np.float32).reshape(self.seeds, -1),
                np.asarray(action, np.float32).reshape(self.seeds, -1),
                np.asarray(reward, np.float32).reshape(self.seeds, 1),
                np.asarray(next_obs, np.float32).reshape(self.seeds, -1),
                1.0 - np.asarray(terminated, np.float32).reshape(self.seeds, 1),
            ],
            axis=1,
        )
        for staged, row in zip(self._staged, rows, strict=True):
            staged.append(row)

    def end_episode(self, seed: int, r_joint_vel: float | None = None, weight: float = 1.0) -> None:
        """Seed ``seed``'s episode has stopped: rewrite its rewards with λ5·R_joint_vel (Eq. 7–8; l. 9),
        or leave them as they are when ``r_joint_vel`` is None, and store its transitions (l. 10)."""
        if not self._staged[seed]:
            return
        rows = np.stack(self._staged[seed]).astype(np.float64)
        if r_joint_vel is not None:
            column = self.obs_dim + self.act_dim
            rows[:, column] = rewrite_episode_rewards(rows[:, column], r_joint_vel, weight)
        self._staged[seed] = []
        self._append(seed, torch.from_numpy(rows.astype(np.float32)))

    def _append(self, seed: int, rows: torch.Tensor) -> None:
        needed = min(self.capacity, int(self.sizes[seed]) + len(rows))
        if needed > self.storage.shape[1]:  # grow by doubling, up to the capacity
            grow = min(self.capacity, max(2 * self.storage.shape[1], needed, 1024))
            extra = torch.empty((self.seeds, grow - self.storage.shape[1], self.width))
            self.storage = torch.cat([self.storage, extra], dim=1)
        store = self.storage[seed]
        for chunk in rows.split(self.capacity):
            start = int(self.positions[seed])
            end = start + len(chunk)
            if end <= self.capacity:
                store[start:end] = chunk
            else:
                first = self.capacity - start
                store[start:] = chunk[:first]
                store[: end - self.capacity] = chunk[first:]
            self.positions[seed] = end % self.capacity
            self.sizes[seed] = min(self.capacity, int(self.sizes[seed]) + len(chunk))

    def sample(self, batch_size: int, generators: Sequence[torch.Generator]) -> Batch:
        """A uniform mini-batch of each seed's stored transitions (Alg. A1 l. 13), from each seed's generator."""
        if (self.sizes == 0).any():
            raise ValueError(f"cannot sample from an empty replay buffer (sizes per seed: {self.sizes.tolist()})")
        index = torch.stack(
            [torch.randint(int(n), (batch_size,), generator=g) for n, g in zip(self.sizes, generators, strict=True)]
        )
        return Batch(self.storage[torch.arange(self.seeds)[:, None], index], self.obs_dim, self.act_dim)

    # --- one seed's part, for checkpoints -----------------------------------------------------------

    def seed_state(self, seed: int) -> dict[str, Any]:
        size = int(self.sizes[seed])
        return {
            "storage": self.storage[seed, :size].clone(),
            "size": size,
            "position": int(self.positions[seed]),
            "staged": [row.copy() for row in self._staged[seed]],
        }

    def load_seed_states(self, states: Sequence[dict[str, Any]]) -> None:
        """Restore every seed of the batch from :meth:`~replication.domain.agents.core.TD3.seed_state` dictionaries, in
        seed order."""
        if len(states) != self.seeds:
            raise ValueError(f"{len(states)} buffer states for a batch of {self.seeds} seeds")
        rows = max([s["size"] for s in states] + [0])
        self.storage = torch.empty((self.seeds, rows, self.width))
        for k, state in enumerate(states):
            self.storage[k, : state["size"]] = state["storage"]
            self.sizes[k], self.positions[k] = state["size"], state["position"]
            self._staged[k] = [np.asarray(row) for row in state["staged"]]
