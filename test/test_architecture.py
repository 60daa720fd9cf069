"""Structure rules: the math core never imports rclpy; only *_node modules and tools may."""
from __future__ import annotations

import json
import pkgutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = {"hexrotor_control": ROOT / "src/hexrotor_control/hexrotor_control",
            "hexrotor_sim": ROOT / "src/hexrotor_sim/hexrotor_sim"}


def core_modules() -> list[str]:
    names = []
    for package, path in PACKAGES.items():
        for info in pkgutil.iter_modules([str(path)]):
            short = info.name
            if short.endswith("_node") or short.startswith("ros_"):
                continue
            names.append(f"{package}.{short}")
    return sorted(names)


def test_there_is_a_core_to_check() -> None:
    assert "hexrotor_control.airframe" in core_modules()
    assert "hexrotor_control.effectiveness" in core_modules()


def test_core_modules_do_not_import_rclpy() -> None:
    # A fresh interpreter per check, so nothing imported by other tests can hide an import.
    script = (
        "import importlib, json, sys\n"
        "bad = {}\n"
        f"for name in {core_modules()!r}:\n"
        "    importlib.import_module(name)\n"
        "    loaded = sorted(m for m in sys.modules if m == 'rclpy' or m.startswith('rclpy.'))\n"
        "    if loaded: bad[name] = loaded[:3]; break\n"
        "print(json.dumps(bad))\n"
    )
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout.strip().splitlines()[-1]) == {}


def test_launch_file_starts_the_shared_node_set() -> None:
    # launch/launch_ros are not on PyPI, so the launch file cannot run here; it must at least
    # compile and build its nodes from the one node-set definition `hexrotor up` uses.
    import ast

    source = (ROOT / "src/hexrotor_sim/launch/hexrotor.launch.py").read_text()
    tree = ast.parse(source)
    imported = {alias.name for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)
                and node.module == "hexrotor_control.node_set" for alias in node.names}
    assert {"NODES", "params_files"} <= imported
    assert any(isinstance(node, ast.FunctionDef) and node.name == "generate_launch_description" for node in tree.body)
