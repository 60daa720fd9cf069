"""Rotor-failure detection (safety/rotor_monitor.py): commanded vs measured through the motor lag."""
from __future__ import annotations

import math

import numpy as np
from hexrotor_control.model.airframe import load_airframe
from hexrotor_control.model.params import default_airframe_path
from hexrotor_control.safety.config import FailsafeConfig
from hexrotor_control.safety.rotor_monitor import COMMAND_DELAY, RotorMonitor

AIRFRAME = load_airframe(default_airframe_path())
TAU = AIRFRAME.motor_time_constant
DT = 0.005


def lagged(x: np.ndarray, u: np.ndarray) -> np.ndarray:
    return x + (u - x) * (1.0 - math.exp(-DT / TAU))


def run(commands, rotor_delay_steps: int = 0, stopped: int | None = None, stop_at: int = 10**9, steps: int = 200):
    """Rotors following ``commands(k)`` ``rotor_delay_steps`` late; rotor ``stopped`` decays from ``stop_at``."""
    monitor = RotorMonitor(AIRFRAME, FailsafeConfig())
    x = np.full(6, 532.0)
    sent = [x.copy()] * (rotor_delay_steps + 1)
    detections = []
    for k in range(steps):
        detections += [(k, i) for i in monitor.measured(k * DT, x)]
        u = np.asarray(commands(k), dtype=float)
        monitor.commanded(u)
        sent.append(u)
        applied = sent[-1 - rotor_delay_steps].copy()
        if stopped is not None and k >= stop_at:
            applied[stopped] = 0.0
        x = lagged(x, applied)
    return detections


def test_a_stopped_rotor_is_detected_within_about_a_tenth_of_a_second() -> None:
    detections = run(lambda k: np.full(6, 532.0), stopped=2, stop_at=40)
    assert detections and detections[0][1] == 2
    assert (detections[0][0] - 40) * DT < 0.12


def test_healthy_rotors_whose_commands_act_late_are_not_failures() -> None:
    # large command steps (a fallback taking over) acting up to COMMAND_DELAY late
    def steps(k: int) -> np.ndarray:
        return np.array([0.0, 800.0, 700.0, 100.0, 850.0, 50.0]) if (k // 30) % 2 else np.full(6, 532.0)

    assert run(steps, rotor_delay_steps=int(COMMAND_DELAY / DT) - 2) == []
    assert run(steps, rotor_delay_steps=int(3 * COMMAND_DELAY / DT)) != []  # far later is not "followed"


def test_detection_stops_after_the_first_failed_rotor() -> None:
    detections = run(lambda k: np.full(6, 532.0), stopped=1, stop_at=20,
                     steps=200) + run(lambda k: np.full(6, 532.0) if k < 60 else np.zeros(6), stopped=1, stop_at=20)
    assert [i for _, i in detections] == [1, 1]  # one per run: the others are never flagged after it
