"""Environment speed: env steps per second of ReachEnv and VectorReachEnv, with gymnasium's Pendulum-v1
stepped in the same run as a reference.

    python benchmarks/bench_env.py [--num-envs 1024] [--steps 20000]

Targets (issue 3): scalar step ≤ 20 µs; vectorised ≥ 1,000,000 env-steps/s at N = 1024.
"""

from __future__ import annotations

import argparse
import time

import gymnasium
import numpy as np

from replication.env import ReachEnv, VectorReachEnv


def scalar_steps_per_second(env, actions: np.ndarray, repeat: int) -> float:
    best = 0.0
    for _ in range(repeat):
        env.reset(seed=0)
        start = time.perf_counter()
        for a in actions:
            _, _, terminated, truncated, _ = env.step(a)
            if terminated or truncated:
                env.reset()
        best = max(best, len(actions) / (time.perf_counter() - start))
    return best


def vector_steps_per_second(env, actions: np.ndarray, repeat: int) -> float:
    best = 0.0
    for _ in range(repeat):
        env.reset(seed=0)
        start = time.perf_counter()
        for a in actions:
            env.step(a)
        best = max(best, actions.shape[0] * actions.shape[1] / (time.perf_counter() - start))
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--num-envs", type=int, default=1024)
    parser.add_argument("--steps", type=int, default=20_000, help="scalar steps per measurement")
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    rng = np.random.default_rng(0)

    actions = rng.uniform(-0.5, 0.5, (args.steps, 3)).astype(np.float32)
    ours = scalar_steps_per_second(ReachEnv(), actions, args.repeat)
    pendulum = scalar_steps_per_second(gymnasium.make("Pendulum-v1").unwrapped, actions[:, :1] * 4, args.repeat)
    vector_actions = rng.uniform(-0.5, 0.5, (max(20, args.steps // args.num_envs * 10), args.num_envs, 3))
    vector = vector_steps_per_second(VectorReachEnv(args.num_envs), vector_actions, args.repeat)

    print(f"{'environment':<36} {'steps/s':>12} {'µs/step':>9}")
    print(f"{'ReachEnv (scalar)':<36} {ours:>12,.0f} {1e6 / ours:>9.2f}   (target ≤ 20 µs)")
    print(f"{'Pendulum-v1 (gymnasium, unwrapped)':<36} {pendulum:>12,.0f} {1e6 / pendulum:>9.2f}")
    print(f"{f'VectorReachEnv (N = {args.num_envs})':<36} {vector:>12,.0f} {1e6 / vector:>9.3f}   (target ≥ 1,000,000 steps/s)")
    print(f"ReachEnv step time / Pendulum-v1 step time: {pendulum / ours:.2f}")
    print(f"ratio vectorised / scalar ReachEnv: {vector / ours:.0f}x")


if __name__ == "__main__":
    main()
