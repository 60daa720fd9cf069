#!/usr/bin/env bash
# make test-load: the DDS and node tests (markers ros, system) while every core is kept busy by
# scripts/cpu_load.py, started here and stopped on exit (it also ends by itself after its bound).
# A test that passes only on a quiet machine fails here. The fuzz tests are left out: they are bounded
# by a count of messages, not by time, so a load only makes them slower. Expects a `source
# ros2_ws/activate` shell.
set -uo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
python3 scripts/cpu_load.py --seconds "${HEXROTOR_LOAD_SECONDS:-1800}" &
load=$!
trap 'kill "$load" 2>/dev/null; wait "$load" 2>/dev/null' EXIT
HEXROTOR_TEST_WORKERS=0 bash scripts/run_tests.sh -m "(ros or system) and not fuzz" "$@"
