"""Attitude specs of a maneuver file -> quaternions (x, y, z, w, body -> world ENU).

"Level" is the airframe's level attitude (reference plane horizontal,
:func:`hexrotor_control.model.geometry.level_attitude`), not the identity quaternion. A spec
without its own yaw takes the maneuver's start yaw.
"""
from __future__ import annotations

import numpy as np
from hexrotor_control.model.airframe import Airframe
from hexrotor_control.model.geometry import level_attitude
from scipy.spatial.transform import Rotation

from hexrotor_bringup.maneuvers.schema import Attitude, FromLevel, Level, QuaternionAttitude, Tilted


def resolve_attitude(spec: Attitude, airframe: Airframe, start_yaw_deg: float = 0.0) -> np.ndarray:
    """The quaternion a spec names for ``airframe``; ``start_yaw_deg`` for specs without a yaw.

    * :class:`Level`: ``level_attitude(yaw)``.
    * :class:`FromLevel`: level(yaw) o Rx(a) Ry(b) Rz(c), rotations about the body x, y, z axes in turn
      (scipy ``from_euler("XYZ", [a, b, c])`` composed on the right).
    * :class:`Tilted`: Rz(yaw) Ry(pitch) Rx(roll) o level(0): the reference plane rolled about the
      heading's x axis, then pitched, as a conventional multirotor's yaw-pitch-roll; its tilt from
      level is arccos(cos roll cos pitch).
    * :class:`QuaternionAttitude`: as given (normalised when the file was read).
    """
    def yaw(value: float | None) -> float:
        return float(np.radians(start_yaw_deg if value is None else value))

    if isinstance(spec, Level):
        return level_attitude(yaw(spec.yaw_deg), airframe)
    if isinstance(spec, FromLevel):
        level = Rotation.from_quat(level_attitude(yaw(spec.yaw_deg), airframe))
        return (level * Rotation.from_euler("XYZ", np.radians(spec.body_xyz_deg))).as_quat()
    if isinstance(spec, Tilted):
        tilt = Rotation.from_euler("ZYX", [yaw(spec.yaw_deg), np.radians(spec.pitch_deg), np.radians(spec.roll_deg)])
        return (tilt * Rotation.from_quat(level_attitude(0.0, airframe))).as_quat()
    if isinstance(spec, QuaternionAttitude):
        return np.array(spec.xyzw, dtype=float)
    raise TypeError(f"not an attitude spec: {spec!r}")
