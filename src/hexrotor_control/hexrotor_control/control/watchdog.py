"""Staleness of input streams by arrival time on the steady clock (``time.monotonic``, s).

The one watchdog of the nodes: the controllers watch ``odometry``; the allocator watches
``odometry``, ``force_cmd`` and ``torque_cmd``. A stream is stale when its last arrival is older
than its timeout; a stream never received is reported by :meth:`ArrivalWatchdog.stale_reason`
(the allocator's failsafe counts it) but is not a *transition* for :meth:`ArrivalWatchdog.check`
(a controller that has seen no odometry simply has nothing to answer).
"""
from __future__ import annotations

import time
from typing import Iterable, Mapping


def steady_now() -> float:
    """The steady clock every watchdog reads, s (CLOCK_MONOTONIC, like rclpy's STEADY_TIME)."""
    return time.monotonic()


class ArrivalWatchdog:
    """Arrival times of named streams, each with a timeout (s)."""

    def __init__(self, timeouts: Mapping[str, float]) -> None:
        self.timeouts = {name: float(timeout) for name, timeout in timeouts.items()}
        self._arrivals: dict[str, float] = {}
        self._stale: set[str] = set()  # streams reported stale by check() and not fed since

    def feed(self, stream: str, now: float) -> bool:
        """``stream`` arrived at ``now``; True if this ends a stale period reported by :meth:`check`."""
        self._arrivals[stream] = now
        resumed = stream in self._stale
        self._stale.discard(stream)
        return resumed

    def check(self, now: float) -> list[str]:
        """Streams that became stale since the last call (each reported once per stale period)."""
        newly = [name for name, timeout in self.timeouts.items()
                 if name in self._arrivals and name not in self._stale and now - self._arrivals[name] > timeout]
        self._stale.update(newly)
        return newly

    def stale_reason(self, now: float, streams: Iterable[str] | None = None) -> str:
        """Why the inputs (``streams``, default all) cannot be trusted at ``now`` ('' when fresh)."""
        reasons = []
        chosen = self.timeouts if streams is None else {name: self.timeouts[name] for name in streams}
        for name, timeout in chosen.items():
            arrival = self._arrivals.get(name)
            if arrival is None:
                reasons.append(f"{name} never received")
            elif now - arrival > timeout:
                reasons.append(f"{name} stale {now - arrival:.2f} s > {timeout:g} s")
        return "; ".join(reasons)
