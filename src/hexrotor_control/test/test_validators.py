"""The one set of typed parameter validators: values in, the core's types out, the name in every error."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hexrotor_control.model.validators import ParameterError, boolean, choice, frame_id, integer, number, numbers


def test_values_come_back_as_the_core_types() -> None:
    assert number("k", 2) == 2.0 and isinstance(number("k", 2), float)
    np.testing.assert_array_equal(numbers("v", [1, 2.5, 3]), [1.0, 2.5, 3.0])
    np.testing.assert_array_equal(numbers("v", [[1, 2], [3, 4]], 4), [1.0, 2.0, 3.0, 4.0])  # rows of a matrix
    np.testing.assert_array_equal(numbers("v", 0.5, 3, broadcast=True), [0.5, 0.5, 0.5])
    assert integer("n", 3.0) == 3 and boolean("b", False) is False
    assert choice("c", "slew", ("step", "slew")) == "slew" and frame_id("f", "odom") == "odom"


@pytest.mark.parametrize("check, text", [
    (lambda: number("odom_timeout", 0.0, minimum=0.0, exclusive=True, unit="s"),
     "odom_timeout: must be a positive number (s); got 0.0"),
    (lambda: number("xi", -0.5, minimum=0.0), "xi: must be >= 0 (cannot be negative); got -0.5"),
    (lambda: number("d", 0.5, minimum=1.0), "d: must be >= 1; got 0.5"),
    (lambda: number("rate", 2e9, maximum=1e9, unit="Hz"), "rate: must be <= 1e+09 (Hz)"),
    (lambda: number("k", math.nan), "k: is NaN or Inf"),
    (lambda: number("k", True), "k: expected a number; got True"),
    (lambda: number("k", "5"), "k: expected a number; got '5'"),
    (lambda: numbers("v", [1.0, math.inf]), "v: contains NaN or Inf"),
    (lambda: numbers("v", [1.0, 2.0], 3), "v: expected 3 numbers, got 2"),
    (lambda: numbers("v", "abc"), "v: expected a list of numbers"),
    (lambda: numbers("v", [1.0, True]), "v: expected a list of numbers"),
    (lambda: numbers("v", [[1.0], [2.0, 3.0]]), "v: expected a list of numbers"),
    (lambda: integer("n", 1.5), "n: expected a whole number"),
    (lambda: integer("n", -1, minimum=0), "n: must be >= 0"),
    (lambda: boolean("b", 1), "b: expected true or false; got 1"),
    (lambda: choice("mode", "warp", ("realtime", "lockstep")), "mode: expected one of realtime, lockstep; got 'warp'"),
    (lambda: frame_id("world_frame", " "), "world_frame: expected a non-empty frame id"),
])
def test_errors_name_the_parameter_and_say_what_is_wrong(check, text: str) -> None:
    with pytest.raises(ParameterError) as error:
        check()
    assert text in str(error.value)
    assert isinstance(error.value, ValueError)
