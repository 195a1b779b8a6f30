#!/usr/bin/env bash
# Re-measure the README's speed table on an idle machine: each benchmark REPEAT times, each grid and
# regenerate twice, into a scratch folder (the committed data stay as they are). Prints one log.
#
#   bash benchmarks/speed_table.sh [REPEAT] > speed.log
set -euo pipefail
cd "$(dirname "$0")/.."
repeat="${1:-3}"
scratch="$(mktemp -d)"
trap 'rm -rf "$scratch"' EXIT
run() { echo "### $*"; "$@"; echo; }
timed() { local start end; start=$(date +%s.%N); "$@" > /dev/null 2>&1; end=$(date +%s.%N); echo "### $*: $(echo "$end - $start" | bc) s"; }
for i in $(seq "$repeat"); do
  echo "## run $i of $repeat"
  run python benchmarks/bench_kinematics.py
  run python benchmarks/bench_env.py
  run python benchmarks/bench_agents.py
  run python benchmarks/bench_batched.py
done
for i in 1 2; do
  timed replicate grid --profile smoke --output "$scratch/smoke$i"
  timed replicate grid --profile quick --output "$scratch/quick$i"
  timed replicate sensitivity --output "$scratch/sensitivity$i"
  timed replicate regenerate --no-train --out "$scratch/regenerate$i"
done
