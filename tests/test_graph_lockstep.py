"""The ROS 2 node graph (one process per node, lockstep over DDS) equals in-process simulate() bit for bit."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from awd_sim.bag import bag_to_table, read_bag, read_metadata
from awd_sim.bag.codec import ns_to_seconds, seconds_to_ns
from awd_sim.conventions import TABLE_COLUMNS, conventions
from awd_sim.launcher import pick_domain_id, run
from awd_sim.params import load_scenario, load_vehicle
from awd_sim.simulation import simulate

ROOT = Path(__file__).resolve().parent.parent
PARAMS = ROOT / "params"


def short_scenario(tmp_path: Path, name: str, **changes: object) -> Path:
    """A copy of params/scenarios/<name>.yaml with ``changes`` applied (e.g. a 1.5 s duration)."""
    data = yaml.safe_load((PARAMS / "scenarios" / f"{name}.yaml").read_text())
    data["/**"]["ros__parameters"]["scenario"].update(changes)
    out = tmp_path / f"{name}_short.yaml"
    out.write_text(yaml.safe_dump(data))
    return out


def assert_graph_equals_inprocess(graph, ref) -> None:
    assert list(graph.columns) == list(TABLE_COLUMNS)
    assert len(graph) == len(ref)
    # t: the bag carries integer-ns stamps; the reference times rounded the same way must match exactly
    assert np.array_equal(graph["t"].to_numpy(), [ns_to_seconds(seconds_to_ns(t)) for t in ref["t"]])
    for name in TABLE_COLUMNS:
        if name in ("t", "yaw"):
            continue
        a, b = graph[name].to_numpy(), ref[name].to_numpy()
        assert np.array_equal(a, b), f"{name}: max |graph - in-process| = {np.max(np.abs(a - b))}"
    # yaw travels as a quaternion (signals.yaml field yaw(pose.orientation)); the chassis' own yaw is
    # exact (x and y, integrated from it, are bitwise equal), the wire value agrees to a few ulp
    yaw_g, yaw_r = graph["yaw"].to_numpy(), ref["yaw"].to_numpy()
    assert np.all(np.abs(yaw_g - yaw_r) <= 8 * np.finfo(float).eps * np.maximum(1.0, np.abs(yaw_r)))


@pytest.mark.parametrize(
    ("vehicle", "scenario", "changes", "moving"),
    [
        ("ice_suv", "ice_slalom_4wd", {"duration": 1.5, "steer_start": 0.2, "steer_period": 1.0}, "yaw_rate"),
        ("vf8", "vf8_0_100_50_50", {"duration": 1.5, "step_time": 0.3}, "vx"),
    ],
)
def test_graph_run_equals_inprocess_simulation_bitwise(tmp_path, vehicle, scenario, changes, moving):
    veh_path = PARAMS / f"{vehicle}.yaml"
    sc_path = short_scenario(tmp_path, scenario, **changes)
    info = run(veh_path, sc_path, tmp_path / "bag", domain_id=pick_domain_id(len(vehicle)), timeout=120)
    assert all(rc == 0 for rc in info.returncodes.values()), info.returncodes
    graph = bag_to_table(info.bag_dir)
    ref = simulate(load_vehicle(veh_path), load_scenario(sc_path)).table
    # the run must exercise the dynamics: the compared signal actually moves
    assert np.ptp(ref[moving].to_numpy()) > 0.05
    assert_graph_equals_inprocess(graph, ref)
    # every lockstep topic (keep_all) carries one message per step; /clock (keep_last 1 in signals.yaml,
    # so the writer may replace a sample not yet taken) has increasing stamps up to the final step
    conv = conventions()
    counts = read_metadata(info.bag_dir).message_counts
    assert set(counts) == set(conv.topics)
    keep_all = [t for t, tp in conv.topics.items() if conv.qos[tp.qos]["history"] == "keep_all"]
    assert {t: counts[t] for t in keep_all} == dict.fromkeys(keep_all, len(ref))
    clock = [ns for _, ns, _ in read_bag(info.bag_dir, ["/clock"], raw=True)]
    assert 1 <= len(clock) <= len(ref) and np.all(np.diff(clock) > 0)
    assert clock[-1] == seconds_to_ns(ref["t"].iloc[-1])


def test_graph_with_a_user_effect_plugin_equals_inprocess_bitwise(tmp_path, catalogue_restored):
    """The chassis node loads a plug-in named in the vehicle file and computes exactly what simulate() does."""
    data = yaml.safe_load((PARAMS / "ice_suv.yaml").read_text())
    plugin = ROOT / "examples" / "effects" / "side_wind.py"
    data["/**"]["ros__parameters"]["effects"]["side_wind"] = {
        "plugin": str(plugin), "enabled": True, "force": 600.0, "lever_arm": 0.8,
    }  # fmt: skip
    veh_path = tmp_path / "ice_suv_side_wind.yaml"
    veh_path.write_text(yaml.safe_dump(data))
    sc_path = short_scenario(tmp_path, "ice_acceleration_4wd", duration=1.5)
    info = run(veh_path, sc_path, tmp_path / "bag", domain_id=pick_domain_id(7), timeout=120)
    assert all(rc == 0 for rc in info.returncodes.values()), info.returncodes
    ref = simulate(load_vehicle(veh_path), load_scenario(sc_path)).table
    assert np.ptp(ref["ay"].to_numpy()) > 0.05  # the side wind moves the car sideways on a straight launch
    assert_graph_equals_inprocess(bag_to_table(info.bag_dir), ref)
