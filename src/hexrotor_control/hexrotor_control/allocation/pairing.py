"""Stamp pairing for the allocator: which world force, body torque and attitude belong together.

The controllers stamp ``force_cmd`` and ``torque_cmd`` with the stamp of the odometry sample they
answer; :class:`WrenchPairing` holds the recent ones of each and the recent odometry attitudes by
stamp, and hands out one :class:`PairedDemand` per answered stamp. Pairing only: rotating the world
force into body axes (eq. 43) is :func:`hexrotor_control.allocation.demand.body_wrench_demand`, and
the arrival-time watchdog is :class:`hexrotor_control.control.watchdog.ArrivalWatchdog`.

Units: N, N m, ns (message stamps). Quaternions x, y, z, w, body -> world (ENU).
"""
from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

ODOMETRY_HISTORY = 64  # odometry attitudes kept by stamp for pairing (160 ms at 400 Hz)
COMMAND_HISTORY = 8  # force and torque commands kept by stamp (a stream up to 7 samples behind the other)


@dataclass(frozen=True)
class PairedDemand:
    """One allocation request: force and torque commands answering odometry stamp ``stamp_ns``."""

    stamp_ns: int
    world_force: np.ndarray  # (3,) N, world (ENU)
    torque: np.ndarray  # (3,) N m, body axes
    attitude: np.ndarray  # (4,) x, y, z, w of the odometry the force is to be rotated with
    attitude_stamp_ns: int  # stamp of that odometry (== stamp_ns unless it was not held)

    @property
    def matched_odometry(self) -> bool:
        return self.attitude_stamp_ns == self.stamp_ns


@dataclass(frozen=True)
class _Stamped:
    stamp_ns: int
    value: np.ndarray


class WrenchPairing:
    """Recent force/torque commands and odometry attitudes by stamp.

    A demand is ready when a force or a torque arrives whose stamp s the other stream has answered
    too (among its last :data:`COMMAND_HISTORY`), s is newer than the last demand taken, and the
    odometry of stamp s has arrived: the force is to be rotated with that sample's attitude (the
    controllers' commands can overtake the odometry on its way to the allocator; waiting for it keeps
    lockstep runs bit-for-bit repeatable). If a newer odometry arrived instead (sample s lost), the
    latest odometry is used. The newest ready stamp wins; one stream running a few samples behind the
    other (a busy machine delivers them in batches) still pairs.
    """

    def __init__(self, history: int = ODOMETRY_HISTORY, command_history: int = COMMAND_HISTORY) -> None:
        if history < 1 or command_history < 1:
            raise ValueError("history: must keep at least one sample")
        self._history = history
        self._command_history = command_history
        self._attitudes: OrderedDict[int, np.ndarray] = OrderedDict()
        self._odometry: _Stamped | None = None  # latest by arrival
        self._forces: OrderedDict[int, np.ndarray] = OrderedDict()  # by stamp, in arrival order
        self._torques: OrderedDict[int, np.ndarray] = OrderedDict()
        self._force: _Stamped | None = None  # latest by arrival
        self._torque: _Stamped | None = None
        self._ready: int | None = None  # the latest stamp both streams answered
        self._last_taken: int | None = None

    # inputs (already validated: finite, unit quaternion)
    def add_odometry(self, stamp_ns: int, attitude: np.ndarray) -> bool:
        """Hold the attitude of this stamp. Returns True when the stamp went back in time (a
        restarted simulation or clock): the history and the last taken stamp are then reset."""
        went_back = self._odometry is not None and stamp_ns < self._odometry.stamp_ns
        if went_back:
            self._attitudes.clear()
            self._forces.clear()
            self._torques.clear()
            self._ready = self._last_taken = None
        attitude = np.array(attitude, dtype=float)
        self._attitudes.pop(stamp_ns, None)
        self._attitudes[stamp_ns] = attitude
        while len(self._attitudes) > self._history:
            self._attitudes.popitem(last=False)
        self._odometry = _Stamped(stamp_ns, attitude)
        return went_back

    def add_force(self, stamp_ns: int, force: np.ndarray) -> None:
        self._force = _Stamped(stamp_ns, np.array(force, dtype=float))
        self._add(self._forces, self._torques, self._force)

    def add_torque(self, stamp_ns: int, torque: np.ndarray) -> None:
        self._torque = _Stamped(stamp_ns, np.array(torque, dtype=float))
        self._add(self._torques, self._forces, self._torque)

    def _add(self, mine: OrderedDict[int, np.ndarray], other: OrderedDict[int, np.ndarray], item: _Stamped) -> None:
        mine.pop(item.stamp_ns, None)
        mine[item.stamp_ns] = item.value
        while len(mine) > self._command_history:
            mine.popitem(last=False)
        if item.stamp_ns in other:
            self._ready = item.stamp_ns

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
        stamp, odometry = self._ready, self._odometry
        if stamp is None or odometry is None or (self._last_taken is not None and stamp <= self._last_taken):
            return None
        if stamp not in self._forces or stamp not in self._torques:  # left the history unanswered
            self._ready = None
            return None
        attitude = self._attitudes.get(stamp)
        attitude_stamp = stamp
        if attitude is None:
            if odometry.stamp_ns < stamp:
                return None  # odometry s is still on its way
            attitude, attitude_stamp = odometry.value, odometry.stamp_ns
        self._last_taken = stamp
        return PairedDemand(stamp_ns=stamp, world_force=self._forces[stamp], torque=self._torques[stamp],
                            attitude=attitude, attitude_stamp_ns=attitude_stamp)

    def restart(self) -> None:
        """Forget the last taken stamp (after a failsafe: a restarted source may reuse stamps)."""
        self._last_taken = None
