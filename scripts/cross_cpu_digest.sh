#!/usr/bin/env bash
# The golden TD3 run's digest on this CPU and on CPUs that QEMU's user-mode emulator presents (their
# CPUID: vendor, model, instruction sets), in both kernel modes: the portable mode's digest must be
# the same everywhere, the native mode's may differ (MKL dispatches by the vendor it finds).
#
#   apt-get install qemu-user   # Debian's package
#   bash scripts/cross_cpu_digest.sh [CPU ...]   # default: Haswell (Intel, AVX2) EPYC (AMD Zen)
#
# The emulator computes in software, exactly as IEEE 754 asks, and is slow (about 3 minutes a run
# here). It offers no AVX-512 (QEMU 7.2), so the AVX-512 kernels stay unchecked by it.
set -euo pipefail
cd "$(dirname "$0")/.."
cpus=("$@")
[ ${#cpus[@]} -gt 0 ] || cpus=(Haswell EPYC)
python="$(command -v python)"
digest='
import sys, tempfile
from dataclasses import replace
from pathlib import Path
from replication.experiments.batch import train_batch
from replication.experiments.kernels import kernel_state
from replication.experiments.runs import RunSpec
from replication.experiments.verify import GOLDEN_CONFIG, run_digest
spec = RunSpec("cross", 1, "td3", replace(GOLDEN_CONFIG, kernels=sys.argv[1]), Path(tempfile.mkdtemp()))
train_batch([spec])
state = kernel_state()
print(run_digest(spec)[:16], "(ATen", state["aten"] + ", MKL", state["mkl_cbwr"] + ")")
'
for mode in portable native; do
  echo "$mode, this CPU ($(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)): $("$python" -c "$digest" "$mode")"
  for cpu in "${cpus[@]}"; do
    # QEMU warns of each CPUID feature it cannot emulate: those lines are left out
    echo "$mode, QEMU -cpu $cpu: $(qemu-x86_64 -cpu "$cpu" "$python" -c "$digest" "$mode" 2> >(grep -v '^qemu-x86_64: warning' >&2))"
  done
done
