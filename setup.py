"""Build script of the eda_ros ament_python package (the repository root).

Built by colcon (``scripts/setup.sh`` or plain ``colcon build`` in the repository root, see README).
The usual ament_python layout: every executable is a ``console_scripts`` entry point, which
``setup.cfg`` installs into ``<prefix>/lib/eda_ros/``, where ``ros2 run eda_ros <executable>`` looks
for it, with the interpreter that runs this build as shebang (the venv python in our setup). The CLI
is one of them; ``bin/eda-ros`` (a data file) runs it from ``<prefix>/bin``, on PATH
(docs/building.md).
"""

from __future__ import annotations

import glob
import os

from setuptools import find_packages, setup

PACKAGE = "eda_ros"
HERE = os.path.dirname(os.path.abspath(__file__))

# The one list of ROS node executables: executable name -> "module:function".
# An entry is installed only when its module file exists at build time.
NODES = {
    "sim_bridge": "sim_bridge.node:main",
    "impedance_controller": "eda_ros.nodes.impedance_controller:main",
    "primitive_sequencer": "eda_ros.nodes.primitive_sequencer:main",
    "trial_recorder": "eda_ros.nodes.trial_recorder:main",
    "trial_visualizer": "eda_ros.nodes.trial_visualizer:main",
}

# The command line interface; also on PATH (``<prefix>/bin``) after ``source .venv/bin/activate``.
CONSOLE_SCRIPTS = {
    "eda-ros": "eda_ros.cli:main",
}


def _module_exists(target: str) -> bool:
    module = target.split(":", 1)[0]
    base = os.path.join(HERE, *module.split("."))
    return os.path.isfile(base + ".py") or os.path.isfile(os.path.join(base, "__init__.py"))


def available_nodes() -> dict[str, str]:
    """Entries of NODES whose module exists in this source tree."""
    return {name: target for name, target in NODES.items() if _module_exists(target)}


def _data_files() -> list[tuple[str, list[str]]]:
    files = [
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
        ("bin", ["bin/eda-ros"]),
    ]
    configs = sorted(glob.glob("config/*.yaml") + glob.glob("config/*.rviz") + glob.glob("config/*.json"))
    if configs:
        files.append(("share/" + PACKAGE + "/config", configs))
    launch_files = sorted(glob.glob("launch/*.launch.py"))  # ros2 launch eda_ros <file>
    if launch_files:
        files.append(("share/" + PACKAGE + "/launch", launch_files))
    return files


def _package_data() -> list[str]:
    root = os.path.join(HERE, PACKAGE)
    found = []
    for path in glob.glob(os.path.join(root, "resources", "urdf", "**", "*"), recursive=True):
        if os.path.isfile(path):
            found.append(os.path.relpath(path, root))
    return sorted(found)


setup(
    name=PACKAGE,
    version="0.1.0",
    description="Elementary Dynamic Actions impedance control for a KUKA iiwa 14 (ROS 2 Jazzy, PyBullet)",
    license="Apache-2.0",
    maintainer="eda_ros maintainers",
    maintainer_email="maintainers@eda-ros.example.com",
    python_requires=">=3.11",
    packages=find_packages(include=["eda_ros", "eda_ros.*", "sim_bridge", "sim_bridge.*"]),
    package_data={PACKAGE: _package_data()},
    data_files=_data_files(),
    zip_safe=False,
    entry_points={
        "console_scripts": [
            f"{name} = {target}" for name, target in {**available_nodes(), **CONSOLE_SCRIPTS}.items()
        ],
    },
)
