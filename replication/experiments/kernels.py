"""Float-kernel modes: which CPU kernels a run's arithmetic takes, and so on which CPUs its bytes repeat.

Two libraries inside torch choose kernels by the CPU they find, and training amplifies the last bit
in which two kernels differ (one seed of the quick grid, retrained on another CPU, ended at a late
Case-1 share of 0.08 instead of 1.0):

- ATen, torch's own operators, dispatches to the widest instruction set it was built for
  (``ATEN_CPU_CAPABILITY``: ``default``, ``avx2``, ``avx512``);
- oneMKL, the BLAS behind every matrix product of a run (SGEMM, SGEMM_BATCH: measured with
  ``MKL_VERBOSE=1``), picks a code branch by the CPU's vendor and instruction set; its conditional
  numerical reproducibility (``MKL_CBWR``) pins one branch, and ``COMPATIBLE`` is the branch that
  Intel documents as giving the same results on Intel and compatible processors.

Both read their setting once, at the first operation that needs it, not when torch is imported.
:func:`use_kernels` sets the knobs of a mode before that moment and checks, through the libraries
themselves (``torch.backends.cpu.get_cpu_capability``, MKL's ``mkl_serv_cbwr_get``), that they
took: a process whose kernels were already chosen otherwise is refused, never trained in a mixed
mode. The process's environment is left as it was, so the processes it starts choose for themselves.

The modes (:attr:`~replication.experiments.runs.RunConfig.kernels`):

- ``native``: whatever the machine and the environment choose; a run repeats byte for byte on the
  same kind of CPU (every run committed before the portable mode existed);
- ``portable``: :data:`PORTABLE`'s knobs, whatever the environment says; on any x86-64 CPU with AVX2
  (Intel since 2013, AMD since 2015). Chosen by ``benchmarks/bench_kernels.py`` as the cheapest
  pinning whose bytes hold under every knob a machine allows (``tests/experiments/test_kernels.py``).
"""

from __future__ import annotations

import ctypes
import os
from functools import cache
from pathlib import Path
from typing import Any

from replication.experiments.runs import KERNEL_MODES

__all__ = [
    "KERNEL_KNOBS",
    "KERNEL_MODES",
    "PORTABLE",
    "KernelModeError",
    "check_kernel_mode",
    "kernel_state",
    "use_kernels",
]

PORTABLE: dict[str, str] = {"MKL_CBWR": "COMPATIBLE", "ATEN_CPU_CAPABILITY": "avx2"}
"""The portable mode's knobs: MKL's compatible branch, ATen's AVX2 kernels (the same compiled code on
every CPU with AVX2). ``benchmarks/README.md`` gives the cost of each candidate pinning."""

KERNEL_KNOBS = ("MKL_CBWR", "ATEN_CPU_CAPABILITY", "MKL_ENABLE_INSTRUCTIONS")
"""The environment variables that change which kernels torch takes on an x86-64 CPU."""

_MKL_BRANCHES = {
    0: "OFF",
    1: "OFF",  # MKL_CBWR_BRANCH_OFF: no branch pinned, MKL dispatches as it likes (the default)
    2: "AUTO",
    3: "COMPATIBLE",
    4: "SSE2",
    6: "SSSE3",
    7: "SSE4_1",
    8: "SSE4_2",
    9: "AVX",
    10: "AVX2",
    11: "AVX512_MIC",
    12: "AVX512",
    13: "AVX512_MIC_E1",
    14: "AVX512_E1",
}
"""MKL's branch codes (``mkl_service.h``, ``MKL_CBWR_*``) by name."""

_MKL_CBWR_BRANCH = 1
"""``mkl_cbwr_get``'s argument for the branch in force."""

_mode: str | None = None
"""The mode this process trains in, once :func:`use_kernels` has fixed it."""


class KernelModeError(RuntimeError):
    """A run cannot train in its kernel mode in this process (already fixed otherwise, or not offered by this CPU)."""


def check_kernel_mode(mode: object) -> str:
    """``mode`` if it is one of :data:`~replication.experiments.runs.KERNEL_MODES`, else a ValueError naming it."""
    if mode not in KERNEL_MODES:
        raise ValueError(f"kernels must be one of {list(KERNEL_MODES)}, got {mode!r}")
    return str(mode)


@cache
def _mkl_cbwr_get() -> Any:
    """MKL's ``mkl_serv_cbwr_get`` from torch's own library, or None where torch has no MKL (not x86-64)."""
    import torch

    library = Path(torch.__file__).parent / "lib" / "libtorch_cpu.so"
    try:
        function = ctypes.CDLL(str(library)).mkl_serv_cbwr_get
    except (OSError, AttributeError):
        return None
    function.argtypes, function.restype = [ctypes.c_int], ctypes.c_int
    return function


def kernel_state() -> dict[str, str]:
    """The kernels this process computes with: ATen's capability and MKL's branch (``"none"``
    without MKL). Asking fixes both for the process, as a first operation would."""
    import torch

    get = _mkl_cbwr_get()
    branch = "none" if get is None else _MKL_BRANCHES.get(get(_MKL_CBWR_BRANCH), f"code {get(_MKL_CBWR_BRANCH)}")
    return {"aten": torch.backends.cpu.get_cpu_capability(), "mkl_cbwr": branch}


def _expected(mode: str) -> dict[str, str] | None:
    """What :func:`kernel_state` must say in ``mode`` (None: whatever the machine chose)."""
    if mode == "native":
        return None
    return {"aten": PORTABLE["ATEN_CPU_CAPABILITY"].upper(), "mkl_cbwr": PORTABLE["MKL_CBWR"]}


def use_kernels(mode: str) -> dict[str, str]:
    """Fix this process's float kernels to ``mode`` (:data:`~replication.experiments.runs.KERNEL_MODES`) before it
    trains, and return
    :func:`kernel_state`. Call it before any torch operation of the process: the knobs are set, the
    libraries made to read them, and the environment given back as it was.

    KernelModeError where the process already computes otherwise: it trained in another mode, or
    torch chose its kernels before the portable mode could pin them, or the CPU has no AVX2. Every
    command trains each batch in a process whose kernels are the batch's own.
    """
    global _mode
    check_kernel_mode(mode)
    if _mode is not None and _mode != mode:
        raise KernelModeError(
            f"this process already trained in the {_mode} kernel mode; a run in the {mode} mode needs a process "
            "of its own (replicate grid and replicate verify start one per batch)"
        )
    before = {knob: os.environ.get(knob) for knob in KERNEL_KNOBS}
    try:
        if mode == "portable":
            os.environ.pop("MKL_ENABLE_INSTRUCTIONS", None)
            os.environ.update(PORTABLE)
        state = kernel_state()
    finally:
        for knob, value in before.items():
            if value is None:
                os.environ.pop(knob, None)
            else:
                os.environ[knob] = value
    expected = _expected(mode)
    if expected is not None and state != expected:
        raise KernelModeError(
            f"the {mode} kernel mode needs ATen {expected['aten']} and MKL branch {expected['mkl_cbwr']}, but this "
            f"process computes with ATen {state['aten']} and MKL branch {state['mkl_cbwr']}: "
            + (
                "torch chose its kernels before the mode could pin them (train in a fresh process, as the "
                "replicate commands do)"
                if _cpu_has_avx2()
                else "this CPU has no AVX2, which the portable mode's kernels need (train in the native mode)"
            )
        )
    _mode = mode
    return state


def _cpu_has_avx2() -> bool:
    """Whether the CPU offers AVX2 (Linux's /proc/cpuinfo flags; False where there is none)."""
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return False
    return any(line.startswith("flags") and " avx2" in line for line in text.splitlines())
