"""The allocator's settings: validated from the node's flattened parameters (config/allocator.yaml)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from hexrotor_control.allocation.allocator import METHOD_NAMES
from hexrotor_control.model.validators import choice, frame_id, number

UP_SOURCES = ("weight", "force")
MAX_TIMEOUT = 2.0  # s: a watchdog slower than this is no watchdog
MIN_FAILSAFE_RATE, MAX_FAILSAFE_RATE = 1.0, 500.0  # Hz: the failsafe timer (checks, descent, motors-off)


# parameter name -> meaning, for error messages and docs (defaults: config/allocator.yaml)
PARAMETERS = {
    "allocation.method": "auto | exact | prioritized",
    "allocation.up_source": "weight | force",
    "failed_rotors": "1-based rotor numbers, [0] = none",
    "odom_timeout": "s, (0, 2]",
    "wrench_timeout": "s, (0, 2]",
    "failsafe_rate": "Hz, [1, 500]",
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
        method=choice("allocation.method", params["allocation.method"], METHOD_NAMES),
        up_source=choice("allocation.up_source", params["allocation.up_source"], UP_SOURCES),
        failed_rotors=parse_failed_rotors(params["failed_rotors"], rotor_count),
        odom_timeout=number("odom_timeout", params["odom_timeout"], minimum=0.0, exclusive=True,
                            maximum=MAX_TIMEOUT, unit="s"),
        wrench_timeout=number("wrench_timeout", params["wrench_timeout"], minimum=0.0, exclusive=True,
                              maximum=MAX_TIMEOUT, unit="s"),
        failsafe_rate=number("failsafe_rate", params["failsafe_rate"], minimum=MIN_FAILSAFE_RATE,
                             maximum=MAX_FAILSAFE_RATE, unit="Hz"),
        world_frame=frame_id("world_frame", params["world_frame"]),
        body_frame=frame_id("body_frame", params["body_frame"]),
    )
