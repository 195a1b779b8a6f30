"""Speed of the batched trainer (issue 10): many seeds on stacked networks against one seed alone,
against the machine's matrix-multiply rates, and against Stable-Baselines3's TD3 when installed.

    python benchmarks/bench_batched.py [--seconds 3] [--skip-sb3] [--profile]

All at one torch thread and with freed memory kept (``replication.experiments.malloc``), as the runs train, every
rate measured in the same run:
- the float32 rates of a 256³ ``torch.mm`` and of a 16 × (256×64 @ 64×64) ``torch.bmm``, each the
  best of a measurement before and one after the updates (the machine's rate drifts);
- 64-64 networks, mini-batch 256: seed-env-steps per second of the whole training step (act, the
  environment's step, the update) for one seed and for a batch of 16, and the update's FLOP rate;
- 256-256: the update's FLOP rate for one seed and a batch of 8, as a share of the mm / bmm rate;
- Stable-Baselines3's TD3 (same networks, batch, learning rates; one environment): gradient updates
  per second at 256-256, training steps per second at 64-64.
Targets (issue 10): 16 seeds ≥ 3× one seed in seed-env-steps/s; the 64-64 batch's update ≥ 60% of the
bmm rate; at 256-256 ≥ 70% of the mm (1 seed) / bmm (8 seeds) rate; ≥ 1.5× SB3's updates/s at
256-256 and ≥ 2× its training steps/s at 64-64.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from dataclasses import replace

import numpy as np
import torch
from bench_agents import update_flops
from gymnasium.vector import AutoresetMode

from replication.domain.agents import AgentConfig
from replication.domain.agents.algorithms import make_agent
from replication.domain.agents.core import TD3
from replication.domain.env import EnvConfig, VectorReachEnv
from replication.experiments.malloc import retain_freed_memory
from replication.experiments.training import BatchTraining

OBS, ACT = 9, 3


def rates(work: dict[str, Callable[[], object]], seconds: float) -> dict[str, float]:
    """Calls per second of each function, the best of five slices of ``seconds`` / 5 each; the functions
    take turns slice by slice, so that the machine's drift reaches all of them alike."""
    for fn in work.values():
        for _ in range(3):
            fn()
    best = dict.fromkeys(work, 0.0)
    for _ in range(5):
        for name, fn in work.items():
            count, start = 0, time.perf_counter()
            while time.perf_counter() - start < seconds / 5:
                fn()
                count += 1
            best[name] = max(best[name], count / (time.perf_counter() - start))
    return best


def rate(work: Callable[[], object], seconds: float) -> float:
    """Calls per second of ``work``, the best of five slices of ``seconds`` / 5."""
    return rates({"work": work}, seconds)["work"]


def matmul_rates(seconds: float) -> tuple[float, float]:
    a, b = torch.randn(256, 256), torch.randn(256, 256)
    x, w = torch.randn(16, 256, 64), torch.randn(16, 64, 64)
    mm = rate(lambda: torch.mm(a, b), seconds) * 2 * 256**3 / 1e9
    bmm = rate(lambda: torch.bmm(x, w), seconds) * 2 * 16 * 256 * 64 * 64 / 1e9
    return mm, bmm


def warm_loop(config: AgentConfig, seeds: int, algorithm: str = "td3") -> tuple[BatchTraining, TD3]:
    env = VectorReachEnv(seeds, EnvConfig(), autoreset_mode=AutoresetMode.SAME_STEP)
    agent = make_agent(algorithm, OBS, ACT, 0.5, config, seeds=list(range(1, seeds + 1)))
    loop = BatchTraining(env, agent, rewrite_weight=1.0, reset_seeds=list(range(seeds)))
    while agent.env_steps <= config.warmup_steps:
        loop.step()
    return loop, agent


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=3.0, help="measuring time per figure (default 3)")
    parser.add_argument("--skip-sb3", action="store_true", help="leave out the Stable-Baselines3 comparison")
    parser.add_argument(
        "--profile", action="store_true", help="only: where the 16-seed 64-64 update's time goes, and its page faults"
    )
    args = parser.parse_args()
    torch.set_num_threads(1)
    if args.profile:
        profile_update(args.seconds)
        return
    retain_freed_memory()  # as the runner trains
    mm, bmm = matmul_rates(args.seconds)
    small = AgentConfig(hidden_sizes=(64, 64), warmup_steps=300)
    large = replace(small, hidden_sizes=(256, 256))
    loops = {seeds: warm_loop(small, seeds) for seeds in (1, 16)}
    steps = {s: r * s for s, r in rates({s: loop.step for s, (loop, _) in loops.items()}, 2 * args.seconds).items()}
    small_flops = {
        s: r * s * update_flops(small, 2, 2) / 1e9
        for s, r in rates({s: agent.update for s, (_, agent) in loops.items()}, 2 * args.seconds).items()
    }
    del loops
    large_flops = {}
    for seeds in (1, 8):
        _, agent = warm_loop(large, seeds)
        large_flops[seeds] = rate(agent.update, args.seconds) * seeds * update_flops(large, 2, 2) / 1e9
    # the machine's rates drift: each is its best, before or after the updates
    mm, bmm = (max(pair) for pair in zip((mm, bmm), matmul_rates(args.seconds), strict=True))

    print(f"torch {torch.__version__}, 1 thread: 256³ mm {mm:.0f} GFLOP/s, 16 × (256×64 @ 64×64) bmm {bmm:.0f} GFLOP/s")
    for seeds in (1, 16):
        print(
            f"64-64, {seeds:>2} seed(s): {steps[seeds]:8.0f} seed-env-steps/s (act + env + update); "
            f"update {small_flops[seeds]:5.1f} GFLOP/s = {small_flops[seeds] / bmm:.0%} of bmm"
        )
    print(f"  16 seeds / 1 seed, seed-env-steps/s: {steps[16] / steps[1]:.2f}× (target ≥ 3×)")
    for seeds, reference, label in ((1, mm, "mm"), (8, bmm, "bmm")):
        share = f"{large_flops[seeds] / reference:.0%} of {label}"
        print(f"256-256, {seeds} seed(s): update {large_flops[seeds]:5.1f} GFLOP/s = {share} (target ≥ 70%)")
    if not args.skip_sb3:
        compare_sb3(args.seconds, small, large)


def profile_update(seconds: float) -> None:
    """The 16-seed 64-64 update: its time and page faults with glibc's defaults and with freed memory
    kept (``replication.experiments.malloc``), then torch.profiler's table of 20 updates by operator and shape."""
    import resource

    from torch.profiler import ProfilerActivity, profile

    _, agent = warm_loop(AgentConfig(hidden_sizes=(64, 64), warmup_steps=300), 16)
    for kept in (False, True):
        if kept:
            retain_freed_memory()
        start = agent.updates, resource.getrusage(resource.RUSAGE_SELF).ru_minflt
        per_second = rate(agent.update, seconds)
        faults = (resource.getrusage(resource.RUSAGE_SELF).ru_minflt - start[1]) / (agent.updates - start[0])
        label = "freed memory kept" if kept else "glibc's defaults"
        print(f"{label:>18}: {1e3 / per_second:.2f} ms per update, ≈ {faults:,.0f} page faults per update")
    with profile(activities=[ProfilerActivity.CPU], record_shapes=True) as prof:
        for _ in range(20):
            agent.update()
    table = prof.key_averages(group_by_input_shape=True).table(sort_by="self_cpu_time_total", row_limit=25)
    print(table)


def compare_sb3(seconds: float, small: AgentConfig, large: AgentConfig) -> None:
    try:
        from stable_baselines3 import TD3 as SB3TD3
        from stable_baselines3.common.noise import NormalActionNoise
    except ImportError:
        print("Stable-Baselines3 is not installed (pip install stable-baselines3): no comparison")
        return
    from replication.domain.env import ReachEnv

    def sb3(config: AgentConfig) -> SB3TD3:
        kwargs = {"net_arch": list(config.hidden_sizes)}
        noise = NormalActionNoise(np.zeros(ACT), config.exploration_noise * np.ones(ACT))  # SB3: [−1, 1] units
        model = SB3TD3("MlpPolicy", ReachEnv(), learning_rate=config.actor_lr, batch_size=config.batch_size,
                       learning_starts=300, action_noise=noise, policy_kwargs=kwargs, device="cpu", seed=0)  # fmt: skip
        model.learn(400)
        return model

    model, ours = sb3(large), warm_loop(large, 1)[1]
    got = rates(
        {"ours": ours.update, "SB3": lambda: model.train(gradient_steps=1, batch_size=large.batch_size)}, 2 * seconds
    )
    mine, theirs = got["ours"], got["SB3"]
    print(f"256-256 updates/s: ours {mine:.0f}, SB3 {theirs:.0f}: {mine / theirs:.2f}× (target ≥ 1.5×)")
    model, loop = sb3(small), warm_loop(small, 1)[0]
    got = rates({"ours": loop.step, "SB3": lambda: model.learn(20, reset_num_timesteps=False)}, 2 * seconds)
    mine, theirs = got["ours"], got["SB3"] * 20
    print(f"64-64 training steps/s: ours {mine:.0f}, SB3 {theirs:.0f}: {mine / theirs:.2f}× (target ≥ 2×)")


if __name__ == "__main__":
    main()
