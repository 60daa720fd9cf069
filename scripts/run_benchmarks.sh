#!/usr/bin/env bash
# make bench: run every scripts/bench_*.py in turn (each prints ratios against a baseline it
# measures in the same process, and writes its table to docs/benchmarks/).
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
shopt -s nullglob
benches=(scripts/bench_*.py)
[ ${#benches[@]} -gt 0 ] || { echo "make bench: no benchmarks (scripts/bench_*.py)" >&2; exit 1; }
for bench in "${benches[@]}"; do
  echo "== $bench"
  python3 "$bench"
done
