"""Saturation, infeasible and failsafe episodes from allocation/status; topic rates and gaps.

An episode is a run of consecutive status messages (in time order, the first copy of a repeated
time) with the condition true: it starts at the time of the first and ends at the time of the
first status after it where the condition is false — or, if it lasts to the last status
considered, at that one's time (``open_ended``). A status message's time is its header stamp, or
where its receive time puts it when the stamp is on another clock (:func:`references.placed_stamps`).

- ``saturated``: any rotor saturated (at a command limit, or marked failed);
- ``infeasible``: ``feasible`` false (the demanded wrench was not achieved within limits);
- ``failsafe``: ``failsafe`` true, with the states it went through and the reasons given.

Topic figures are :func:`hexrotor_bringup.analysis.topic_stats.topic_stats` of the log times.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field

import numpy as np

from hexrotor_bringup.analysis.topic_stats import topic_stats
from hexrotor_bringup.reporting.session_data import SessionData, StatusSeries

KINDS = ("saturated", "infeasible", "failsafe")
MAX_REASONS = 5  # reasons listed per episode (one per kind of reason)
_NUMBER = re.compile(r"[-+]?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?")


@dataclass(frozen=True)
class Episode:
    kind: str  # one of KINDS
    start: float  # s, on the report's time axis
    end: float  # s
    open_ended: bool  # still true at the last status message
    rotors: tuple[int, ...] = ()  # saturated: the rotors (1-based) at a limit during it
    states: tuple[str, ...] = ()  # the failsafe states in the order entered
    reasons: tuple[str, ...] = ()  # the first reason of each kind (see distinct_reasons), in order
    more_reasons: int = 0  # kinds of reason beyond those listed
    methods: tuple[str, ...] = ()  # distinct allocation methods, in order

    @property
    def duration(self) -> float:
        return self.end - self.start

    def as_dict(self) -> dict:
        return {"kind": self.kind, "start": self.start, "end": self.end, "duration": self.duration,
                "open_ended": self.open_ended, "rotors": list(self.rotors), "states": list(self.states),
                "reasons": list(self.reasons), "more_reasons": self.more_reasons, "methods": list(self.methods)}


@dataclass(frozen=True)
class Episodes:
    by_kind: dict[str, list[Episode]] = field(default_factory=lambda: {kind: [] for kind in KINDS})
    available: bool = False  # allocation/status was recorded (for the messages asked about)

    def all(self) -> list[Episode]:
        return sorted((e for kind in KINDS for e in self.by_kind[kind]), key=lambda e: (e.start, e.kind))

    def seconds(self, kind: str) -> float:
        return float(sum(e.duration for e in self.by_kind[kind]))


def _distinct(values) -> tuple[str, ...]:
    seen: dict[str, None] = {}
    for value in values:
        if value:
            seen.setdefault(value, None)
    return tuple(seen)


def distinct_reasons(values, limit: int = MAX_REASONS) -> tuple[tuple[str, ...], int]:
    """(the first reason of each kind, how many kinds more than ``limit``): reasons that differ only in
    their numbers ("0.04 N m torque unallocated" / "0.05 N m ...") are one kind."""
    kinds: dict[str, str] = {}
    for value in values:
        if value:
            kinds.setdefault(_NUMBER.sub("#", value), value)
    examples = tuple(kinds.values())
    return examples[:limit], max(0, len(examples) - limit)


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(first, one past last) index of each run of True."""
    padded = np.concatenate([[False], mask, [False]]).astype(np.int8)
    edges = np.diff(padded)
    return list(zip(np.flatnonzero(edges == 1).tolist(), np.flatnonzero(edges == -1).tolist()))


def find_episodes(status: StatusSeries | None, origin_ns: int = 0, placed_ns: np.ndarray | None = None,
                  rows: np.ndarray | None = None) -> Episodes:
    """The episodes of ``status`` (None: not recorded); times in s from ``origin_ns``.

    ``placed_ns``: each message's time (default its stamp; see :func:`references.placed_stamps`);
    ``rows``: a mask of the messages to use (default all)."""
    if status is None or status.stamp_ns.size == 0:
        return Episodes()
    times = status.stamp_ns if placed_ns is None else np.asarray(placed_ns, dtype=np.int64)
    candidates = np.arange(times.size) if rows is None else np.flatnonzero(rows)
    if candidates.size == 0:
        return Episodes(available=True)
    _, unique = np.unique(times[candidates], return_index=True)  # sorted by time, first copy of each
    first = candidates[unique]
    t = (times[first] - origin_ns) * 1e-9
    saturated = status.saturated[first]
    masks = {"saturated": saturated.any(axis=1) if saturated.size else np.zeros(first.size, dtype=bool),
             "infeasible": ~status.feasible[first], "failsafe": status.failsafe[first]}
    by_kind: dict[str, list[Episode]] = {}
    for kind in KINDS:
        found = []
        for a, b in _runs(masks[kind]):
            rows = first[a:b]
            open_ended = b == first.size
            end = t[-1] if open_ended else t[b]
            reasons, more = distinct_reasons(status.reason[r] for r in rows)
            found.append(Episode(
                kind, float(t[a]), float(end), open_ended,
                rotors=tuple(int(r) + 1 for r in np.flatnonzero(saturated[a:b].any(axis=0))) if kind == "saturated"
                else (),
                states=_distinct(status.state[r] for r in rows) if kind == "failsafe" else (),
                reasons=reasons, more_reasons=more, methods=_distinct(status.method[r] for r in rows)))
        by_kind[kind] = found
    return Episodes(by_kind, True)


def episode_metrics(episodes: Episodes, prefix: str = "") -> dict[str, float | None]:
    """``<prefix><kind>.seconds`` and ``<prefix><kind>.episodes``; None (no value) when
    allocation/status is missing."""
    out: dict[str, float | None] = {}
    for kind in KINDS:
        out[f"{prefix}{kind}.seconds"] = episodes.seconds(kind) if episodes.available else None
        out[f"{prefix}{kind}.episodes"] = float(len(episodes.by_kind[kind])) if episodes.available else None
    return out


def metric_topic_name(session: SessionData, topic: str) -> str:
    """A topic's name in metric names: relative to the vehicle namespace, ``/`` as ``_``
    (``/hexrotor/allocation/status`` -> ``allocation_status``); other topics keep their full name."""
    prefix = session.namespace + "/"
    relative = topic[len(prefix):] if topic.startswith(prefix) else topic.lstrip("/")
    return relative.replace("/", "_")


def topic_table(session: SessionData) -> list[dict]:
    """One row per recorded topic: name, type, count, rate (Hz), duration, median period, gaps (s)."""
    rows = []
    for name in sorted(session.topics):
        info = session.topics[name]
        stats = topic_stats(info.log_ns)
        rows.append({"topic": name, "type": info.msgtype, "count": stats.count, "rate": stats.rate,
                     "duration": stats.duration, "median_period": stats.median_period,
                     "gaps": len(stats.gaps), "longest_gap": stats.longest_gap,
                     "vehicle": name.startswith(session.namespace + "/")})
    return rows
