"""awd-sim CLI: exit codes and messages for bad input, no overwriting of bags, bag info, topic echo/hz,
--help of every option, the launch file names every node executable."""

from __future__ import annotations

import ast
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from awd_sim.bag import table_to_bag
from awd_sim.conventions import TABLE_COLUMNS
from awd_sim.launcher import graph_env

ROOT = Path(__file__).resolve().parent.parent
PARAMS = ROOT / "params"
VEHICLE = PARAMS / "ice_suv.yaml"
SCENARIO = PARAMS / "scenarios" / "ice_slalom_4wd.yaml"
DOMAIN = 163


def cli(*args: str, timeout: float = 120, **kw) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "awd_sim.cli", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=graph_env(DOMAIN),
        **kw,
    )


def small_table(n: int = 200, dt: float = 0.01) -> pd.DataFrame:
    rng = np.random.default_rng(3)
    t = np.round(np.arange(n) * dt, 10)
    return pd.DataFrame({"t": t} | {c: rng.normal(size=n) for c in TABLE_COLUMNS if c not in ("t", "yaw")})


@pytest.mark.parametrize(
    "args, message",
    [
        (["--vehicle", "{binary}"], "expected a ROS 2 params file (YAML) as UTF-8"),
        (["--vehicle", "{dir}"], "is a directory"),
        (["--vehicle", "{missing}"], "not found"),
    ],
)
@pytest.mark.parametrize("command", ["run", "simulate"])
def test_unreadable_params_files_exit_2_with_the_loaders_message_and_no_traceback(tmp_path, command, args, message):
    (tmp_path / "bin.yaml").write_bytes(bytes(range(256)))
    subs = {"{binary}": str(tmp_path / "bin.yaml"), "{dir}": str(tmp_path), "{missing}": str(tmp_path / "no.yaml")}
    args = [subs.get(a, a) for a in args]
    proc = cli(command, *args, "--scenario", str(SCENARIO), "--out", str(tmp_path / "out"))
    assert proc.returncode == 2, proc.stderr
    assert message in proc.stderr and "Traceback" not in proc.stderr


@pytest.mark.parametrize(
    "args, message",
    [
        (["--domain-id", "233"], "out of range; ROS 2 allows 0..232"),
        (["--domain-id", "-1"], "out of range"),
        (["--exclude", "gearbox"], "unknown node 'gearbox'"),
        (["--exclude", "recorder"], "recorder cannot be excluded"),
        (["--wait-for", "/vehicle/twist:0"], "count >= 1"),
    ],
)
def test_bad_run_options_exit_2_naming_the_problem(tmp_path, args, message):
    proc = cli("run", "--vehicle", str(VEHICLE), "--scenario", str(SCENARIO), "--out", str(tmp_path), *args)
    assert proc.returncode == 2, proc.stderr
    assert message in proc.stderr and "Traceback" not in proc.stderr


def test_replay_of_a_missing_bag_or_at_rate_0_exits_2(tmp_path):
    proc = cli("replay", str(tmp_path / "nothere"))
    assert proc.returncode == 2 and "metadata.yaml: does not exist" in proc.stderr
    proc = cli("replay", str(tmp_path / "nothere"), "--rate", "0")
    assert proc.returncode == 2 and "expected a finite number > 0" in proc.stderr


def test_run_never_overwrites_an_earlier_bag_without_overwrite(tmp_path):
    bag = tmp_path / "ice_suv__ice_slalom_4wd"
    table_to_bag(small_table(), bag)
    before = {p.name: p.read_bytes() for p in bag.iterdir()}
    proc = cli("run", "--vehicle", str(VEHICLE), "--scenario", str(SCENARIO), "--out", str(tmp_path))
    assert proc.returncode == 2, proc.stderr
    assert f"{bag}: a bag is already recorded there; not overwritten (give --overwrite" in proc.stderr
    assert {p.name: p.read_bytes() for p in bag.iterdir()} == before


@pytest.mark.parametrize("command", ["run", "replay", "reference", "simulate"])
def test_help_describes_every_option_and_lists_the_exit_codes(command):
    proc = cli(command, "--help")
    assert proc.returncode == 0
    from awd_sim.cli import _parser

    ap, sub = _parser()
    parser = sub.choices[command]
    for action in parser._actions:
        assert action.help, f"{command} {action.option_strings or action.dest} has no help text"
    assert "exit codes:" in proc.stdout and "130  interrupted" in proc.stdout and "2    bad input" in proc.stdout


def test_bag_info_lists_topics_types_counts_rates_qos_and_time_span(tmp_path):
    bag = table_to_bag(small_table(200, 0.01), tmp_path / "bag")
    proc = cli("bag", "info", str(bag))
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    assert "Storage id:    mcap" in out and "Duration:      1.990000 s" in out
    assert "Start:         0.000000 s" in out and "End:           1.990000 s" in out
    line = next(x for x in out.splitlines() if x.strip().startswith("/vehicle/twist "))
    assert "geometry_msgs/msg/TwistStamped" in line and "count     200" in line
    assert "100.00 Hz" in line and "qos reliable, volatile, keep_all" in line


def test_bag_info_of_a_damaged_bag_says_what_is_recoverable(tmp_path):
    bag = table_to_bag(small_table(1200, 0.01), tmp_path / "bag", chunk_size=1 << 15)
    (mcap,) = bag.glob("*.mcap")
    data = bytearray(mcap.read_bytes())
    mid = len(data) // 2
    data[mid : mid + 64] = b"\x00" * 64
    mcap.write_bytes(bytes(data))
    proc = cli("bag", "info", str(bag))
    assert proc.returncode == 0, proc.stderr
    assert "Damaged:" in proc.stdout and "read stopped there" in proc.stdout or "before its footer" in proc.stdout
    assert "(metadata.yaml: 1200)" in proc.stdout


def test_launch_file_names_every_node_executable_of_setup_py():
    def tuple_named(path: Path, name: str) -> tuple[str, ...]:
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Assign) and any(getattr(t, "id", None) == name for t in node.targets):
                return tuple(ast.literal_eval(node.value))
        raise AssertionError(f"{path}: no {name} = (...)")

    launch = tuple_named(ROOT / "launch" / "awd_sim.launch.py", "NODES")
    entry_points = tuple_named(ROOT / "setup.py", "NODES")
    assert sorted(launch) == sorted(entry_points)
    tree = ast.parse((ROOT / "launch" / "awd_sim.launch.py").read_text())
    names = {n.name for n in ast.walk(tree) if isinstance(n, ast.FunctionDef)}
    assert "generate_launch_description" in names
    from awd_sim.nodes.graph import NODES

    assert sorted(launch) == sorted(NODES)


def test_topic_echo_and_hz_see_a_replayed_bag(tmp_path):
    bag = table_to_bag(small_table(300, 0.01), tmp_path / "bag")
    env = graph_env(DOMAIN)
    echo = subprocess.Popen(
        [sys.executable, "-m", "awd_sim.cli", "topic", "echo", "/vehicle/twist", "--count", "3", "--timeout", "60"],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    hz = subprocess.Popen(
        [sys.executable, "-m", "awd_sim.cli", "topic", "hz", "/vehicle/twist", "--duration", "12"],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(4)  # both subscribed (replay waits 1 s more for discovery)
    replay = cli("replay", str(bag), "--quiet", "--domain-id", str(DOMAIN))
    out, err = echo.communicate(timeout=60)
    hz_out, hz_err = hz.communicate(timeout=60)
    assert replay.returncode == 0, replay.stderr
    from awd_sim.bag import read_metadata

    info = read_metadata(bag)
    total = sum(info.message_counts.values())
    assert f"replayed {total} of {total} messages on {len(info.topics)} topics" in replay.stdout
    assert echo.returncode == 0, err
    blocks = [b for b in out.split("---\n") if b.strip()]
    assert len(blocks) == 3
    assert blocks[0].startswith("stamp: ") and "vx: " in blocks[0] and "yaw_rate: " in blocks[0]
    assert hz.returncode == 0, hz_err
    rates = [float(x.split(":")[1]) for x in hz_out.splitlines() if x.startswith("average rate:")]
    assert rates and 60 < rates[-1] < 140  # 100 Hz at rate 1


def test_ctrl_c_during_a_run_prints_one_line_exits_130_and_leaves_a_readable_bag(tmp_path):
    import os
    import signal

    from awd_sim.bag.info import bag_info

    cmd = [sys.executable, "-m", "awd_sim.cli", "run", "--vehicle", str(VEHICLE), "--scenario", str(SCENARIO)]
    proc = subprocess.Popen(
        [*cmd, "--out", str(tmp_path), "--quiet"],
        env=graph_env(DOMAIN),
        start_new_session=True,  # a process group, as a terminal's Ctrl-C signals it
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    bag = tmp_path / "ice_suv__ice_slalom_4wd"
    logs = tmp_path / "ice_suv__ice_slalom_4wd.logs"
    deadline = time.monotonic() + 90
    while not ((log := next(logs.glob("*/recorder.log"), None)) and "progress" in log.read_text()):
        assert time.monotonic() < deadline and proc.poll() is None, proc.communicate()
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert err.strip() == f"awd-sim run: interrupted; the bag recorded so far is closed and readable: {bag}"
    info = bag_info(bag)
    assert info["messages"] > 0 and not info["damaged"] and info["end_ns"] < 12_000_000_000
