"""simulator node: rotor_cmd in, odometry out, the dynamics core (``hexrotor_sim.dynamics``) between.

Thin: parameters, message conversions, calls into :class:`~hexrotor_sim.dynamics.Simulator`,
publishing. The physics (paper eq. 48-52, 71, motor lag, ground, disturbances) is the core's.

Node ``simulator``, default namespace ``/hexrotor`` (``-r __ns:=/hex1`` moves it); every topic
name is relative.

Subscribes
    ``rotor_cmd`` (hexrotor_msgs/RotorCommand, STREAM_QOS): one command per rotor. Rejected with a
    throttled warning, keeping the last good command, when ``values`` has the wrong length, when
    ``mode`` does not match the airframe (fixed_pitch <-> MODE_ROTOR_SPEED, variable_pitch <->
    MODE_COLLECTIVE_PITCH) or when a value is NaN/Inf. Until the first good command the rotors
    are held at their initial state: the airframe's ``safe_command``, or the level-hover
    commands with ``start_hovering``.

Publishes (all stamped with the sim time t_k = k * control period, in whole nanoseconds)
    ``odom`` (nav_msgs/Odometry, RECORDED_STREAM_QOS: reliable, keep-last 1000): the core's ``measure()`` (configured odometry
    noise) of the state, frame ``odom`` (ENU), child ``base_link`` (REP-105 twist).
    ``rotor_state`` (sensor_msgs/JointState): ``rotor_1`` .. ``rotor_m``; fixed pitch:
    ``velocity`` = actual rotor speed (rad/s, after the motor lag); variable pitch: ``position``
    = actual collective pitch (rad), ``velocity`` = the airframe's ``fixed_speed`` (rad/s).
    ``applied_wrench`` (geometry_msgs/WrenchStamped, frame ``base_link``): the core's
    ``applied_wrench`` (rotors + drag + external, no gravity).
    ``/clock`` (rosgraph_msgs/Clock) when ``publish_clock``: the simulator is then the clock
    source for nodes with ``use_sim_time``.
    ``simulator/status`` (diagnostic_msgs/DiagnosticStatus, STATUS_QOS), 1 Hz wall and on every
    lockstep or rotor_cmd-loss event: mode, sim_time, steps, lockstep_timeouts, rejected_commands,
    waiting, rotor_cmd_loss (action: state).

Parameters
    ``airframe.*`` (``declare_airframe``), ``simulation.*`` (``hexrotor_sim.sim_config``) and the
    run keys ``mode``, ``control_rate``, ``publish_clock``, ``lockstep_timeout``,
    ``start_hovering``, ``duration``, ``start_subscribers``, all with defaults from ``config/simulation.yaml`` (section
    ``simulator``; units there and in ``sim_config``). Bad values: ``ValueError`` -> one line, exit 2.

realtime
    A wall (steady-clock) timer at ``control_rate`` advances the physics one control period with
    the latest command, then publishes (wall clock even with ``use_sim_time``: this node is the
    clock source). No valid rotor_cmd for ``rotor_cmd_loss.timeout`` -> the vehicle's signal-loss
    failsafe, ``rotor_cmd_loss.action`` (:mod:`hexrotor_sim.command_loss`: land, stop or hold),
    logged and reported in ``simulator/status``.

lockstep
    One control period per ``rotor_cmd`` stamped with the current sample's stamp; the protocol
    (first answer, republishing, timeouts) is in docs/architecture.md, "Lockstep".

``duration`` > 0: when the sim time reaches it the node stops advancing, waits until every reader
of ``odom`` and ``rotor_state`` has acknowledged the last samples (at most 30 s), logs and shuts
its context down, so the process exits 0. Live parameter changes are validated, then refused: every
parameter is read at start.
"""
from __future__ import annotations

import time

from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
from hexrotor_control.nodes.common import (
    RECORDED_STREAM_QOS,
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
    BODY_FRAME,
    clock_to_msg,
    diagnostic_status_to_msg,
    odom_to_msg,
    rotor_command_from_msg,
    rotor_state_to_msg,
    wrench_to_msg,
)
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import QoSProfile, QoSReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState

from hexrotor_msgs.msg import RotorCommand
from hexrotor_sim.command_loss import CommandLossFailsafe, command_loss_config_from_params, default_command_loss_params
from hexrotor_sim.dynamics import Simulator
from hexrotor_sim.sim_config import (
    RunConfig,
    default_run_params,
    default_simulation_params,
    hover_start_state,
    run_config_from_params,
    simulation_config_from_params,
)

NODE_NAME = "simulator"
DEFAULT_NAMESPACE = "/hexrotor"
LOCKSTEP = "lockstep"
REALTIME = "realtime"
STATUS_PERIOD = 1.0  # s wall
FINISH_DELIVERY_TIMEOUT = 30.0  # s wall: at the end, wait this long for readers to have every sample
CLOCK_QOS = QoSProfile(depth=1, reliability=QoSReliabilityPolicy.RELIABLE)
LOG_THROTTLE = 1.0  # s


def simulator_defaults() -> dict[str, object]:
    """Every parameter the node declares besides ``airframe.*``: code defaults, then the config file."""
    defaults: dict[str, object] = {**default_simulation_params(), **default_run_params(),
                                   **default_command_loss_params()}
    defaults.update(config_defaults("simulation.yaml", NODE_NAME))
    return defaults


class SimulatorNode(Node):
    """The simulated vehicle on ROS: see the module docstring for topics, parameters and lockstep."""

    def __init__(self, **kwargs) -> None:
        kwargs.setdefault("namespace", DEFAULT_NAMESPACE)
        super().__init__(NODE_NAME, **kwargs)
        self.airframe = declare_airframe(self)
        params = declare_from_defaults(self, simulator_defaults())
        self._params = params
        self.run: RunConfig = run_config_from_params(params)
        config = simulation_config_from_params(params)
        start = hover_start_state(self.airframe, config) if self.run.start_hovering else None
        self.simulator = Simulator(self.airframe, config, start)
        self._command = self.simulator.rotor_speeds  # held until the first good rotor_cmd
        self.command_loss = CommandLossFailsafe(self.airframe, command_loss_config_from_params(params))
        self._period_ns = self.run.control_period_ns
        self._step = 0
        self._answered = False  # lockstep: the first answering rotor_cmd has arrived
        self._finished = False
        self._lockstep_timeouts = 0
        self._rejected_commands = 0
        self._published_at = 0.0  # monotonic s of the last publication of the current sample
        self._outputs: tuple = ()

        self._odom_pub = self.create_publisher(Odometry, "odom", RECORDED_STREAM_QOS)
        self._rotor_state_pub = self.create_publisher(JointState, "rotor_state", RECORDED_STREAM_QOS)
        self._wrench_pub = self.create_publisher(WrenchStamped, "applied_wrench", STREAM_QOS)
        self._status_pub = self.create_publisher(DiagnosticStatus, "simulator/status", STATUS_QOS)
        self._clock_pub = self.create_publisher(ClockMsg, "/clock", CLOCK_QOS) if self.run.publish_clock else None
        self._rotor_cmd_sub = self.create_subscription(RotorCommand, "rotor_cmd", self._on_rotor_cmd, STREAM_QOS)

        wall = Clock(clock_type=ClockType.STEADY_TIME)
        if self.run.mode == REALTIME:
            self.create_timer(self._period_ns * 1e-9, self._on_realtime_tick, clock=wall)
        else:
            self.create_timer(self._watchdog_period(), self._on_lockstep_watchdog, clock=wall)
        self.create_timer(STATUS_PERIOD, self.publish_status, clock=wall)

        self.add_on_set_parameters_callback(self._on_set_parameters)
        # Lockstep starts only when the loop is matched both ways: odom readers and a rotor_cmd writer.
        self._started = self.run.start_subscribers == 0 and self.run.mode != LOCKSTEP
        if self._started:
            self._start()
        else:
            self._start_timer = self.create_timer(0.01, self._on_start_check, clock=wall)
        self.get_logger().info(
            f"simulating airframe {self.airframe.name!r} ({self.airframe.rotor_count} {self.airframe.rotor_kind} "
            f"rotors), {self.run.mode} at {1e9 / self._period_ns:g} Hz, dt {config.dt:g} s"
            + (", starting at hover" if self.run.start_hovering else "")
            + (f", for {self.run.duration:g} s" if self.run.duration_ns else ""))

    # ------------------------------------------------------------------ parameters
    def _on_set_parameters(self, parameters: list) -> SetParametersResult:
        """Every parameter of the simulator is read at start: a live change is validated (a bad value
        is refused with the reason, as by the other nodes) and then refused as a live change."""
        ours = [p for p in parameters if p.name in self._params or p.name.startswith("airframe.")]
        if not ours:
            return set_parameters_result(True)  # e.g. use_sim_time: rclpy's own
        merged = dict(self._params)
        merged.update((p.name, p.value) for p in ours)
        try:
            run_config_from_params(merged)
            simulation_config_from_params(merged)
            command_loss_config_from_params(merged)
        except ValueError as exc:
            return set_parameters_result(False, str(exc))
        names = ", ".join(sorted(p.name for p in ours))
        return set_parameters_result(False, f"{names}: the simulator reads its parameters at start; "
                                            "restart it to change them")

    # ------------------------------------------------------------------ state
    @property
    def sim_time_ns(self) -> int:
        """Stamp of the current sample, t_k = k * control period."""
        return self._step * self._period_ns

    @property
    def steps(self) -> int:
        return self._step

    @property
    def lockstep_timeouts(self) -> int:
        return self._lockstep_timeouts

    @property
    def rejected_commands(self) -> int:
        return self._rejected_commands

    @property
    def started(self) -> bool:
        """The first sample has been published (lockstep: the loop was matched both ways)."""
        return self._started

    @property
    def finished(self) -> bool:
        """``duration`` reached: no more advancing."""
        return self._finished

    @property
    def waiting(self) -> bool:
        """Lockstep, before the first answering command."""
        return self.run.mode == LOCKSTEP and not self._answered

    def _start(self) -> None:
        """Publish the first sample: from here on the clock runs (real time) or steps (lockstep)."""
        self._started = True
        self._prepare_outputs()
        self._publish_outputs()

    def _on_start_check(self) -> None:
        if self._started:  # a tick already queued when the timer was destroyed (a loaded machine)
            return
        readers = self._odom_pub.get_subscription_count()
        writers = self._rotor_cmd_sub.get_publisher_count()
        if readers >= self.run.start_subscribers and (self.run.mode != LOCKSTEP or writers >= 1):
            self.destroy_timer(self._start_timer)
            self.get_logger().info(f"{readers} odom subscribers, {writers} rotor_cmd publishers: starting")
            self._start()

    # ------------------------------------------------------------------ inputs
    def _on_rotor_cmd(self, msg: RotorCommand) -> None:
        parsed = parse_or_reject(self, lambda: rotor_command_from_msg(msg, self.airframe), "rotor_cmd",
                                 "keeping the last command")
        if parsed is None:
            self._rejected_commands += 1
            return
        stamp, command = parsed
        self._command = command
        self.command_loss.received(time.monotonic())
        if self.run.mode == LOCKSTEP and self._started and stamp == self.sim_time_ns and not self._finished:
            first_answer = not self._answered
            self._answered = True
            self._advance()
            if first_answer:
                self.get_logger().info("control chain answered: lockstep running")
                self.publish_status()

    def _on_realtime_tick(self) -> None:
        if self._started and not self._finished:
            self._advance(self._realtime_command())

    def _realtime_command(self):
        """The received command, or the signal-loss failsafe's (``rotor_cmd_loss``, realtime only)."""
        loss = self.command_loss
        command = loss.commands(time.monotonic(), self.sim_time_ns * 1e-9, self.simulator.state.vehicle_state(),
                                self._command)
        for t in loss.transitions:
            self.get_logger().warning(f"rotor_cmd loss ({loss.config.action}): {t.source} -> {t.target}: {t.reason}")
        if loss.transitions:
            loss.transitions.clear()
            self.publish_status()
        return command

    def _on_lockstep_watchdog(self) -> None:
        if not self._started or self._finished or time.monotonic() - self._published_at < self.run.lockstep_timeout:
            return
        if not self._answered:
            self.get_logger().info(
                f"waiting for the control chain: no rotor_cmd stamped {self.sim_time_ns * 1e-9:.3f} s yet, "
                "republishing odom", throttle_duration_sec=LOG_THROTTLE)
            self._publish_outputs()
            return
        self._lockstep_timeouts += 1
        if self.run.lockstep_advance_on_timeout:
            outcome = "advanced with the last command (lockstep_advance_on_timeout)"
        else:
            outcome = "republished it and waiting on"
        self.get_logger().warning(
            f"lockstep timeout: no rotor_cmd answered odom at {self.sim_time_ns * 1e-9:.3f} s within "
            f"{self.run.lockstep_timeout:g} s; {outcome} ({self._lockstep_timeouts} timeouts)",
            throttle_duration_sec=LOG_THROTTLE)
        if self.run.lockstep_advance_on_timeout:
            self._advance()
        else:
            self._publish_outputs()  # the same sample again: receivers treat a repeated stamp as one
        self.publish_status()

    def _watchdog_period(self) -> float:
        """Deadline check period: a tenth of the timeout, within 1 ms .. 50 ms."""
        return min(max(self.run.lockstep_timeout / 10.0, 0.001), 0.05)

    # ------------------------------------------------------------------ stepping
    def _advance(self, command=None) -> None:
        """One control period with ``command`` (default: the latest received), then publish sample k+1."""
        self.simulator.advance(self._command if command is None else command, self._period_ns * 1e-9)
        self._step += 1
        self._prepare_outputs()
        self._publish_outputs()
        if self.run.duration_ns and self.sim_time_ns >= self.run.duration_ns:
            self._finish()

    def _finish(self) -> None:
        self._finished = True
        self.publish_status()
        # The recorded streams are reliable: before the process (and its writers) go, every matched
        # reader must have the last samples, or a slow recorder loses the end of the run.
        for publisher in (self._odom_pub, self._rotor_state_pub):
            if not publisher.wait_for_all_acked(Duration(seconds=FINISH_DELIVERY_TIMEOUT)):
                self.get_logger().warning(f"{publisher.topic_name}: not every reader acknowledged the last samples "
                                          f"within {FINISH_DELIVERY_TIMEOUT:g} s")
        self.get_logger().info(f"simulated {self.sim_time_ns * 1e-9:g} s (duration reached): exiting")
        self.context.try_shutdown()

    # ------------------------------------------------------------------ outputs
    def _prepare_outputs(self) -> None:
        """Messages of the current sample, built (and the odometry noise drawn) once per step."""
        stamp = self.sim_time_ns
        odom = odom_to_msg(stamp, self.simulator.measure().vehicle_state())
        wrench = self.simulator.applied_wrench
        applied = wrench_to_msg(stamp, BODY_FRAME, wrench[:3], wrench[3:])
        clock = clock_to_msg(stamp) if self._clock_pub is not None else None
        self._outputs = (clock, rotor_state_to_msg(stamp, self.airframe, self.simulator.rotor_speeds), applied, odom)

    def _publish_outputs(self) -> None:
        """Clock first (sim-time nodes see the new time), then rotor_state (the allocator's rotor monitor
        has it before the sample it answers), odometry (it triggers the chain), and the applied wrench,
        which no node of the chain reads, after it."""
        clock, rotor_state, applied, odom = self._outputs
        if clock is not None:
            self._clock_pub.publish(clock)
        self._rotor_state_pub.publish(rotor_state)
        self._published_at = time.monotonic()
        self._odom_pub.publish(odom)
        self._wrench_pub.publish(applied)

    def publish_status(self) -> None:
        if self._finished:
            message = "finished (duration reached)"
        elif self.waiting:
            message = "waiting for the control chain"
        else:
            message = f"{self.run.mode}: running"
        if self._lockstep_timeouts:
            message += f"; {self._lockstep_timeouts} lockstep timeouts"
        if self.command_loss.state not in ("waiting", "nominal"):
            message += f"; rotor_cmd lost: {self.command_loss.state} ({self.command_loss.config.action})"
        values = {
            "mode": self.run.mode,
            "sim_time": f"{self.sim_time_ns * 1e-9:.9f}",
            "steps": str(self._step),
            "lockstep_timeouts": str(self._lockstep_timeouts),
            "rejected_commands": str(self._rejected_commands),
            "waiting": str(self.waiting).lower(),
            "control_rate": f"{1e9 / self._period_ns:g}",
            "rotor_cmd_loss": f"{self.command_loss.config.action}: {self.command_loss.state}",
        }
        status = diagnostic_status_to_msg(self.get_fully_qualified_name(), self.airframe.name,
                                          bool(self._lockstep_timeouts), message, values)
        self._status_pub.publish(status)


def main(args: list[str] | None = None) -> int:
    return node_main(SimulatorNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
