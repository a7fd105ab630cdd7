#!/usr/bin/env bash
# The one prepared run for a machine with a GPU (the device tool): grades the reference shaders
# and the mistakes set through that machine's EGL (NVIDIA's there) and compares the verdicts with
# llvmpipe's (docs/verdicts-llvmpipe.json, from `scripts/verdicts.py`). Needs a .venv that works
# there (the device has no network). Writes into $OUT (or gpu-check/): summary.txt first.
set -uo pipefail
cd "$(dirname "$0")/.."
out="${OUT:-gpu-check}"
mkdir -p "$out"
nvidia-smi > "$out/nvidia-smi.txt" 2>&1
timeout 300 .venv/bin/grader selftest --junit "$out/selftest.xml" > "$out/selftest.txt" 2>&1
echo "selftest exit $?" >> "$out/summary.txt"
timeout 200 .venv/bin/python scripts/verdicts.py --compare docs/verdicts-llvmpipe.json > "$out/verdicts.txt" 2>&1
echo "verdicts exit $?" >> "$out/summary.txt"
tail -n 2 "$out/verdicts.txt" >> "$out/summary.txt"
cat "$out/summary.txt"
