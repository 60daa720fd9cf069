"""allocator node: force_cmd (world) + torque_cmd (body) -> rotor_cmd + allocation/status.

Thin: parameters, message conversions (``nodes.convert``), calls into the core (``allocation``
for pairing, the eq. 43 demand, the solve and the status text; ``control.watchdog`` for the
arrival watchdog), publishing.

Pairing: the controllers stamp force_cmd and torque_cmd with the odometry stamp they answer.
When the latest force and the latest torque carry the same stamp s, newer than the last one
allocated, the world force is rotated into body axes with the odometry of stamp s (the latest
odometry if s is no longer held), allocated, and rotor_cmd + allocation/status are published
stamped s - the lockstep simulator waits for exactly that stamp.

Failsafe: odometry, force_cmd or torque_cmd older than its timeout on the steady clock of
arrival (or never received) -> the airframe's safe_command at ``failsafe_rate``, stamped with
the node clock, status failsafe=true / method "failsafe" / the reason. Transitions are logged
once each way. Bad input is rejected with a rate-limited warning; the last good input is kept.
"""
from __future__ import annotations

import numpy as np
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from hexrotor_control.allocation.allocator import AllocationResult, Allocator
from hexrotor_control.allocation.demand import body_wrench_demand, up_direction
from hexrotor_control.allocation.model import at_limits
from hexrotor_control.allocation.pairing import PairedDemand, WrenchPairing
from hexrotor_control.allocation.settings import AllocatorSettings, settings_from_params
from hexrotor_control.allocation.status import infeasibility_reason
from hexrotor_control.control.watchdog import ArrivalWatchdog, steady_now
from hexrotor_control.nodes.common import (
    STATUS_QOS,
    STREAM_QOS,
    config_defaults,
    declare_airframe,
    declare_from_defaults,
    node_main,
    parse_or_reject,
    set_parameters_result,
)
from hexrotor_control.nodes.convert import (
    COMMAND_MODES,
    allocation_status_to_msg,
    odom_from_msg,
    rotor_command_to_msg,
    wrench_from_msg,
)
from hexrotor_msgs.msg import AllocationStatus, RotorCommand

KEEPING = "keeping the last good one"
EXACT_WARNING = ("allocation.method=exact: the plain eq. 43 inverse with commands CLIPPED to the limits - "
                 "a comparison mode that loses the vehicle when the wrench is infeasible (Sec. VIII.C)")


class AllocatorNode(Node):
    def __init__(self, **kwargs) -> None:
        kwargs.setdefault("namespace", "/hexrotor")
        super().__init__("allocator", **kwargs)
        self.airframe = declare_airframe(self)
        self._params = declare_from_defaults(self, config_defaults("allocator.yaml", "allocator"))
        self.settings: AllocatorSettings = settings_from_params(self._params, self.airframe.rotor_count)
        self._allocator = Allocator(self.airframe)
        self._mode = COMMAND_MODES[self.airframe.rotor_kind]
        self._safe = self.airframe.safe_command.astype(float)
        self.pairing = WrenchPairing()
        self.arrivals = ArrivalWatchdog(self._timeouts(self.settings))
        self._failsafe_reason = ""  # why the output is the safe command ("" = it is not)
        self._in_failsafe = False

        self._rotor_pub = self.create_publisher(RotorCommand, "rotor_cmd", STREAM_QOS)
        self._status_pub = self.create_publisher(AllocationStatus, "allocation/status", STATUS_QOS)
        self.create_subscription(Odometry, "odom", self._on_odom, STREAM_QOS)
        for topic in ("force_cmd", "torque_cmd"):
            self.create_subscription(WrenchStamped, topic, lambda msg, topic=topic: self._on_wrench(msg, topic),
                                     STREAM_QOS)
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._watchdog = self._make_watchdog()
        self.add_on_set_parameters_callback(self._on_set_parameters)
        if self.settings.method == "exact":
            self.get_logger().warning(EXACT_WARNING)
        self.get_logger().info(
            f"allocating for airframe {self.airframe.name!r} ({self.airframe.rotor_count} rotors, "
            f"{self.airframe.rotor_kind}), method {self.settings.method}, up {self.settings.up_source}"
            + (f", failed rotors {[i + 1 for i in self.settings.failed_rotors]}" if self.settings.failed_rotors else ""))

    # ------------------------------------------------------------------ inputs
    def _on_odom(self, msg: Odometry) -> None:
        s = self.settings
        parsed = parse_or_reject(self, lambda: odom_from_msg(msg, s.world_frame, s.body_frame), "odom", KEEPING)
        if parsed is None:
            return
        stamp, state = parsed
        self.arrivals.feed("odometry", steady_now())
        if self.pairing.add_odometry(stamp, state.attitude):
            self.get_logger().info("odometry stamp went back in time: pairing restarted", throttle_duration_sec=1.0)
        self._try_allocate()

    def _on_wrench(self, msg: WrenchStamped, topic: str) -> None:
        """force_cmd (world force, frame ``world_frame``) or torque_cmd (body torque, ``body_frame``)."""
        force = topic == "force_cmd"
        frame = self.settings.world_frame if force else self.settings.body_frame
        parsed = parse_or_reject(self, lambda: wrench_from_msg(msg, topic, frame), topic, KEEPING)
        if parsed is None:
            return
        stamp, force_value, torque_value = parsed
        self.arrivals.feed(topic, steady_now())
        if force:
            self.pairing.add_force(stamp, force_value)
        else:
            self.pairing.add_torque(stamp, torque_value)
        self._try_allocate()

    # ---------------------------------------------------------------- watchdog
    @staticmethod
    def _timeouts(settings: AllocatorSettings) -> dict[str, float]:
        return {"odometry": settings.odom_timeout, "force_cmd": settings.wrench_timeout,
                "torque_cmd": settings.wrench_timeout}

    def _stale_reason(self) -> str:
        return self.arrivals.stale_reason(steady_now())

    def _update_failsafe(self, reason: str) -> bool:
        """Track failsafe transitions (logged once each way); True while in failsafe."""
        if reason and not self._in_failsafe:
            self._in_failsafe = True
            self.pairing.restart()
            self.get_logger().warning(f"failsafe: commanding the safe output ({reason})")
        elif not reason and self._in_failsafe:
            self._in_failsafe = False
            self.get_logger().info("failsafe cleared: inputs fresh, allocating again")
        self._failsafe_reason = reason
        return self._in_failsafe

    def _on_watchdog(self) -> None:
        if self._update_failsafe(self._stale_reason()):
            self._publish_safe(self._failsafe_reason)

    def _make_watchdog(self):
        return self.create_timer(1.0 / self.settings.failsafe_rate, self._on_watchdog, clock=self._steady)

    # -------------------------------------------------------------- allocation
    def _try_allocate(self) -> None:
        if self._update_failsafe(self._stale_reason()):
            return
        demand = self.pairing.take()
        if demand is None:
            return
        s = self.settings
        up = up_direction(s.up_source, demand.attitude)
        wrench = body_wrench_demand(demand.attitude, demand.world_force, demand.torque)  # eq. 43: R^T f0
        try:
            result = self._allocator.allocate(wrench, up=up, failed=s.failed_rotors, method=s.method)
        except ValueError as exc:  # not expected after validation; never crash the loop
            self.get_logger().error(f"allocation failed: {exc}", throttle_duration_sec=1.0)
            self._publish_safe(f"allocation failed: {exc}", demand.stamp_ns, wrench)
            return
        self._publish(demand, result, infeasibility_reason(result, up))

    def _publish(self, demand: PairedDemand, result: AllocationResult, reason: str) -> None:
        command = rotor_command_to_msg(demand.stamp_ns, self.settings.body_frame, self._mode, result.commands)
        status = allocation_status_to_msg(command.header, result.demanded_wrench, result.achieved_wrench,
                                          result.saturated | result.failed, result.feasible, False, result.method,
                                          reason, result.solve_time_s)
        self._rotor_pub.publish(command)
        self._status_pub.publish(status)

    def _publish_safe(self, reason: str, stamp_ns: int | None = None, demanded: np.ndarray | None = None) -> None:
        if stamp_ns is None:
            stamp_ns = self.get_clock().now().nanoseconds
        command = rotor_command_to_msg(stamp_ns, self.settings.body_frame, self._mode, self._safe)
        failed = np.zeros(self.airframe.rotor_count, dtype=bool)
        failed[list(self.settings.failed_rotors)] = True
        status = allocation_status_to_msg(command.header, np.zeros(6) if demanded is None else demanded,
                                          self._allocator.model.wrench(self._safe),
                                          at_limits(self.airframe, self._safe) | failed,
                                          False, True, "failsafe", reason, 0.0)
        self._rotor_pub.publish(command)
        self._status_pub.publish(status)

    # -------------------------------------------------------------- parameters
    def _on_set_parameters(self, parameters):
        updates = {p.name: p.value for p in parameters}
        fixed = sorted(name for name in updates if name.startswith("airframe."))
        if fixed:
            return set_parameters_result(False, f"{', '.join(fixed)}: the airframe is read at start; "
                                                "restart the allocator to change it")
        merged = dict(self._params)
        merged.update((name, value) for name, value in updates.items() if name in self._params)
        try:
            settings = settings_from_params(merged, self.airframe.rotor_count)
        except ValueError as exc:
            return set_parameters_result(False, str(exc))
        previous, self._params, self.settings = self.settings, merged, settings
        self.arrivals.timeouts = self._timeouts(settings)
        if settings.failsafe_rate != previous.failsafe_rate:
            self.destroy_timer(self._watchdog)
            self._watchdog = self._make_watchdog()
        if settings.method == "exact" and previous.method != "exact":
            self.get_logger().warning(EXACT_WARNING)
        if settings != previous:
            self.get_logger().info(f"allocator settings: {settings}")
        return set_parameters_result(True)


def main(args: list[str] | None = None) -> int:
    return node_main(AllocatorNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
