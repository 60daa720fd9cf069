"""``hexrotor airframe info`` / ``hexrotor allocate`` in-process (argparse + register)."""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pytest
from hexrotor_bringup.cli import math_commands as cli_math
from hexrotor_control.model.geometry import REFERENCE_NORMAL

AIRFRAMES = Path(__file__).resolve().parents[3] / "config" / "airframes"
HOVER_FORCE = [str(v) for v in 5.006 * 9.81 * REFERENCE_NORMAL]


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = cli_math.main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def run_json(capsys: pytest.CaptureFixture[str], *argv: str) -> dict:
    code, out, err = run(capsys, *argv, "--json")
    assert code == 0, err
    return json.loads(out)


def test_register_adds_both_subcommands_to_a_foreign_parser() -> None:
    parser = argparse.ArgumentParser(prog="hexrotor")
    sub = parser.add_subparsers(dest="command", required=True)
    cli_math.register(sub)
    args = parser.parse_args(["allocate", "--force", "0", "0", "1", "--torque", "0", "0", "0"])
    assert callable(args.func) and args.force == [0.0, 0.0, 1.0]
    assert callable(parser.parse_args(["airframe", "info"]).func)


def test_airframe_info_json_for_the_default_airframe(capsys: pytest.CaptureFixture[str]) -> None:
    info = run_json(capsys, "airframe", "info")
    assert info["name"] == "paper_hexrotor" and info["rotor_count"] == 6
    assert len(info["rotors"]) == 6 and set(info["rotors"][0]) >= {"position", "axis", "spin"}
    assert [r["spin"] for r in info["rotors"]] == [1, -1, 1, -1, 1, -1]
    assert info["thrust_coefficient"] == 5e-5 and info["torque_coefficient"] == 1e-6
    assert np.asarray(info["effectiveness"]).shape == (6, 6)
    assert info["condition_number"] == pytest.approx(3.125)
    np.testing.assert_allclose(info["level_hover_commands"], 532.475, atol=1e-3)
    assert info["disk_plane_angle_deg"] == pytest.approx(54.7356, abs=1e-3)
    assert info["alpha_deg"] == pytest.approx(90.0) and info["beta_deg"] == pytest.approx(60.0)
    assert 0.1 < info["hover_feasible_fraction"] < 0.15
    assert "reaction_effectiveness" not in info
    assert info["rotor_pairs"] == [[1, 4], [2, 5], [3, 6]]


def test_airframe_info_reports_what_the_airframe_can_carry(capsys: pytest.CaptureFixture[str]) -> None:
    carry = run_json(capsys, "airframe", "info", "--samples", "100")["can_carry"]
    assert carry["margin"] == 0.05 and carry["tilt_directions"] == 36
    # the octant's faces are 35.3 deg from level, less the margin (4.7 deg); its pair axes 54.7 deg
    assert carry["max_tilt_deg_min"] == pytest.approx(30.53, abs=0.05)
    assert carry["max_tilt_deg_max"] == pytest.approx(48.0, abs=0.1)
    assert carry["upside_down"] is False and carry["upside_down_margin"] == pytest.approx(-0.350, abs=1e-3)
    code, out, _ = run(capsys, "airframe", "info", "--samples", "100")
    assert code == 0 and "can carry        tilts from level up to 30.5 .. 48.0 deg" in out
    assert "upside down: no (margin -0.350)" in out
    code, out, _ = run(capsys, "airframe", "info", "--airframe", "paper_hexrotor_variable_pitch", "--samples", "100")
    assert code == 0 and "can carry        any attitude (margin 0.05 of each rotor's range, level has 0.278)" in out


def test_airframe_info_variable_pitch_has_the_reaction_part(capsys: pytest.CaptureFixture[str]) -> None:
    info = run_json(capsys, "airframe", "info", "--airframe", "paper_hexrotor_variable_pitch", "--samples", "200")
    reaction = np.asarray(info["reaction_effectiveness"])
    assert reaction.shape == (6, 6) and np.all(reaction[:3] == 0.0)
    assert info["hover_feasible_fraction"] == 1.0 and info["command_unit"] == "rad"


def test_airframe_info_by_file_path_and_as_text(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "airframe", "info", "--airframe", str(AIRFRAMES / "face_centred_phi45.yaml"), "--samples", "100")
    assert code == 0
    assert "face_centred_phi45" in out and "disk-plane angle 45.00 deg" in out and "alpha 75.52 deg" in out


def test_allocate_level_hover(capsys: pytest.CaptureFixture[str]) -> None:
    result = run_json(capsys, "allocate", "--force", *HOVER_FORCE, "--torque", "0", "0", "0")
    assert result["feasible"] and result["method"] == "exact"
    np.testing.assert_allclose(result["rotor_commands"], 532.475, atol=1e-3)
    np.testing.assert_allclose(result["achieved_force"], [float(v) for v in HOVER_FORCE], atol=1e-9)
    assert result["saturated"] == [False] * 6 and result["solve_time_s"] >= 0.0
    assert {"demanded_force", "demanded_torque", "achieved_torque"} <= set(result)


def test_allocate_upside_down_is_reported_infeasible(capsys: pytest.CaptureFixture[str]) -> None:
    down = [str(-float(v)) for v in HOVER_FORCE]
    up = [str(-v) for v in REFERENCE_NORMAL]
    result = run_json(capsys, "allocate", "--force", *down, "--torque", "0", "0", "0", "--up", *up)
    assert not result["feasible"] and result["method"] == "prioritized"
    np.testing.assert_allclose(result["achieved_torque"], 0.0, atol=1e-9)


def test_allocate_with_failed_rotors_numbered_from_one(capsys: pytest.CaptureFixture[str]) -> None:
    result = run_json(capsys, "allocate", "--force", *HOVER_FORCE, "--torque", "0", "0", "0", "--failed", "1", "4")
    assert result["failed_rotors"] == [1, 4]
    assert result["rotor_commands"][0] == 0.0 and result["rotor_commands"][3] == 0.0


def test_allocate_text_output(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "allocate", "--force", *HOVER_FORCE, "--torque", "30", "0", "0")
    assert code == 0 and "INFEASIBLE" in out and "prioritized" in out


@pytest.mark.parametrize(
    "argv, phrase",
    [
        (["airframe", "info", "--airframe", "no_such_airframe"], "no airframe file"),
        (["allocate", "--airframe", "/nonexistent/x.yaml", "--force", "0", "0", "0", "--torque", "0", "0", "0"], "no airframe file"),
        (["allocate", "--force", "0", "0", "0", "--torque", "0", "0", "0", "--failed", "7"], "rotor numbers are 1..6"),
        (["allocate", "--force", "nan", "0", "0", "--torque", "0", "0", "0"], "finite"),
        (["allocate", "--force", "0", "0", "1", "--torque", "0", "0", "0", "--up", "0", "0", "0"], "up"),
    ],
)
def test_bad_input_is_one_line_on_stderr_with_status_2(capsys: pytest.CaptureFixture[str], argv: list[str], phrase: str) -> None:
    code, out, err = run(capsys, *argv)
    assert code == 2 and out == ""
    assert phrase in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_malformed_airframe_file_names_the_field(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text((AIRFRAMES / "paper_hexrotor.yaml").read_text().replace("mass: 5.006", "mass: -1.0"))
    code, _, err = run(capsys, "airframe", "info", "--airframe", str(bad))
    assert code == 2 and "airframe.mass" in err and len(err.strip().splitlines()) == 1


def test_not_yaml_is_a_clean_error(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("/**: [unclosed\n")
    code, _, err = run(capsys, "airframe", "info", "--airframe", str(bad))
    assert code == 2 and "not valid YAML" in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1


def test_missing_required_option_is_an_argparse_error() -> None:
    with pytest.raises(SystemExit) as exit_info:
        cli_math.main(["allocate", "--force", "0", "0", "1"])
    assert exit_info.value.code == 2
