"""position_controller: odometry + setpoints -> world force f0 (eq. 53) on ``force_cmd``.

Subscribes ``odom``, ``setpoint/pose``, ``setpoint/trajectory`` (handling shared with the
attitude controller: :mod:`hexrotor_control.nodes.controller_node`); publishes one
geometry_msgs/WrenchStamped per odometry on ``force_cmd`` (frame ``odom``, N; torque zero),
stamped with the odometry's stamp. Gains: ``config/control.yaml`` section
``position_controller`` (damping_ratio, natural_frequency, integral_gain, integral_limit),
changeable live. Stale odometry (``odom_timeout``): no output, and the integral is reset.
Flight envelope: ``envelope.*`` (``config/envelope.yaml``, changeable live): eq. 53 flown as a
cascade with the reference clamped into the fence and the speed and acceleration limited
(:class:`~hexrotor_control.control.laws.PositionController` with an envelope).
"""
from __future__ import annotations

from typing import Any, Mapping

import numpy as np
from geometry_msgs.msg import WrenchStamped

from hexrotor_control.control.laws import PositionController
from hexrotor_control.control.parameters import position_gains_from_params
from hexrotor_control.control.setpoints import Reference
from hexrotor_control.model.state import VehicleState
from hexrotor_control.nodes.common import node_main
from hexrotor_control.nodes.controller_node import ControllerNode
from hexrotor_control.nodes.convert import WORLD_FRAME, wrench_to_msg

_ZERO = np.zeros(3)


class PositionControllerNode(ControllerNode):
    uses_attitude = False
    uses_position = True

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("position_controller", "force_cmd", {}, **kwargs)
        self.controller = PositionController.from_airframe(self.airframe, position_gains_from_params(
            self.parameters, motor_time_constant=self.airframe.motor_time_constant), self.envelope)
        self.start()

    def configure(self, params: Mapping[str, Any]):
        gains = position_gains_from_params(params, self.controller.gains, self.airframe.motor_time_constant)
        PositionController.check_gains(gains, self.envelope)  # the node always flies an envelope

        def apply() -> None:
            self.controller.gains = gains
            self.controller.envelope = self.envelope  # set just before by the shared node body

        return apply

    def control(self, stamp: int, t: float, state: VehicleState, reference: Reference) -> WrenchStamped:
        command = self.controller.update(t, state, reference.position)
        return wrench_to_msg(stamp, WORLD_FRAME, command.force, _ZERO)

    def on_stale(self) -> None:
        self.controller.reset()  # no integral wind-up across an odometry gap


def main(args: list[str] | None = None) -> int:
    return node_main(PositionControllerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
