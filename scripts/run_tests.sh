#!/usr/bin/env bash
# Every test in one pytest run (one summary line): core unit tests (no ROS), in-process rclpy
# tests and system tests (real processes over DDS). Expects a `source ros2_ws/activate` shell.
# Each run gets its own ROS_DOMAIN_ID base and localhost-only discovery (see conftest.py).
set -uo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export PYTHONDONTWRITEBYTECODE=1
python3 -m pytest "$@"
status=$?
if [ "$status" -eq 5 ]; then
  echo "run_tests: pytest collected no tests — treating as failure" >&2
fi
exit "$status"
