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
"""
from __future__ import annotations

from typing import Any, Mapping

import numpy as np
from geometry_msgs.msg import WrenchStamped

from hexrotor_control.control.laws import AttitudeController
from hexrotor_control.control.parameters import attitude_gains_from_params, reference_mode
from hexrotor_control.control.setpoints import AttitudeShaper, Reference
from hexrotor_control.control.slew import slew_limits_from_params
from hexrotor_control.model.state import VehicleState
from hexrotor_control.nodes.common import node_main
from hexrotor_control.nodes.controller_node import ControllerNode
from hexrotor_control.nodes.convert import BODY_FRAME, wrench_to_msg

_ZERO = np.zeros(3)


class AttitudeControllerNode(ControllerNode):
    def __init__(self, **kwargs: Any) -> None:
        super().__init__("attitude_controller", "torque_cmd", {"reference.mode": "slew"}, **kwargs)
        self.controller = AttitudeController.from_airframe(self.airframe, attitude_gains_from_params(self.parameters))
        self.shaper = AttitudeShaper(reference_mode(self.parameters), slew_limits_from_params(self.parameters))
        self.start()

    def configure(self, params: Mapping[str, Any]):
        gains = attitude_gains_from_params(params, self.controller.gains)
        mode, limits = reference_mode(params), slew_limits_from_params(params)

        def apply() -> None:
            self.controller.gains = gains
            self.shaper.configure(mode, limits)

        return apply

    def control(self, stamp: int, t: float, state: VehicleState, reference: Reference) -> WrenchStamped:
        command = self.controller.update(t, state, self.shaper.sample(t, state, reference))
        return wrench_to_msg(stamp, BODY_FRAME, _ZERO, command.torque)

    def on_stale(self) -> None:
        self.shaper.restart()  # on resume, a slew starts again from the measured attitude


def main(args: list[str] | None = None) -> int:
    return node_main(AttitudeControllerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
