#!/usr/bin/env bash
# Equal-budget tuning: each named algorithm's search advances one trial at a time, in turn, so that
# a search stopped at any point has given every algorithm the same number of trials (or one less).
#
#   bash scripts/tune_interleaved.sh TRIALS ALGORITHM [ALGORITHM ...]
#   bash scripts/tune_interleaved.sh 8 ddpg td3 rtd3 atrtd3
#   ROUND=third bash scripts/tune_interleaved.sh 6 td3 atrtd3     (a declared round, tuning.ROUNDS)
#
# JOBS (default 1) is each trial's --jobs. Each `replicate tune` resumes the search in
# data/tuning/tuning.sqlite3 (a killed trial is finished first), so the script can be stopped and rerun. Two of them on two cores split the algorithms.
set -euo pipefail
trials="$1"
shift
for n in $(seq 1 "$trials"); do
  for algorithm in "$@"; do
    replicate tune --algorithm "$algorithm" --round "${ROUND:-first}" --trials "$n" --jobs "${JOBS:-1}"
  done
done
