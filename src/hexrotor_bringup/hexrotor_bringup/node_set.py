"""The hexrotor node set: which executables, with which parameter files and arguments.

One definition, used by the ROS launch file (`ros2 launch hexrotor_bringup hexrotor.launch.py`) and
by `hexrotor up` (the bare-mode equivalent), so both start the same nodes the same way.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from hexrotor_control.model.params import airframe_path, config_dir


@dataclass(frozen=True)
class NodeSpec:
    package: str
    executable: str
    name: str
    config_files: tuple[str, ...]  # under config/, after the airframe file


NODES: tuple[NodeSpec, ...] = (
    NodeSpec("hexrotor_sim", "simulator", "simulator", ("simulation.yaml",)),
    NodeSpec("hexrotor_control", "position_controller", "position_controller", ("control.yaml",)),
    NodeSpec("hexrotor_control", "attitude_controller", "attitude_controller", ("control.yaml",)),
    NodeSpec("hexrotor_control", "allocator", "allocator", ("allocator.yaml",)),
)
NODE_NAMES: tuple[str, ...] = tuple(spec.name for spec in NODES)


def params_files(spec: NodeSpec, airframe: str = "paper_hexrotor", extra: tuple[str, ...] = ()) -> list[Path]:
    """Airframe first, then the node's own config files, then the user's (later ones win)."""
    files = [airframe_path(airframe), *(config_dir() / name for name in spec.config_files)]
    files += [Path(f) for f in extra]
    for path in files:
        if not path.is_file():
            raise FileNotFoundError(f"parameter file not found: {path}")
    return files


def ros_arguments(spec: NodeSpec, namespace: str, files: list[Path], overrides: dict[str, str]) -> list[str]:
    """``--ros-args`` for one node: params files, namespace, ``-p name:=value`` overrides."""
    args = ["--ros-args", "-r", f"__ns:={namespace}"]
    for path in files:
        args += ["--params-file", str(path)]
    for name, value in overrides.items():
        args += ["-p", f"{name}:={value}"]
    return args


def select(names: list[str] | None) -> tuple[NodeSpec, ...]:
    if not names:
        return NODES
    unknown = sorted(set(names) - set(NODE_NAMES))
    if unknown:
        raise ValueError(f"unknown node(s) {', '.join(unknown)}; the set is {', '.join(NODE_NAMES)}")
    return tuple(spec for spec in NODES if spec.name in names)
