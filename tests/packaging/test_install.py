"""The installed project: the `flexrbo` console script, the built interfaces from a
plain .venv/bin/python (nothing sourced), and the colcon install/ tree when sourced.

The last three check what `make setup` leaves (they skip under an interpreter that is
not the project's .venv, e.g. a full ROS 2 install running `colcon test`).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

import flexrbo_ros

ROOT = Path(__file__).resolve().parents[2]
IN_PROJECT_VENV = (Path(sys.prefix) / ".flexrbo-setup").is_dir()
needs_project_venv = pytest.mark.skipif(
    not IN_PROJECT_VENV, reason="checks what `make setup` builds into .venv and install/")


def _flexrbo() -> str:
    """The console script of this interpreter's environment (.venv/bin/flexrbo)."""
    exe = Path(sys.executable).parent / "flexrbo"
    if exe.is_file():
        return str(exe)
    found = shutil.which("flexrbo")
    if found:
        return found
    for prefix in filter(None, os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)):
        exe = Path(prefix) / "lib" / "flexrbo_ros" / "flexrbo"  # colcon-built (ros2 run)
        if exe.is_file():
            return str(exe)
    pytest.fail(f"no 'flexrbo' console script next to {sys.executable}, on PATH or in a "
                "sourced ROS workspace: run `make setup`")


def _plain_env(**extra: str) -> dict[str, str]:
    """A fresh shell's environment: nothing sourced, no LD_LIBRARY_PATH, localhost DDS."""
    env = {"HOME": os.environ.get("HOME", "/root"), "PATH": "/usr/bin:/bin", "LANG": "C.UTF-8",
           "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
           "ROS_DOMAIN_ID": os.environ.get("ROS_DOMAIN_ID", "0"),
           "ROS_LOG_DIR": tempfile.mkdtemp(prefix="flexrbo-test-roslog-")}
    env.update(extra)
    return env


def test_console_script_help():
    r = subprocess.run([_flexrbo(), "--help"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("usage: flexrbo")
    assert "--version" in r.stdout


def test_console_script_version():
    r = subprocess.run([_flexrbo(), "--version"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == f"flexrbo {flexrbo_ros.__version__}"


NODE_SCRIPT = r"""
import rclpy
from rclpy.action import ActionServer
from rclpy.node import Node
from flexrbo_interfaces.action import Optimise
from flexrbo_interfaces.msg import Design, TipState
from flexrbo_interfaces.srv import EvaluateReliability
import flexrbo_interfaces, flexrbo_ros
rclpy.init()
try:
    node = Node("flexrbo_plain_venv_check")
    node.create_publisher(TipState, "tip_state", 10).publish(TipState(hub_angle=0.5))
    node.create_service(EvaluateReliability, "evaluate_reliability", lambda req, res: res)
    ActionServer(node, Optimise, "optimise", lambda goal: Optimise.Result())
    print("NODE", node.get_fully_qualified_name())
    print("IFACE", flexrbo_interfaces.__file__)
    print("PKG", flexrbo_ros.__file__)
    node.destroy_node()
finally:
    rclpy.shutdown()
"""


@needs_project_venv
def test_plain_venv_python_creates_node_with_interfaces():
    """`.venv/bin/python` in a fresh shell: rclpy, a node, flexrbo_interfaces types."""
    r = subprocess.run([sys.executable, "-c", NODE_SCRIPT], env=_plain_env(), cwd=tempfile.gettempdir(),
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    out = dict(line.split(" ", 1) for line in r.stdout.splitlines() if " " in line)
    assert out["NODE"] == "/flexrbo_plain_venv_check"
    assert out["IFACE"].startswith(str(ROOT / "install" / "flexrbo_interfaces"))
    assert out["PKG"] == str(ROOT / "flexrbo_ros" / "__init__.py")  # the editable install


@needs_project_venv
def test_sourced_install_tree():
    """`source install/setup.bash` use: the colcon-built packages, nothing else sourced."""
    script = (
        "set -e; source install/setup.bash; "
        "printf 'AMENT %s\\n' \"$AMENT_PREFIX_PATH\"; "
        f"'{sys.executable}' -c 'import flexrbo_interfaces.msg as m, flexrbo_ros; "
        "print(\"IFACE\", m.__file__); print(\"PKG\", flexrbo_ros.__file__)'; "
        "install/flexrbo_ros/lib/flexrbo_ros/flexrbo --version"
    )
    r = subprocess.run(["bash", "-c", script], env=_plain_env(), cwd=ROOT,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    lines = r.stdout.splitlines()
    out = dict(line.split(" ", 1) for line in lines if " " in line)
    assert str(ROOT / "install" / "flexrbo_ros") in out["AMENT"].split(":")
    assert str(ROOT / "install" / "flexrbo_interfaces") in out["AMENT"].split(":")
    assert out["IFACE"].startswith(str(ROOT / "install" / "flexrbo_interfaces"))
    assert out["PKG"].endswith(os.path.join("flexrbo_ros", "__init__.py"))
    assert lines[-1] == f"flexrbo {flexrbo_ros.__version__}"


@needs_project_venv
def test_colcon_finds_both_packages():
    """`colcon build` in the repository root builds flexrbo_interfaces and flexrbo_ros."""
    colcon = Path(sys.executable).parent / "colcon"
    r = subprocess.run([str(colcon), "list", "--names-only", "--topological-order"],
                       env=_plain_env(), cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["flexrbo_interfaces", "flexrbo_ros"]


def test_distribution_holds_every_module(tmp_path):
    """A plain (non-editable) build, as `colcon build` in a ROS workspace makes it,
    installs every module of flexrbo_ros, also of subpackages without __init__.py."""
    import zipfile

    src = tmp_path / "src"
    src.mkdir()
    for name in ("setup.py", "setup.cfg", "package.xml"):
        shutil.copy(ROOT / name, src / name)
    shutil.copytree(ROOT / "resource", src / "resource")
    shutil.copytree(ROOT / "flexrbo_ros", src / "flexrbo_ros",
                    ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation",
                        "--use-pep517", "-q", "-w", str(tmp_path / "dist"), str(src)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    (wheel,) = (tmp_path / "dist").glob("flexrbo_ros-*.whl")
    in_wheel = {n for n in zipfile.ZipFile(wheel).namelist() if n.endswith(".py")}
    in_source = {p.relative_to(src).as_posix() for p in (src / "flexrbo_ros").rglob("*.py")}
    assert in_source - in_wheel == set()
