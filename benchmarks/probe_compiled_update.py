"""What fusing would give: the critics' gradient step of 16 seeds at 64-64 (forward, loss gradient,
backward), as the library computes it and compiled by torch.compile (inductor, C++ on this CPU).

    python benchmarks/probe_compiled_update.py [--mode default|max-autotune-no-cudagraphs]

The compiled step fuses the elementwise passes into loops of its own, so its sums are in another
order: its gradients differ from ours in the last bits (printed), and every committed run would change
if training used it. This is a measurement for that decision, not a path the package takes. One torch
thread, freed memory kept, the two measured in turns.
"""

from __future__ import annotations

import argparse
import time

import torch
from bench_batched import rates, warm_loop

from replication.domain.agents import AgentConfig
from replication.domain.agents.backprop import mlp_backward
from replication.experiments.malloc import retain_freed_memory

SEEDS, HIDDEN, BATCH = 16, 64, 256


def critic_gradients(x: torch.Tensor, y: torch.Tensor, *layers: torch.Tensor) -> tuple[torch.Tensor, ...]:
    """The twin critics' parameter gradients of Σ mean (Q − y)², written as plain tensor code for
    torch.compile; ``layers`` are weight, bias, weight, bias, … of the three layers."""
    w1, b1, w2, b2, w3, b3 = layers
    h1 = torch.relu(torch.baddbmm(b1, x, w1.mT))
    h2 = torch.relu(torch.baddbmm(b2, h1, w2.mT))
    grad = (torch.baddbmm(b3, h2, w3.mT) - y) * (2.0 / x.shape[1])
    d2 = torch.bmm(grad, w3) * (h2 > 0)
    d1 = torch.bmm(d2, w2) * (h1 > 0)
    sums = [g.sum(dim=1, keepdim=True) for g in (d1, d2, grad)]
    return torch.bmm(d1.mT, x), sums[0], torch.bmm(d2.mT, h1), sums[1], torch.bmm(grad.mT, h2), sums[2]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--mode", default="default", help="torch.compile mode (default: default)")
    parser.add_argument("--seconds", type=float, default=6.0, help="measuring time per step (default 6)")
    args = parser.parse_args()
    torch.set_num_threads(1)
    retain_freed_memory()
    _, agent = warm_loop(AgentConfig(hidden_sizes=(HIDDEN, HIDDEN), warmup_steps=300), SEEDS)
    critics = agent.critics
    batch = agent.buffer.sample(BATCH, agent.streams("sampling"))
    y = torch.randn(SEEDS, 1, BATCH, 1, generator=torch.Generator().manual_seed(0))

    def ours() -> None:
        q, inputs = critics.forward_saving(batch.obs, batch.action)
        grad = (q - y).mul_(2).mul_(1 / BATCH)
        mlp_backward(critics, inputs, grad.view(-1, BATCH, 1))

    x = torch.cat([batch.obs, batch.action], dim=-1)[:, None].expand(-1, 2, -1, -1).reshape(2 * SEEDS, BATCH, -1)
    targets = y.expand(-1, 2, -1, -1).reshape(2 * SEEDS, BATCH, 1)
    weights = [t.clone() for t in critics.tensors()]
    compiled = torch.compile(critic_gradients, mode=None if args.mode == "default" else args.mode)
    start = time.perf_counter()
    fused = compiled(x, targets, *weights)
    print(f"torch {torch.__version__}, compile mode {args.mode}: compiled in {time.perf_counter() - start:.0f} s")
    ours()
    mine = critics.views(critics.flat.grad)
    difference = max((a - b).abs().max().item() for a, b in zip(mine, fused, strict=True))
    print(f"largest difference from our gradients: {difference:.1e}")

    macs = 2 * SEEDS * BATCH * (3 * (12 + HIDDEN + 1) * HIDDEN - 12 * HIDDEN)  # forward, both backward products
    got = rates({"ours": ours, "compiled": lambda: compiled(x, targets, *weights)}, args.seconds)
    for name, per_second in got.items():
        print(f"{name:>8}: {1e3 / per_second:.2f} ms per critic step, {2 * macs * per_second / 1e9:.1f} GFLOP/s")
    print(f"compiled / ours: {got['compiled'] / got['ours']:.2f}×")


if __name__ == "__main__":
    main()
