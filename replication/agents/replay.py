"""Replay buffer with episode staging: rewriting experience replay (Alg. A1 l. 8–10, Fig. 6).

An episode's transitions wait in a staging area ("temporary store", l. 8); when the episode stops
they get the rewrite of Eq. 7–8 (l. 9) and enter the buffer (l. 10).
"""

from __future__ import annotations

from typing import SupportsFloat

import numpy as np
import torch
from numpy.typing import ArrayLike

from replication.env.task import rewrite_episode_rewards

__all__ = ["Batch", "ReplayBuffer"]


class Batch:
    """A sampled mini-batch: views into one gathered tensor."""

    __slots__ = ("action", "next_obs", "not_done", "obs", "reward")

    def __init__(self, rows: torch.Tensor, obs_dim: int, act_dim: int) -> None:
        o, a = obs_dim, act_dim
        self.obs = rows[:, :o]
        self.action = rows[:, o : o + a]
        self.reward = rows[:, o + a : o + a + 1]
        self.next_obs = rows[:, o + a + 1 : 2 * o + a + 1]
        self.not_done = rows[:, 2 * o + a + 1 :]


class ReplayBuffer:
    """A ring buffer of transitions (s, a, r, s', 1 − terminated), one float32 row each, sampled uniformly."""

    def __init__(self, obs_dim: int, act_dim: int, capacity: int) -> None:
        self.obs_dim, self.act_dim, self.capacity = obs_dim, act_dim, capacity
        self.width = 2 * obs_dim + act_dim + 2
        self.storage = torch.empty((0, self.width))  # grows as needed, up to capacity rows
        self.size = 0
        self.position = 0
        self._staged: list[np.ndarray] = []

    def __len__(self) -> int:
        return self.size

    @property
    def staged(self) -> int:
        """Transitions of the current episode, not yet in the buffer."""
        return len(self._staged)

    def stage(
        self, obs: ArrayLike, action: ArrayLike, reward: SupportsFloat, next_obs: ArrayLike, terminated: bool
    ) -> None:
        """Hold one transition of the running episode (Alg. A1 l. 8)."""
        self._staged.append(
            np.concatenate(
                [
                    np.asarray(obs, np.float32).ravel(),
                    np.asarray(action, np.float32).ravel(),
                    [reward],
                    np.asarray(next_obs, np.float32).ravel(),
                    [0.0 if terminated else 1.0],
                ]
            )
        )

    def end_episode(self, r_joint_vel: float | None = None, weight: float = 1.0) -> None:
        """The episode has stopped: rewrite its rewards with λ5·R_joint_vel (Eq. 7–8; l. 9), or leave
        them as they are when ``r_joint_vel`` is None, and store its transitions (l. 10)."""
        if not self._staged:
            return
        rows = np.stack(self._staged).astype(np.float64)
        if r_joint_vel is not None:
            column = self.obs_dim + self.act_dim
            rows[:, column] = rewrite_episode_rewards(rows[:, column], r_joint_vel, weight)
        self._staged = []
        self._append(torch.from_numpy(rows.astype(np.float32)))

    def _append(self, rows: torch.Tensor) -> None:
        needed = min(self.capacity, self.size + len(rows))
        if needed > self.storage.shape[0]:  # grow by doubling, up to the capacity
            grow = min(self.capacity, max(2 * self.storage.shape[0], needed, 1024))
            self.storage = torch.cat([self.storage, torch.empty((grow - self.storage.shape[0], self.width))])
        for row in rows.split(self.capacity):
            end = self.position + len(row)
            if end <= self.capacity:
                self.storage[self.position : end] = row
            else:
                first = self.capacity - self.position
                self.storage[self.position :] = row[:first]
                self.storage[: end - self.capacity] = row[first:]
            self.position = end % self.capacity
            self.size = min(self.capacity, self.size + len(row))

    def sample(self, batch_size: int, generator: torch.Generator) -> Batch:
        """A uniform mini-batch of stored transitions (Alg. A1 l. 13)."""
        if self.size == 0:
            raise ValueError("cannot sample from an empty replay buffer")
        index = torch.randint(self.size, (batch_size,), generator=generator)
        return Batch(self.storage.index_select(0, index), self.obs_dim, self.act_dim)

    def state_dict(self) -> dict:
        return {
            "storage": self.storage[: self.size].clone(),
            "size": self.size,
            "position": self.position,
            "staged": [row.copy() for row in self._staged],
        }

    def load_state_dict(self, state: dict) -> None:
        self.storage = torch.empty((max(state["size"], 0), self.width))
        self.storage[: state["size"]] = state["storage"]
        self.size, self.position = state["size"], state["position"]
        self._staged = [np.asarray(row) for row in state["staged"]]
