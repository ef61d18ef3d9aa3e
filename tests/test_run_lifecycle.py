"""`awd-sim run` and its node processes live and die together (issue 20): SIGTERM is handled like Ctrl-C (a
message, exit 143, nodes stopped, the bag readable); a SIGKILLed launcher leaves no node behind and a readable
bag (the nodes get the parent-death signal or see their parent gone)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from rosbags.highlevel import AnyReader

from awd_sim.launcher import pick_domain_id
from tests.test_graph_launcher import ROOT, VEHICLE, scenario_file


def _node_pids(marker: str) -> list[int]:
    """Node processes whose command line names ``marker`` (this test's scenario file)."""
    pids = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            cmd = (d / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        args = [c.decode(errors="replace") for c in cmd]
        try:
            if "\nState:\tZ" in (d / "status").read_text():  # a zombie is not running (its parent reaps it)
                continue
        except OSError:
            continue
        if any(a.startswith("awd_sim.nodes.") for a in args) and marker in args:
            pids.append(int(d.name))
    return pids


def _start(tmp_path: Path, salt: int) -> tuple[subprocess.Popen, Path, Path]:
    sc = scenario_file(tmp_path, 120.0)
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    argv = [sys.executable, "-m", "awd_sim.cli", "run", "--vehicle", str(VEHICLE), "--scenario", str(sc)]
    argv += ["--out", str(out), "--domain-id", str(pick_domain_id(salt)), "--quiet"]
    proc = subprocess.Popen(argv, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    logs = out / "ice_suv__ice_slalom_4wd.logs"
    deadline = time.monotonic() + 90
    log = None
    while time.monotonic() < deadline and proc.poll() is None:
        log = next(logs.glob("*/recorder.log"), None)
        if log is not None and "progress t =" in log.read_text():
            break
        time.sleep(0.2)
    assert proc.poll() is None, proc.communicate()
    assert log is not None and "progress t =" in log.read_text(), "the run never started recording"
    return proc, sc, out / "ice_suv__ice_slalom_4wd"


def _gone_within(marker: str, seconds: float) -> list[int]:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        left = _node_pids(marker)
        if not left:
            return []
        time.sleep(0.1)
    return _node_pids(marker)


def _readable(bag: Path) -> int:
    with AnyReader([bag]) as reader:
        return sum(1 for _ in reader.messages())


@pytest.fixture
def cleanup():
    markers: list[str] = []
    yield markers
    for m in markers:  # never leave a node of this test running
        for pid in _node_pids(m):
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass


def test_sigkill_of_the_launcher_leaves_no_node_and_a_readable_bag(tmp_path, cleanup):
    proc, sc, bag = _start(tmp_path, 41)
    cleanup.append(str(sc))
    assert len(_node_pids(str(sc))) == 6
    proc.kill()
    proc.communicate()
    left = _gone_within(str(sc), 5.0)
    assert left == [], [Path(f"/proc/{p}/cmdline").read_bytes() for p in left]
    assert _readable(bag) > 0


def test_sigterm_stops_the_run_with_a_message_exit_143_and_a_readable_bag(tmp_path, cleanup):
    proc, sc, bag = _start(tmp_path, 43)
    cleanup.append(str(sc))
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 143
    assert "terminated by SIGTERM" in err and "Traceback" not in err
    assert _gone_within(str(sc), 5.0) == []
    assert _readable(bag) > 0
