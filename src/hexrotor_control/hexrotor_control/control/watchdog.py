"""Staleness of input streams by arrival time on a steady clock."""
from __future__ import annotations


# ---------------------------------------------------------------- staleness (no rclpy)
class ArrivalWatchdog:
    """Odometry staleness by arrival time (steady clock, seconds). Not stale before the first one."""

    def __init__(self, timeout: float) -> None:
        self.timeout = float(timeout)
        self._last: float | None = None
        self.stale = False

    def feed(self, now: float) -> bool:
        """A good odometry arrived; True if this ends a stale period."""
        self._last = now
        resumed, self.stale = self.stale, False
        return resumed

    def check(self, now: float) -> bool:
        """True exactly once, when the last arrival becomes older than the timeout."""
        if self.stale or self._last is None or now - self._last <= self.timeout:
            return False
        self.stale = True
        return True
