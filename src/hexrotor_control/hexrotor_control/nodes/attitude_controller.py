"""attitude_controller: odometry + setpoints -> body torque (eq. 55, 58, 59) on ``torque_cmd``.

Subscribes ``odom``, ``setpoint/pose``, ``setpoint/trajectory`` (handling shared with the
position controller: :mod:`hexrotor_control.nodes.controller_node`); publishes one
geometry_msgs/WrenchStamped per odometry on ``torque_cmd`` (frame ``base_link``, N m; force
zero), stamped with the odometry's stamp. Gains: ``config/control.yaml`` section
``attitude_controller`` (rate_gain, attitude_gain), changeable live. ``reference.mode``:
``step`` (the raw setpoint, as in the paper) or ``slew`` (the setpoint flown as a limited slew
with Sec. VII feed-forward; limits ``slew.max_rate``, ``slew.max_acceleration``); the default is
the config file's (``slew``). Stale odometry
(``odom_timeout``): no output; on resume a slew restarts from the measured attitude.

Feasible attitudes only: every setpoint attitude (pose, hold, each trajectory point, a zero
quaternion once resolved) the airframe cannot hover at with ``attitude_margin`` (a share of each
rotor's command range, :mod:`hexrotor_control.allocation.hover_attitudes`) is replaced by the
nearest one it can (smallest rotation angle), with a warning (at most one a second) naming both
attitudes and their angles from level; a replaced trajectory point flies without its body-rate
and body-acceleration feed-forward. A new margin applies to setpoints that arrive after it.
"""
from __future__ import annotations

from typing import Any, Mapping

import numpy as np
from geometry_msgs.msg import WrenchStamped

from hexrotor_control.allocation.hover_attitudes import DEFAULT_MARGIN, HoverEnvelope, tilt_from_level
from hexrotor_control.control.laws import AttitudeController
from hexrotor_control.control.parameters import attitude_gains_from_params, reference_mode
from hexrotor_control.control.setpoints import AttitudeFilter, AttitudeShaper, Reference
from hexrotor_control.control.slew import slew_limits_from_params
from hexrotor_control.model.state import VehicleState
from hexrotor_control.model.validators import ParameterError, number
from hexrotor_control.nodes.common import node_main
from hexrotor_control.nodes.controller_node import ControllerNode
from hexrotor_control.nodes.convert import BODY_FRAME, wrench_to_msg

_ZERO = np.zeros(3)
ATTITUDE_MARGIN_MAX = 0.5  # exclusive: a margin of half the range leaves only one command per rotor
REPLACEMENT_LOG_PERIOD = 1.0  # s: at most one "not hoverable" warning a second


def attitude_margin(params: Mapping[str, Any]) -> float:
    """``attitude_margin``: 0 <= margin < 0.5 (share of each rotor's command range); ParameterError."""
    value = number("attitude_margin", params.get("attitude_margin", DEFAULT_MARGIN), minimum=0.0)
    if value >= ATTITUDE_MARGIN_MAX:
        raise ParameterError(f"attitude_margin: must be < {ATTITUDE_MARGIN_MAX:g} (a share of each rotor's "
                             f"command range); got {value!r}")
    return value


def _quaternion_text(q: np.ndarray) -> str:
    return "(" + ", ".join(f"{v:+.4f}" for v in q) + ")"


class AttitudeControllerNode(ControllerNode):
    def __init__(self, **kwargs: Any) -> None:
        super().__init__("attitude_controller", "torque_cmd",
                         {"reference.mode": "slew", "attitude_margin": DEFAULT_MARGIN}, **kwargs)
        self.hover = HoverEnvelope(self.airframe)  # the position controller ignores attitudes: no filter there
        self.controller = AttitudeController.from_airframe(self.airframe, attitude_gains_from_params(
            self.parameters, motor_time_constant=self.airframe.motor_time_constant))
        self.shaper = AttitudeShaper(reference_mode(self.parameters), slew_limits_from_params(self.parameters))
        self.start()

    def configure(self, params: Mapping[str, Any]):
        gains = attitude_gains_from_params(params, self.controller.gains, self.airframe.motor_time_constant)
        mode, limits = reference_mode(params), slew_limits_from_params(params)
        margin = attitude_margin(params)
        self.hover.check_level(margin, "attitude_margin")  # so a hoverable attitude always exists
        self.hover.hoverable_candidates(margin)  # the search's set, built now rather than at a setpoint

        def apply() -> None:
            self.controller.gains = gains
            self.shaper.configure(mode, limits)
            self.tracker.attitude_filter = self._hoverable_only(margin)

        return apply

    def _hoverable_only(self, margin: float) -> AttitudeFilter:
        """The tracker's attitude filter: the nearest attitude with ``margin``, with a warning."""

        def attitude_filter(attitudes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            flown, replaced = self.hover.nearest(attitudes, margin)
            if replaced.any():
                self._warn_replaced(attitudes, flown, replaced, margin)
            return flown, replaced

        return attitude_filter

    def _warn_replaced(self, attitudes: np.ndarray, flown: np.ndarray, replaced: np.ndarray, margin: float) -> None:
        first = int(np.flatnonzero(replaced)[0])
        requested, instead = attitudes[first], flown[first]
        which = ("setpoint attitude" if len(attitudes) == 1 else
                 f"{int(replaced.sum())} of {len(attitudes)} setpoint attitudes (first: point {first})")
        moved = float(np.degrees(2.0 * np.arccos(min(1.0, abs(float(np.dot(requested, instead)))))))
        self.get_logger().warning(
            f"{which} not hoverable with attitude_margin {margin:g}: requested {_quaternion_text(requested)} "
            f"({np.degrees(tilt_from_level(self.airframe, requested)):.1f} deg from level, hover margin "
            f"{self.hover.margins(requested):.3f}) replaced by {_quaternion_text(instead)} "
            f"({np.degrees(tilt_from_level(self.airframe, instead)):.1f} deg from level, {moved:.1f} deg away)",
            throttle_duration_sec=REPLACEMENT_LOG_PERIOD)

    def control(self, stamp: int, t: float, state: VehicleState, reference: Reference) -> WrenchStamped:
        command = self.controller.update(t, state, self.shaper.sample(t, state, reference))
        return wrench_to_msg(stamp, BODY_FRAME, _ZERO, command.torque)

    def on_stale(self) -> None:
        self.shaper.restart()  # on resume, a slew starts again from the measured attitude


def main(args: list[str] | None = None) -> int:
    return node_main(AttitudeControllerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
