# hexrotor — see README.md. Every target sets up what it needs first.
SHELL := /bin/bash
.SHELLFLAGS := -eo pipefail -c
ACTIVATE := source ros2_ws/activate
PYTEST_ARGS ?=

.PHONY: setup test test-load demo bench clean help

help:
	@echo "make setup  - venv + pinned ROS 2 Jazzy wheels (or a sourced Jazzy) + colcon build"
	@echo "make test   - set up if needed, then run every test (unit, rclpy, system)"
	@echo "make test-load - the rclpy and system tests (not fuzz) while a CPU load keeps every core busy"
	@echo "make demo   - set up if needed, then fly the paper's maneuvers in simulation"
	@echo "make bench  - set up if needed, then run the benchmarks (results in docs/benchmarks/)"
	@echo "make clean  - remove the venv and the colcon build/install/log trees"

setup:
	@bash scripts/setup.sh

test: setup
	@$(ACTIVATE) && bash scripts/run_tests.sh $(PYTEST_ARGS)

test-load: setup
	@$(ACTIVATE) && bash scripts/run_tests_under_load.sh $(PYTEST_ARGS)

demo: setup
	@$(ACTIVATE) && python3 scripts/demo.py

bench: setup
	@$(ACTIVATE) && bash scripts/run_benchmarks.sh

clean:
	rm -rf .venv ros2_ws/build ros2_ws/install ros2_ws/log
