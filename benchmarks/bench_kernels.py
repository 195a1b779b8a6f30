"""The cost of each candidate float-kernel pinning (issue 33), as CPU time of training steps against
the native kernels, measured in the same run.

    python benchmarks/bench_kernels.py [--rounds 3] [--seconds 3]

A pinning is a set of environment variables that torch's libraries read at their first operation
(:mod:`replication.experiments.kernels`), so each measurement is a process of its own
(``--worker``), started with the candidate's variables: it warms a TD3 batch up (replay filled past
the warm-up), then times whole training steps (act, environment step, update) for ``--seconds`` of
CPU time, and prints CPU seconds per seed-step. Workloads: 64-64 and 256-256 networks, one seed and
a batch of 8 (mini-batch 256, one torch thread, freed memory kept: as the runs train). Rounds take
the candidates in turn, workload by workload, so that the machine's drift reaches all alike; each
figure is the median over rounds, and each ratio is against the native kernels of the same round.
Every worker also reports the kernels it computed with (ATen capability, MKL branch).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

CANDIDATES: dict[str, dict[str, str]] = {
    "native": {},
    "MKL COMPATIBLE + ATen avx2": {"MKL_CBWR": "COMPATIBLE", "ATEN_CPU_CAPABILITY": "avx2"},
    "MKL COMPATIBLE,STRICT + ATen avx2": {"MKL_CBWR": "COMPATIBLE,STRICT", "ATEN_CPU_CAPABILITY": "avx2"},
    "MKL COMPATIBLE + ATen default": {"MKL_CBWR": "COMPATIBLE", "ATEN_CPU_CAPABILITY": "default"},
    "ATen default alone": {"ATEN_CPU_CAPABILITY": "default"},
}
"""Each candidate's environment, over the user's with every kernel knob cleared."""

WORKLOADS = ((64, 1), (64, 8), (256, 1), (256, 8))
"""(hidden width, seeds in the batch)."""

KNOBS = ("MKL_CBWR", "ATEN_CPU_CAPABILITY", "MKL_ENABLE_INSTRUCTIONS")


def worker(width: int, seeds: int, seconds: float) -> None:
    """In a process of its own: CPU seconds per seed-step of ``seeds`` TD3 seeds at ``width``."""
    import torch
    from bench_batched import warm_loop

    from replication.domain.agents import AgentConfig
    from replication.experiments.kernels import kernel_state
    from replication.experiments.malloc import retain_freed_memory

    torch.set_num_threads(1)
    retain_freed_memory()
    loop, _ = warm_loop(AgentConfig(hidden_sizes=(width, width), warmup_steps=300), seeds)
    for _ in range(3):  # past the first updates' allocations
        loop.step()
    steps, start = 0, time.process_time()
    while time.process_time() - start < seconds:
        loop.step()
        steps += 1
    per_step = (time.process_time() - start) / (steps * seeds)
    print(json.dumps({"seconds_per_seed_step": per_step, **kernel_state()}))


def measure(candidate: dict[str, str], width: int, seeds: int, seconds: float) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in KNOBS} | candidate
    command = [sys.executable, __file__, "--worker", str(width), str(seeds), "--seconds", str(seconds)]
    out = subprocess.run(command, env=env, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rounds", type=int, default=3, help="rounds over every candidate (default 3)")
    parser.add_argument("--seconds", type=float, default=3.0, help="CPU seconds timed per measurement (default 3)")
    parser.add_argument("--worker", nargs=2, type=int, metavar=("WIDTH", "SEEDS"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        worker(*args.worker, args.seconds)
        return
    import torch

    print(f"torch {torch.__version__}, 1 thread; {_cpu_model()}")
    ratios: dict[str, dict[tuple[int, int], list[float]]] = {c: {w: [] for w in WORKLOADS} for c in CANDIDATES}
    costs: dict[str, dict[tuple[int, int], list[float]]] = {c: {w: [] for w in WORKLOADS} for c in CANDIDATES}
    kernels: dict[str, str] = {}
    for _ in range(args.rounds):
        for workload in WORKLOADS:
            native = None
            for name, candidate in CANDIDATES.items():
                result = measure(candidate, *workload, args.seconds)
                native = result["seconds_per_seed_step"] if name == "native" else native
                assert native is not None
                costs[name][workload].append(result["seconds_per_seed_step"])
                ratios[name][workload].append(result["seconds_per_seed_step"] / native)
                kernels[name] = f"ATen {result['aten']}, MKL {result['mkl_cbwr']}"
    header = " | ".join(f"{w}-{w}, {s} seed{'s' if s > 1 else ''}" for w, s in WORKLOADS)
    print(f"| pinning | kernels | {header} |")
    print("|---|---|" + "---|" * len(WORKLOADS))
    for name in CANDIDATES:
        cells = []
        for workload in WORKLOADS:
            ms = statistics.median(costs[name][workload]) * 1e3
            cells.append(f"{ms:.2f} ms, {statistics.median(ratios[name][workload]):.2f}×")
        print(f"| {name} | {kernels[name]} | " + " | ".join(cells) + " |")
    print(f"(CPU ms per seed-step and the ratio to native, medians of {args.rounds} rounds)")


def _cpu_model() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            return next((line.split(":", 1)[1].strip() for line in f if line.startswith("model name")), "")
    except OSError:
        return ""


if __name__ == "__main__":
    main()
