"""The colcon build into the venv: ament index entries, share files and node launchers."""

from __future__ import annotations

import ast
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from ament_index_python.packages import (
    get_package_prefix,
    get_package_share_directory,
    get_packages_with_prefixes,
)

REPO_ROOT = Path(__file__).resolve().parents[1]


def _setup_py_dict(name: str) -> dict[str, str]:
    """A dict literal assigned at module level of setup.py (without running setup())."""
    tree = ast.parse((REPO_ROOT / "setup.py").read_text())
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(getattr(t, "id", None) == name for t in node.targets):
            return ast.literal_eval(node.value)
    raise AssertionError(f"setup.py has no {name}")


def _module_exists(target: str) -> bool:
    base = REPO_ROOT.joinpath(*target.split(":")[0].split("."))
    return base.with_suffix(".py").is_file() or (base / "__init__.py").is_file()


def test_ament_index_registers_both_packages() -> None:
    packages = get_packages_with_prefixes()
    assert "eda_ros" in packages and "eda_ros_msgs" in packages
    prefix = Path(get_package_prefix("eda_ros"))
    assert prefix == Path(get_package_prefix("eda_ros_msgs"))
    assert (prefix / "lib" / "eda_ros").is_dir()
    share = Path(get_package_share_directory("eda_ros"))
    assert (share / "package.xml").read_text() == (REPO_ROOT / "package.xml").read_text(), "stale build"
    for config in sorted((REPO_ROOT / "config").glob("*.yaml")):
        installed = share / "config" / config.name
        assert installed.is_file() and installed.read_text() == config.read_text(), (
            f"{installed} differs from the source: run scripts/setup.sh"
        )
    msgs_share = Path(get_package_share_directory("eda_ros_msgs"))
    assert (msgs_share / "msg" / "CartesianImpedance.msg").is_file()


def test_python_package_installed_with_urdf() -> None:
    prefix = Path(get_package_prefix("eda_ros"))
    site = prefix / "lib" / f"python{sys.version_info.major}.{sys.version_info.minor}" / "site-packages"
    urdf = site / "eda_ros" / "resources" / "urdf" / "iiwa14.urdf"
    assert urdf.is_file()
    assert (site / "eda_ros" / "resources" / "urdf" / "meshes" / "link_0.obj").is_file()


NODES = _setup_py_dict("NODES")


@pytest.mark.parametrize("exe", sorted(NODES))
def test_node_launcher(exe: str) -> None:
    """lib/eda_ros/<exe> exists iff its module does; it is executable, its shebang python imports it."""
    target = NODES[exe]
    launcher = Path(get_package_prefix("eda_ros")) / "lib" / "eda_ros" / exe
    if not _module_exists(target):
        assert not launcher.exists(), f"{launcher} installed but {target} does not exist"
        pytest.skip(f"{target} not written yet")
    assert launcher.is_file(), f"{launcher} missing: run scripts/setup.sh"
    assert os.access(launcher, os.X_OK)
    shebang = launcher.read_text().splitlines()[0]
    assert shebang.startswith("#!")
    python = shebang[2:].strip()
    assert os.access(python, os.X_OK), shebang
    module = target.split(":")[0]
    # imports the *installed* module (cwd outside the tree, no PYTHONPATH)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    result = subprocess.run(
        [python, "-c", f"import {module} as m; assert callable(m.{target.split(':')[1]})"],
        cwd="/", env=env, capture_output=True, text=True, timeout=120,
    )
    assert result.returncode == 0, result.stderr


def test_console_script_on_path() -> None:
    if not (REPO_ROOT / "eda_ros" / "cli.py").is_file():
        pytest.skip("eda_ros/cli.py not written yet")
    exe = shutil.which("eda-ros")
    assert exe is not None, "eda-ros not on PATH: source .venv/bin/activate"
    result = subprocess.run([exe, "--help"], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert "usage" in result.stdout.lower()


def test_the_cli_on_path_runs_the_console_script_beside_the_nodes() -> None:
    """<prefix>/bin/eda-ros runs <prefix>/lib/eda_ros/eda-ros (``ros2 run eda_ros eda-ros``), even with
    no environment at all."""
    prefix = Path(get_package_prefix("eda_ros"))
    assert os.access(prefix / "lib" / "eda_ros" / "eda-ros", os.X_OK)
    result = subprocess.run([str(prefix / "bin" / "eda-ros"), "--help"], env={}, cwd="/",
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert "usage: eda-ros" in result.stdout
