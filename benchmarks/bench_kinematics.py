"""Forward-kinematics speed: the generated model against a naive per-pose product of Eq. 1 matrices.

    python benchmarks/bench_kinematics.py [--batch 10000] [--repeat 7]

Prints µs per pose for one call on one pose and for one call on a batch, and the same for a naive
loop that builds the six 4×4 numpy matrices of Eq. 1 per pose and multiplies them, measured in the
same run. Targets (issue 2): single call ≤ 20 µs; batched ≥ 200× faster per pose than the naive product.
"""

from __future__ import annotations

import argparse
import timeit

import numpy as np
import torch

from replication.domain.kinematics import forward_kinematics, numeric_dh_product


def best_time_per_call(fn, repeat: int, min_time: float = 0.2) -> float:
    timer = timeit.Timer(fn)
    number, _ = timer.autorange()
    number = max(number, int(number * min_time / 0.2))
    return min(timer.repeat(repeat=repeat, number=number)) / number


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch", type=int, default=10_000)
    parser.add_argument("--repeat", type=int, default=7)
    parser.add_argument("--threads", type=int, default=1, help="torch threads (default 1, as in the training runs)")
    args = parser.parse_args()
    # With 2 torch threads on this 2-vCPU machine the batch figure is bimodal (≈0.08 or ≈0.15 µs/pose):
    # OpenMP's idle worker spins on the sibling vCPU. One thread per process is how the runs use torch.
    torch.set_num_threads(args.threads)

    rng = np.random.default_rng(0)
    one = rng.uniform(-np.pi, np.pi, 6)
    many = rng.uniform(-np.pi, np.pi, (args.batch, 6))
    forward_kinematics(one)  # derive and generate the model before timing
    forward_kinematics(many)
    assert np.allclose(forward_kinematics(many[:50]), [numeric_dh_product(q) for q in many[:50]], atol=1e-12)

    single = best_time_per_call(lambda: forward_kinematics(one), args.repeat) * 1e6
    batched = best_time_per_call(lambda: forward_kinematics(many), args.repeat) * 1e6 / args.batch
    naive = best_time_per_call(lambda: numeric_dh_product(one), args.repeat) * 1e6

    print(f"torch threads: {torch.get_num_threads()}")
    print(f"{'method':<40} {'µs/pose':>10}")
    print(f"{'generated, single call':<40} {single:>10.2f}   (target ≤ 20)")
    print(f"{f'generated, batch of {args.batch}':<40} {batched:>10.4f}")
    print(f"{'naive numpy product, per pose':<40} {naive:>10.2f}")
    print(f"ratio naive / batched per pose: {naive / batched:.0f}x   (target ≥ 200x)")
    print(f"ratio naive / single call:      {naive / single:.1f}x")


if __name__ == "__main__":
    main()
