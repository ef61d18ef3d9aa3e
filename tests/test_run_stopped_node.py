"""A node stopped by SIGSTOP mid-run (issue 20): the run fails (exit 1) naming the stopped node as the one whose
message was missing, says it is stopped (not "exited -9": it is read before the other nodes are stopped), names
the node that waited for it directly (the chain of waits, when the first to time out waited for someone else),
and attaches that node's log, whose last line names the stopped node; a stopped recorder (which only reads) is
named too, when the node whose publish it blocked fails."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time

import yaml

from awd_sim.launcher import free_domain_id, pick_domain_id
from tests.test_bag_repair import rosbags_counts
from tests.test_graph_launcher import ROOT, VEHICLE, scenario_file
from tests.test_run_lifecycle import _gone_within, _node_pids

BAG = "ice_suv__ice_slalom_4wd"


def node_pid(marker: str, node: str) -> int:
    for pid in _node_pids(marker):
        if f"awd_sim.nodes.{node}".encode() in open(f"/proc/{pid}/cmdline", "rb").read().split(b"\0"):
            return pid
    raise AssertionError(f"no {node} process of {marker}")


def _progress(log) -> float:
    """The recorder's latest progress time [s] (every topic written up to it), -1 before its first line."""
    found = re.findall(r"progress t = ([0-9.]+)", log.read_text())
    return float(found[-1]) if found else -1.0


def stop_mid_run(tmp_path, node: str, salt: int, duration_s: float = 120.0) -> tuple[subprocess.Popen, str, list[int]]:
    """``awd-sim run`` (step timeout 5 s) of a ``duration_s`` slalom with ``node`` SIGSTOPped once the recorder
    logged progress; returns the ended run, its stderr and the nodes still alive 10 s after it ended (killed
    then)."""
    sc = scenario_file(tmp_path, duration_s)
    out = tmp_path / "out"
    argv = [sys.executable, "-m", "awd_sim.cli", "run", "--vehicle", str(VEHICLE), "--scenario", str(sc)]
    argv += ["--out", str(out), "--domain-id", str(free_domain_id(100 + pick_domain_id(salt))), "--quiet"]
    argv += ["--step-timeout", "5"]  # 5 s: a healthy node on a loaded 2-core machine never misses it
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(argv, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        # every topic written up to t > 0 (the recorder's progress line): a stop right at its first line ("t = 0")
        # left a bag of one /awd/capacity message, and the bag's content checks below need some of every topic
        while not ((log := next((out / f"{BAG}.logs").glob("*/recorder.log"), None)) and _progress(log) > 0.05):
            assert time.monotonic() < deadline and proc.poll() is None, proc.communicate()
            time.sleep(0.05)
        os.kill(node_pid(str(sc), node), signal.SIGSTOP)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
        left = _gone_within(str(sc), 10.0)  # the stopped node too: the launcher continues it to stop it
        for pid in left:
            os.kill(pid, signal.SIGKILL)
    return proc, err, left


def test_a_node_stopped_by_sigstop_is_named_as_the_missing_publisher_with_its_waiters_log(tmp_path):
    proc, err, left = stop_mid_run(tmp_path, "driver", 75)
    assert proc.returncode == 1, err
    first, *rest = err.strip().splitlines()
    # the powertrain and the chassis both read /driver/command (the chassis its steer and brake): whichever times
    # out first reports it (a clean-clone CI run had the chassis first), with its own log attached
    m = re.match(
        r"error: node 'driver' \(stopped by SIGSTOP or a debugger, not running\) did not publish in time: "
        r"node '(powertrain|chassis)' exited with code 1 waiting for it",
        first,
    )
    assert m and first.endswith(f"/{m.group(1)}.log:"), first
    assert "expected from node 'driver'" in rest[-1] and "no message on /driver/command" in rest[-1], rest
    assert left == [], "a node outlived the run"


def test_a_stopped_recorder_is_named_and_its_bag_is_closed(tmp_path):
    """A stopped recorder acknowledges nothing. Either a lockstep node's publish fails once its writer history is
    full (Fast DDS keeps 5000 samples: 50 s of the slalom) and that node exits 1, or, on a slower machine, DDS
    drops the silent recorder's participant first (its lease runs out) and the simulation nodes end the run
    without it. Both ways the stopped recorder is the one named, and once continued it closes its bag. 60 s of
    simulated time leaves room for the first way and bounds the second (a 120 s slalom took 53 s of a CI run)."""
    proc, err, left = stop_mid_run(tmp_path, "recorder", 77, duration_s=60.0)
    assert proc.returncode == 1, err
    first = err.strip().splitlines()[0]
    assert first.startswith(
        "error: node 'recorder' (stopped by SIGSTOP or a debugger, not running) took no part in the run: node '"
    ), first
    assert left == [], "a node outlived the run"
    # closed: rosbags reads it, and every message it holds is listed in its metadata.yaml
    bag = tmp_path / "out" / BAG
    counts = rosbags_counts(bag)
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    listed = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    assert counts and all(listed.get(t) == n for t, n in counts.items()), (counts, listed)
