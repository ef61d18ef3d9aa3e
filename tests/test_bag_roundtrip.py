"""table -> bag -> table is lossless; rows merge by stamp; the rosbags reader sees the exported values."""

import math

import numpy as np
import pandas as pd
import pytest
from rosbags.highlevel import AnyReader

from awd_sim.bag import BagWriter, bag_to_table, codec, msgtypes, table_to_bag
from awd_sim.conventions import TABLE_COLUMNS, conventions
from awd_sim.table import to_table


def _full_table(n=1500, seed=7):
    rng = np.random.default_rng(seed)
    cols = {c: rng.normal(scale=10.0, size=n) for c in TABLE_COLUMNS}
    cols["t"] = np.arange(n) / 200  # on the ns grid
    cols["yaw"] = 0.3 + np.cumsum(rng.uniform(-0.2, 0.6, size=n))  # unwrapped heading, many turns
    cols["gear"] = rng.integers(0, 7, size=n).astype(float)
    cols["vx"][5] = np.nan
    return to_table(cols)


def _bits(a):
    return np.asarray(a, dtype=np.float64).view(np.int64)


def test_full_table_round_trips_bitwise_except_yaw_within_a_few_ulp(tmp_path):
    table = _full_table()
    back = bag_to_table(table_to_bag(table, tmp_path / "bag"))
    assert list(back.columns) == list(table.columns)
    assert len(back) == len(table)
    for col in table.columns:
        if col == "yaw":
            assert np.max(np.abs(back[col] - table[col])) <= 8 * np.spacing(np.max(np.abs(table[col])))
        else:
            assert np.array_equal(_bits(back[col]), _bits(table[col])), col


@pytest.mark.parametrize("compression", ["zstd", "lz4", "none"])
def test_partial_table_comes_back_with_exactly_its_columns(tmp_path, compression):
    t = np.arange(300) / 100
    table = to_table({"t": t, "vx": 20 + np.sin(t), "wheel_speed_rl": 60 + t, "awd_pressure_cmd": 1e5 * t})
    back = bag_to_table(table_to_bag(table, tmp_path / "bag", compression=compression))
    pd.testing.assert_frame_equal(back, table, check_exact=True)


def test_yaw_is_unwrapped_over_many_turns(tmp_path):
    t = np.arange(2000) / 100
    yaw = 0.5 * t**1.5  # 0 .. 44.7 rad, steps < pi
    back = bag_to_table(table_to_bag(to_table({"t": t, "yaw": yaw}), tmp_path / "bag"))
    assert np.max(np.abs(back["yaw"].to_numpy() - yaw)) < 1e-12
    assert back["yaw"].iloc[-1] > 44.0


def test_signals_with_the_same_stamp_merge_and_other_stamps_get_their_own_rows(tmp_path):
    bag = tmp_path / "bag"
    twist = msgtypes.new_message("geometry_msgs/msg/TwistStamped")
    accel = msgtypes.new_message("geometry_msgs/msg/AccelStamped")
    with BagWriter(bag) as w:
        for t, vx in [(0.0, 1.0), (0.01, 2.0)]:
            codec.fill(twist, "/vehicle/twist", {"vx": vx, "vy": 0.0, "yaw_rate": 0.0}, t)
            w.write("/vehicle/twist", 0, twist)
        for t, ax in [(0.005, -1.0), (0.01, -2.0)]:
            codec.fill(accel, "/vehicle/accel", {"ax": ax, "ay": 0.5}, t)
            w.write("/vehicle/accel", 0, accel)
    back = bag_to_table(bag)
    assert list(back.columns) == ["t", "vx", "vy", "ax", "ay", "yaw_rate"]
    assert back["t"].tolist() == [0.0, 0.005, 0.01]
    assert back["vx"].tolist()[0::2] == [1.0, 2.0] and math.isnan(back["vx"][1])
    assert math.isnan(back["ax"][0]) and back["ax"].tolist()[1:] == [-1.0, -2.0]


def test_table_rows_come_from_header_stamps_not_log_times(tmp_path):
    bag = tmp_path / "bag"
    msg = msgtypes.new_message("sensor_msgs/msg/FluidPressure")
    with BagWriter(bag) as w:
        for k in range(5):  # received late and out of order on the wall clock
            codec.fill(msg, "/awd/pressure", {"awd_pressure": 1e5 * k}, k / 10)
            w.write("/awd/pressure", 10**18 - k, msg)
    back = bag_to_table(bag)
    assert back["t"].tolist() == [0.0, 0.1, 0.2, 0.3, 0.4]
    assert back["awd_pressure"].tolist() == [0.0, 1e5, 2e5, 3e5, 4e5]


def test_clock_only_bag_gives_a_time_column(tmp_path):
    back = bag_to_table(table_to_bag(to_table({"t": np.arange(10) / 10}), tmp_path / "bag"))
    assert list(back.columns) == ["t"]
    assert np.array_equal(_bits(back["t"]), _bits(np.arange(10) / 10))


def test_rosbags_reads_the_exported_bag_with_one_message_per_row_and_topic(tmp_path):
    table = _full_table(n=200)
    bag = table_to_bag(table, tmp_path / "bag")
    conv = conventions()
    per_topic = {}
    with AnyReader([bag]) as r:
        for conn, log_ns, raw in r.messages():
            msg = r.deserialize(raw, conn.msgtype)
            assert codec.stamp_ns(msg) == log_ns
            per_topic.setdefault(conn.topic, []).append(codec.decode(conn.topic, msg))
    expected_topics = {t for t in conv.topics if any(s.name in TABLE_COLUMNS for s in conv.on_topic(t))}
    assert set(per_topic) == expected_topics
    assert all(len(v) == len(table) for v in per_topic.values())
    assert [d["wheel_speed_fr"] for d in per_topic["/vehicle/wheels"]] == table["wheel_speed_fr"].tolist()
    assert [d["t"] for d in per_topic["/clock"]] == table["t"].tolist()


def test_exporter_rejects_bad_tables(tmp_path):
    with pytest.raises(ValueError, match="strictly increasing"):
        table_to_bag(pd.DataFrame({"t": [0.0, 0.0], "vx": [1.0, 2.0]}), tmp_path / "a")
    with pytest.raises(ValueError, match="velocity_x"):
        table_to_bag(pd.DataFrame({"t": [0.0], "velocity_x": [1.0]}), tmp_path / "b")
    with pytest.raises(ValueError, match="'t'"):
        table_to_bag(pd.DataFrame({"vx": [1.0]}), tmp_path / "c")


def test_awd_capacity_the_recorder_has_is_a_table_column_but_never_a_compared_output(tmp_path):
    """/awd/capacity (awd_module's clutch-pack capacity) reaches the table: bag_to_table reads it."""
    from awd_sim.conventions import OUTPUT_SIGNALS

    bag = tmp_path / "bag"
    cap = msgtypes.new_message("sensor_msgs/msg/JointState")
    with BagWriter(bag) as w:
        for t, value in [(0.0, 0.0), (0.01, 123.5), (0.02, 250.25)]:
            codec.fill(cap, "/awd/capacity", {"awd_capacity": value}, t)
            w.write("/awd/capacity", 0, cap)
    back = bag_to_table(bag)
    assert list(back.columns) == ["t", "awd_capacity"]
    assert back["awd_capacity"].tolist() == [0.0, 123.5, 250.25]
    assert "awd_capacity" in TABLE_COLUMNS and "awd_capacity" not in OUTPUT_SIGNALS
