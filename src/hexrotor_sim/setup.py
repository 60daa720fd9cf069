"""hexrotor_sim: dynamics core + simulator node + the in-process closed loop."""
from setuptools import find_packages, setup

PACKAGE = "hexrotor_sim"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="hexrotor maintainers",
    maintainer_email="maintainers@hexrotor.dev",
    description="hexrotor dynamics core and simulator node",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "simulator = hexrotor_sim.simulator_node:main",
        ],
    },
)
