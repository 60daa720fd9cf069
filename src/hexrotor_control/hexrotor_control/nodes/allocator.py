"""allocator node: force_cmd (world) + torque_cmd (body) -> rotor_cmd + allocation/status.

Thin: parameters, message conversions (``nodes.convert``), calls into
:class:`~hexrotor_control.safety.supervisor.AllocationSupervisor` (pairing, the eq. 43 demand,
the solve, the watchdogs, the failsafe state machine and its fallbacks), publishing and logging.

Pairing: the controllers stamp force_cmd and torque_cmd with the odometry stamp they answer.
When a force and a torque of the same stamp s have arrived (among each stream's last few), s newer
than the last one allocated, the world force is rotated into body axes with the odometry of stamp s, allocated,
and rotor_cmd + allocation/status are published stamped s - the lockstep simulator waits for
exactly that stamp.

Failsafes (docs/architecture.md, "Failsafes"): nothing is published until odometry and both
controllers' outputs are fresh (while waiting, a "still waiting" line every 5 s names what is
not fresh yet); a stale or non-progressing controller output -> ``hold`` with
the allocator's own fallback from odometry, then ``land`` at ``failsafe.land_speed``, then
``landed`` (the airframe's safe_command: motors off); stale odometry -> the last command for
``failsafe.odometry_grace``, then an open-loop ``descent``; a rotor failure (detected on
``rotor_state``, or ``failed_rotors``) -> hold and land on the thrust axis the other rotors
leave. Every transition is logged and shown in allocation/status (``state``, ``failsafe``,
``method``, ``reason``). Bad input is rejected with a rate-limited warning; the last good input is kept.
"""
from __future__ import annotations

from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import JointState

from hexrotor_control.allocation.settings import AllocatorSettings, settings_from_params
from hexrotor_control.control.watchdog import steady_now
from hexrotor_control.model.validators import numbers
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
    odom_from_raw,
    rotor_command_to_msg,
    rotor_state_from_msg,
    stamp_ns,
    wrench_from_raw,
)
from hexrotor_control.safety.config import (
    FailsafeConfig,
    check_fallback_gains,
    default_failsafe_params,
    failsafe_config_from_params,
)
from hexrotor_control.safety.state_machine import FAILSAFE_STATES
from hexrotor_control.safety.supervisor import AllocationSupervisor, Output
from hexrotor_msgs.msg import AllocationStatus, RotorCommand

KEEPING = "keeping the last good one"
EXACT_WARNING = ("allocation.method=exact: the plain eq. 43 inverse with commands CLIPPED to the limits - "
                 "a comparison mode that loses the vehicle when the wrench is infeasible (Sec. VIII.C)")
WAITING_LOG_PERIOD = 5.0  # s between "still waiting" lines (which input is not fresh yet)
FLOOR_PARAMETER = "envelope.fence.min"  # its z is the ground the open-loop descent aims for


class AllocatorNode(Node):
    def __init__(self, **kwargs) -> None:
        kwargs.setdefault("namespace", "/hexrotor")
        super().__init__("allocator", **kwargs)
        self.airframe = declare_airframe(self)
        defaults = {**default_failsafe_params(), **config_defaults("allocator.yaml", "allocator"),
                    **_envelope_defaults()}
        self._params = declare_from_defaults(self, defaults)
        self.settings: AllocatorSettings = settings_from_params(self._params, self.airframe.rotor_count)
        self.failsafe_config: FailsafeConfig = failsafe_config_from_params(self._params)
        check_fallback_gains(self.failsafe_config, self.airframe.motor_time_constant)
        self.supervisor = AllocationSupervisor(self.airframe, self.settings, self.failsafe_config,
                                               floor=_floor(self._params))
        self._mode = COMMAND_MODES[self.airframe.rotor_kind]

        self._rotor_pub = self.create_publisher(RotorCommand, "rotor_cmd", STREAM_QOS)
        self._status_pub = self.create_publisher(AllocationStatus, "allocation/status", STATUS_QOS)
        self.create_subscription(Odometry, "odom", self._on_odom, STREAM_QOS, raw=True)  # read by nodes.cdr
        for topic in ("force_cmd", "torque_cmd"):
            self.create_subscription(WrenchStamped, topic, lambda raw, topic=topic: self._on_wrench(raw, topic),
                                     STREAM_QOS, raw=True)
        self.create_subscription(JointState, "rotor_state", self._on_rotor_state, STREAM_QOS)
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._waiting_logged = steady_now()  # the first "still waiting" line after WAITING_LOG_PERIOD
        self._watchdog = self._make_watchdog()
        self.add_on_set_parameters_callback(self._on_set_parameters)
        if self.settings.method == "exact":
            self.get_logger().warning(EXACT_WARNING)
        failed = self.supervisor.failed_rotors
        self.get_logger().info(
            f"allocating for airframe {self.airframe.name!r} ({self.airframe.rotor_count} rotors, "
            f"{self.airframe.rotor_kind}), method {self.settings.method}, up {self.settings.up_source}; "
            "waiting for fresh odometry, force_cmd and torque_cmd before sending anything"
            + (f"; failed rotors {[i + 1 for i in failed]}" if failed else ""))
        self._flush()

    # ------------------------------------------------------------------ inputs
    def _on_odom(self, raw: bytes) -> None:
        s = self.settings
        parsed = parse_or_reject(self, lambda: odom_from_raw(raw, s.world_frame, s.body_frame), "odom", KEEPING)
        if parsed is not None:
            self._publish(self.supervisor.odometry(steady_now(), *parsed))

    def _on_wrench(self, raw: bytes, topic: str) -> None:
        """force_cmd (world force, frame ``world_frame``) or torque_cmd (body torque, ``body_frame``)."""
        force = topic == "force_cmd"
        frame = self.settings.world_frame if force else self.settings.body_frame
        parsed = parse_or_reject(self, lambda: wrench_from_raw(raw, topic, frame), topic, KEEPING)
        if parsed is not None:
            stamp, force_value, torque_value = parsed
            self._publish(self.supervisor.wrench(steady_now(), topic, stamp, force_value if force else torque_value))

    def _on_rotor_state(self, msg: JointState) -> None:
        parsed = parse_or_reject(self, lambda: (stamp_ns(msg.header.stamp), rotor_state_from_msg(msg, self.airframe)),
                                 "rotor_state", "rotor-failure detection skips it")
        if parsed is not None:
            self._publish(self.supervisor.rotor_state(steady_now(), *parsed))

    def _on_watchdog(self) -> None:
        now = steady_now()
        self._publish(self.supervisor.tick(now))
        if now - self._waiting_logged >= WAITING_LOG_PERIOD:
            waiting = self.supervisor.waiting_for(now)
            if waiting:
                self._waiting_logged = now
                self.get_logger().info(f"still waiting, nothing sent: {waiting}")

    def _make_watchdog(self):
        return self.create_timer(1.0 / self.settings.failsafe_rate, self._on_watchdog, clock=self._steady)

    # ------------------------------------------------------------------ outputs
    def _publish(self, outputs: list[Output]) -> None:
        self._flush()
        for out in outputs:
            stamp = out.stamp_ns if out.stamp_ns is not None else self.get_clock().now().nanoseconds
            command = rotor_command_to_msg(stamp, self.settings.body_frame, self._mode, out.commands)
            status = allocation_status_to_msg(command.header, out.demanded, out.achieved, out.saturated, out.feasible,
                                              out.failsafe, out.method, out.reason, out.solve_time, out.state)
            self._rotor_pub.publish(command)
            self._status_pub.publish(status)

    def _flush(self) -> None:
        """Log the supervisor's transitions (each once) and events."""
        log = self.get_logger()
        for event in self.supervisor.events:
            log.warning(event)
        self.supervisor.events.clear()
        for t in self.supervisor.transitions:
            text = f"failsafe state {t.source} -> {t.target}: {t.reason}"
            if t.target in FAILSAFE_STATES:  # one call site per severity (rclpy requires it)
                log.warning(text)
            else:
                log.info(text)
        self.supervisor.transitions.clear()

    # -------------------------------------------------------------- parameters
    def _on_set_parameters(self, parameters):
        updates = {p.name: p.value for p in parameters}
        fixed = sorted(name for name in updates if name.startswith("airframe.") or name.startswith("envelope."))
        if fixed:
            return set_parameters_result(False, f"{', '.join(fixed)}: read at start; restart the allocator to change it")
        merged = dict(self._params)
        merged.update((name, value) for name, value in updates.items() if name in self._params)
        try:
            settings = settings_from_params(merged, self.airframe.rotor_count)
            config = failsafe_config_from_params(merged)
            check_fallback_gains(config, self.airframe.motor_time_constant)
        except ValueError as exc:
            return set_parameters_result(False, str(exc))
        if set(self.supervisor.told_failed) - set(settings.failed_rotors):
            return set_parameters_result(False, "failed_rotors: a failed rotor stays failed until the allocator "
                                                "restarts (failsafes are latched)")
        previous, self._params = self.settings, merged
        self.settings, self.failsafe_config = settings, config
        self.supervisor.reconfigure(settings, config)
        if settings.failsafe_rate != previous.failsafe_rate:
            self.destroy_timer(self._watchdog)
            self._watchdog = self._make_watchdog()
        if settings.method == "exact" and previous.method != "exact":
            self.get_logger().warning(EXACT_WARNING)
        if settings != previous:
            self.get_logger().info(f"allocator settings: {settings}")
        self._flush()
        return set_parameters_result(True)


def _envelope_defaults() -> dict:
    try:
        defaults = config_defaults("envelope.yaml", "allocator")
    except ValueError:  # no envelope file: the ground is at z = 0
        defaults = {}
    return {FLOOR_PARAMETER: defaults.get(FLOOR_PARAMETER, [-1e3, -1e3, 0.0])}


def _floor(params: dict) -> float:
    return float(numbers(FLOOR_PARAMETER, params[FLOOR_PARAMETER], 3)[2])


def main(args: list[str] | None = None) -> int:
    return node_main(AllocatorNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
