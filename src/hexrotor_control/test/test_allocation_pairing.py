"""The allocator's core pieces: settings validation, stamp pairing, the eq. 43 demand, the arrival
watchdog's text, infeasibility reasons."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hexrotor_control.allocation.allocator import Allocator
from hexrotor_control.allocation.demand import body_wrench_demand, up_direction
from hexrotor_control.allocation.pairing import WrenchPairing
from hexrotor_control.allocation.settings import AllocatorSettings, parse_failed_rotors, settings_from_params
from hexrotor_control.allocation.status import infeasibility_reason
from hexrotor_control.control.watchdog import ArrivalWatchdog
from hexrotor_control.model.airframe import load_airframe
from hexrotor_control.model.frames import world_to_body
from hexrotor_control.model.geometry import level_attitude, reference_plane_normal
from hexrotor_control.model.params import config_dir, default_airframe_path, read_params_file
from hexrotor_control.model.state import VehicleState
from hexrotor_control.safety.config import FailsafeConfig
from hexrotor_control.safety.supervisor import AllocationSupervisor
from scipy.spatial.transform import Rotation

AIRFRAME = load_airframe(default_airframe_path())
LEVEL = level_attitude(0.0, reference_plane_normal(AIRFRAME))
IDENTITY = np.array([0.0, 0.0, 0.0, 1.0])


def shipped() -> dict:
    return read_params_file(config_dir() / "allocator.yaml", "allocator")


def test_shipped_file_gives_the_documented_defaults() -> None:
    assert settings_from_params(shipped(), 6) == AllocatorSettings()


@pytest.mark.parametrize("name, value, text", [
    ("allocation.method", "pinv", "expected one of auto, exact, prioritized"),
    ("allocation.method", 1, "allocation.method"),
    ("allocation.up_source", "down", "expected one of weight, force"),
    ("odom_timeout", 0.0, "odom_timeout: must be a positive"),
    ("wrench_timeout", math.inf, "wrench_timeout"),
    ("failsafe_rate", "fast", "failsafe_rate: expected a number"),
    ("odom_timeout", True, "odom_timeout"),
    ("world_frame", "", "world_frame"),
])
def test_bad_parameters_are_named(name: str, value, text: str) -> None:
    params = shipped()
    params[name] = value
    with pytest.raises(ValueError, match=text):
        settings_from_params(params, 6)


def test_missing_parameter_is_named() -> None:
    params = shipped()
    del params["failsafe_rate"]
    with pytest.raises(ValueError, match="missing parameter.*failsafe_rate"):
        settings_from_params(params, 6)


@pytest.mark.parametrize("value, indices", [([0], ()), ([], ()), ((), ()), ([2], (1,)), ([6, 1], (0, 5)),
                                            (3, (2,)), (np.array([4]), (3,))])
def test_failed_rotors_are_one_based_with_zero_meaning_none(value, indices) -> None:
    assert parse_failed_rotors(value, 6) == indices


@pytest.mark.parametrize("value, text", [([7], "1..6"), ([0, 2], "1..6"), ([-1], "1..6"), ([2, 2], "repeated"),
                                         ([1, 2, 3, 4, 5, 6], "every rotor"), ([1.0], "integers"),
                                         ([True], "integers"), ("2", "integers"), (None, "list")])
def test_bad_failed_rotors_are_refused(value, text) -> None:
    with pytest.raises(ValueError, match=text):
        parse_failed_rotors(value, 6)


def test_pairing_needs_equal_stamps_newer_than_the_last() -> None:
    pairing = WrenchPairing()
    force, torque = np.array([0.0, 0.0, 49.0]), np.array([0.1, 0.0, 0.0])
    assert pairing.take() is None
    pairing.add_force(10, force)
    pairing.add_torque(10, torque)
    assert pairing.take() is None  # no odometry at all yet
    pairing.add_odometry(9, IDENTITY)
    pairing.add_odometry(10, LEVEL)
    demand = pairing.take()
    assert demand is not None and demand.stamp_ns == 10 and demand.matched_odometry
    np.testing.assert_array_equal(demand.attitude, LEVEL)
    np.testing.assert_allclose(body_wrench_demand(demand.attitude, demand.world_force, demand.torque),
                               np.concatenate([world_to_body(LEVEL, force), torque]))
    assert pairing.take() is None  # taken once
    pairing.add_torque(11, torque)
    assert pairing.take() is None  # force 10, torque 11
    pairing.add_force(11, force)
    assert pairing.take() is None  # odometry 11 not here yet: the commands overtook it, wait
    pairing.add_odometry(12, IDENTITY)  # a newer one came instead (11 lost): use the latest
    demand = pairing.take()
    assert demand.stamp_ns == 11 and not demand.matched_odometry and demand.attitude_stamp_ns == 12
    pairing.add_force(9, force)
    pairing.add_torque(9, torque)
    assert pairing.take() is None  # older than the last taken
    pairing.restart()
    assert pairing.take().stamp_ns == 9  # after a failsafe a restarted source may reuse stamps


def test_pairing_uses_the_attitude_of_the_stamp_and_keeps_a_bounded_history() -> None:
    pairing = WrenchPairing(history=3)
    attitudes = {k: Rotation.from_euler("z", 0.1 * k).as_quat() for k in range(1, 6)}
    for k, q in attitudes.items():
        pairing.add_odometry(k, q)
    assert pairing.odometry_stamps == (3, 4, 5)
    force = np.array([1.0, 0.0, 0.0])
    for stamp, used in ((4, 4), (2, 5)):  # 2 was dropped from the history: latest (5) used
        pairing.restart()
        pairing.add_force(stamp, force)
        pairing.add_torque(stamp, np.zeros(3))
        demand = pairing.take()
        assert demand.attitude_stamp_ns == used
        body_force = body_wrench_demand(demand.attitude, demand.world_force, demand.torque)[:3]
        np.testing.assert_allclose(body_force, Rotation.from_quat(attitudes[used]).inv().apply(force))


def test_odometry_going_back_in_time_restarts_pairing() -> None:
    pairing = WrenchPairing()
    pairing.add_odometry(100, IDENTITY)
    pairing.add_force(100, np.zeros(3))
    pairing.add_torque(100, np.zeros(3))
    assert pairing.take().stamp_ns == 100
    assert not pairing.add_odometry(100, IDENTITY)  # a repeat is not a reset
    assert pairing.add_odometry(5, LEVEL)  # simulation restarted
    assert pairing.odometry_stamps == (5,) and pairing.last_taken is None
    pairing.add_force(5, np.zeros(3))
    pairing.add_torque(5, np.zeros(3))
    assert pairing.take().stamp_ns == 5


def test_stale_reason_names_each_input() -> None:
    dog = ArrivalWatchdog({"odometry": 0.5, "force_cmd": 0.5, "torque_cmd": 0.5})
    assert dog.stale_reason(0.0) == "odometry never received; force_cmd never received; torque_cmd never received"
    dog.feed("odometry", 10.0)
    dog.feed("force_cmd", 10.4)
    dog.feed("torque_cmd", 10.6)
    assert dog.stale_reason(10.5) == ""  # at the timeout: still fresh
    assert dog.stale_reason(10.73) == "odometry stale 0.73 s > 0.5 s"
    assert dog.stale_reason(11.0) == "odometry stale 1.00 s > 0.5 s; force_cmd stale 0.60 s > 0.5 s"
    assert dog.stale_reason(11.0, ("force_cmd", "torque_cmd")) == "force_cmd stale 0.60 s > 0.5 s"  # chosen streams
    assert dog.stale_reason(11.0, ("odometry",)) == "odometry stale 1.00 s > 0.5 s"
    dog.timeouts["odometry"] = 2.0
    assert dog.stale_reason(11.0) == "force_cmd stale 0.60 s > 0.5 s"  # separate timeouts


def test_watchdog_reports_a_stale_period_once_and_its_end() -> None:
    dog = ArrivalWatchdog({"odometry": 0.5})
    assert dog.check(100.0) == []  # never fed: no transition (a controller has nothing to answer)
    assert not dog.feed("odometry", 100.0)
    assert dog.check(100.5) == [] and dog.check(100.6) == ["odometry"] and dog.check(101.0) == []
    assert dog.feed("odometry", 101.0) and dog.stale_reason(101.0) == ""


def test_up_direction_is_the_world_vertical_in_body_axes() -> None:
    np.testing.assert_allclose(up_direction("weight", LEVEL), reference_plane_normal(AIRFRAME), atol=1e-12)
    assert up_direction("force", LEVEL) is None
    with pytest.raises(ValueError, match="up_source"):
        up_direction("down", LEVEL)


def test_infeasibility_reason_says_what_was_traded() -> None:
    allocator = Allocator(AIRFRAME)
    body = world_to_body(LEVEL, [0.0, 0.0, AIRFRAME.weight])
    up = up_direction("weight", LEVEL)
    feasible = allocator.allocate(np.concatenate([body, np.zeros(3)]), up=up)
    assert feasible.feasible and infeasibility_reason(feasible, up) == ""
    upside_down = allocator.allocate(np.concatenate([-body, np.zeros(3)]), up=-up)
    text = infeasibility_reason(upside_down, -up)
    assert text.startswith("prioritized: kept torque") and "traded force along up (49.1 N unallocated)" in text
    assert text.endswith("rotors at limits: 1, 2, 3, 4, 5, 6")
    clipped = allocator.allocate(np.concatenate([-body, np.zeros(3)]), up=-up, method="exact")
    assert infeasibility_reason(clipped, -up).startswith("exact inverse (eq. 43) clipped to the limits")
    lost_rotor = allocator.allocate(np.concatenate([body, np.zeros(3)]), up=up, failed=[1])
    text = infeasibility_reason(lost_rotor, up)
    assert "kept torque, force along up; traded force across up" in text and text.endswith("failed rotors: 2")
    # up = None: the demanded force direction, as the allocator uses
    by_force = allocator.allocate(np.concatenate([-body, np.zeros(3)]), up=None)
    assert "traded force along up" in infeasibility_reason(by_force, None)


def test_a_stream_running_behind_the_other_still_pairs() -> None:
    """Delivered in batches, torque_cmd a few samples behind force_cmd: each stamp both answered pairs
    (the latest force and the latest torque never carry the same stamp here)."""
    pairing = WrenchPairing()
    taken = []
    for k in range(1, 21):
        pairing.add_odometry(k, IDENTITY)
        pairing.add_force(k, np.array([0.0, 0.0, float(k)]))
        if k > 3:
            pairing.add_torque(k - 3, np.array([float(k - 3), 0.0, 0.0]))
        demand = pairing.take()
        if demand is not None:
            assert demand.world_force[2] == demand.torque[0] == demand.stamp_ns  # the same stamp's pair
            taken.append(demand.stamp_ns)
    assert taken == list(range(1, 18))


def test_a_pair_whose_commands_left_the_history_is_not_taken() -> None:
    pairing = WrenchPairing(command_history=2)
    pairing.add_odometry(5, IDENTITY)
    pairing.add_torque(1, np.zeros(3))
    pairing.add_force(1, np.ones(3))  # ready: 1
    for k in (2, 3):
        pairing.add_force(k, np.ones(3))  # force 1 drops out of a history of 2
    assert pairing.take() is None


def test_a_waiting_supervisor_names_the_input_not_fresh_yet() -> None:
    supervisor = AllocationSupervisor(AIRFRAME, AllocatorSettings(), FailsafeConfig())
    assert "odometry" in supervisor.waiting_for(0.0)
    hover = VehicleState(position=np.array([0.0, 0.0, 2.0]), attitude=LEVEL)
    supervisor.odometry(0.0, 10, hover)
    assert supervisor.waiting_for(0.01).startswith("force_cmd")
    supervisor.wrench(0.01, "force_cmd", 10, np.array([0.0, 0.0, 49.0]))
    supervisor.wrench(0.01, "torque_cmd", 10, np.zeros(3))
    assert supervisor.state == "nominal" and supervisor.waiting_for(0.02) == ""
