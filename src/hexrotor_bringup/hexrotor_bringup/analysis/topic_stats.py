"""Count, rate, duration and gaps of one recorded stream, from its message times (no ROS).

Used by `hexrotor bag info` and `hexrotor report`, so both print the same figures. A gap is an
interval between consecutive messages longer than ``gap_factor`` times the stream's median
interval (and at least ``min_gap`` seconds): a stall of a periodic stream, not its normal jitter.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

GAP_FACTOR = 5.0
MIN_GAP = 0.05  # s


@dataclass(frozen=True)
class Gap:
    start: float  # s, time of the message before the gap
    length: float  # s


@dataclass(frozen=True)
class TopicStats:
    count: int
    first: float | None  # s
    last: float | None  # s
    duration: float  # s, last - first (0 for fewer than two messages)
    rate: float  # Hz, (count - 1) / duration; 0 when undefined
    median_period: float | None  # s
    gaps: tuple[Gap, ...] = field(default_factory=tuple)

    @property
    def longest_gap(self) -> float:
        return max((g.length for g in self.gaps), default=0.0)


def topic_stats(times_ns: np.ndarray | list[int], gap_factor: float = GAP_FACTOR, min_gap: float = MIN_GAP) -> TopicStats:
    """Figures of one stream from its message times (ns, any order; duplicates count as messages)."""
    t = np.sort(np.asarray(times_ns, dtype=np.int64)) * 1e-9
    if t.size == 0:
        return TopicStats(0, None, None, 0.0, 0.0, None)
    duration = float(t[-1] - t[0])
    if t.size < 2 or duration <= 0.0:
        return TopicStats(int(t.size), float(t[0]), float(t[-1]), duration, 0.0, None)
    intervals = np.diff(t)
    median = float(np.median(intervals))
    threshold = max(gap_factor * median, min_gap)
    gaps = tuple(Gap(float(t[i]), float(intervals[i])) for i in np.flatnonzero(intervals > threshold))
    return TopicStats(int(t.size), float(t[0]), float(t[-1]), duration, (t.size - 1) / duration, median, gaps)
