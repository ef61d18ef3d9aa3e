"""A recorder SIGKILLed mid-run (issue 20): the run fails naming the recorder (exit 1), and the bag it leaves
keeps, on every topic, at least 90 % of the steps the recorder had written before the kill, without holes and in
time order; the launcher closes it (footer, summary, metadata.yaml agreeing with the MCAP), so the independent
``rosbags`` reader opens it."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
import warnings
from collections import Counter
from pathlib import Path

import yaml

from awd_sim.bag import TruncatedBagWarning, bag_to_table, read_bag
from awd_sim.launcher import free_domain_id, pick_domain_id
from awd_sim.nodes.lockstep import step_ns
from awd_sim.params import load_scenario
from tests.test_bag_repair import rosbags_counts
from tests.test_graph_launcher import ROOT, VEHICLE, scenario_file

BAG = "ice_suv__ice_slalom_4wd"


def recorder_pid(marker: str) -> int | None:
    """The recorder node process whose command line names ``marker`` (this test's scenario file)."""
    for d in Path("/proc").iterdir():
        try:
            args = (d / "cmdline").read_bytes().split(b"\0") if d.name.isdigit() else []
        except OSError:
            continue
        if b"awd_sim.nodes.recorder" in args and marker.encode() in args:
            return int(d.name)
    return None


def kill_recorder_after(out: Path, marker: str, proc: subprocess.Popen, t_min: float) -> float:
    """SIGKILL the recorder right after it logged a progress line of at least ``t_min`` [s]; returns that t (a
    stamp the recorder had written to its bag writer before the kill)."""
    deadline = time.monotonic() + 120
    while True:
        assert time.monotonic() < deadline and proc.poll() is None, proc.communicate()
        log = next((out / f"{BAG}.logs").glob("*/recorder.log"), None)
        shown = re.findall(r"progress t = (\S+)", log.read_text()) if log else []
        if shown and float(shown[-1]) >= t_min:
            os.kill(recorder_pid(marker), signal.SIGKILL)
            return float(shown[-1])
        time.sleep(0.01)


def start_run(tmp_path: Path, salt: int) -> tuple[subprocess.Popen, Path, Path]:
    """``awd-sim run`` of a 120 s slalom on a free domain; returns the process, its scenario file and --out."""
    sc = scenario_file(tmp_path, 120.0)
    out = tmp_path / "out"
    argv = [sys.executable, "-m", "awd_sim.cli", "run", "--vehicle", str(VEHICLE), "--scenario", str(sc)]
    argv += ["--out", str(out), "--domain-id", str(free_domain_id(100 + pick_domain_id(salt))), "--quiet"]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.Popen(argv, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True), sc, out


def finish(proc: subprocess.Popen) -> str:
    """stderr of the run once it ended (killed if still running after 120 s)."""
    try:
        return proc.communicate(timeout=120)[1]
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()


def _lossy(topic: str) -> bool:
    """Whether ``topic``'s QoS (signals.yaml) keeps only the latest samples: its readers may miss some."""
    from awd_sim.conventions import conventions

    c = conventions()
    return c.qos[c.topics[topic].qos]["history"] == "keep_last"


def test_a_killed_recorder_leaves_a_closed_bag_with_90_percent_of_its_steps_on_every_topic(tmp_path):
    proc, sc, out = start_run(tmp_path, 71)
    try:
        t_kill = kill_recorder_after(out, str(sc), proc, 3.0)
    finally:
        err = finish(proc)
    assert proc.returncode == 1, err
    assert "node 'recorder' exited with code -9" in err and "the launcher closed it" in err, err
    dt = load_scenario(sc).cosim_step
    steps = round(t_kill / dt) + 1  # steps 0 .. t_kill were handed to the bag writer before the kill
    bag = out / BAG
    stamps: dict[str, list[int]] = {}
    with warnings.catch_warnings():
        warnings.simplefilter("error", TruncatedBagWarning)  # closed: read to its footer
        for topic, ns, _ in read_bag(bag, raw=True):
            stamps.setdefault(topic, []).append(ns)
    kept = {topic: len(s) for topic, s in stamps.items()}
    print(f"killed at t = {t_kill} s ({steps} steps); kept per topic: {kept}")
    assert len(stamps) == 13
    for topic, got in stamps.items():
        if _lossy(topic):  # /clock: keep_last 1 by its QoS, a reader behind the publisher gets the latest only
            on_grid = all(ns == step_ns(round(ns * 1e-9 / dt), dt) for ns in got)
            assert got == sorted(set(got)) and on_grid, topic  # on the step grid, in time order, no repeat
            continue
        assert got == [step_ns(k, dt) for k in range(len(got))], topic  # every step from 0, in time order
        assert len(got) >= 0.9 * steps, (topic, len(got), steps)
    assert rosbags_counts(bag) == kept
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert {e["topic_metadata"]["name"]: e["message_count"] for e in meta["topics_with_message_count"]} == kept
    table = bag_to_table(bag)
    assert len(table) >= 0.9 * steps and "note" not in table.attrs
    # every row up to the shortest topic's last step is complete (the lost last chunk ends topics a few steps apart)
    assert table[["vx", "vy", "yaw_rate", "ax", "x", "wheel_speed_fl"]].iloc[: min(kept.values())].notna().all().all()


def test_a_recorder_killed_as_it_opens_the_bag_leaves_a_closed_bag_that_rosbags_opens(tmp_path):
    proc, sc, out = start_run(tmp_path, 73)
    try:
        deadline = time.monotonic() + 120
        while not list((out / BAG).glob("*.mcap")):  # the recorder's BagWriter has just created its file
            assert time.monotonic() < deadline and proc.poll() is None, proc.communicate()
            time.sleep(0.005)
        os.kill(recorder_pid(str(sc)), signal.SIGKILL)
    finally:
        err = finish(proc)
    assert proc.returncode == 1 and "node 'recorder' exited with code -9" in err, err
    bag = out / BAG
    assert sorted(p.name for p in bag.iterdir()) == [f"{BAG}_0.mcap", "metadata.yaml"]
    with warnings.catch_warnings():
        warnings.simplefilter("error", TruncatedBagWarning)
        kept = Counter(topic for topic, _, _ in read_bag(bag, raw=True))
    assert rosbags_counts(bag) == dict(kept)  # it may hold the first messages, or none
    print(f"killed as the bag opened: {sum(kept.values())} messages kept")
