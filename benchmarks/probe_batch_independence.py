"""Which torch kernels give a seed's numbers independently of how many seeds share its batch (issue 10)?

For the shapes of the TD3 networks (16-16, 64-64, 256-256; mini-batch 32 or 256; one row when acting),
compares member 0 of a batched operation over S members with the same operation in a batch of two,
bit for bit: ``baddbmm`` forward, its two backward products, the bias reduction, and fused Adam with
the soft update. Prints one line per (operation, shape) that differs, with the largest difference.
What it finds on this machine is why ``replication.domain.agents.networks`` evaluates a matrix-vector-shaped
product of a batch of one as a batch of two, and keeps each network's parameters in one padded tensor.

    python benchmarks/probe_batch_independence.py
"""

from __future__ import annotations

import torch

torch.set_num_threads(1)
SIZES = (1, 2, 3, 5, 16)
SHAPES = [  # (rows, fan_in, fan_out) of the layers of a 16-16, 64-64 and 256-256 TD3, acting and learning
    (256, 12, 64), (256, 64, 64), (256, 64, 1), (256, 64, 3), (256, 9, 64), (1, 9, 64), (1, 64, 3),
    (256, 256, 256), (256, 256, 1), (32, 16, 1), (32, 16, 3), (1, 256, 3),
]  # fmt: skip


def _products(x: torch.Tensor, w: torch.Tensor, b: torch.Tensor, g: torch.Tensor) -> dict[str, torch.Tensor]:
    return {
        "baddbmm forward": torch.baddbmm(b, x, w),
        "grad of weight (xᵀg)": torch.bmm(x.mT, g),
        "grad of input (g wᵀ)": torch.bmm(g, w.mT),
        "grad of bias (sum over rows)": g.sum(1, keepdim=True),
    }


def probe_products() -> list[str]:
    generator = torch.Generator().manual_seed(0)
    found = []
    for rows, fan_in, fan_out in SHAPES:
        n = max(SIZES)
        x, w = torch.randn(n, rows, fan_in, generator=generator), torch.randn(n, fan_in, fan_out, generator=generator)
        b, g = torch.randn(n, 1, fan_out, generator=generator), torch.randn(n, rows, fan_out, generator=generator)
        reference = {name: value[:1] for name, value in _products(x[:2], w[:2], b[:2], g[:2]).items()}
        for size in SIZES:
            for name, value in _products(x[:size], w[:size], b[:size], g[:size]).items():
                gap = (value[:1] - reference[name]).abs().max().item()
                if gap:
                    found.append(f"{name:<30} rows {rows:>3}, {fan_in:>3} → {fan_out:<3} batch of {size}: {gap:.2e}")
    return found


def probe_adam() -> list[str]:
    """Fused Adam and the soft update (lerp) on stacked tensors, member 0 alone and in batches; the small
    per-member shapes (an output bias: 3 or 1 elements) put a member in the kernels' scalar tail or not."""
    generator = torch.Generator().manual_seed(1)
    found = []
    for shape in [(64, 64), (13, 64), (64, 1), (1, 64), (64, 3), (1, 3), (1, 1), (2, 1)]:
        start = torch.randn(7, *shape, generator=generator)
        grads = [torch.randn(7, *shape, generator=generator) for _ in range(5)]
        results = {}
        for size in (1, 2, 3, 5, 7):
            p = torch.nn.Parameter(start[:size].clone())
            optimizer = torch.optim.Adam([p], lr=3e-4, fused=True)
            target = start[:size].clone()
            for grad in grads:
                p.grad = grad[:size].clone()
                optimizer.step()
                torch._foreach_lerp_([target], [p.detach()], 0.005)
            results[size] = torch.cat([p.detach()[:1].flatten(), target[:1].flatten()])
        for size, value in results.items():
            gap = (value - results[1]).abs().max().item()
            if gap:
                found.append(f"fused Adam + lerp, member {shape}, batch of {size}: {gap:.2e}")
    return found


if __name__ == "__main__":
    print(f"torch {torch.__version__}, 1 thread; member 0 compared with member 0 of a batch of 2")
    lines = probe_products() + probe_adam()
    print("\n".join(lines) if lines else "no difference")
