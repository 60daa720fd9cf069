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

import math
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any, Iterable, Mapping

import numpy as np

from hexrotor_control.allocation import SATURATION_TOL, WRENCH_TOL, AllocationResult, priority_errors
from hexrotor_control.airframe import Airframe
from hexrotor_control.frames import world_to_body

METHODS = ("auto", "exact", "prioritized")
UP_SOURCES = ("weight", "force")
ODOMETRY_HISTORY = 64  # odometry attitudes kept by stamp for pairing (160 ms at 400 Hz)
WORLD_UP = np.array([0.0, 0.0, 1.0])  # ENU vertical
TRADED_TOL = 10.0 * WRENCH_TOL  # N or N m: a priority level with a larger error was traded

# parameter name -> meaning, for error messages and docs (defaults: config/allocator.yaml)
PARAMETERS = {
    "allocation.method": "auto | exact | prioritized",
    "allocation.up_source": "weight | force",
    "failed_rotors": "1-based rotor numbers, [0] = none",
    "odom_timeout": "s",
    "wrench_timeout": "s",
    "failsafe_rate": "Hz",
    "world_frame": "frame id of force_cmd",
    "body_frame": "frame id of torque_cmd, rotor_cmd and allocation/status",
}


@dataclass(frozen=True)
class AllocatorSettings:
    method: str = "auto"
    up_source: str = "weight"
    failed_rotors: tuple[int, ...] = ()  # 0-based indices (the parameter is 1-based)
    odom_timeout: float = 0.5
    wrench_timeout: float = 0.5
    failsafe_rate: float = 20.0
    world_frame: str = "odom"
    body_frame: str = "base_link"


def _choice(params: Mapping[str, Any], name: str, choices: tuple[str, ...]) -> str:
    value = params[name]
    if not isinstance(value, str) or value not in choices:
        raise ValueError(f"{name}: expected one of {', '.join(choices)}; got {value!r}")
    return value


def _positive(params: Mapping[str, Any], name: str, unit: str) -> float:
    value = params[name]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{name}: expected a number ({unit}); got {value!r}")
    value = float(value)
    if not math.isfinite(value) or value <= 0.0:
        raise ValueError(f"{name}: must be a positive finite number ({unit}); got {value!r}")
    return value


def _frame(params: Mapping[str, Any], name: str) -> str:
    value = params[name]
    if not isinstance(value, str) or not value.strip():
        raise ValueError(f"{name}: expected a non-empty frame id; got {value!r}")
    return value


def parse_failed_rotors(value: Any, rotor_count: int) -> tuple[int, ...]:
    """1-based rotor numbers ([0] or [] = none) -> sorted 0-based indices; at least one works."""
    items = [value] if isinstance(value, (int, float)) and not isinstance(value, bool) else value
    try:
        numbers = list(items)
    except TypeError:
        raise ValueError(f"failed_rotors: expected a list of rotor numbers 1..{rotor_count}; got {value!r}") from None
    if any(isinstance(n, bool) or not isinstance(n, (int, np.integer)) for n in numbers):
        raise ValueError(f"failed_rotors: expected integers (1..{rotor_count}, [0] = none); got {numbers!r}")
    numbers = [int(n) for n in numbers]
    if numbers in ([], [0]):
        return ()
    if any(n < 1 or n > rotor_count for n in numbers):
        raise ValueError(f"failed_rotors: rotor numbers are 1..{rotor_count} ([0] alone = none); got {numbers}")
    if len(set(numbers)) != len(numbers):
        raise ValueError(f"failed_rotors: repeated rotor number in {numbers}")
    if len(numbers) >= rotor_count:
        raise ValueError(f"failed_rotors: every rotor would be failed ({numbers})")
    return tuple(sorted(n - 1 for n in numbers))


def settings_from_params(params: Mapping[str, Any], rotor_count: int) -> AllocatorSettings:
    """Validated settings from the node's flattened parameters; ValueError names the bad one."""
    missing = [name for name in PARAMETERS if name not in params]
    if missing:
        raise ValueError(f"missing parameter(s): {', '.join(missing)}")
    return AllocatorSettings(
        method=_choice(params, "allocation.method", METHODS),
        up_source=_choice(params, "allocation.up_source", UP_SOURCES),
        failed_rotors=parse_failed_rotors(params["failed_rotors"], rotor_count),
        odom_timeout=_positive(params, "odom_timeout", "s"),
        wrench_timeout=_positive(params, "wrench_timeout", "s"),
        failsafe_rate=_positive(params, "failsafe_rate", "Hz"),
        world_frame=_frame(params, "world_frame"),
        body_frame=_frame(params, "body_frame"),
    )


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


def up_direction(source: str, attitude: np.ndarray) -> np.ndarray | None:
    """Body-axes direction of the weight-holding force for the priorities: ``weight`` = the world
    vertical R^T e_z; ``force`` = None (the allocator then uses the demanded force direction)."""
    if source == "weight":
        return world_to_body(attitude, WORLD_UP)
    if source == "force":
        return None
    raise ValueError(f"allocation.up_source: expected one of {', '.join(UP_SOURCES)}; got {source!r}")


# ------------------------------------------------------------------------ status text


def _rotor_list(indices: Iterable[int]) -> str:
    return ", ".join(str(i + 1) for i in indices)


def at_limits(airframe: Airframe, commands: np.ndarray) -> np.ndarray:
    """Per rotor: command at command_min or command_max (the allocator's tolerance)."""
    tol = SATURATION_TOL * (airframe.command_max - airframe.command_min)
    return (commands <= airframe.command_min + tol) | (commands >= airframe.command_max - tol)


def infeasibility_reason(result: AllocationResult, up: np.ndarray | None) -> str:
    """'' when feasible; else which priority level was kept and which traded, and by how much.

    ``up`` is the weight-holding direction passed to the allocator (None: the demanded force
    direction, as the allocator does).
    """
    if result.feasible:
        return ""
    demanded, achieved = result.demanded_wrench, result.achieved_wrench
    if up is None:
        norm = float(np.linalg.norm(demanded[:3]))
        up = demanded[:3] / norm if norm > 1e-12 else None
    errors = priority_errors(achieved, demanded, up)
    names = ("torque", "force along up", "force across up") if up is not None else ("torque", "force")
    units = ("N m", "N", "N")
    limited = np.flatnonzero(result.saturated & ~result.failed)
    if result.method == "exact":
        unallocated = demanded - achieved
        text = (f"exact inverse (eq. 43) clipped to the limits: {np.linalg.norm(unallocated[3:]):.3g} N m torque "
                f"and {np.linalg.norm(unallocated[:3]):.3g} N force unallocated")
    else:
        kept = [n for n, e in zip(names, errors) if e <= TRADED_TOL]
        traded = [f"{n} ({e:.3g} {u} unallocated)" for n, e, u in zip(names, errors, units) if e > TRADED_TOL]
        text = f"{result.method}: kept {', '.join(kept) if kept else 'nothing'}; traded {', '.join(traded)}"
    if limited.size:
        text += f"; rotors at limits: {_rotor_list(limited)}"
    if result.failed.any():
        text += f"; failed rotors: {_rotor_list(np.flatnonzero(result.failed))}"
    return text
