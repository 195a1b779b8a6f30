"""Learning check on a task no one here wrote: gymnasium's Pendulum-v1.

    python scripts/validate_pendulum.py [--steps 20000] [--seeds 0 1 2] [--algorithms td3 ddpg] [--jobs 2]

Trains each algorithm with the default AgentConfig (256-256 networks) for ``--steps`` environment
steps per seed and prints the mean return of the last 10 episodes. Known-good TD3 reaches about
−150 to −200 on Pendulum-v1 in 20,000 steps; a random policy scores about −1200.
Warm-up: 1,000 random steps (the reaching task's default of 2,000 would be a tenth of the run here).
"""

from __future__ import annotations

import argparse
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace

import gymnasium
import numpy as np
import torch

from replication.agents import AgentConfig
from replication.agents.algorithms import ALGORITHMS, make_agent
from replication.training import train_episode


def run(algorithm: str, seed: int, steps: int) -> tuple[str, int, float, float, float]:
    torch.set_num_threads(1)
    env = gymnasium.make("Pendulum-v1")
    agent = make_agent(algorithm, 3, 1, 2.0, replace(AgentConfig(), warmup_steps=1000), seed=seed)
    returns, start = [], time.perf_counter()
    while agent.env_steps < steps:
        returns.append(train_episode(env, agent, reset_seed=seed if not returns else None).episode_return)
    return algorithm, seed, float(np.mean(returns[:5])), float(np.mean(returns[-10:])), time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20_000)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--algorithms", nargs="+", default=["td3", "ddpg"], choices=list(ALGORITHMS))
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args()
    jobs = [(a, s, args.steps) for a in args.algorithms for s in args.seeds]
    with ProcessPoolExecutor(args.jobs) as pool:
        results = list(pool.map(run, *zip(*jobs, strict=True)))
    print(f"{'algorithm':<9} {'seed':>4} {'first 5 episodes':>17} {'last 10 episodes':>17} {'time (s)':>9}")
    for algorithm, seed, first, last, seconds in results:
        print(f"{algorithm:<9} {seed:>4} {first:>17.1f} {last:>17.1f} {seconds:>9.0f}")
    for algorithm in args.algorithms:
        last = [r[3] for r in results if r[0] == algorithm]
        print(
            f"{algorithm}: mean of last-10 returns over seeds {np.mean(last):.1f} "
            f"(min {np.min(last):.1f}, max {np.max(last):.1f})"
        )


if __name__ == "__main__":
    main()
