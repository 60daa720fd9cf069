"""Bounded fuzz of the simulator's subscriber (hypothesis, in-process): generated rotor_cmd messages
(any mode, any length, NaN/Inf/huge or out-of-range values, any stamp) are fed to the node's callback,
each followed by one real-time step. Nothing may escape; a command it cannot use is refused and
counted, never clipped into the physics; the state stays finite with rotor speeds within limits."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

rclpy = pytest.importorskip("rclpy")

from hexrotor_control.model.airframe import load_airframe  # noqa: E402
from hexrotor_control.model.params import default_airframe_path  # noqa: E402
from hexrotor_control.nodes.convert import (
    InvalidMessage,  # noqa: E402
    rotor_command_from_msg,  # noqa: E402
)
from hexrotor_sim.simulator_node import SimulatorNode  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402

from hexrotor_msgs.msg import RotorCommand  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.fuzz]

AIRFRAME = load_airframe(default_airframe_path())
numbers = st.one_of(st.floats(0.0, 900.0), st.floats(allow_nan=True, allow_infinity=True),
                    st.sampled_from([-900.0, 1e6, 900.0 + 1e-3, -1e-3, math.nan, math.inf]))


@st.composite
def rotor_commands(draw) -> RotorCommand:
    msg = RotorCommand()
    msg.header.stamp.sec, msg.header.stamp.nanosec = draw(st.integers(0, 2**31 - 1)), draw(st.integers(0, 999_999_999))
    msg.header.frame_id = draw(st.sampled_from(["base_link", "", "odom"]))
    msg.mode = draw(st.one_of(st.just(RotorCommand.MODE_ROTOR_SPEED), st.integers(0, 255)))
    msg.values = draw(st.one_of(st.lists(numbers, min_size=6, max_size=6), st.lists(numbers, max_size=9)))
    return msg


def test_simulator_rotor_cmd_survives_fuzz_refuses_and_counts_what_it_cannot_use(rclpy_context) -> None:
    node = SimulatorNode(context=rclpy_context, parameter_overrides=[
        Parameter("start_hovering", value=True), Parameter("simulation.initial_position", value=[0.0, 0.0, 50.0])])
    expected_rejections = [0]

    @settings(max_examples=2000, deadline=None, database=None, derandomize=True,
              suppress_health_check=[HealthCheck.too_slow])
    @given(rotor_commands())
    def feed(msg: RotorCommand) -> None:
        try:
            rotor_command_from_msg(msg, AIRFRAME)
        except InvalidMessage:
            expected_rejections[0] += 1
        node._on_rotor_cmd(msg)  # nothing may escape
        assert node.rejected_commands == expected_rejections[0]
        node._on_realtime_tick()
        state = node.simulator.state
        assert np.all(np.isfinite(state.position)) and np.all(np.isfinite(state.velocity))
        assert np.all(np.isfinite(state.attitude)) and np.all(np.isfinite(state.body_rate))
        assert np.all(state.rotor >= AIRFRAME.command_min - 1e-9) and np.all(state.rotor <= AIRFRAME.command_max + 1e-9)

    try:
        feed()
        assert expected_rejections[0] > 100  # the fuzz did reach the refusals
    finally:
        node.destroy_node()
