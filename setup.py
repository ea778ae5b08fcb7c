"""ament_python package flexrbo_ros (setuptools).

Built by `colcon build` in a ROS 2 Jazzy workspace, or installed editable into the
project's .venv by `make setup`. The interface package flexrbo_interfaces lives in
msg_defs/ and is built separately (ament_cmake).
"""

from glob import glob
import os
import re

from setuptools import find_namespace_packages, setup

package_name = "flexrbo_ros"
here = os.path.dirname(os.path.abspath(__file__))


def _version() -> str:
    with open(os.path.join(here, package_name, "__init__.py"), encoding="utf-8") as f:
        return re.search(r'^__version__\s*=\s*"([^"]+)"', f.read(), re.M).group(1)


def _files(pattern: str) -> list[str]:
    # relative paths (setuptools wants them); empty folders give an empty list
    return sorted(p for p in glob(pattern) if os.path.isfile(p))


setup(
    name=package_name,
    version=_version(),
    # namespace discovery: a subpackage without __init__.py (e.g. flexrbo_ros/model) is
    # still installed by a plain (non-editable) `colcon build`
    packages=find_namespace_packages(include=[package_name, package_name + ".*"],
                                     exclude=["*.__pycache__"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", _files("config/*.yaml")),
        ("share/" + package_name + "/launch", _files("launch/*.py")),
    ],
    install_requires=["setuptools", "numpy", "scipy", "pymoo", "matplotlib", "pyyaml", "tqdm"],
    zip_safe=True,
    maintainer="flexrbo maintainers",
    maintainer_email="flexrbo@example.com",
    description="Reliability-based design optimisation of a one-link flexible "
    "manipulator and its ROS 2 node suite",
    license="Apache-2.0",
    python_requires=">=3.10",
    extras_require={"test": ["pytest"]},
    entry_points={
        "console_scripts": [
            "flexrbo = flexrbo_ros.cli.main:main",
            "simulator_node = flexrbo_ros.nodes.simulator_node:main",
            "reliability_node = flexrbo_ros.nodes.reliability_node:main",
            "optimiser_node = flexrbo_ros.nodes.optimiser_node:main",
        ],
    },
)
