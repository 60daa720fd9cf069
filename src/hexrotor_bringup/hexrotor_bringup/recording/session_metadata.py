"""What flew, as stored in a bag: node parameters, the airframe file, the source revision (no rclpy).

In the MCAP file: the attachment ``parameters.yaml`` (``{node_name: {parameter: value}}``, every
node of the namespace, fetched through its parameter services once the nodes are discovered),
the attachment ``airframe.yaml`` (the file given to ``hexrotor record --airframe``, verbatim), and
the metadata record ``hexrotor`` with the same string map as metadata.yaml ``custom_data``:
``hexrotor.git_revision`` (``git rev-parse HEAD`` of the source tree, ``unknown`` outside a git
checkout), ``hexrotor.git_dirty`` (``true``/``false``/``unknown``: uncommitted changes to tracked
files), ``hexrotor.airframe`` (name, or ``unknown`` without ``--airframe``), ``hexrotor.namespace``
and ``hexrotor.command_line``. :func:`read_session_metadata` reads them back.
"""
from __future__ import annotations

import subprocess
from pathlib import Path
from typing import Any, Mapping

import yaml

from hexrotor_bringup.recording import bag_files

PARAMETERS_ATTACHMENT = "parameters.yaml"
AIRFRAME_ATTACHMENT = "airframe.yaml"
UNKNOWN = "unknown"
_SOURCE_DIR = Path(__file__).resolve().parent


def _git(directory: Path, *args: str) -> str | None:
    try:
        done = subprocess.run(["git", "-C", str(directory), *args], capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return done.stdout.strip() if done.returncode == 0 else None


def source_git_revision(directory: Path = _SOURCE_DIR) -> str:
    """``git rev-parse HEAD`` of the checkout holding ``directory`` (this source tree); ``unknown`` if none."""
    return _git(directory, "rev-parse", "HEAD") or UNKNOWN


def source_git_dirty(directory: Path = _SOURCE_DIR) -> str:
    """``true`` if tracked files have uncommitted changes, ``false`` if not, ``unknown`` outside git."""
    status = _git(directory, "status", "--porcelain", "--untracked-files=no")
    return UNKNOWN if status is None else ("true" if status else "false")


def resolve_airframe(name_or_file: str) -> Path:
    """The airframe file for ``--airframe``: a name in ``config/airframes`` or a path."""
    from hexrotor_control.model.params import airframe_path

    path = Path(name_or_file) if Path(name_or_file).is_file() else airframe_path(name_or_file)
    if not path.is_file():
        raise FileNotFoundError(f"airframe {name_or_file!r}: no such file {path} "
                                "(give a name from config/airframes or a path to an airframe file)")
    return path


def session_custom_data(namespace: str, airframe: str | None, command_line: str) -> dict[str, str]:
    """The ``custom_data`` of a recorded session (see the module docstring for the keys)."""
    return {
        "hexrotor.git_revision": source_git_revision(),
        "hexrotor.git_dirty": source_git_dirty(),
        "hexrotor.airframe": Path(airframe).stem if airframe else UNKNOWN,
        "hexrotor.namespace": namespace,
        "hexrotor.command_line": command_line,
    }


def plain_value(value: Any) -> Any:
    """A parameter value as plain YAML data (lists for arrays of any kind)."""
    if isinstance(value, (str, bool, int, float)) or value is None:
        return value
    if isinstance(value, (bytes, bytearray)):
        return list(value)
    if hasattr(value, "tolist"):
        return value.tolist()
    return [plain_value(v) for v in value]


def parameters_yaml(parameters: Mapping[str, Mapping[str, Any]]) -> bytes:
    """``parameters.yaml``: ``{node_name: {parameter: value}}``, names sorted."""
    tree = {node: {name: plain_value(v) for name, v in sorted(values.items())}
            for node, values in sorted(parameters.items())}
    dumper = getattr(yaml, "CSafeDumper", yaml.SafeDumper)  # libyaml when there: the recorder is busy meanwhile
    return yaml.dump(tree, Dumper=dumper, sort_keys=False, default_flow_style=None).encode()


def read_session_metadata(bag_path: str | Path) -> dict[str, Any]:
    """What flew, from a bag directory or its .mcap file (complete or cut short).

    Returns ``{"parameters": {node: {param: value}} ({} if none were stored), "airframe_yaml": str | None,
    "custom_data": {key: value}}``.
    """
    scan = bag_files.scan_bag(bag_path)
    bag_dir = bag_files.bag_directory(bag_path)
    info = bag_files.read_metadata_file(bag_dir) if bag_dir else None
    params = scan.attachment(PARAMETERS_ATTACHMENT)
    airframe = scan.attachment(AIRFRAME_ATTACHMENT)
    return {
        "parameters": (yaml.safe_load(params.data) or {}) if params else {},
        "airframe_yaml": airframe.data.decode() if airframe else None,
        "custom_data": bag_files.custom_data_of(scan, info),
    }
