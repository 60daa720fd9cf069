"""System test (issue 4, item 5): lockstep is deterministic; real time agrees with lockstep.

The paper's Sec. VIII.B step (shortened to 8 s of simulated time to keep CI short) is flown
twice in lockstep by the node set as separate processes over DDS: the odometry must be
identical sample for sample. Flown once more in real time, its step figures must match the
lockstep ones within the acceptance band of the paper comparison (zeta +-0.02, omega_n +-3 %):
real time differs by scheduling — on a loaded 2-core machine a late command is held one more
period (seen: omega_n +1.3 %).
"""
from __future__ import annotations

import os

import numpy as np
import pytest
from conftest import next_domain_id
from hexrotor_bringup.analysis.scenarios import START, TRANSLATION_STEP, step_axis
from hexrotor_bringup.flight import Flight, fly_node_set

pytestmark = pytest.mark.system

FLIGHT = Flight("VIII.B (8 s)", "paper_hexrotor", TRANSLATION_STEP, False,
                ("attitude_controller:reference.mode:=step",), 8.0)


@pytest.fixture(scope="module")
def lockstep_runs(tmp_path_factory):
    # Module scope runs before the per-test domain fixture: take a domain of its own here.
    with pytest.MonkeyPatch.context() as env, open(tmp_path_factory.mktemp("flights") / "nodes.log", "wb") as log:
        env.setenv("ROS_DOMAIN_ID", str(next_domain_id()))
        env.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        return [fly_node_set(FLIGHT, f"/determinism{os.getpid()}_{i}", log, mode="lockstep") for i in range(2)]


def test_two_lockstep_runs_give_identical_odometry(ros_domain_id, lockstep_runs) -> None:
    first, second = lockstep_runs
    assert len(first["time"]) == len(second["time"]) == 8 * 200 + 1  # every sample, t = 0 .. 8 s
    np.testing.assert_array_equal(first["time"], second["time"])
    np.testing.assert_array_equal(first["position"], second["position"])
    np.testing.assert_array_equal(first["attitude"], second["attitude"])


def test_real_time_metrics_match_lockstep(ros_domain_id, lockstep_runs, tmp_path) -> None:
    with open(tmp_path / "nodes.log", "wb") as log:
        realtime = fly_node_set(FLIGHT, f"/determinism{os.getpid()}_rt", log, mode="realtime")
    for axis in (0, 1):
        target = START[axis] + TRANSLATION_STEP[axis]
        lock = step_axis(lockstep_runs[0]["time"], lockstep_runs[0]["position"][:, axis], START[axis], target)
        real = step_axis(realtime["time"], realtime["position"][:, axis], START[axis], target)
        assert abs(real.damping_ratio - lock.damping_ratio) <= 0.02
        assert abs(real.natural_frequency - lock.natural_frequency) <= 0.03 * lock.natural_frequency
        assert abs(real.overshoot - lock.overshoot) <= 0.01
