#!/usr/bin/env bash
# Regenerate environment.lock from pyproject.toml (runtime, test, lint, ray, peer and docs dependencies), with pip-tools.
#
#   pip install pip-tools && bash tools/lock.sh
#
# The resolver sees the CPU build of torch that lies on this machine's disk (torch==2.13.0+cpu, found
# through pip's find-links), so no CUDA packages enter the lock. "+cpu" is a local version label that
# no public index serves; the pin is normalised to torch==2.13.0, which pip satisfies with the local
# CPU wheel where one is present (PEP 440: a pin without a local label matches any local label).
set -euo pipefail
cd "$(dirname "$0")/.."
CUSTOM_COMPILE_COMMAND="bash tools/lock.sh" pip-compile --quiet --extra test --extra lint --extra ray --extra peer --extra docs --strip-extras --allow-unsafe \
  --no-emit-index-url --no-emit-find-links \
  -o environment.lock pyproject.toml
sed -i -E 's/^torch==([0-9.]+)\+cpu$/torch==\1/' environment.lock
if grep -qiE '^(nvidia-|triton==)' environment.lock; then
  echo "environment.lock lists CUDA packages; resolve against the CPU build of torch" >&2
  exit 1
fi
