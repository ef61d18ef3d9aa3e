"""Two runs on one ROS domain never mix their bags; a run without --domain-id picks a free domain."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
import warnings
from collections import Counter
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

from awd_sim.bag import TruncatedBagWarning, bag_to_table, read_bag, read_metadata, seconds_to_ns
from awd_sim.bag.repair import is_closed, mcap_file
from awd_sim.launcher import domain_in_use, free_domain_id, graph_env
from awd_sim.params import load_scenario, load_vehicle
from awd_sim.simulation import simulate
from tests.test_bag_repair import rosbags_counts

ROOT = Path(__file__).resolve().parent.parent
PARAMS = ROOT / "params"
VEHICLE = PARAMS / "ice_suv.yaml"
# this file's domain: a free one from 170 on (a fixed id collided with the same test run from another checkout
# on this host: its run A failed with "foreign participant on ROS domain 161" before its run B started)
DOMAIN = free_domain_id(170 + os.getpid() % 30)


def slalom(tmp_path: Path, name: str, duration: float, amplitude_deg: float) -> Path:
    """A short slalom; two runs get different steering amplitudes so a foreign row cannot pass as one's own."""
    data = yaml.safe_load((PARAMS / "scenarios" / "ice_slalom_4wd.yaml").read_text())
    sc = data["/**"]["ros__parameters"]["scenario"]
    sc.update(duration=duration, steer_start=0.1, name=name)
    sc["steer_amplitude"] = float(np.deg2rad(amplitude_deg))
    out = tmp_path / f"{name}.yaml"
    out.write_text(yaml.safe_dump(data))
    return out


def awd_sim_run(scenario: Path, out: Path, *extra: str) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "awd_sim.cli", "run", "--vehicle", str(VEHICLE), "--scenario", str(scenario)]
    return subprocess.Popen(
        [*cmd, "--out", str(out), "--quiet", *extra],
        env=graph_env(DOMAIN),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def assert_only_own_rows(bag: Path, scenario: Path, partial: bool = False) -> int:
    """Every row of the bag equals the in-process run of its own scenario at that time (bitwise; yaw, which
    travels as a quaternion, to 8 ulp as in test_graph_lockstep); returns rows."""
    graph = bag_to_table(bag)
    ref = simulate(load_vehicle(VEHICLE), load_scenario(scenario)).table
    ref.index = [seconds_to_ns(t) for t in ref["t"]]  # rows keyed by their stamp [ns]
    assert len(graph) > 0
    keys = [seconds_to_ns(t) for t in graph["t"]]
    own = ref.loc[keys, [c for c in graph.columns if c != "t"]].reset_index(drop=True)
    # a bag cut short by the collision (``partial``) may hold only some topics: every column it has is checked
    assert partial or "yaw" in graph.columns
    exact = [c for c in graph.columns if c not in ("t", "yaw")]
    if partial:  # a cut step may hold only some topics: a missing message (NaN) is no foreign one
        got, want = graph[exact].to_numpy(), own[exact].to_numpy()
        assert np.all(np.isnan(got) | (got == want)), "a recorded value differs from the run's own"
    else:
        pd.testing.assert_frame_equal(graph[exact], own[exact], check_exact=True)
    if "yaw" in graph.columns:
        yaw_g, yaw_r = graph["yaw"].to_numpy(), own["yaw"].to_numpy()
        close = np.abs(yaw_g - yaw_r) <= 8 * np.finfo(float).eps * np.maximum(1.0, np.abs(yaw_r))
        assert np.all(close | (partial & np.isnan(yaw_g)))
    return len(graph)


def test_scenarios_of_the_two_runs_differ():
    """The check below is only meaningful if a foreign row would differ from an own one."""
    a = slalom(Path("/tmp"), "coll_a_check", 1.0, 4.0)
    b = slalom(Path("/tmp"), "coll_b_check", 1.0, 9.0)
    ta = simulate(load_vehicle(VEHICLE), load_scenario(a)).table
    tb = simulate(load_vehicle(VEHICLE), load_scenario(b)).table
    assert (ta["yaw_rate"] != tb["yaw_rate"]).sum() > 0.5 * len(ta)


def test_two_concurrent_runs_on_one_domain_never_record_a_foreign_message(tmp_path):
    sa, sb = slalom(tmp_path, "coll_a", 1.5, 4.0), slalom(tmp_path, "coll_b", 1.5, 9.0)
    a = awd_sim_run(sa, tmp_path / "a", "--domain-id", str(DOMAIN))
    b = awd_sim_run(sb, tmp_path / "b", "--domain-id", str(DOMAIN))
    (_, err_a), (_, err_b) = a.communicate(timeout=300), b.communicate(timeout=300)
    outcomes = {}
    for proc, err, sc, out in ((a, err_a, sa, tmp_path / "a"), (b, err_b, sb, tmp_path / "b")):
        assert proc.returncode in (0, 2), err
        if proc.returncode == 2:  # failed cleanly, naming the collision and the foreign node
            assert f"another participant uses this run's topics on ROS domain {DOMAIN}" in err, err
            assert "foreign participant" in err and "/awd_sim_run_" in err, err
            assert "Traceback" not in err
        bag = out / f"ice_suv__coll_{out.name}"
        if (bag / "metadata.yaml").is_file() and bag_to_table_rows(bag):
            assert_only_own_rows(bag, sc, partial=proc.returncode == 2)
        outcomes[out.name] = proc.returncode
    if outcomes == {"a": 0, "b": 0}:  # both succeeded: both bags complete and correct
        for sc, out in ((sa, tmp_path / "a"), (sb, tmp_path / "b")):
            bag = out / f"ice_suv__coll_{out.name}"
            assert assert_only_own_rows(bag, sc) == round(1.5 / load_scenario(sc).cosim_step) + 1


def bag_to_table_rows(bag: Path) -> int:
    try:
        return len(bag_to_table(bag))
    except Exception:
        return 0


def assert_closed_or_absent(bag: Path) -> None:
    """The losing run's bag: none at all, or a closed one (MCAP footer) that rosbags and read_bag read alike."""
    if not bag.exists():
        return
    mcap = mcap_file(bag)
    assert mcap is not None and is_closed(mcap), sorted(p.name for p in bag.iterdir())
    with warnings.catch_warnings():
        warnings.simplefilter("error", TruncatedBagWarning)
        ours = Counter(topic for topic, _, _ in read_bag(bag, raw=True))
    assert rosbags_counts(bag) == dict(ours)
    assert sum(read_metadata(bag).message_counts.values()) == sum(ours.values())


def test_a_run_started_while_another_runs_on_its_domain_fails_with_exit_2_and_the_first_is_unharmed(tmp_path):
    sa, sb = slalom(tmp_path, "coll_a", 40.0, 4.0), slalom(tmp_path, "coll_b", 1.0, 9.0)  # A steps while B starts
    a = awd_sim_run(sa, tmp_path / "a", "--domain-id", str(DOMAIN))
    deadline = time.monotonic() + 60
    while (
        not list((tmp_path / "a").glob("*.logs/*/recorder.log"))
        or "progress" not in next((tmp_path / "a").glob("*.logs/*/recorder.log")).read_text()
    ):
        assert time.monotonic() < deadline and a.poll() is None, a.communicate()[1]
        time.sleep(0.1)
    b = awd_sim_run(sb, tmp_path / "b", "--domain-id", str(DOMAIN))
    _, err_b = b.communicate(timeout=300)
    _, err_a = a.communicate(timeout=300)
    assert b.returncode == 2, err_b
    assert f"foreign participant on ROS domain {DOMAIN}" in err_b and "/awd_sim_run_" in err_b
    assert a.returncode == 0, err_a
    bag_a = tmp_path / "a" / "ice_suv__coll_a"
    assert assert_only_own_rows(bag_a, sa) == round(40.0 / load_scenario(sa).cosim_step) + 1
    bag_b = tmp_path / "b" / "ice_suv__coll_b"
    assert_closed_or_absent(bag_b)
    if (bag_b / "metadata.yaml").is_file() and bag_to_table_rows(bag_b):
        assert_only_own_rows(bag_b, sb, partial=True)  # cut short by the collision: some topics may be missing


def test_free_domain_id_skips_a_domain_with_a_participant_on_this_host():
    start = free_domain_id(150)
    # occupy the first unicast discovery port of participant 0 on that domain, as a DDS participant does
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("", 7400 + 250 * start + 10))
        assert domain_in_use(start)
        assert free_domain_id(start) != start
    assert not domain_in_use(start)
    assert free_domain_id(start) == start
