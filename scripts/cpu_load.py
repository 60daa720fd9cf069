#!/usr/bin/env python3
"""A bounded CPU load: one busy worker process per core, for ``make test-load``.

Each worker spins until ``--seconds`` have passed or its parent is gone, so a load left behind
by an interrupted run ends by itself. SIGTERM (or Ctrl-C) stops all workers at once.
"""
from __future__ import annotations

import argparse
import multiprocessing
import os
import signal
import sys
import time


def _spin(deadline: float, parent: int) -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)  # forked: drop the parent's handlers
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    x = 0
    while time.monotonic() < deadline:
        for _ in range(200_000):
            x = (x * 1103515245 + 12345) & 0xFFFFFFFF
        if os.getppid() != parent:  # the parent died: stop
            return


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="busy processes (default: cores)")
    parser.add_argument("--seconds", type=float, default=1800.0, help="upper bound on the load's life (default 1800)")
    args = parser.parse_args()
    if args.workers < 1 or not args.seconds > 0:
        parser.error("--workers must be >= 1 and --seconds > 0")
    deadline = time.monotonic() + args.seconds
    workers = [multiprocessing.Process(target=_spin, args=(deadline, os.getpid()), daemon=True)
               for _ in range(args.workers)]

    for worker in workers:
        worker.start()

    def stop(*_: object) -> None:
        for worker in workers:
            worker.terminate()
        sys.exit(0)

    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, stop)
    print(f"cpu_load: {args.workers} busy workers for at most {args.seconds:g} s (pid {os.getpid()})", flush=True)
    for worker in workers:
        worker.join()
    return 0


if __name__ == "__main__":
    sys.exit(main())
