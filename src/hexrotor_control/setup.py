"""hexrotor_control: the runtime on the vehicle - model, control, allocation and the controller/allocator nodes."""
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
    description="hexrotor model, control laws, allocation, and the controller and allocator nodes",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "position_controller = hexrotor_control.nodes.position_controller:main",
            "attitude_controller = hexrotor_control.nodes.attitude_controller:main",
            "allocator = hexrotor_control.nodes.allocator:main",
        ],
    },
)
