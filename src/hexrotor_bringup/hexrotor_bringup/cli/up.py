"""`hexrotor up`: start the node set as separate processes (the bare-mode `ros2 launch`).

Each node runs as its own process with the same parameter files the launch file passes; their
output is prefixed with the node name. Ctrl-C (or SIGTERM) stops them all; when one exits, the
rest are stopped too and `hexrotor up` exits with the first non-zero status (0 if all were 0).
"""
from __future__ import annotations

import argparse
import signal
import subprocess
import threading
import time
from typing import IO

from hexrotor_bringup.cli.ament import CliError, find_executable
from hexrotor_bringup.node_set import NODE_NAMES, params_files, ros_arguments, select
from hexrotor_bringup.processes import stop_process_groups


def register(subparsers: argparse._SubParsersAction) -> None:
    up = subparsers.add_parser(
        "up",
        help="start the node set (simulator, controllers, allocator) as separate processes",
        description=__doc__.split("\n\n", 1)[1],
    )
    up.add_argument("--namespace", "--ns", default="/hexrotor", help="vehicle namespace (default /hexrotor)")
    up.add_argument("--airframe", default="paper_hexrotor", help="airframe name in config/airframes or a file")
    up.add_argument("--params-file", action="append", default=[], metavar="FILE",
                    help="extra parameter file for every node (repeatable; later files win)")
    up.add_argument("--only", nargs="+", metavar="NODE", choices=NODE_NAMES, help="start only these nodes")
    up.add_argument("-p", "--param", action="append", default=[], metavar="NODE:NAME:=VALUE",
                    help="override one parameter of one node, e.g. simulator:mode:=lockstep")
    up.set_defaults(func=run_up)


def _overrides(items: list[str]) -> dict[str, dict[str, str]]:
    result: dict[str, dict[str, str]] = {}
    for item in items:
        node, sep, rest = item.partition(":")
        name, eq, value = rest.partition(":=")
        if not sep or not eq or node not in NODE_NAMES or not name:
            raise CliError(f"bad -p {item!r}: expected NODE:NAME:=VALUE with NODE one of {', '.join(NODE_NAMES)}")
        result.setdefault(node, {})[name] = value
    return result


def _pump(prefix: str, stream: IO[bytes], lock: threading.Lock) -> None:
    for raw in iter(stream.readline, b""):
        line = raw.decode(errors="replace").rstrip("\n")
        with lock:
            print(f"[{prefix}] {line}", flush=True)
    stream.close()


def run_up(args: argparse.Namespace) -> int:
    try:
        specs = select(args.only)
        overrides = _overrides(args.param)
        commands = []
        for spec in specs:
            files = params_files(spec, args.airframe, tuple(args.params_file))
            argv = [find_executable(spec.package, spec.executable),
                    *ros_arguments(spec, args.namespace, files, overrides.get(spec.name, {}))]
            commands.append((spec.name, argv))
    except (ValueError, FileNotFoundError) as exc:
        raise CliError(str(exc)) from None

    lock = threading.Lock()
    procs: list[tuple[str, subprocess.Popen]] = []
    stopping = threading.Event()

    def request_stop(signum: int, _frame: object) -> None:
        stopping.set()

    previous = {sig: signal.signal(sig, request_stop) for sig in (signal.SIGINT, signal.SIGTERM)}
    pumps = []
    status = 0
    try:
        for name, argv in commands:
            proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                    stdin=subprocess.DEVNULL, start_new_session=True)
            procs.append((name, proc))
            pump = threading.Thread(target=_pump, args=(name, proc.stdout, lock), daemon=True)
            pump.start()
            pumps.append(pump)
        with lock:
            print(f"[up] started {', '.join(n for n, _ in procs)} in {args.namespace}; Ctrl-C stops all", flush=True)
        while not stopping.is_set():
            exited = [(n, p.returncode) for n, p in procs if p.poll() is not None]
            if exited:
                name, code = exited[0]
                with lock:
                    print(f"[up] {name} exited with status {code}; stopping the others", flush=True)
                status = code if code >= 0 else 128 - code  # killed by a signal: 128 + signal
                break
            time.sleep(0.05)
    finally:
        stop_process_groups([proc for _, proc in procs])
        for pump in pumps:
            pump.join(timeout=2.0)
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return status  # Ctrl-C / SIGTERM: 0


