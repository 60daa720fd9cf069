"""hexrotor_control: math core + controller/allocator/bridge nodes + the `hexrotor` tool."""
from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = "hexrotor_control"
HERE = Path(__file__).resolve().parent


def config_files() -> list[tuple[str, list[str]]]:
    """Install the repository's config/ tree (symlinked here) into share/<pkg>/config."""
    groups: dict[str, list[str]] = {}
    for path in sorted((HERE / "config").rglob("*.yaml")):
        rel = path.relative_to(HERE)
        groups.setdefault(f"share/{PACKAGE}/{rel.parent}", []).append(str(rel))
    return sorted(groups.items())


setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        *config_files(),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="hexrotor maintainers",
    maintainer_email="maintainers@hexrotor.dev",
    description="hexrotor math core, controller and allocator nodes, and the hexrotor tool",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "hexrotor = hexrotor_control.cli:main",
            "position_controller = hexrotor_control.position_controller_node:main",
            "attitude_controller = hexrotor_control.attitude_controller_node:main",
            "allocator = hexrotor_control.allocator_node:main",
        ],
    },
)
