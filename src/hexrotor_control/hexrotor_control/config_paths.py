"""Where the shipped ``config/`` files are, without rclpy.

Order: ``$HEXROTOR_CONFIG_DIR``; the installed share directory of
``hexrotor_control`` (ament index, as ``ros2 run`` and launch files see it);
the source tree's ``config/`` (tests run from a checkout).
"""
from __future__ import annotations

import os
from pathlib import Path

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
