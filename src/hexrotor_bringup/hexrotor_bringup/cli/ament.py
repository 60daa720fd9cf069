"""What every ``hexrotor`` subcommand shares: the user-facing error, and executables found through the ament index as ``ros2 run`` finds them."""
from __future__ import annotations

import os


class CliError(Exception):
    """A user-facing error: printed as one line, exit status 2."""


def package_executables(package: str) -> tuple[str, list[str]]:
    """``(lib_dir, names)``: the executables in ``<prefix>/lib/<package>`` (what ``ros2 run`` sees)."""
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix

    try:
        prefix = get_package_prefix(package)
    except PackageNotFoundError:
        raise CliError(f"Package '{package}' not found (is the workspace sourced? source ros2_ws/activate)") from None
    except (OSError, ValueError) as exc:  # AMENT_PREFIX_PATH unset
        raise CliError(f"cannot search the ament index: {exc} (source ros2_ws/activate)") from None
    lib_dir = os.path.join(prefix, "lib", package)
    if not os.path.isdir(lib_dir):
        return lib_dir, []
    names = sorted(
        name for name in os.listdir(lib_dir)
        if os.path.isfile(os.path.join(lib_dir, name)) and os.access(os.path.join(lib_dir, name), os.X_OK)
    )
    return lib_dir, names


def find_executable(package: str, executable: str) -> str:
    """Locate ``lib/<package>/<executable>`` under the package's ament prefix, as ``ros2 run``."""
    lib_dir, names = package_executables(package)
    if executable not in names:
        known = ", ".join(names) or "none"
        raise CliError(f"No executable '{executable}' found in package '{package}' (executables: {known})")
    return os.path.join(lib_dir, executable)
