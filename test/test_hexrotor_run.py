"""`hexrotor run` finds executables through the ament index, as `ros2 run` does."""
from __future__ import annotations

import subprocess

import pytest
from hexrotor_bringup.cli.ament import CliError, find_executable, package_executables
from hexrotor_bringup.cli.main import main


def test_finds_installed_executable_under_package_prefix() -> None:
    from ament_index_python.packages import get_package_prefix

    path = find_executable("hexrotor_bringup", "hexrotor")
    assert path == f"{get_package_prefix('hexrotor_bringup')}/lib/hexrotor_bringup/hexrotor"
    assert "hexrotor" in package_executables("hexrotor_bringup")[1]


def test_unknown_package_and_executable_are_clear_errors(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(CliError, match="Package 'no_such_pkg' not found"):
        find_executable("no_such_pkg", "x")
    assert main(["run", "hexrotor_control", "no_such_exe"]) == 2
    err = capsys.readouterr().err
    assert "No executable 'no_such_exe' found in package 'hexrotor_control'" in err


def test_run_execs_the_executable_with_its_arguments() -> None:
    # The installed `hexrotor` executable itself, run through `hexrotor run`, gets `--help`.
    out = subprocess.run(["hexrotor", "run", "hexrotor_bringup", "hexrotor", "--help"],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert "usage: hexrotor" in out.stdout
