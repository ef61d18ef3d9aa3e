"""A bag writer killed hard (issue 20): the MCAP on disk holds every chunk but the one in progress (chunks of at
most 256 messages), the tolerant reader recovers them in time order, and ``close_bag`` / ``awd-sim bag repair``
turn the file into a complete bag that the independent ``rosbags`` reader opens, with a metadata.yaml whose counts
and QoS agree with the MCAP's channels."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import warnings
from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader

from awd_sim.bag import CorruptBagError, TruncatedBagWarning, UnknownMessageTypeError, read_bag
from awd_sim.bag.repair import close_bag, is_closed, mcap_file
from awd_sim.conventions import conventions
from tests.test_bag_damaged import damaged_bag
from tests.test_run_cli_tools import small_table

ROOT = Path(__file__).resolve().parent.parent
DT_NS = 10_000_000  # one step [ns] of the child writer

# writes every convention topic once per step (stamp k x 10 ms), prints k once the step is queued, 1 ms apart
CHILD = """
import sys, time
from awd_sim.bag import BagWriter, codec, msgtypes
from awd_sim.conventions import conventions
topics = conventions().topics
w = BagWriter(sys.argv[1]{args})
k = 0
while True:
    for topic, tp in topics.items():
        msg = codec.fill(msgtypes.new_message(tp.type), topic, {{}}, k * 0.01)
        w.write_cdr(topic, k * {dt}, msgtypes.serialize(msg, tp.type))
    print(k, flush=True)
    k += 1
    time.sleep(0.001)
"""


def killed_writer(bag: Path, steps: int, args: str = "") -> int:
    """Run a BagWriter in a child process and SIGKILL it once ``steps`` steps were queued (about 0.5 s of wall
    time: less than the writer's flush interval); returns the steps queued before the kill."""
    code = textwrap.dedent(CHILD.format(args=args, dt=DT_NS))
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen([sys.executable, "-c", code, str(bag)], stdout=subprocess.PIPE, env=env, text=True)
    try:
        for line in proc.stdout:
            if int(line) + 1 >= steps:
                proc.send_signal(signal.SIGKILL)
                return int(line) + 1
    finally:
        proc.kill()
        proc.wait(timeout=30)
    raise AssertionError("the writer ended before the kill")


def per_topic_stamps(bag: Path) -> tuple[dict[str, list[int]], list]:
    stamps: dict[str, list[int]] = {}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for topic, ns, _ in read_bag(bag, raw=True):
            stamps.setdefault(topic, []).append(ns)
    return stamps, [w for w in caught if issubclass(w.category, TruncatedBagWarning)]


def rosbags_counts(bag: Path) -> dict[str, int]:
    counts: dict[str, int] = {}
    with AnyReader([bag]) as reader:
        for conn, _, raw in reader.messages():
            reader.deserialize(raw, conn.msgtype)
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
    return counts


def test_a_killed_writer_keeps_every_step_but_the_last_chunk_on_every_topic_in_time_order(tmp_path):
    bag = tmp_path / "bag"
    queued = killed_writer(bag, 400)
    stamps, partial = per_topic_stamps(bag)
    assert partial, "a killed writer leaves no footer"
    assert set(stamps) == set(conventions().topics)
    for topic, got in stamps.items():
        # a prefix of the steps, without holes, in time order; at most one chunk (256 messages ~ 20 steps) lost
        assert got == [k * DT_NS for k in range(len(got))], topic
        assert len(got) >= 0.9 * queued, (topic, len(got), queued)


def test_close_bag_makes_a_killed_writers_bag_complete_for_rosbags_with_matching_metadata(tmp_path):
    bag = tmp_path / "bag"
    killed_writer(bag, 300)
    before, _ = per_topic_stamps(bag)
    with pytest.raises(Exception):  # noqa: B017 - whatever rosbags says: it cannot open a file without footer
        rosbags_counts(bag)
    done = close_bag(bag)
    assert done.repaired and done.per_topic == {t: len(s) for t, s in before.items()}
    after, partial = per_topic_stamps(bag)
    assert after == before and not partial  # nothing lost, nothing reordered, no warning any more
    assert rosbags_counts(bag) == done.per_topic
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    with mcap_file(bag).open("rb") as f:
        channels = {c.topic: c for c in make_reader(f).get_summary().channels.values()}
    for entry in info["topics_with_message_count"]:
        tm = entry["topic_metadata"]
        assert entry["message_count"] == done.per_topic[tm["name"]]
        assert tm["offered_qos_profiles"] == yaml.safe_load(channels[tm["name"]].metadata["offered_qos_profiles"])
    assert info["message_count"] == done.messages
    assert not (bag / "metadata.yaml.tmp").exists()
    assert close_bag(bag).repaired is False  # a complete bag is left as it is


def test_a_writer_killed_at_once_leaves_a_bag_that_closes_empty(tmp_path):
    bag = tmp_path / "bag"
    code = "import os, sys\nfrom awd_sim.bag import BagWriter\nBagWriter(sys.argv[1])\nos.kill(os.getpid(), 9)"
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    assert subprocess.run([sys.executable, "-c", code, str(bag)], env=env).returncode == -9
    assert mcap_file(bag).stat().st_size > 8 and not is_closed(mcap_file(bag))  # magic and header, no footer
    done = close_bag(bag)
    assert done.repaired and done.messages == 0
    assert rosbags_counts(bag) == {}
    stamps, partial = per_topic_stamps(bag)
    assert stamps == {} and not partial


def test_close_bag_refuses_a_bag_damaged_in_the_middle_and_leaves_it_as_it_was(tmp_path):
    bag, _, _ = damaged_bag(small_table(1200, 0.01), tmp_path / "bag")
    mcap = mcap_file(bag)
    data = mcap.read_bytes()[:-100]  # cut off the footer too: only the damage stops the repair
    mcap.write_bytes(data)
    with pytest.raises(CorruptBagError, match="damaged in the middle"):
        close_bag(bag)
    assert mcap.read_bytes() == data and sorted(p.name for p in bag.iterdir()) == ["bag_0.mcap", "metadata.yaml"]


def test_bag_repair_command_closes_a_killed_bag_and_exits_2_on_a_missing_one(tmp_path):
    bag = tmp_path / "bag"
    killed_writer(bag, 200)
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    cmd = [sys.executable, "-m", "awd_sim.cli", "bag", "repair"]
    proc = subprocess.run([*cmd, str(bag)], env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert f"{bag}: closed: " in proc.stdout and "/vehicle/twist " in proc.stdout
    assert sum(rosbags_counts(bag).values()) > 0
    again = subprocess.run([*cmd, str(bag)], env=env, capture_output=True, text=True, timeout=120)
    assert again.returncode == 0 and "complete already" in again.stdout
    missing = subprocess.run([*cmd, str(tmp_path / "nope")], env=env, capture_output=True, text=True, timeout=120)
    assert missing.returncode == 2 and "Traceback" not in missing.stderr
    assert missing.stderr.strip().splitlines() == [missing.stderr.strip()] and "nope" in missing.stderr


def test_close_bag_names_a_channel_of_an_unknown_type_and_leaves_the_bag_as_it_was(tmp_path):
    from mcap.writer import Writer

    bag = tmp_path / "bag"
    bag.mkdir()
    mcap = bag / "bag_0.mcap"
    with mcap.open("wb") as f:  # a foreign writer's bag cut before its footer, with a custom type
        w = Writer(f)
        w.start(profile="ros2")
        sid = w.register_schema("my_pkg/msg/Foo", "ros2msg", b"int32 a")
        cid = w.register_channel("/foo", "cdr", sid, {"offered_qos_profiles": ""})
        w.add_message(cid, 1, b"\x00\x01\x00\x00\x01\x00\x00\x00", 1)
        w.flush()
    data = mcap.read_bytes()
    with pytest.raises(UnknownMessageTypeError, match="/foo.*my_pkg/msg/Foo"):
        close_bag(bag)
    assert mcap.read_bytes() == data and [p.name for p in bag.iterdir()] == ["bag_0.mcap"]
