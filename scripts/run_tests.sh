#!/usr/bin/env bash
# Every test in one pytest run (one summary line): core unit tests (no ROS), in-process rclpy
# tests and system tests (real processes over DDS). Expects a `source ros2_ws/activate` shell.
# Each run gets its own ROS_DOMAIN_ID base and localhost-only discovery (see conftest.py).
set -uo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export PYTHONDONTWRITEBYTECODE=1
# HEXROTOR_TEST_WORKERS (default 2): pytest-xdist workers; the unit tests share them while every
# rclpy/system test runs on one of them, in order (conftest.py); 0 = one process, no xdist.
workers=${HEXROTOR_TEST_WORKERS:-2}
xdist=()
if [ "$workers" != 0 ]; then xdist=(-n "$workers" --dist loadgroup); fi
python3 -m pytest "${xdist[@]}" "$@"
status=$?
if [ "$status" -eq 5 ]; then
  echo "run_tests: pytest collected no tests — treating as failure" >&2
fi
exit "$status"
