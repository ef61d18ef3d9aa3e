"""Launcher and recorder behaviour: failing or silent participants are named, bags stay valid."""

from __future__ import annotations

import signal
import subprocess
import time
from pathlib import Path

import pytest
import yaml
from rosbags.highlevel import AnyReader

from awd_sim.launcher import GraphRunError, graph_env, node_command, pick_domain_id, run
from awd_sim.nodes.lockstep import step_ns
from awd_sim.params import load_scenario

ROOT = Path(__file__).resolve().parent.parent
PARAMS = ROOT / "params"
VEHICLE = PARAMS / "ice_suv.yaml"


def scenario_file(tmp_path: Path, duration: float, name: str = "short") -> Path:
    data = yaml.safe_load((PARAMS / "scenarios" / "ice_slalom_4wd.yaml").read_text())
    data["/**"]["ros__parameters"]["scenario"].update(duration=duration, steer_start=0.1)
    out = tmp_path / f"{name}.yaml"
    out.write_text(yaml.safe_dump(data))
    return out


def rosbags_counts(bag_dir: Path) -> dict[str, int]:
    """Messages per topic as the independent rosbags reader sees them (deserializing every one)."""
    counts: dict[str, int] = {}
    with AnyReader([bag_dir]) as reader:
        for conn, _, raw in reader.messages():
            reader.deserialize(raw, conn.msgtype)
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
    return counts


def test_missing_participant_is_named_instead_of_hanging(tmp_path):
    sc = scenario_file(tmp_path, 1.0)
    t0 = time.monotonic()
    # 8 s: discovery among the nodes that are there takes 0.4-3.5 s here; with 3 s a clean-clone CI run had every
    # node time out before it saw its peers, and the node blamed was one that was only late, not the missing one
    with pytest.raises(GraphRunError) as err:
        run(
            VEHICLE, sc, tmp_path / "bag", exclude=("awd_controller",), domain_id=pick_domain_id(3), discovery_timeout=8
        )
    assert time.monotonic() - t0 < 60
    # awd_module misses the writer of /awd/pressure_cmd, the chassis a reader of /vehicle/wheels:
    # whichever times out first reports it, and the missing node is blamed, with the topic
    msg = str(err.value)
    assert err.value.node == "awd_controller"
    assert err.value.reporter in ("awd_module", "chassis")
    topic = "/awd/pressure_cmd" if err.value.reporter == "awd_module" else "/vehicle/wheels"
    assert (
        f"node 'awd_controller' (external: not started by this run) never appeared: node '{err.value.reporter}'" in msg
    )
    assert topic in msg and "discovery timed out after 8 s" in msg


def test_participant_that_stops_answering_fails_the_run_with_a_valid_bag(tmp_path):
    """An external awd_controller that ends after 0.5 s: awd_module times out on /awd/pressure_cmd
    at the first step after 0.5 s, the launcher names it, stops the rest, and the bag so far reads with rosbags.
    (step_timeout 5 s: with 2 s a load spike on a busy 2-core machine made a healthy node miss it.)"""
    sc = scenario_file(tmp_path, 1.5)
    early = scenario_file(tmp_path, 0.5, "early")
    domain = pick_domain_id(5)
    ext = subprocess.Popen(
        node_command("awd_controller", VEHICLE, early), env=graph_env(domain), stderr=subprocess.PIPE, text=True
    )
    try:
        with pytest.raises(GraphRunError) as err:
            run(VEHICLE, sc, tmp_path / "bag", exclude=("awd_controller",), domain_id=domain, step_timeout=5.0)
    finally:
        ext.wait(timeout=30)
    dt = load_scenario(sc).cosim_step
    sent = round(0.5 / dt) + 1  # steps 0 .. 0.5 s
    assert err.value.node == "awd_controller" and err.value.reporter == "awd_module"  # whose message is missing
    assert "node 'awd_controller' (external: not started by this run) did not publish in time" in str(err.value)
    assert "/awd/pressure_cmd" in str(err.value) and f"t = {sent * dt:.6f} s" in str(err.value)
    counts = rosbags_counts(tmp_path / "bag")
    assert counts["/awd/pressure_cmd"] == sent
    assert sent <= counts["/vehicle/twist"] < 3 * sent


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_recorder_leaves_a_complete_bag_after_a_signal(tmp_path, sig):
    import rclpy
    from rclpy.node import Node
    from sensor_msgs.msg import FluidPressure

    from awd_sim.bag import codec
    from awd_sim.nodes.lockstep import qos_profile

    domain = pick_domain_id(7 + sig)
    bag = tmp_path / "bag"
    rec = subprocess.Popen(
        [*node_command("recorder", VEHICLE, scenario_file(tmp_path, 1.0))[:3], "--ros-args", "-p", f"bag_dir:={bag}"],
        env=graph_env(domain),
        stderr=subprocess.PIPE,
        text=True,
    )
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    try:
        node = Node("test_publisher", context=ctx)
        pub = node.create_publisher(FluidPressure, "/awd/pressure", qos_profile("/awd/pressure"))
        deadline = time.monotonic() + 30
        while pub.get_subscription_count() < 1:
            assert time.monotonic() < deadline, "recorder never subscribed"
            time.sleep(0.02)
        for k in range(200):
            pub.publish(codec.fill(FluidPressure(), "/awd/pressure", {"awd_pressure": 1000.0 * k}, k * 0.005))
        from rclpy.duration import Duration

        assert pub.wait_for_all_acked(Duration(seconds=10))
        rec.send_signal(sig)
        _, err = rec.communicate(timeout=30)
    finally:
        if rec.poll() is None:
            rec.kill()
        ctx.shutdown()
    assert rec.returncode == 0, err
    assert rosbags_counts(bag) == {"/awd/pressure": 200}
    with AnyReader([bag]) as reader:
        stamps = [ts for _, ts, _ in reader.messages()]
    assert stamps == [step_ns(k, 0.005) for k in range(200)]  # log time = message stamp (sim time)


def test_run_rejects_an_unknown_node_name(tmp_path):
    with pytest.raises(GraphRunError, match="unknown node 'gearbox'"):
        run(VEHICLE, scenario_file(tmp_path, 1.0), tmp_path / "bag", exclude=("gearbox",))
