"""Live view over the Foxglove WebSocket protocol: a client receives what the bag records, as it is produced."""

from __future__ import annotations

import asyncio
import json
import socket
import struct
import subprocess
import sys
import threading
import time
from collections import defaultdict
from pathlib import Path

import pytest
import yaml

from awd_sim.bag import read_bag
from awd_sim.bag.importer import bag_to_table
from awd_sim.bag.msgtypes import deserialize
from awd_sim.conventions import conventions
from awd_sim.launcher import graph_env, pick_domain_id, run
from awd_sim.nodes.live_view import FoxgloveView

websockets = pytest.importorskip("websockets")

ROOT = Path(__file__).resolve().parent.parent
VEHICLE = ROOT / "params" / "ice_suv.yaml"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def scenario_file(tmp_path: Path, duration: float) -> Path:
    data = yaml.safe_load((ROOT / "params" / "scenarios" / "ice_slalom_4wd.yaml").read_text())
    data["/**"]["ros__parameters"]["scenario"].update(duration=duration, steer_start=0.1)
    out = tmp_path / "short.yaml"
    out.write_text(yaml.safe_dump(data))
    return out


async def _collect(port: int, n_channels: int, timeout_s: float) -> tuple[dict, dict]:
    """Connect (retrying until the server is up), subscribe to every channel once all are advertised, collect
    ``{topic: [(log_time_ns, payload), ...]}`` until the server closes; also the advertised channels."""
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            ws = await websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1"], proxy=None)
            break
        except OSError:
            if time.monotonic() > deadline:
                raise
            await asyncio.sleep(0.05)
    channels: dict[int, dict] = {}
    got: dict[str, list] = defaultdict(list)
    subscribed = False
    try:
        async with asyncio.timeout(max(deadline - time.monotonic(), 1.0)):
            async for frame in ws:
                if isinstance(frame, str):
                    msg = json.loads(frame)
                    if msg["op"] == "advertise":
                        channels.update({c["id"]: c for c in msg["channels"]})
                    if not subscribed and len(channels) == n_channels:
                        subs = [{"id": 100 + cid, "channelId": cid} for cid in channels]
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
                        subscribed = True
                elif frame[0] == 1:  # MessageData: opcode, subscription id u32, log time u64, payload
                    sid, log_ns = struct.unpack_from("<IQ", frame, 1)
                    got[channels[sid - 100]["topic"]].append((log_ns, bytes(frame[13:])))
    except websockets.ConnectionClosed:
        pass
    return dict(got), channels


def collect_in_thread(port: int, n_channels: int, timeout_s: float = 150.0) -> tuple[threading.Thread, dict]:
    out: dict = {}

    def body() -> None:
        out["got"], out["channels"] = asyncio.run(_collect(port, n_channels, timeout_s))

    th = threading.Thread(target=body, daemon=True)
    th.start()
    return th, out


def assert_same_as_bag(got: dict, bag: Path) -> None:
    recorded: dict[str, list] = defaultdict(list)
    for topic, log_ns, data in read_bag(bag, raw=True):
        recorded[topic].append((log_ns, bytes(data)))
    assert {t: len(v) for t, v in got.items()} == {t: len(v) for t, v in recorded.items()}
    for topic, msgs in recorded.items():  # the same CDR bytes, log time = the stamp (simulation time)
        assert sorted(got[topic]) == sorted(msgs), topic


@pytest.fixture(scope="module")
def live_run(tmp_path_factory):
    """A 0.5 s run with --foxglove and the start barrier, a WebSocket client subscribed to every channel."""
    tmp = tmp_path_factory.mktemp("live")
    port = free_port()
    n_topics = len(conventions().topics)
    th, out = collect_in_thread(port, n_topics)
    info = run(
        VEHICLE, scenario_file(tmp, 0.5), tmp / "bag", domain_id=pick_domain_id(41), foxglove_port=port,
        foxglove_wait=True,
    )  # fmt: skip
    th.join(timeout=30)
    return info, out


def test_foxglove_client_receives_every_message_the_bag_records_with_ros2_schemas(live_run):
    info, out = live_run
    got, channels = out["got"], out["channels"]
    conv = conventions()
    assert {c["topic"]: c["schemaName"] for c in channels.values()} == {t: tp.type for t, tp in conv.topics.items()}
    assert {c["schemaEncoding"] for c in channels.values()} == {"ros2msg"}
    assert {c["encoding"] for c in channels.values()} == {"cdr"}
    twist = next(c for c in channels.values() if c["topic"] == "/vehicle/twist")
    assert "geometry_msgs/Twist twist" in twist["schema"] and "MSG: geometry_msgs/Vector3" in twist["schema"]
    assert_same_as_bag(got, info.bag_dir)
    # values: the client's decoded vx and capacity at the last step are the bag table's
    table = bag_to_table(info.bag_dir)
    last_ns, data = max(got["/vehicle/twist"])
    assert last_ns == round(table["t"].iloc[-1] * 1e9)
    assert deserialize(data, "geometry_msgs/msg/TwistStamped").twist.linear.x == table["vx"].iloc[-1]
    assert info.live_view is not None and "dropped 0 in the view" in info.live_view
    assert f"served {table.shape[0] * len(conv.topics)} of" in info.live_view


def test_replay_serves_the_bag_to_a_foxglove_client(live_run, tmp_path):
    info, _ = live_run
    port = free_port()
    th, out = collect_in_thread(port, len(conventions().topics), timeout_s=90)
    domain = pick_domain_id(43)
    cmd = [sys.executable, "-m", "awd_sim.cli", "replay", str(info.bag_dir), "--rate", "4", "--quiet"]
    cmd += ["--domain-id", str(domain), "--foxglove", str(port), "--foxglove-wait"]
    res = subprocess.run(cmd, env=graph_env(domain), capture_output=True, text=True, timeout=120)
    th.join(timeout=30)
    assert res.returncode == 0, res.stderr
    assert "dropped 0 in the view" in res.stdout
    assert_same_as_bag(out["got"], info.bag_dir)


def test_slow_viewer_never_blocks_the_producer_and_its_drops_are_counted():
    view = FoxgloveView(["/awd/pressure"], port=0, queue_size=3)
    release = threading.Event()
    real_log = view.channels["/awd/pressure"].log
    view.channels["/awd/pressure"] = type(
        "Slow", (), {"log": lambda self, d, log_time: (release.wait(), real_log(d, log_time=log_time))}
    )()
    t0 = time.monotonic()
    for k in range(50):
        view.offer("/awd/pressure", k * 10_000_000, b"\x00\x01\x00\x00" + bytes(24))
    offered_s = time.monotonic() - t0
    release.set()
    stats = view.close(0.0)
    assert offered_s < 0.5  # a blocked sender never blocks offer()
    assert stats.offered["/awd/pressure"] == 50
    assert stats.dropped["/awd/pressure"] >= 46  # at most one in the sender, three in the queue
    assert stats.sent["/awd/pressure"] + stats.dropped["/awd/pressure"] == 50
    assert "dropped" in stats.line(view.url) and "/awd/pressure" in stats.line(view.url)


def test_every_channel_exists_before_a_client_can_connect(monkeypatch):
    """A client subscribing to a channel advertised while the server was still adding it got 'unknown channel'
    and none of that topic (3 of 20 replays lost one whole topic with 50 ms per channel creation)."""
    import foxglove

    created, at_start = [], []
    real_channel, real_start = foxglove.Channel, foxglove.start_server
    monkeypatch.setattr(foxglove, "Channel", lambda *a, **k: created.append(a[0]) or real_channel(*a, **k))
    monkeypatch.setattr(foxglove, "start_server", lambda **k: at_start.append(list(created)) or real_start(**k))
    topics = list(conventions().topics)
    view = FoxgloveView(topics, port=0)
    view.close(0.0)
    assert at_start == [topics]
