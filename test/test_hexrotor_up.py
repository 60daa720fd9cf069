"""`hexrotor up`: separate processes, prefixed logs, all stopped on Ctrl-C or when one dies."""
from __future__ import annotations

import os
import signal
import subprocess
import time

import pytest

from conftest import wait_for

pytestmark = pytest.mark.system


def _children(pid: int) -> list[int]:
    out = subprocess.run(["ps", "-o", "pid=", "--ppid", str(pid)], capture_output=True, text=True)
    return [int(p) for p in out.stdout.split()]


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    state = subprocess.run(["ps", "-o", "stat=", "-p", str(pid)], capture_output=True, text=True).stdout.strip()
    return bool(state) and not state.startswith("Z")


def _start(processes, namespace: str, *args: str) -> subprocess.Popen:
    up = processes.start("up", ["hexrotor", "up", "--ns", namespace, "--only", "position_controller",
                                "allocator", *args])
    wait_for(lambda: len(_children(up.pid)) == 2 and "allocating for airframe" in processes.log("up")
             and "position_controller running" in processes.log("up"), 30.0, what="both nodes to start")
    return up


def test_ctrl_c_stops_every_node_and_exits_0(processes, ros_namespace) -> None:
    up = _start(processes, ros_namespace)
    children = _children(up.pid)
    os.kill(up.pid, signal.SIGINT)
    assert up.wait(timeout=20) == 0
    assert not any(_alive(pid) for pid in children)
    log = processes.log("up")
    assert "[position_controller] " in log and "[allocator] " in log  # prefixed output
    assert "Traceback" not in log


def test_a_dying_node_stops_the_others_with_its_status(processes, ros_namespace) -> None:
    up = _start(processes, ros_namespace)
    children = _children(up.pid)
    victim = children[-1]
    os.kill(victim, signal.SIGKILL)
    status = up.wait(timeout=20)
    assert status == 128 + signal.SIGKILL
    assert not any(_alive(pid) for pid in children)
    assert "exited with status -9; stopping the others" in processes.log("up")


def test_bad_override_is_a_clear_error() -> None:
    out = subprocess.run(["hexrotor", "up", "-p", "nonode:x:=1"], capture_output=True, text=True, timeout=30)
    assert out.returncode == 2
    assert "bad -p 'nonode:x:=1'" in out.stderr
    assert "Traceback" not in out.stderr
    started = time.monotonic()
    out = subprocess.run(["hexrotor", "up", "--airframe", "no_such_airframe"], capture_output=True, text=True,
                         timeout=30)
    assert out.returncode == 2 and "parameter file not found" in out.stderr
    assert time.monotonic() - started < 30
