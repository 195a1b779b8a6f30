"""Keep freed memory in the process: a training update allocates and frees the same large tensors again
and again.

glibc's malloc serves blocks above a threshold with ``mmap`` and gives freed memory at the top of
the heap back to the kernel. An update allocates its activations and gradients afresh (at 16 seeds,
two critics, mini-batch 256 and 64 units, each is 2 MiB), so without this the kernel maps and
zero-fills their pages again in every update: 500–2,500 page faults per update, 9–34% more time
(``python benchmarks/bench_batched.py --profile`` measures both). Numbers do not change, only
where the memory comes from; the process keeps its peak heap instead of returning it.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import functools

__all__ = ["MMAP_THRESHOLD", "TRIM_THRESHOLD", "retain_freed_memory"]

_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3  # glibc's mallopt parameters (malloc.h)

MMAP_THRESHOLD = 32 << 20
"""Blocks from this size up (32 MiB, glibc's largest allowed threshold) are mapped directly (the replay buffer)."""
TRIM_THRESHOLD = 1 << 30
"""Free memory at the top of the heap is given back to the kernel only beyond 1 GiB."""


@functools.cache
def retain_freed_memory() -> bool:
    """Set glibc's thresholds (:data:`MMAP_THRESHOLD`, :data:`TRIM_THRESHOLD`) for this process;
    False, changing nothing, where the C library is not glibc."""
    name = ctypes.util.find_library("c")
    try:
        libc = ctypes.CDLL(name)
        mallopt = libc.mallopt
        libc.gnu_get_libc_version  # noqa: B018 - glibc only: musl and macOS have no such symbol
    except (OSError, AttributeError, TypeError):
        return False
    return bool(mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD)) and bool(mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD))
