"""Stopping the process groups of started nodes: SIGTERM, then SIGKILL after a grace period."""
from __future__ import annotations

import os
import signal
import subprocess
import time

STOP_GRACE = 5.0  # s between SIGTERM and SIGKILL


def stop_process_groups(procs: list[subprocess.Popen], grace: float = STOP_GRACE) -> None:
    """SIGTERM every still-running process group, then SIGKILL whatever outlives ``grace`` s.

    SIGTERM, not SIGINT: a node still importing (before node_main handles signals) then ends
    silently instead of printing a KeyboardInterrupt traceback; a running node stops cleanly.
    """
    for proc in procs:
        if proc.poll() is None:
            try:
                os.killpg(proc.pid, signal.SIGTERM)
            except ProcessLookupError:
                pass
    deadline = time.monotonic() + grace
    for proc in procs:
        try:
            proc.wait(timeout=max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            proc.wait(timeout=5)
