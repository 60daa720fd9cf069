"""hexrotor_bringup: launch files, the node set, the `hexrotor` command, flight drivers, offline analysis."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE = "hexrotor_bringup"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/launch", sorted(glob("launch/*.py"))),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="hexrotor maintainers",
    maintainer_email="maintainers@hexrotor.dev",
    description="hexrotor node set, launch files, the hexrotor command and offline analysis",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "hexrotor = hexrotor_bringup.cli.main:main",
        ],
    },
)
