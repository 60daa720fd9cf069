"""Two separate processes exchange a hexrotor_msgs/RotorCommand over DDS, every field intact."""
from __future__ import annotations

import json
import math
import subprocess
from pathlib import Path

import pytest

PEER = str(Path(__file__).parent / "peers" / "rotor_command_peer.py")

pytestmark = pytest.mark.system


def test_rotor_command_crosses_processes_intact(processes) -> None:
    # Values chosen to catch truncation, reordering and sign loss: a 7-rotor command (the
    # message is not fixed at 6), -0.0, subnormal-adjacent and large magnitudes, pi.
    values = [532.4754790, 0.0, -0.0, 1e-300, 1.7976931348623157e308, -math.pi, 899.999999999]
    sent = {
        "stamp": [1765591234, 999999999],
        "frame_id": "base_link",
        "mode": 1,  # MODE_COLLECTIVE_PITCH
        "values": [v.hex() for v in values],
    }
    subscriber = processes.python("subscriber", PEER, "subscribe", "--timeout", "20")
    processes.python("publisher", PEER, "publish", "--message", json.dumps(sent), "--timeout", "25")
    try:
        out, _ = subscriber.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        pytest.fail("subscriber process did not finish within 30 s\n" + processes.dump_logs())
    assert subscriber.returncode == 0, processes.dump_logs()
    received = json.loads(processes.log("subscriber").strip().splitlines()[-1])
    assert received == sent
    got = [float.fromhex(v) for v in received["values"]]
    assert math.copysign(1.0, got[2]) == -1.0  # -0.0 kept its sign

