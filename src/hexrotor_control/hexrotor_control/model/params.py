"""Read ROS 2 parameter files (``/**: ros__parameters: ...``) without rclpy.

Nested mappings are flattened to the dotted names ROS 2 itself gives them
(``airframe: {mass: 5}`` -> ``airframe.mass``), so a node that declares
``airframe.mass`` and a tool that reads the file see the same names.
"""
from __future__ import annotations

import os
import re
from pathlib import Path
from typing import Any, Mapping

import yaml


class _ParamsLoader(yaml.SafeLoader):
    """YAML as ROS 2's parameter-file parser reads it: ``5e-05`` is a float (YAML 1.2), not the
    string PyYAML's YAML 1.1 rules make of an exponent without a dot."""


_ParamsLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"),
)


class ParamsFileError(ValueError):
    """A parameter file that cannot be read or has no ``ros__parameters``."""


def flatten(tree: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Flatten nested mappings into ``a.b.c`` keys (ROS 2 parameter naming)."""
    flat: dict[str, Any] = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            flat.update(flatten(value, name + "."))
        else:
            flat[name] = value
    return flat


def read_params_file(path: str | Path, node_name: str | None = None) -> dict[str, Any]:
    """Return the flattened parameters of ``path`` that apply to ``node_name``.

    Sections are merged in the order ROS 2 applies them: the ``/**`` wildcard
    first, then a section naming the node (with or without a namespace).
    """
    path = Path(path)
    try:
        document = yaml.load(path.read_text(), Loader=_ParamsLoader)
    except FileNotFoundError:
        raise ParamsFileError(f"{path}: no such parameter file") from None
    except yaml.YAMLError as exc:
        raise ParamsFileError(f"{path}: not valid YAML: {exc}") from None
    if not isinstance(document, Mapping):
        raise ParamsFileError(f"{path}: expected a mapping of node names to 'ros__parameters'")
    merged: dict[str, Any] = {}
    sections = [k for k in document if k in ("/**", "**")]
    if node_name:
        sections += [k for k in document if k.strip("/").split("/")[-1] == node_name]
    if not sections:
        sections = list(document)[:1]
    for section in sections:
        body = document[section]
        if not isinstance(body, Mapping) or "ros__parameters" not in body:
            raise ParamsFileError(f"{path}: section '{section}' has no 'ros__parameters'")
        merged.update(flatten(body["ros__parameters"] or {}))
    return merged


PACKAGE = "hexrotor_control"


def config_dir() -> Path:
    override = os.environ.get("HEXROTOR_CONFIG_DIR")
    if override:
        return Path(override)
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

        try:
            share = Path(get_package_share_directory(PACKAGE)) / "config"
            if share.is_dir():
                return share
        except (PackageNotFoundError, OSError):  # OSError: AMENT_PREFIX_PATH unset
            pass
    except ImportError:
        pass
    return Path(__file__).resolve().parents[3] / "config"


def airframe_path(name: str = "paper_hexrotor") -> Path:
    """A shipped airframe by name (``paper_hexrotor``) or a path as given."""
    if name.endswith((".yaml", ".yml")) or os.sep in name:
        return Path(name)
    return config_dir() / "airframes" / f"{name}.yaml"


def default_airframe_path() -> Path:
    return airframe_path("paper_hexrotor")
