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

from replication.domain.env import ReachEnv, VectorReachEnv


def best_rate(env, actions: np.ndarray, repeat: int, step) -> float:
    """Best env-steps per second over ``repeat`` passes of ``step(env, action)`` through ``actions``."""
    steps = int(np.prod(actions.shape[:-1]))
    best = 0.0
    for _ in range(repeat):
        env.reset(seed=0)
        start = time.perf_counter()
        for a in actions:
            step(env, a)
        best = max(best, steps / (time.perf_counter() - start))
    return best


def scalar_step(env, action) -> None:
    _, _, terminated, truncated, _ = env.step(action)
    if terminated or truncated:
        env.reset()


def vector_step(env, actions) -> None:
    env.step(actions)  # autoreset inside


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--num-envs", type=int, default=1024)
    parser.add_argument("--steps", type=int, default=20_000, help="scalar steps per measurement")
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    rng = np.random.default_rng(0)

    actions = rng.uniform(-0.5, 0.5, (args.steps, 3)).astype(np.float32)
    ours = best_rate(ReachEnv(), actions, args.repeat, scalar_step)
    pendulum = best_rate(gymnasium.make("Pendulum-v1").unwrapped, actions[:, :1] * 4, args.repeat, scalar_step)
    vector_actions = rng.uniform(-0.5, 0.5, (max(20, args.steps // args.num_envs * 10), args.num_envs, 3))
    vector = best_rate(VectorReachEnv(args.num_envs), vector_actions, args.repeat, vector_step)

    print(f"{'environment':<36} {'steps/s':>12} {'µs/step':>9}")
    print(f"{'ReachEnv (scalar)':<36} {ours:>12,.0f} {1e6 / ours:>9.2f}   (target ≤ 20 µs)")
    print(f"{'Pendulum-v1 (gymnasium, unwrapped)':<36} {pendulum:>12,.0f} {1e6 / pendulum:>9.2f}")
    print(
        f"{f'VectorReachEnv (N = {args.num_envs})':<36} {vector:>12,.0f} {1e6 / vector:>9.3f}"
        "   (target ≥ 1,000,000 steps/s)"
    )
    print(f"ReachEnv step time / Pendulum-v1 step time: {pendulum / ours:.2f}")
    print(f"ratio vectorised / scalar ReachEnv: {vector / ours:.0f}x")


if __name__ == "__main__":
    main()
