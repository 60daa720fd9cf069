"""Structure rules, checked on the real import graph of every module under src/.

Layers (docs/architecture.md), each allowed to import only the layers listed for it:

    model       hexrotor_control.model        airframe, geometry, frames, effectiveness, params
    control     hexrotor_control.control      control laws, slew, setpoints, watchdog  -> model
    allocation  hexrotor_control.allocation   methods, solver, pairing, settings       -> model
    safety      hexrotor_control.safety       failsafe state machine, fallbacks        -> model, control, allocation
    nodes       hexrotor_control.nodes        rclpy shells + the one message boundary  -> model, control, allocation, safety
    sim         hexrotor_sim (core)           dynamics, disturbances, closed loop      -> model, control, allocation, safety
    sim_node    hexrotor_sim.simulator_node   the simulator's rclpy shell               -> the above and nodes
    bringup     hexrotor_bringup              CLI, node set, launch, flights, analysis -> anything below

The math layers (model, control, allocation, safety, sim) never import ROS; nothing imports upwards;
there are no import circles. Every import counts, a function-local one too; only imports
under ``if TYPE_CHECKING:`` (type hints, never executed) are left out.
"""
from __future__ import annotations

import ast
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE_DIRS = {name: ROOT / "src" / name / name for name in ("hexrotor_control", "hexrotor_sim", "hexrotor_bringup")}
ALLOWED = {
    "model": {"model"},
    "control": {"model", "control"},
    "allocation": {"model", "allocation"},
    "safety": {"model", "control", "allocation", "safety"},
    "nodes": {"model", "control", "allocation", "safety", "nodes"},
    "sim": {"model", "control", "allocation", "safety", "sim"},
    "sim_node": {"model", "control", "allocation", "safety", "nodes", "sim", "sim_node"},
    "bringup": {"model", "control", "allocation", "safety", "nodes", "sim", "sim_node", "bringup"},
}
CORE_LAYERS = ("model", "control", "allocation", "safety", "sim")
# bringup modules that work on files alone (analysis, maneuver files, reports, bag files): no ROS runtime
OFFLINE_MODULES = ("hexrotor_bringup.analysis", "hexrotor_bringup.maneuvers", "hexrotor_bringup.reporting",
                   "hexrotor_bringup.recording.bag_writer", "hexrotor_bringup.recording.bag_files",
                   "hexrotor_bringup.recording.types", "hexrotor_bringup.recording.session_metadata")
ROS_RUNTIME = ("rclpy", "rcl_interfaces", "rosgraph_msgs", "builtin_interfaces", "launch", "launch_ros",
               "geometry_msgs", "nav_msgs", "sensor_msgs", "std_msgs", "trajectory_msgs", "diagnostic_msgs",
               "hexrotor_msgs")


def layer_of(module: str) -> str | None:
    parts = module.split(".")
    if parts[0] == "hexrotor_control" and len(parts) > 1 and parts[1] in ("model", "control", "allocation", "safety", "nodes"):
        return parts[1]
    if parts[0] == "hexrotor_sim":
        return "sim_node" if module == "hexrotor_sim.simulator_node" else "sim"
    if parts[0] == "hexrotor_bringup":
        return "bringup"
    return None


def modules() -> dict[str, Path]:
    found = {}
    for package, directory in PACKAGE_DIRS.items():
        for path in sorted(directory.rglob("*.py")):
            rel = path.relative_to(directory.parent).with_suffix("")
            name = ".".join(rel.parts)
            found[name.removesuffix(".__init__")] = path
    return found


def _type_checking_lines(tree: ast.Module) -> set[int]:
    lines: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            for child in node.body:
                lines.update(range(child.lineno, (child.end_lineno or child.lineno) + 1))
    return lines


def imports_of(path: Path, known: set[str]) -> set[str]:
    """Every module imported by ``path`` (project modules resolved to the module, not the package)."""
    tree = ast.parse(path.read_text())
    skipped = _type_checking_lines(tree)
    targets: set[str] = set()
    for node in ast.walk(tree):
        if getattr(node, "lineno", None) in skipped:
            continue
        if isinstance(node, ast.Import):
            targets.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            for alias in node.names:
                candidate = f"{node.module}.{alias.name}"
                targets.add(candidate if candidate in known else node.module)
    return targets


def import_graph() -> dict[str, set[str]]:
    found = modules()
    known = set(found)
    return {name: imports_of(path, known) for name, path in found.items()}


def layering_violations(graph: dict[str, set[str]]) -> list[str]:
    problems = []
    for module, targets in sorted(graph.items()):
        layer = layer_of(module)
        if layer is None:  # package roots (hexrotor_control, hexrotor_control.model, ...) hold no code
            continue
        for target in sorted(targets):
            target_layer = layer_of(target)
            if target_layer is not None and target_layer not in ALLOWED[layer]:
                problems.append(f"{module} ({layer}) imports {target} ({target_layer})")
            top = target.split(".")[0]
            if layer in CORE_LAYERS and top in ROS_RUNTIME:
                problems.append(f"{module} ({layer}) imports the ROS runtime: {target}")
            if module.startswith(OFFLINE_MODULES) and top in ROS_RUNTIME:
                problems.append(f"{module} (offline) imports the ROS runtime: {target}")
    return problems


def import_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan), among project modules."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    cycles: list[list[str]] = []
    counter = [0]

    def visit(node: str) -> None:
        index[node] = low[node] = counter[0]
        counter[0] += 1
        stack.append(node)
        on_stack.add(node)
        for target in graph.get(node, ()):
            if target not in graph:
                continue
            if target not in index:
                visit(target)
                low[node] = min(low[node], low[target])
            elif target in on_stack:
                low[node] = min(low[node], index[target])
        if low[node] == index[node]:
            component = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.append(member)
                if member == node:
                    break
            if len(component) > 1 or node in graph.get(node, ()):
                cycles.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return cycles


def test_every_layer_has_modules() -> None:
    layers = {layer_of(name) for name in modules()}
    assert set(ALLOWED) <= layers


def test_no_module_imports_a_layer_above_it_and_the_core_never_imports_ros() -> None:
    assert layering_violations(import_graph()) == []


def test_there_are_no_import_circles() -> None:
    assert import_cycles(import_graph()) == []


def test_the_checks_catch_an_upward_import_and_a_circle() -> None:
    graph = {"hexrotor_control.model.frames": {"hexrotor_control.nodes.common", "rclpy"},
             "hexrotor_control.nodes.common": {"hexrotor_control.model.frames"}}
    problems = layering_violations(graph)
    assert "hexrotor_control.model.frames (model) imports hexrotor_control.nodes.common (nodes)" in problems
    assert "hexrotor_control.model.frames (model) imports the ROS runtime: rclpy" in problems
    assert import_cycles(graph) == [sorted(graph)]


@pytest.mark.parametrize("layer", CORE_LAYERS)
def test_core_modules_load_without_rclpy(layer: str) -> None:
    # A fresh interpreter, so nothing imported by other tests can hide an import.
    names = sorted(name for name in modules() if layer_of(name) == layer)
    script = (
        "import importlib, json, sys\n"
        "bad = {}\n"
        f"for name in {names!r}:\n"
        "    importlib.import_module(name)\n"
        "    loaded = sorted(m for m in sys.modules if m.split('.')[0] == 'rclpy')\n"
        "    if loaded: bad[name] = loaded[:3]; break\n"
        "print(json.dumps(bad))\n"
    )
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout.strip().splitlines()[-1]) == {}


def test_launch_file_starts_the_shared_node_set() -> None:
    # launch/launch_ros are not on PyPI, so the launch file cannot run here; it must at least
    # compile and build its nodes from the one node-set definition `hexrotor up` uses.
    source = (ROOT / "src/hexrotor_bringup/launch/hexrotor.launch.py").read_text()
    tree = ast.parse(source)
    imported = {alias.name for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)
                and node.module == "hexrotor_bringup.node_set" for alias in node.names}
    assert {"NODES", "params_files"} <= imported
    assert any(isinstance(node, ast.FunctionDef) and node.name == "generate_launch_description" for node in tree.body)


def test_the_module_map_in_docs_lists_every_module() -> None:
    text = (ROOT / "docs/architecture.md").read_text()
    section = text.split("## Module map", 1)[1].split("\n## ", 1)[0]
    listed = set(re.findall(r"^- `([\w/.]+\.py)`", section, flags=re.MULTILINE))
    actual = {str(path.relative_to(PACKAGE_DIRS[path.parts[len(ROOT.parts) + 1]].parent))
              for path in modules().values() if path.name != "__init__.py"}
    actual = {p.replace("hexrotor_control/", "", 1) if p.startswith("hexrotor_control/") else p for p in actual}
    actual.add("launch/hexrotor.launch.py")
    assert sorted(listed - actual) == [], "listed in docs/architecture.md but not in the tree"
    assert sorted(actual - listed) == [], "in the tree but missing from the module map of docs/architecture.md"
