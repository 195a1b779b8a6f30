"""Evaluation episodes: the greedy policy (no exploration noise, no amnesia) on a fixed set of targets,
apart from training (ours; the paper reports training episodes only).

They measure what a policy has learnt at a point of training without the noise that training
episodes carry, and they use no random stream of training: a run's training log is the same with
or without them (tested).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from replication.domain.env.config import EnvConfig
from replication.domain.env.reach import draw_target, position_function
from replication.domain.env.vector import VectorReachEnv

__all__ = ["EVALUATION_STREAM", "evaluate", "evaluation_targets"]

EVALUATION_STREAM = 0xE7A1
"""Mixed with a run's seed for its held-out targets, so that they are not the training targets."""

Policy = Callable[[np.ndarray], np.ndarray]
"""Greedy actions (S, M, act_dim) for observations (S, M, obs_dim): M episodes for each of S seeds."""


def evaluation_targets(config: EnvConfig, seed: int, count: int) -> np.ndarray:
    """The joint offsets (M, 3) of a run's evaluation targets: with one fixed target per run, that
    target (M = 1); with targets drawn per episode, ``count`` held-out targets drawn from ``seed``
    (the same for every algorithm, none of them a training draw)."""
    if config.target_mode == "fixed":
        env = VectorReachEnv(1, config)
        env.reset(seed=[seed])
        return env.target_offset.copy()
    rng = np.random.default_rng([seed, EVALUATION_STREAM])
    position = position_function(config)
    return np.array([draw_target(rng, config, position)[0] for _ in range(count)])


def evaluate(policy: Policy, config: EnvConfig, offsets: np.ndarray) -> list[list[dict]]:
    """One greedy episode per target of ``offsets`` (S, M, 3) for each of S seeds. Returns, per seed,
    one row per target with the outcome columns of :data:`~replication.experiments.runs.EVAL_COLUMNS`
    (from ``target``)."""
    seeds, targets = offsets.shape[:2]
    env = VectorReachEnv(seeds * targets, config)
    obs, _ = env.reset(seed=0, options={"target_offset": offsets.reshape(-1, 3)})
    final: dict[int, dict] = {}
    while len(final) < seeds * targets:
        actions = policy(obs.reshape(seeds, targets, -1)).reshape(seeds * targets, -1)
        obs, _, terminated, truncated, info = env.step(actions)
        for i in np.flatnonzero(terminated | truncated):
            if int(i) in final:
                continue  # its episode ended earlier; this step was the autoreset's
            omega = np.abs(info["final_omega"][i])
            final[int(i)] = {
                "target": int(i) % targets,
                "steps": int(info["T_stop"][i]),
                "final_distance": float(info["distance"][i]),
                "abs_omega_base": float(omega[0]),
                "abs_omega_shoulder": float(omega[1]),
                "abs_omega_elbow": float(omega[2]),
                "outcome": int(info["outcome"][i]),
                "success": int(info["outcome"][i] == 1),
            }
    return [[final[k * targets + m] for m in range(targets)] for k in range(seeds)]
