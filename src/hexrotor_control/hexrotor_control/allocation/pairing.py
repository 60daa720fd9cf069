"""The allocator node's logic without rclpy: settings, stamp pairing, watchdog, status text.

The node (``allocator_node.py``) only converts messages and calls these:

- :func:`settings_from_params` validates the node's parameters (start-up and live changes)
  and names the bad one.
- :class:`WrenchPairing` pairs the world force command and the body torque command by their
  stamp (the controllers stamp both with the odometry sample they answer), rotates the force
  into body axes with the attitude of that odometry sample (eq. 43: R^T f0) and tracks the
  steady-clock arrival of every input for the watchdog.
- :func:`up_direction` gives the weight-holding direction for the prioritized allocator.
- :func:`infeasibility_reason` says which priority level was traded when the wrench is not met.

Units: N, N m, s (steady-clock arrival times), ns (message stamps). Quaternions x, y, z, w,
body -> world (ENU).
"""
from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from hexrotor_control.model.frames import world_to_body

ODOMETRY_HISTORY = 64  # odometry attitudes kept by stamp for pairing (160 ms at 400 Hz)


# --------------------------------------------------------------------------- pairing


@dataclass(frozen=True)
class PairedDemand:
    """One allocation request: force and torque commands answering odometry stamp ``stamp_ns``."""

    stamp_ns: int
    world_force: np.ndarray  # (3,) N, world (ENU)
    body_force: np.ndarray  # (3,) N, body axes: R(q)^T world_force (eq. 43)
    torque: np.ndarray  # (3,) N m, body axes
    attitude: np.ndarray  # (4,) x, y, z, w used for the rotation
    attitude_stamp_ns: int  # stamp of that odometry (== stamp_ns unless it was not held)

    @property
    def wrench(self) -> np.ndarray:
        """Body wrench [fx, fy, fz, tx, ty, tz] for :meth:`Allocator.allocate`."""
        return np.concatenate([self.body_force, self.torque])

    @property
    def matched_odometry(self) -> bool:
        return self.attitude_stamp_ns == self.stamp_ns


@dataclass(frozen=True)
class _Sample:
    stamp_ns: int
    value: np.ndarray
    arrival: float  # steady clock, s


class WrenchPairing:
    """Latest force/torque commands, recent odometry attitudes by stamp, arrival times.

    A demand is ready when the latest force and the latest torque carry the same stamp s, s is
    newer than the last demand taken, and the odometry of stamp s has arrived: the force is
    rotated with that sample's attitude (the controllers' commands can overtake the odometry
    on its way to the allocator; waiting for it keeps lockstep runs bit-for-bit repeatable). If
    a newer odometry arrived instead (sample s lost), the latest odometry is used.
    """

    def __init__(self, history: int = ODOMETRY_HISTORY) -> None:
        if history < 1:
            raise ValueError("history: must keep at least one odometry sample")
        self._history = history
        self._attitudes: OrderedDict[int, np.ndarray] = OrderedDict()
        self._odometry: _Sample | None = None  # latest by arrival
        self._force: _Sample | None = None
        self._torque: _Sample | None = None
        self._last_taken: int | None = None

    # inputs (already validated: finite, unit quaternion)
    def add_odometry(self, stamp_ns: int, attitude: np.ndarray, arrival: float) -> bool:
        """Hold the attitude of this stamp. Returns True when the stamp went back in time (a
        restarted simulation or clock): the history and the last taken stamp are then reset."""
        went_back = self._odometry is not None and stamp_ns < self._odometry.stamp_ns
        if went_back:
            self._attitudes.clear()
            self._last_taken = None
        attitude = np.array(attitude, dtype=float)
        self._attitudes.pop(stamp_ns, None)
        self._attitudes[stamp_ns] = attitude
        while len(self._attitudes) > self._history:
            self._attitudes.popitem(last=False)
        self._odometry = _Sample(stamp_ns, attitude, arrival)
        return went_back

    def add_force(self, stamp_ns: int, force: np.ndarray, arrival: float) -> None:
        self._force = _Sample(stamp_ns, np.array(force, dtype=float), arrival)

    def add_torque(self, stamp_ns: int, torque: np.ndarray, arrival: float) -> None:
        self._torque = _Sample(stamp_ns, np.array(torque, dtype=float), arrival)

    # queries
    @property
    def odometry_stamps(self) -> tuple[int, ...]:
        return tuple(self._attitudes)

    @property
    def force_stamp(self) -> int | None:
        return None if self._force is None else self._force.stamp_ns

    @property
    def torque_stamp(self) -> int | None:
        return None if self._torque is None else self._torque.stamp_ns

    @property
    def last_taken(self) -> int | None:
        return self._last_taken

    def take(self) -> PairedDemand | None:
        """The ready demand (marking its stamp as taken), or None."""
        force, torque, odometry = self._force, self._torque, self._odometry
        if force is None or torque is None or odometry is None:
            return None
        stamp = force.stamp_ns
        if torque.stamp_ns != stamp or (self._last_taken is not None and stamp <= self._last_taken):
            return None
        attitude = self._attitudes.get(stamp)
        attitude_stamp = stamp
        if attitude is None:
            if odometry.stamp_ns < stamp:
                return None  # odometry s is still on its way
            attitude, attitude_stamp = odometry.value, odometry.stamp_ns
        self._last_taken = stamp
        return PairedDemand(
            stamp_ns=stamp,
            world_force=force.value,
            body_force=world_to_body(attitude, force.value),
            torque=torque.value,
            attitude=attitude,
            attitude_stamp_ns=attitude_stamp,
        )

    def restart(self) -> None:
        """Forget the last taken stamp (after a failsafe: a restarted source may reuse stamps)."""
        self._last_taken = None

    def stale_reason(self, now: float, odom_timeout: float, wrench_timeout: float) -> str:
        """Why the inputs cannot be trusted at steady time ``now`` ('' when all are fresh)."""
        reasons = []
        for name, sample, timeout in (("odometry", self._odometry, odom_timeout),
                                      ("force_cmd", self._force, wrench_timeout),
                                      ("torque_cmd", self._torque, wrench_timeout)):
            if sample is None:
                reasons.append(f"{name} never received")
            elif now - sample.arrival > timeout:
                reasons.append(f"{name} stale {now - sample.arrival:.2f} s > {timeout:g} s")
        return "; ".join(reasons)


# ------------------------------------------------------------------------ status text


