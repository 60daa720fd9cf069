#!/usr/bin/env bash
# make bench: run every scripts/bench_*.py in turn (each prints ratios against a baseline it
# measures in the same process, and writes its table to docs/benchmarks/).
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
# Benchmark-only packages (requirements/bench.txt: RotorPy beside the simulator), without their
# dependencies (see that file); quick when they are installed already.
python3 -m pip install --quiet --disable-pip-version-check --no-deps -r requirements/bench.txt 2>&1 \
  | { grep -v "^WARNING: Location 'file:" || true; }
shopt -s nullglob
benches=(scripts/bench_*.py)
[ ${#benches[@]} -gt 0 ] || { echo "make bench: no benchmarks (scripts/bench_*.py)" >&2; exit 1; }
for bench in "${benches[@]}"; do
  echo "== $bench"
  python3 "$bench"
done
