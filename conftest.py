"""Shared pytest fixtures: DDS isolation, rclpy contexts, managed processes, bounded waits.

Every test that touches DDS gets its own ROS_DOMAIN_ID (unique within the run, offset by the
pytest process id so two runs on one host rarely meet) and localhost-only discovery, so no
packet leaves the host; system tests also fly under a namespace unique to the pytest process
(``ros_namespace``), so even two runs that share a domain never hear each other. Waits are
always bounded.
"""
from __future__ import annotations

import itertools
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Callable, Iterator

import pytest

ROOT = Path(__file__).resolve().parent
_DOMAIN_RANGE = 100  # ROS 2 recommends domain IDs 0..101 on Linux; we use 1..100
_domains = itertools.count()
_domain_base = os.getpid() % _DOMAIN_RANGE


def next_domain_id() -> int:
    return 1 + (_domain_base + next(_domains)) % _DOMAIN_RANGE


def wait_for(predicate: Callable[[], bool], timeout: float, interval: float = 0.02,
             what: str = "condition") -> None:
    """Poll ``predicate`` until true; fail the test after ``timeout`` seconds."""
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            pytest.fail(f"timed out after {timeout:.1f} s waiting for {what}")
        time.sleep(interval)


@pytest.fixture
def ros_domain_id(monkeypatch: pytest.MonkeyPatch) -> int:
    """A fresh DDS domain for this test, exported for child processes too."""
    domain = next_domain_id()
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain))
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    return domain


_namespaces = itertools.count()


@pytest.fixture
def ros_namespace() -> str:
    """A vehicle namespace no other test, nor another pytest run on this host, uses: domain
    IDs can collide between concurrent runs, names then still keep them apart."""
    return f"/t{os.getpid()}_{next(_namespaces)}"


@pytest.fixture
def rclpy_context(ros_domain_id: int) -> Iterator[object]:
    """An initialised rclpy Context on this test's own domain; shut down afterwards."""
    import rclpy

    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=ros_domain_id)
    try:
        yield context
    finally:
        context.try_shutdown()


class NodeRig:
    """Nodes under test + a probe node in one EventsExecutor, spun from the test thread only (the
    wheels' EventsExecutor deadlocks when woken from another thread). A subclass creates the
    probe's publishers and subscriptions, adds the probe with ``executor.add_node``, and starts
    nodes with :meth:`add_node`; :meth:`close` destroys them all."""

    timeout = 5.0  # s, default bound of every wait (discovery is bimodal up to ~2.6 s)

    def __init__(self, context: object, namespace: str, probe_name: str = "probe") -> None:
        import rclpy
        from rclpy.experimental import EventsExecutor

        self.context = context
        self.executor = EventsExecutor(context=context)
        self.nodes: list[object] = []
        self.probe = rclpy.create_node(probe_name, namespace=namespace, context=context)

    def add_node(self, node):
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def close(self) -> None:
        self.executor.shutdown()
        for node in [*self.nodes, self.probe]:
            node.destroy_node()

    def spin_until(self, predicate: Callable[[], bool], timeout: float | None = None, what: str = "condition") -> None:
        import rclpy.executors

        def spun() -> bool:
            if self.context.ok():
                try:
                    self.executor.spin_once(timeout_sec=0.005)
                except rclpy.executors.ExternalShutdownException:  # a node under test ended the run
                    pass
            return predicate()

        wait_for(spun, self.timeout if timeout is None else timeout, interval=0.0, what=what)

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end and self.context.ok():
            self.executor.spin_once(timeout_sec=0.005)


class ManagedProcesses:
    """Processes started by a test; all are stopped (SIGTERM, then SIGKILL) at teardown."""

    def __init__(self, log_dir: Path) -> None:
        self.log_dir = log_dir
        self.procs: list[tuple[str, subprocess.Popen, Path]] = []

    def start(self, name: str, argv: list[str], env: dict[str, str] | None = None) -> subprocess.Popen:
        log_path = self.log_dir / f"{name}.log"
        log = open(log_path, "wb")
        full_env = dict(os.environ)
        full_env.update(env or {})
        full_env.setdefault("PYTHONUNBUFFERED", "1")
        proc = subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                env=full_env, cwd=ROOT, start_new_session=True)
        log.close()
        self.procs.append((name, proc, log_path))
        return proc

    def python(self, name: str, *args: str, env: dict[str, str] | None = None) -> subprocess.Popen:
        return self.start(name, [sys.executable, *args], env)

    def log(self, name: str) -> str:
        for proc_name, _, path in self.procs:
            if proc_name == name:
                return path.read_text(errors="replace")
        raise KeyError(name)

    def stop_all(self, grace: float = 5.0) -> None:
        from hexrotor_bringup.processes import stop_process_groups

        stop_process_groups([proc for _, proc, _ in self.procs], grace)

    def dump_logs(self) -> str:
        parts = []
        for name, proc, path in self.procs:
            parts.append(f"----- {name} (exit {proc.returncode}) -----\n{path.read_text(errors='replace')[-4000:]}")
        return "\n".join(parts)


@pytest.fixture
def processes(ros_domain_id: int, tmp_path: Path, request: pytest.FixtureRequest) -> Iterator[ManagedProcesses]:
    managed = ManagedProcesses(tmp_path)
    try:
        yield managed
    finally:
        managed.stop_all()
        report = getattr(request.node, "rep_call", None)
        if report is not None and report.failed:
            print(managed.dump_logs())


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo) -> Iterator[None]:
    outcome = yield
    report = outcome.get_result()
    setattr(item, f"rep_{report.when}", report)


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """With pytest-xdist (``make test`` runs ``-n 2 --dist loadgroup``) every rclpy and system test
    goes to one worker, one after another - they own DDS and real processes - while the unit tests
    share the other worker."""
    if not config.pluginmanager.hasplugin("xdist"):
        return
    for item in items:
        if item.get_closest_marker("ros") or item.get_closest_marker("system"):
            item.add_marker(pytest.mark.xdist_group("dds"))
