"""What one recorded session holds, as plain arrays (no ROS types): the output of :mod:`bag_reader`.

Times: ``stamp_ns`` are header stamps (the simulation's clock, or the vehicle's), ``log_ns`` the
recorder's receive times. Every series is in the order the recorder received it.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

# Vehicle topics the report reads, relative to the vehicle namespace.
ODOM = "odom"
SETPOINT_POSE = "setpoint/pose"
SETPOINT_TRAJECTORY = "setpoint/trajectory"
ROTOR_CMD = "rotor_cmd"
ROTOR_STATE = "rotor_state"
ALLOCATION_STATUS = "allocation/status"
FORCE_CMD = "force_cmd"
TORQUE_CMD = "torque_cmd"
VEHICLE_TOPICS = (ODOM, SETPOINT_POSE, SETPOINT_TRAJECTORY, ROTOR_CMD, ROTOR_STATE, ALLOCATION_STATUS,
                  FORCE_CMD, TORQUE_CMD)


@dataclass(frozen=True)
class TopicInfo:
    """One recorded topic: its full name, message type (``pkg/msg/Name``) and receive times."""

    name: str
    msgtype: str
    log_ns: np.ndarray  # (n,) int64


@dataclass(frozen=True)
class OdometrySeries:
    """nav_msgs/Odometry: pose in the world frame (ENU), twist in the body frame (REP-105)."""

    stamp_ns: np.ndarray  # (n,) int64
    log_ns: np.ndarray  # (n,) int64
    position: np.ndarray  # (n, 3) m
    attitude: np.ndarray  # (n, 4) x, y, z, w, body -> world, unit
    velocity_body: np.ndarray  # (n, 3) m/s, body axes
    angular_velocity: np.ndarray  # (n, 3) rad/s, body axes


@dataclass(frozen=True)
class PoseSetpointMsg:
    """One accepted setpoint/pose; ``attitude`` None = the all-zero quaternion, "level, current yaw"."""

    log_ns: int
    stamp_ns: int
    position: np.ndarray  # (3,) m
    attitude: np.ndarray | None  # (4,) x, y, z, w, normalised


@dataclass(frozen=True)
class TrajectoryPointData:
    """One MultiDOFJointTrajectory point (first joint); the fields SetpointTracker.set_trajectory reads."""

    time_from_start_ns: int
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    attitude: np.ndarray | None  # None: all-zero rotation, "level, current yaw"
    body_rate: np.ndarray
    body_acceleration: np.ndarray


@dataclass(frozen=True)
class TrajectoryMsg:
    log_ns: int
    stamp_ns: int  # header stamp; 0 = from the time of receipt
    points: tuple[TrajectoryPointData, ...]


@dataclass(frozen=True)
class RotorCommandSeries:
    """hexrotor_msgs/RotorCommand: values rad/s (mode 0) or collective pitch rad (mode 1)."""

    stamp_ns: np.ndarray  # (n,) the odometry stamp each command answers
    log_ns: np.ndarray
    mode: np.ndarray  # (n,) uint8
    values: np.ndarray  # (n, m)


@dataclass(frozen=True)
class RotorStateSeries:
    """sensor_msgs/JointState rotor_state: both fields kept; which holds the rotor state depends on
    the airframe (fixed pitch: ``velocity``, rad/s; variable pitch: ``position``, rad)."""

    stamp_ns: np.ndarray
    log_ns: np.ndarray
    position: np.ndarray  # (n, m), NaN where absent
    velocity: np.ndarray  # (n, m), NaN where absent


@dataclass(frozen=True)
class StatusSeries:
    """hexrotor_msgs/AllocationStatus: body wrenches [fx, fy, fz, tx, ty, tz] (N, N m) and outcome."""

    stamp_ns: np.ndarray
    log_ns: np.ndarray
    demanded: np.ndarray  # (n, 6)
    achieved: np.ndarray  # (n, 6)
    saturated: np.ndarray  # (n, m) bool
    feasible: np.ndarray  # (n,) bool
    failsafe: np.ndarray  # (n,) bool
    state: tuple[str, ...]
    method: tuple[str, ...]
    reason: tuple[str, ...]


@dataclass(frozen=True)
class WrenchSeries:
    """geometry_msgs/WrenchStamped: force_cmd (world frame) or torque_cmd (body frame)."""

    stamp_ns: np.ndarray
    log_ns: np.ndarray
    force: np.ndarray  # (n, 3) N
    torque: np.ndarray  # (n, 3) N m


@dataclass
class SessionData:
    """Everything the report uses from one bag. A vehicle series is None when its topic is missing."""

    bag_path: str
    storage: str  # "rosbag2 directory" or "mcap file"
    namespace: str  # e.g. "/hexrotor" ("" for topics at the root)
    topics: dict[str, TopicInfo]  # every topic of the bag, by full name
    odometry: OdometrySeries
    pose_setpoints: list[PoseSetpointMsg] = field(default_factory=list)
    trajectories: list[TrajectoryMsg] = field(default_factory=list)
    rotor_cmd: RotorCommandSeries | None = None
    rotor_state: RotorStateSeries | None = None
    status: StatusSeries | None = None
    force_cmd: WrenchSeries | None = None
    torque_cmd: WrenchSeries | None = None
    attachments: dict[str, bytes] = field(default_factory=dict)  # MCAP attachments by name
    custom_data: dict[str, str] = field(default_factory=dict)  # rosbag2 custom_data
    mcap_metadata: dict[str, dict[str, str]] = field(default_factory=dict)  # MCAP metadata records by name
    notes: list[str] = field(default_factory=list)  # messages skipped while reading, and why

    def topic(self, relative: str) -> str:
        """The full name of a vehicle topic (``odom`` -> ``/hexrotor/odom``)."""
        return f"{self.namespace}/{relative}"

    def missing_topics(self) -> list[str]:
        """Vehicle topics (relative names) with no message in the bag."""
        return [name for name in VEHICLE_TOPICS if self.topic(name) not in self.topics
                or self.topics[self.topic(name)].log_ns.size == 0]
