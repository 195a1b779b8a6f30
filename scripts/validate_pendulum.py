"""Learning check on a task no one here wrote: gymnasium's Pendulum-v1.

    python scripts/validate_pendulum.py [--steps 20000] [--seeds 0 1 2] [--algorithms td3 ddpg] [--jobs 2]

Trains each algorithm with the default AgentConfig (256-256 networks) for ``--steps`` environment
steps per seed and prints the mean return of the first 5 and the last 10 episodes of each seed. The
seeds of one algorithm train as one batch (one agent, one vector environment with same-step
autoreset; each seed bitwise as it would train alone), the algorithms in ``--jobs`` processes.
Known-good TD3 reaches about −150 to −200 on Pendulum-v1 in 20,000 steps; a random policy scores
about −1200. Warm-up: 1,000 random steps (the reaching task's default of 2,000 would be a tenth of
the run here; the batched loop needs at least batch 256 + episode 200 − 1 = 455).
"""

from __future__ import annotations

import argparse
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace

import gymnasium
import numpy as np
import torch
from gymnasium.vector import AutoresetMode

from replication.domain.agents import AgentConfig
from replication.domain.agents.algorithms import ALGORITHMS, make_agent
from replication.experiments.training import BatchTraining

WARMUP = 1000


def run(algorithm: str, seeds: list[int], steps: int) -> list[tuple[str, int, float, float, float]]:
    """(algorithm, seed, mean of the first 5 returns, mean of the last 10, seconds) for each seed."""
    torch.set_num_threads(1)
    env = gymnasium.make_vec(
        "Pendulum-v1",
        num_envs=len(seeds),
        vectorization_mode="sync",
        vector_kwargs={"autoreset_mode": AutoresetMode.SAME_STEP},
    )
    agent = make_agent(algorithm, 3, 1, 2.0, replace(AgentConfig(), warmup_steps=WARMUP), seeds=seeds)
    loop = BatchTraining(env, agent, reset_seeds=seeds)
    returns: list[list[float]] = [[] for _ in seeds]
    start = time.perf_counter()
    while agent.env_steps < steps:
        for k, result in loop.step():
            returns[k].append(result.episode_return)
    seconds = time.perf_counter() - start
    env.close()
    return [
        (algorithm, seed, float(np.mean(r[:5])), float(np.mean(r[-10:])), seconds)
        for seed, r in zip(seeds, returns, strict=True)
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20_000, help="environment steps per seed (≥ 200: one episode)")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--algorithms", nargs="+", default=["td3", "ddpg"], choices=list(ALGORITHMS))
    parser.add_argument("--jobs", type=int, default=2, help="processes (one algorithm each)")
    args = parser.parse_args()
    if args.steps < 200:
        parser.error(f"--steps must be at least 200 (one Pendulum episode), got {args.steps}")
    with ProcessPoolExecutor(args.jobs) as pool:
        n = len(args.algorithms)
        batches = list(pool.map(run, args.algorithms, [args.seeds] * n, [args.steps] * n))
    results = [row for batch in batches for row in batch]
    print(f"{'algorithm':<9} {'seed':>4} {'first 5 episodes':>17} {'last 10 episodes':>17} {'time (s)':>9}")
    for algorithm, seed, first, last, seconds in results:
        print(f"{algorithm:<9} {seed:>4} {first:>17.1f} {last:>17.1f} {seconds:>9.0f}")
    print(f"(time: the batch of {len(args.seeds)} seeds' wall-clock time, shared by its seeds)")
    for algorithm in args.algorithms:
        last = [r[3] for r in results if r[0] == algorithm]
        print(
            f"{algorithm}: mean of last-10 returns over seeds {np.mean(last):.1f} "
            f"(min {np.min(last):.1f}, max {np.max(last):.1f})"
        )


if __name__ == "__main__":
    main()
