"""System tests: `hexrotor fly` flies a maneuver file with the node set, records it and reports on it.

The VIII.B session's report (read from its bag alone) must give the step figures of the node chain:
the lockstep node chain equals the in-process chain to 1e-9 (test_system_determinism.py), so the
report's zeta, omega_n and overshoot must equal `step_axis` on the in-process trace. The bag is read
back by two independent readers (rosbags AnyReader and the mcap library), whose counts must equal
`hexrotor bag info`. A bad maneuver file is refused before anything starts.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hexrotor_bringup.analysis.scenarios import START, TRANSLATION_STEP, step_axis
from hexrotor_control.control.envelope import default_envelope
from hexrotor_control.model.airframe import load_airframe
from hexrotor_control.model.geometry import level_attitude
from hexrotor_control.model.params import airframe_path
from hexrotor_sim.closed_loop import LoopSettings, Setpoint, fly_in_process
from hexrotor_sim.sim_config import hover_state

from conftest import ROOT

pytestmark = pytest.mark.system


def _fly(maneuver: str, directory: Path, namespace: str, *extra: str) -> subprocess.CompletedProcess:
    return subprocess.run(["hexrotor", "fly", maneuver, "-o", str(directory), "--ns", namespace, *extra],
                          capture_output=True, text=True, timeout=600, cwd=ROOT)


@pytest.fixture(scope="module")
def viii_b_session(tmp_path_factory) -> tuple[Path, subprocess.CompletedProcess]:
    # Module scope runs before the per-test domain fixture: take a domain of its own here.
    from conftest import next_domain_id

    directory = tmp_path_factory.mktemp("fly") / "viii_b"
    with pytest.MonkeyPatch.context() as env:
        env.setenv("ROS_DOMAIN_ID", str(next_domain_id()))
        env.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        flown = _fly("paper_viii_b", directory, f"/fly{os.getpid()}")
    return directory, flown


def test_fly_writes_bag_report_and_passes_the_maneuver_criteria(ros_domain_id, viii_b_session) -> None:
    directory, flown = viii_b_session
    assert flown.returncode == 0, f"{flown.stdout}\n{flown.stderr}\n{(directory / 'nodes.log').read_text()[-3000:]}"
    assert "PASS" in flown.stdout and "FAIL" not in flown.stdout
    assert (directory / "bag" / "metadata.yaml").is_file()
    report = json.loads((directory / "report" / "report.json").read_text())
    figures = sorted((directory / "report").glob("*.png"))
    assert len(figures) >= 5 and all(f.stat().st_size > 10_000 for f in figures)
    assert (directory / "report" / "report.md").stat().st_size > 500
    assert report["metrics"]["failsafe.seconds"] == 0.0
    flown_with = report["flown"]  # what flew, from the bag alone
    assert sorted(flown_with["attachments"]) == ["airframe.yaml", "parameters.yaml"]
    assert {"allocator", "attitude_controller", "position_controller", "simulator"} <= set(
        flown_with["nodes_with_parameters"])
    assert len(flown_with["git_revision"]) == 40 and flown_with["command_limits"]["source"].startswith("allocator")


def test_report_of_the_viii_b_bag_gives_the_node_chain_step_figures(ros_domain_id, viii_b_session) -> None:
    directory, flown = viii_b_session
    assert flown.returncode == 0, flown.stderr
    metrics = json.loads((directory / "report" / "report.json").read_text())["metrics"]
    airframe = load_airframe(airframe_path("paper_hexrotor"))
    level = level_attitude(0.0, airframe)
    trace = fly_in_process(airframe, [Setpoint(0.0, START + TRANSLATION_STEP, level)], 15.0,
                           LoopSettings(attitude_reference="step", envelope=default_envelope(airframe)),
                           initial=hover_state(airframe, START, level)).arrays()
    for axis, name in ((0, "x"), (1, "y")):
        chain = step_axis(trace["time"], trace["position"][:, axis], START[axis], START[axis] + TRANSLATION_STEP[axis])
        key = f"step1.position_{name}"
        print(f"{name}: report zeta {metrics[key + '.damping_ratio']:.4f} omega_n {metrics[key + '.natural_frequency']:.4f}"
              f" overshoot {metrics[key + '.overshoot']:.4f}; chain {chain.damping_ratio:.4f}"
              f" {chain.natural_frequency:.4f} {chain.overshoot:.4f}")
        assert metrics[key + ".damping_ratio"] == pytest.approx(chain.damping_ratio, abs=1e-6)
        assert metrics[key + ".natural_frequency"] == pytest.approx(chain.natural_frequency, abs=1e-6)
        assert metrics[key + ".overshoot"] == pytest.approx(chain.overshoot, abs=1e-6)


def test_two_independent_readers_count_what_bag_info_counts(ros_domain_id, viii_b_session) -> None:
    directory, flown = viii_b_session
    assert flown.returncode == 0, flown.stderr
    checked = subprocess.run([sys.executable, str(ROOT / "scripts" / "check_bag_readers.py"), str(directory / "bag")],
                             capture_output=True, text=True, timeout=120)
    print(checked.stdout)
    assert checked.returncode == 0, checked.stdout + checked.stderr
    assert "odom" in checked.stdout


def test_a_bad_maneuver_file_is_refused_with_the_field_named(ros_domain_id, tmp_path, ros_namespace) -> None:
    bad = tmp_path / "bad_step.yaml"
    bad.write_text("name: bad_step\ndescription: a step with a negative duration\nairframe: paper_hexrotor\n"
                   "duration: -3.0\nstart: {position: [0.0, 0.0, 5.0]}\n"
                   "setpoints:\n  - {t: 0.0, pose: {position: [1.0, 0.0, 5.0]}}\n")
    flown = _fly(str(bad), tmp_path / "session", ros_namespace)
    assert flown.returncode == 2
    assert "duration" in flown.stderr and "bad_step.yaml" in flown.stderr
    assert not (tmp_path / "session").exists()  # nothing started, nothing written


def test_fly_lists_the_shipped_maneuvers() -> None:
    listed = subprocess.run(["hexrotor", "fly", "--list"], capture_output=True, text=True, timeout=60)
    assert listed.returncode == 0
    names = listed.stdout.split()
    for name in ("paper_viii_b", "paper_viii_c", "figure_eight", "hover_tilted", "rotor_failure"):
        assert name in names
    assert np.all([not n.endswith(".yaml") for n in names])


def test_a_trajectory_maneuver_with_a_live_parameter_change(ros_domain_id, tmp_path, ros_namespace) -> None:
    """The pose + trajectory delivery over DDS, and a live change through the parameter service."""
    maneuver = tmp_path / "short_move.yaml"
    maneuver.write_text(
        "name: short_move\ndescription: hover, a 3 s minimum-jerk move of 1 m in x, a live gain change\n"
        "airframe: paper_hexrotor\nduration: 6.0\nstart: {position: [0.0, 0.0, 5.0]}\n"
        "setpoints:\n  - {t: 0.0, pose: {position: [0.0, 0.0, 5.0]}}\n"
        "  - {t: 1.0, trajectory: {minimum_jerk: {duration: 3.0, position: [1.0, 0.0, 5.0]}}}\n"
        "parameter_changes:\n  - {t: 2.0, node: position_controller, name: integral_gain, value: 0.05}\n"
        "criteria:\n  - {metric: position_error.final, max: 0.02}\n  - {metric: failsafe.seconds, max: 0.0}\n")
    directory = tmp_path / "session"
    flown = _fly(str(maneuver), directory, ros_namespace)
    assert flown.returncode == 0, f"{flown.stdout}\n{flown.stderr}"
    assert "parameter change t = 2 s: position_controller integral_gain := 0.05: set" in flown.stdout
    report = json.loads((directory / "report" / "report.json").read_text())
    assert report["metrics"]["setpoint_trajectory.count"] == 1 and report["metrics"]["setpoint_pose.count"] == 1
    assert report["metrics"]["position_error.max"] < 0.1  # tracked the move, feed-forward and all
