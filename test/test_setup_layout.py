"""The installed layout is what a ROS 2 user expects, the core is ROS-free, and the code is lint-clean."""

from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

from ament_index_python.packages import get_package_prefix, get_package_share_directory

REPO = Path(__file__).resolve().parents[1]
INSTALL = REPO / "install"


def console_scripts() -> list[str]:
    """The console-script names declared in setup.py's CONSOLE_SCRIPTS list."""
    tree = ast.parse((REPO / "setup.py").read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Assign) and getattr(node.targets[0], "id", "") == "CONSOLE_SCRIPTS":
            return [ast.literal_eval(element).split("=")[0].strip() for element in node.value.elts]
    raise AssertionError("setup.py has no CONSOLE_SCRIPTS list")


def test_every_console_script_is_installed_under_lib_for_ros2_run() -> None:
    scripts = console_scripts()
    assert "bt-learn" in scripts
    lib = INSTALL / "bt_learner_ros" / "lib" / "bt_learner_ros"
    for name in scripts:
        path = lib / name
        assert path.is_file() and os.access(path, os.X_OK), f"{path} missing or not executable"
        module = next(line for line in (REPO / "setup.py").read_text().splitlines() if f'"{name} =' in line)
        target = module.split("=")[1].split(":")[0].strip()
        assert (REPO / (target.replace(".", "/") + ".py")).is_file(), f"{name} points to missing module {target}"


def test_packages_are_registered_in_the_ament_index_with_share_files() -> None:
    assert Path(get_package_prefix("bt_learner_ros")) == INSTALL / "bt_learner_ros"
    assert Path(get_package_prefix("bt_learner_msgs")) == INSTALL / "bt_learner_msgs"
    share = Path(get_package_share_directory("bt_learner_ros"))
    assert (share / "package.xml").read_text() == (REPO / "package.xml").read_text()
    shipped = sorted(p.name for p in (REPO / "config").glob("*.yaml"))
    installed = sorted(p.name for p in (share / "config").glob("*.yaml"))
    assert installed == shipped
    msgs_share = Path(get_package_share_directory("bt_learner_msgs"))
    assert (msgs_share / "action" / "ExecuteSkill.action").is_file()
    assert (msgs_share / "msg" / "FeatureFrame.msg").is_file()


def test_installed_bt_learn_runs() -> None:
    result = subprocess.run([str(INSTALL / "bt_learner_ros" / "lib" / "bt_learner_ros" / "bt-learn"), "--help"],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    assert "usage: bt-learn" in result.stdout


CORE_IMPORT_CHECK = r"""
import importlib, pkgutil, sys
sys.modules["rclpy"] = None            # import rclpy -> ImportError
sys.modules["bt_learner_msgs"] = None  # and the generated messages
import bt_learner_ros
names = [m.name for m in pkgutil.walk_packages(bt_learner_ros.__path__, "bt_learner_ros.")
         if not m.name.startswith(("bt_learner_ros.nodes", "bt_learner_ros.demo"))]
for name in names:
    importlib.import_module(name)
leaked = [m for m in sys.modules if m.startswith(("rclpy.", "bt_learner_msgs.", "rosidl"))]
print(len(names), "core modules;", "leaked:", leaked)
sys.exit(1 if leaked else 0)
"""


def test_core_imports_with_rclpy_made_unimportable() -> None:
    result = subprocess.run([sys.executable, "-c", CORE_IMPORT_CHECK], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr
    count = int(result.stdout.split()[0])
    assert count >= 6, result.stdout


def test_nodes_package_really_needs_rclpy() -> None:
    """The check above can fail: importing a node module with rclpy blocked raises ImportError."""
    code = ('import sys; sys.modules["rclpy"] = None; sys.modules["bt_learner_msgs"] = None\n'
            'try:\n import bt_learner_ros.nodes.conversions\nexcept ImportError: sys.exit(0)\nsys.exit(1)')
    assert subprocess.run([sys.executable, "-c", code], timeout=60).returncode == 0


def test_ruff_lint_is_clean() -> None:
    paths = ["bt_learner_ros", "test", "benchmarks", "scripts", "launch"]
    result = subprocess.run([sys.executable, "-m", "ruff", "check", *paths], cwd=REPO, capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr


def test_bootstrap_explains_a_missing_cmake_in_one_line(tmp_path: Path) -> None:
    import shutil

    bin_dir = tmp_path / "bin"  # a PATH with Python and the shell tools, but no CMake
    bin_dir.mkdir()
    for tool in ("python3.11", "dirname", "mkdir", "cat", "sha256sum", "cut"):
        found = shutil.which(tool)
        if found:
            (bin_dir / tool).symlink_to(found)
    result = subprocess.run(["/bin/bash", str(REPO / "scripts" / "bootstrap.sh")], capture_output=True, text=True,
                            env={"PATH": str(bin_dir), "HOME": str(tmp_path)}, timeout=60)
    assert result.returncode == 1
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("bootstrap: error: CMake is needed"), result.stderr
