"""Gradient-update speed of the four algorithms against the machine's float32 matrix-multiply rate.

    python benchmarks/bench_agents.py [--updates 300] [--threads 1 2] [--batch 1 4]

For each thread count: the float32 matmul rate at the update's dominant shape (a 256 × 256 by
256 × 256 product, torch.mm) measured in the same run; then, for each batch size S (seeds trained
by one agent), updates per second of each algorithm at the default config (256-256 networks,
batch 256, reaching-task sizes), each update being one update of every seed of the batch; the FLOPs
of one update counted from the layer shapes (S times one seed's), the share of the matmul rate the
update reaches, and the time per seed. Also one training step (act + update) to include ATRTD3's
per-step amnesia.
Targets (issue 4): TD3 at ≥ 60% of the matmul rate; ATRTD3's overhead over TD3 ≤ 10%.
"""

from __future__ import annotations

import argparse
import functools
import itertools
import time
from collections.abc import Callable

import numpy as np
import torch

from replication.domain.agents import AgentConfig
from replication.domain.agents.algorithms import ALGORITHMS, make_agent
from replication.domain.agents.core import TD3
from replication.experiments.malloc import retain_freed_memory

OBS, ACT = 9, 3


def mlp_macs(sizes: tuple[int, ...]) -> int:
    """Multiply-accumulates of one forward pass per sample."""
    return sum(a * b for a, b in itertools.pairwise(sizes))


def update_flops(config: AgentConfig, n_critics: int, policy_delay: int) -> float:
    """FLOPs (2 per multiply-accumulate) of one update of the core, from its matrix products.

    Target actor and target critics forward; online critics forward and backward (≈ 2× forward);
    every d updates the actor step: actor forward and backward, critic 1 forward and its input gradient.
    """
    actor = mlp_macs((OBS, *config.hidden_sizes, ACT))
    critic = mlp_macs((OBS + ACT, *config.hidden_sizes, 1))
    critic_step = actor + n_critics * critic + 3 * n_critics * critic
    actor_step = 3 * actor + 2 * critic
    return 2.0 * config.batch_size * (critic_step + actor_step / policy_delay)


def matmul_gflops(n: int = 256, seconds: float = 0.5) -> float:
    a, b = torch.randn(n, n), torch.randn(n, n)
    for _ in range(20):
        torch.mm(a, b)
    best = 0.0
    for _ in range(5):
        count, start = 0, time.perf_counter()
        while time.perf_counter() - start < seconds / 5:
            torch.mm(a, b)
            count += 1
        best = max(best, 2 * n**3 * count / (time.perf_counter() - start) / 1e9)
    return best


def filled_agent(name: str, seeds: int = 1):
    """An agent of seeds 0 … seeds − 1 whose buffers hold 500 episodes of 20 random transitions each."""
    agent = make_agent(name, OBS, ACT, 0.5, AgentConfig(), seeds=list(range(seeds)))
    rng = np.random.default_rng(0)
    for _ in range(500):
        for _ in range(20):
            agent.buffer.stage(
                rng.normal(size=(seeds, OBS)),
                rng.uniform(-0.5, 0.5, (seeds, ACT)),
                -rng.uniform(size=seeds),
                rng.normal(size=(seeds, OBS)),
                np.zeros(seeds, dtype=bool),
            )
        for k in range(seeds):
            agent.buffer.end_episode(k, -0.1, 1.0)
    return agent


def seconds_per(fns: dict[str, Callable[[], object]], repeats: int, rounds: int = 5) -> dict[str, float]:
    """Seconds per call of each function, the best of ``rounds`` rounds of ``repeats`` calls; the
    functions take turns within each round, so that the machine's drift reaches all of them alike."""
    best = dict.fromkeys(fns, float("inf"))
    for _ in range(rounds):
        for name, fn in fns.items():
            start = time.perf_counter()
            for _ in range(repeats):
                fn()
            best[name] = min(best[name], (time.perf_counter() - start) / repeats)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--updates", type=int, default=300)
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--batch", type=int, nargs="+", default=[1], help="seeds per agent (batch sizes to time)")
    args = parser.parse_args()
    if any(b < 1 for b in args.batch) or args.updates < 2:
        parser.error("--batch sizes must be positive and --updates at least 2")
    retain_freed_memory()  # as the runner trains
    for threads in args.threads:
        torch.set_num_threads(threads)
        limit = matmul_gflops()
        print(f"\n{threads} thread(s): float32 matmul 256x256x256 = {limit:.1f} GFLOP/s")
        for seeds in args.batch:
            bench_batch(seeds, args.updates, limit)


def bench_batch(seeds: int, updates: int, limit: float) -> None:
    """One table: each algorithm's update and training step for an agent of ``seeds`` seeds."""
    obs = np.zeros((seeds, OBS), np.float32)
    print(f"batch of {seeds} seed(s)")
    print(
        f"{'algorithm':<8} {'updates/s':>10} {'ms/update':>10} {'ms/seed':>8} {'GFLOP/s':>8} {'share':>6} "
        f"{'ms/step (act+update)':>21}"
    )
    agents = {name: filled_agent(name, seeds) for name in ALGORITHMS}
    for agent in agents.values():
        for _ in range(20):
            agent.update()

    def step(agent: TD3) -> None:
        agent.act(obs)
        agent.update()

    update_time = seconds_per({name: agent.update for name, agent in agents.items()}, updates)
    step_time = seconds_per({name: functools.partial(step, agent) for name, agent in agents.items()}, updates // 2)
    limit = max(limit, matmul_gflops())  # the machine's rate drifts: its best, before or after the updates
    for name, agent in agents.items():
        flops = seeds * update_flops(agent.config, agent.n_critics, agent.delay)
        rate = flops / update_time[name] / 1e9
        print(
            f"{name:<8} {1 / update_time[name]:>10.0f} {1e3 * update_time[name]:>10.2f} "
            f"{1e3 * update_time[name] / seeds:>8.2f} {rate:>8.1f} {rate / limit:>6.0%} {1e3 * step_time[name]:>21.2f}"
        )
    print(
        f"ATRTD3 overhead over TD3: update {update_time['atrtd3'] / update_time['td3'] - 1:+.1%}, "
        f"training step {step_time['atrtd3'] / step_time['td3'] - 1:+.1%}   (target ≤ +10%)"
    )
    td3_share = seeds * update_flops(AgentConfig(), 2, 2) / update_time["td3"] / 1e9 / limit
    print(f"TD3 share of the matmul rate ({limit:.0f} GFLOP/s, best before or after): {td3_share:.0%} (target ≥ 60%)")


if __name__ == "__main__":
    main()
