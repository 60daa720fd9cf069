"""Typed parameter validators: the one style every node, config file and tool checks values with.

Each takes the parameter's full name and its raw value (from a ROS 2 parameter, a YAML file or
a live change), returns the value as the type the core uses, and raises :class:`ParameterError`
(a ``ValueError``) whose message starts with the name: ``"odom_timeout: must be a positive
number (s); got 0.0"``. Booleans are never numbers, strings never numbers or lists.
"""
from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np


class ParameterError(ValueError):
    """A parameter value that cannot be used; the message names the parameter."""


def _unit(unit: str) -> str:
    return f" ({unit})" if unit else ""


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_))


def number(name: str, value: Any, *, minimum: float | None = None, exclusive: bool = False,
           maximum: float | None = None, unit: str = "") -> float:
    """A finite number within ``[minimum, maximum]`` (``exclusive``: above ``minimum``)."""
    if not _is_number(value):
        raise ParameterError(f"{name}: expected a number{_unit(unit)}; got {value!r}")
    result = float(value)
    if not math.isfinite(result):
        raise ParameterError(f"{name}: is NaN or Inf; got {value!r}")
    if minimum is not None and (result <= minimum if exclusive else result < minimum):
        if minimum == 0.0:
            need = "a positive number" if exclusive else ">= 0 (cannot be negative)"
        else:
            need = f"{'>' if exclusive else '>='} {minimum:g}"
        raise ParameterError(f"{name}: must be {need}{_unit(unit)}; got {value!r}")
    if maximum is not None and result > maximum:
        raise ParameterError(f"{name}: must be <= {maximum:g}{_unit(unit)}; got {value!r}")
    return result


def numbers(name: str, value: Any, length: int | None = None, *, broadcast: bool = False) -> np.ndarray:
    """Finite numbers (a list; ``broadcast``: a single number fills ``length``), ``length`` of them if given."""
    if broadcast and length is not None and _is_number(value):
        value = [value] * length
    if isinstance(value, (str, bytes, bool, np.bool_)) or not hasattr(value, "__iter__"):
        raise ParameterError(f"{name}: expected a list of numbers; got {value!r}")
    try:  # nested lists (rows of a matrix) are read row by row
        items = list(np.asarray(value, dtype=object).reshape(-1))
    except ValueError:  # ragged
        raise ParameterError(f"{name}: expected a list of numbers; got {value!r}") from None
    if not all(_is_number(item) for item in items):
        raise ParameterError(f"{name}: expected a list of numbers; got {value!r}")
    result = np.array([float(item) for item in items], dtype=float)
    if not np.isfinite(result).all():
        raise ParameterError(f"{name}: contains NaN or Inf; got {value!r}")
    if length is not None and result.size != length:
        raise ParameterError(f"{name}: expected {length} numbers, got {result.size}")
    return result


def integer(name: str, value: Any, *, minimum: int | None = None) -> int:
    """A whole number (an integral float such as ``2.0`` from a YAML file is accepted)."""
    if not _is_number(value) or not float(value).is_integer():
        raise ParameterError(f"{name}: expected a whole number; got {value!r}")
    if minimum is not None and value < minimum:
        raise ParameterError(f"{name}: must be >= {minimum}; got {value!r}")
    return int(value)


def boolean(name: str, value: Any) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise ParameterError(f"{name}: expected true or false; got {value!r}")
    return bool(value)


def choice(name: str, value: Any, choices: Sequence[str]) -> str:
    if not isinstance(value, str) or value not in choices:
        raise ParameterError(f"{name}: expected one of {', '.join(choices)}; got {value!r}")
    return value


def frame_id(name: str, value: Any) -> str:
    if not isinstance(value, str) or not value.strip():
        raise ParameterError(f"{name}: expected a non-empty frame id; got {value!r}")
    return value
