"""Start barrier: with --wait-for, step 0 waits for a late subscriber, which then gets every step."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import yaml

from awd_sim.launcher import graph_env
from awd_sim.nodes.lockstep import step_ns

ROOT = Path(__file__).resolve().parent.parent
PARAMS = ROOT / "params"
VEHICLE = PARAMS / "ice_suv.yaml"
DOMAIN = 164


def short_slalom(tmp_path: Path, duration: float = 1.0) -> Path:
    data = yaml.safe_load((PARAMS / "scenarios" / "ice_slalom_4wd.yaml").read_text())
    data["/**"]["ros__parameters"]["scenario"].update(duration=duration, steer_start=0.1)
    out = tmp_path / "short.yaml"
    out.write_text(yaml.safe_dump(data))
    return out


def start_run(scenario: Path, out: Path, *extra: str) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "awd_sim.cli", "run", "--vehicle", str(VEHICLE), "--scenario", str(scenario)]
    return subprocess.Popen(
        [*cmd, "--out", str(out), "--quiet", "--domain-id", str(DOMAIN), *extra],
        env=graph_env(DOMAIN),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def test_subscriber_started_after_the_run_gets_step_0_and_every_step_with_wait_for(tmp_path):
    import rclpy
    from rclpy.node import Node

    from awd_sim.bag import codec
    from awd_sim.nodes.lockstep import Taker

    sc = short_slalom(tmp_path)
    run = start_run(sc, tmp_path / "out", "--wait-for", "/vehicle/twist:1")
    time.sleep(4.0)  # the graph is up and discovered well before the subscriber exists
    assert run.poll() is None, run.communicate()
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=DOMAIN)
    stamps: list[int] = []
    final = step_ns(100, 0.01)
    try:
        node = Node("late_listener", context=ctx)
        taker = Taker(node, ["/vehicle/twist"], keep_all=True)
        deadline = time.monotonic() + 120
        while final not in stamps and time.monotonic() < deadline:
            stamps += [codec.stamp_ns(m) for _, m in taker.take(0.1)]
    finally:
        ctx.shutdown()
    _, err = run.communicate(timeout=120)
    assert run.returncode == 0, err
    assert stamps == [step_ns(k, 0.01) for k in range(101)]  # from step 0, none lost, none repeated


def test_wait_for_a_node_that_never_comes_fails_after_the_discovery_timeout_naming_it(tmp_path):
    sc = short_slalom(tmp_path)
    t0 = time.monotonic()
    run = start_run(sc, tmp_path / "out", "--wait-for", "my_logger", "--discovery-timeout", "3")
    _, err = run.communicate(timeout=120)
    assert run.returncode == 1, err
    assert time.monotonic() - t0 < 60
    assert "discovery timed out after 3 s: " in err and "wait_for: node 'my_logger' is not in the graph" in err
    assert "Traceback" not in err
