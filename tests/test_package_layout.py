"""`colcon build` of the package gives `ros2 run awd_sim <node>` executables that start."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from awd_sim.launcher import pick_domain_id

ROOT = Path(__file__).resolve().parent.parent
NODES = ("driver", "powertrain", "awd_module", "awd_controller", "chassis", "recorder")
COLCON = Path(sys.executable).parent / "colcon"


@pytest.fixture(scope="module")
def install(tmp_path_factory) -> Path:
    """A colcon build of a copy of the source tree (the checkout itself stays untouched)."""
    base = tmp_path_factory.mktemp("colcon")
    src = base / "src" / "awd_sim"
    skip = shutil.ignore_patterns(".venv", ".git", "out", "build", "install", "log", "__pycache__", "*.egg-info")
    shutil.copytree(ROOT, src, ignore=skip)
    proc = subprocess.run(
        [str(COLCON), "build", "--paths", str(src), "--build-base", "build", "--install-base", "install"],
        cwd=base,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    # ament_python, not a plain python package: colcon-ros read package.xml (a rejected maintainer
    # email would make it fall back silently) and ran the ament_python steps
    assert (base / "install" / "awd_sim" / "share" / "awd_sim" / "package.xml").is_file()
    assert (base / "install" / "awd_sim" / "share" / "colcon-core" / "packages" / "awd_sim").is_file()
    return base / "install"


def in_install(install: Path, command: str, **env: str) -> subprocess.CompletedProcess:
    """Run ``command`` in bash with the install's setup sourced (AMENT_PREFIX_PATH keeps the venv)."""
    environ = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH",)}
    environ.update(AMENT_PREFIX_PATH=sys.prefix, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", **env)
    script = f". {install}/setup.sh && {command}"
    return subprocess.run(
        ["bash", "-c", script], cwd=install.parent, env=environ, capture_output=True, text=True, timeout=120
    )


def test_install_has_bash_setup_scripts_that_source(install):
    """colcon-bash (requirements-dev.txt) writes the bash setup next to the sh one; sourcing it finds the package."""
    assert (install / "local_setup.bash").is_file() and (install / "setup.bash").is_file()
    environ = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "AMENT_PREFIX_PATH")}
    proc = subprocess.run(
        ["bash", "-c", f"source {install}/local_setup.bash && echo $AMENT_PREFIX_PATH"],
        env=environ,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 0, proc.stderr
    assert str(install / "awd_sim") in proc.stdout.splitlines()[0]


def test_install_has_ament_index_marker_share_data_and_launch_file(install):
    share = install / "awd_sim" / "share"
    assert (share / "ament_index" / "resource_index" / "packages" / "awd_sim").is_file()
    assert (share / "awd_sim" / "msg_conventions" / "signals.yaml").is_file()
    assert (share / "awd_sim" / "params" / "ice_suv.yaml").is_file()
    assert (share / "awd_sim" / "params" / "scenarios" / "ice_slalom_4wd.yaml").is_file()
    launch = share / "awd_sim" / "launch" / "awd_sim.launch.py"
    compile(launch.read_text(), str(launch), "exec")  # full ROS 2 needed to run it; it must at least parse


def test_every_node_executable_is_installed_in_lib_awd_sim_and_prints_help(install):
    lib = install / "awd_sim" / "lib" / "awd_sim"
    for node in NODES:
        exe = lib / node
        assert exe.is_file() and os.access(exe, os.X_OK), f"{exe} missing"
        proc = in_install(install, f"{exe} --help")
        assert proc.returncode == 0, proc.stderr
        assert f"usage: ros2 run awd_sim {node} --ros-args --params-file" in proc.stdout
    assert (lib / "awd-sim").is_file()
    (entry_points,) = (install / "awd_sim" / "lib").glob("python*/site-packages/awd_sim*/entry_points.txt")
    assert "awd-sim = awd_sim.cli:main" in entry_points.read_text()


def test_installed_nodes_load_installed_data_and_fail_cleanly(install):
    """Without params files: a one-line error, exit 1. With the installed params but no peers: the
    node loads them and the installed conventions, then names the missing peer after its discovery timeout."""
    lib = install / "awd_sim" / "lib" / "awd_sim"
    proc = in_install(install, f"{lib / 'chassis'}")
    assert proc.returncode == 1
    assert "awd_sim chassis: error: expected --ros-args --params-file VEHICLE.yaml --params-file SCENARIO.yaml" in (
        proc.stderr
    )
    share = install / "awd_sim" / "share" / "awd_sim" / "params"
    args = f"--ros-args --params-file {share}/ice_suv.yaml --params-file {share}/scenarios/ice_slalom_4wd.yaml"
    check = "python -c 'import awd_sim.conventions as c; print(c.data_dir(\"msg_conventions\"))'"
    proc = in_install(
        install,
        f"cd / && {check} && {lib / 'driver'} {args} -p discovery_timeout:=1.0",
        ROS_DOMAIN_ID=str(pick_domain_id(11)),
    )
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert proc.stdout.strip() == str(install / "awd_sim" / "share" / "awd_sim" / "msg_conventions")
    assert "awd_sim driver: error: discovery timed out after 1 s" in proc.stderr
    assert "/driver/command" in proc.stderr or "/vehicle/twist" in proc.stderr
