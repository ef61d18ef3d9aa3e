"""Canonical time-series table -> rosbag2 bag on the convention topics (no ROS).

Each row becomes one message per convention topic that carries a column of the table, stamped
(header.stamp and log time) with the row's ``t`` [s] rounded to whole ns (see codec), plus one
``/clock`` message. Scalar fields of a written message whose signal is not a table column are NaN
(the importer drops all-NaN columns), so a table with some columns comes back with the
same columns. Used to turn synthetic or converted 'measured' logs into bags.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from awd_sim.bag import codec, msgtypes
from awd_sim.bag.writer import BagWriter
from awd_sim.conventions import TABLE_COLUMNS, conventions

__all__ = ["table_to_bag"]


def table_to_bag(
    table: pd.DataFrame, bag_dir: str | Path, *, compression: str = "zstd", chunk_size: int = 1 << 20
) -> Path:
    """Write ``table`` (canonical columns, ``t`` [s] finite and strictly increasing) as a bag in the
    new directory ``bag_dir``;
    ``compression`` and ``chunk_size`` [bytes] as in BagWriter; returns ``bag_dir``.
    ValueError names bad columns or times."""
    conv = conventions()
    unknown = [c for c in table.columns if c not in TABLE_COLUMNS]
    if unknown:
        raise ValueError(f"table columns {unknown} are not table signals of msg_conventions/signals.yaml")
    if "t" not in table.columns:
        raise ValueError("table has no 't' column; expected simulation time [s]")
    t = table["t"].to_numpy(dtype=np.float64)
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0.0):
        raise ValueError("table column 't' must be finite and strictly increasing")
    stamps = [codec.seconds_to_ns(v) for v in t]
    if len(set(stamps)) != len(stamps):
        raise ValueError("table column 't' has rows closer than 1 ns; they would share one stamp")
    clock = conv.signals["t"].topic
    nan = np.full(len(t), np.nan)
    plan: list[tuple[str, list[tuple[str, np.ndarray]]]] = []
    for topic in conv.topics:
        names = [s.name for s in conv.on_topic(topic) if s.name in table.columns and s.name != "t"]
        cols = [(n, table[n].to_numpy(dtype=np.float64)) for n in names]
        if cols:  # scalar fields of signals not in the table carry NaN ("not measured"), not 0
            absent = [s for s in conv.on_topic(topic) if s.name not in names and s.name != "t"]
            cols += [(s.name, nan) for s in absent if codec.parse_field(s.name, s.field).kind in ("path", "yaw")]
        if cols or topic == clock:
            plan.append((topic, cols))
    # offline: chunks of chunk_size bytes (no per-message-count chunks, no timed flushes)
    with BagWriter(
        bag_dir, compression=compression, chunk_size=chunk_size, chunk_messages=None, flush_interval_s=None
    ) as writer:
        templates = {topic: msgtypes.new_message(conv.topics[topic].type) for topic, _ in plan}
        for i, ns in enumerate(stamps):
            for topic, cols in plan:
                msg = codec.fill(templates[topic], topic, {n: v[i] for n, v in cols}, t[i])
                writer.write(topic, ns, msg)
    return Path(bag_dir)
