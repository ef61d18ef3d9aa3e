"""read_bag / bag_to_table: truncated files recover a prefix; bad bags raise named errors."""

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as RosbagsWriter
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from awd_sim.bag import (
    BagWriter,
    CorruptBagError,
    DamagedBagWarning,
    MissingMetadataError,
    NoConventionTopicsError,
    TopicTypeMismatchError,
    TruncatedBagWarning,
    UnknownMessageTypeError,
    bag_to_table,
    read_bag,
    table_to_bag,
)
from awd_sim.table import to_table

ROOT = Path(__file__).resolve().parent.parent
CLOCK = "rosgraph_msgs/msg/Clock"


def _clock_cdr(ns):
    sec, nsec = divmod(ns, 1_000_000_000)
    return b"\x00\x01\x00\x00" + sec.to_bytes(4, "little", signed=True) + nsec.to_bytes(4, "little")


def _chunked_bag(bag, n=3000):
    """/clock bag with many small chunks and distinct log times i * 1 ms."""
    with BagWriter(bag, chunk_size=2000, flush_interval_s=None) as w:
        for i in range(n):
            w.write_cdr("/clock", i * 1_000_000, _clock_cdr(i * 1_000_000))
    return bag / f"{bag.name}_0.mcap"


def _chunk_indexes(mcap_path):
    with open(mcap_path, "rb") as f:
        return make_reader(f).get_summary().chunk_indexes


def test_reader_reads_every_message_of_a_complete_bag_without_warning(tmp_path, recwarn):
    _chunked_bag(tmp_path / "bag", n=500)
    got = [(topic, ns, msg.clock.sec * 10**9 + msg.clock.nanosec) for topic, ns, msg in read_bag(tmp_path / "bag")]
    assert got == [("/clock", i * 1_000_000, i * 1_000_000) for i in range(500)]
    assert not [w for w in recwarn if issubclass(w.category, TruncatedBagWarning)]


@pytest.mark.parametrize("where", ["mid_chunk", "chunk_boundary", "in_summary"])
def test_truncated_mcap_recovers_the_messages_of_complete_chunks(tmp_path, where):
    mcap = _chunked_bag(tmp_path / "bag")
    chunks = _chunk_indexes(mcap)
    assert len(chunks) > 10
    k = len(chunks) // 2
    if where == "mid_chunk":
        cut = chunks[k].chunk_start_offset + chunks[k].chunk_length // 2
        expected = [i for i in range(3000) if i * 1_000_000 < chunks[k].message_start_time]
    elif where == "chunk_boundary":
        cut = chunks[k].chunk_start_offset
        expected = [i for i in range(3000) if i * 1_000_000 < chunks[k].message_start_time]
    else:
        last = chunks[-1]
        cut = last.chunk_start_offset + last.chunk_length + last.message_index_length + 10
        expected = list(range(3000))
    data = mcap.read_bytes()
    mcap.write_bytes(data[:cut])
    with pytest.warns(TruncatedBagWarning, match=f"recovered {len(expected)} messages"):
        got = [ns for _, ns, _ in read_bag(tmp_path / "bag")]
    assert got == [i * 1_000_000 for i in expected]


def test_bag_of_a_killed_writer_process_gives_a_table_prefix(tmp_path):
    bag = tmp_path / "bag"
    child = textwrap.dedent(
        f"""
        import numpy as np
        from awd_sim.bag import BagWriter, codec, msgtypes
        w = BagWriter({str(bag)!r}, chunk_size=4096, flush_interval_s=0.02)
        msg = msgtypes.new_message("geometry_msgs/msg/TwistStamped")
        k = 0
        while True:
            t = k / 1000
            codec.fill(msg, "/vehicle/twist", {{"vx": float(k), "vy": 0.5, "yaw_rate": -0.25}}, t)
            w.write("/vehicle/twist", codec.seconds_to_ns(t), msg)
            k += 1
            if k == 2000:
                print("ready", flush=True)
        """
    )
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen([sys.executable, "-c", child], stdout=subprocess.PIPE, env=env, text=True)
    assert proc.stdout.readline().strip() == "ready"
    time.sleep(0.3)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    with pytest.warns(TruncatedBagWarning):
        table = bag_to_table(bag)
    n = len(table)
    assert n > 0
    assert np.array_equal(table["vx"].to_numpy(), np.arange(n, dtype=float))
    assert np.array_equal(table["t"].to_numpy(), np.arange(n) / 1000)
    assert (table["vy"] == 0.5).all() and (table["yaw_rate"] == -0.25).all()


def test_missing_metadata_is_a_named_error(tmp_path):
    _chunked_bag(tmp_path / "bag", n=10)
    (tmp_path / "bag" / "metadata.yaml").unlink()
    with pytest.raises(MissingMetadataError, match="metadata.yaml"):
        list(read_bag(tmp_path / "bag"))
    with pytest.raises(MissingMetadataError):
        bag_to_table(tmp_path / "nowhere")


def test_garbage_metadata_is_a_corrupt_bag(tmp_path):
    _chunked_bag(tmp_path / "bag", n=10)
    (tmp_path / "bag" / "metadata.yaml").write_text("just: [a list\n")
    with pytest.raises(CorruptBagError, match="metadata.yaml"):
        list(read_bag(tmp_path / "bag"))


def test_flipped_bytes_inside_a_chunk_recover_the_chunks_before_it_with_a_warning(tmp_path):
    mcap = _chunked_bag(tmp_path / "bag", n=1000)
    indexes = _chunk_indexes(mcap)
    chunk = indexes[2]
    before = indexes[1].message_end_time // 1_000_000 + 1  # messages i * 1 ms in chunks 0 and 1
    data = bytearray(mcap.read_bytes())
    mid = chunk.chunk_start_offset + chunk.chunk_length - 40
    data[mid : mid + 16] = bytes(b ^ 0xFF for b in data[mid : mid + 16])
    mcap.write_bytes(bytes(data))
    with pytest.warns(DamagedBagWarning, match=f"damaged: invalid MCAP record .* at byte {chunk.chunk_start_offset}"):
        got = [ns for _, ns, _ in read_bag(tmp_path / "bag")]
    assert 0 < before < 1000
    assert got == [i * 1_000_000 for i in range(before)]


@pytest.mark.parametrize("content", [b"", b"not an mcap file at all"])
def test_non_mcap_file_is_a_corrupt_bag(tmp_path, content):
    mcap = _chunked_bag(tmp_path / "bag", n=10)
    mcap.write_bytes(content)
    with pytest.raises(CorruptBagError, match="MCAP"):
        list(read_bag(tmp_path / "bag"))


def _rosbags_bag(path, topic, msgtype, msgdef_text):
    """A bag written by the independent rosbags writer, with a message type of our choosing."""
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(msgdef_text, msgtype))
    cls = store.types[msgtype]
    with RosbagsWriter(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conn = w.add_connection(topic, msgtype, typestore=store)
        fields = {name: 1.0 for name, _ in store.fielddefs[msgtype][1]}
        w.write(conn, 42, store.serialize_cdr(cls(**fields), msgtype))


def test_unknown_message_type_names_topic_and_type(tmp_path):
    _rosbags_bag(tmp_path / "bag", "/foo", "my_pkg/msg/Foo", "float64 x\n")
    with pytest.raises(UnknownMessageTypeError, match="'/foo'.*'my_pkg/msg/Foo'"):
        list(read_bag(tmp_path / "bag"))
    assert [(t, ns, len(raw)) for t, ns, raw in read_bag(tmp_path / "bag", raw=True)] == [("/foo", 42, 12)]


def test_bag_without_convention_topics_is_a_named_error(tmp_path):
    _rosbags_bag(tmp_path / "bag", "/foo", "my_pkg/msg/Foo", "float64 x\n")
    with pytest.raises(NoConventionTopicsError, match="/foo"):
        bag_to_table(tmp_path / "bag")


def test_convention_topic_with_another_type_is_a_named_error(tmp_path):
    _rosbags_bag(tmp_path / "bag", "/vehicle/twist", "my_pkg/msg/Twist", "float64 linear_x\n")
    with pytest.raises(TopicTypeMismatchError, match="/vehicle/twist.*geometry_msgs/msg/TwistStamped"):
        bag_to_table(tmp_path / "bag")


def test_table_of_a_truncated_exported_bag_is_a_prefix_of_the_table(tmp_path):
    n = 4000
    t = np.arange(n) / 200
    table = to_table({"t": t, "vx": np.sin(t), "throttle": np.linspace(0, 1, n)})
    table_to_bag(table, tmp_path / "bag", chunk_size=20_000)
    mcap = tmp_path / "bag" / "bag_0.mcap"
    chunks = _chunk_indexes(mcap)
    data = mcap.read_bytes()
    mcap.write_bytes(data[: chunks[-1].chunk_start_offset + 100])
    with pytest.warns(TruncatedBagWarning):
        back = bag_to_table(tmp_path / "bag")
    assert 0 < len(back) < n
    assert back.equals(table.iloc[: len(back)].reset_index(drop=True))
