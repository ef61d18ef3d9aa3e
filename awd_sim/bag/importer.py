"""rosbag2 bag -> canonical time-series table (awd_sim/table.py), without ROS.

Rows: one per distinct header stamp of the convention topics that carry table signals (``/clock``
only if no other such topic is in the bag); ``t`` [s] is the stamp (exact ns -> nearest double).
Signals with the same stamp are merged into one row; a signal missing at a stamp is NaN; if a
topic repeats a stamp the later message wins. Columns: ``t`` and the table signals found, in
signals.yaml order; a signal that is NaN in every message counts as not found.
``yaw`` is unwrapped along time (``numpy.unwrap``, steps < pi between samples),
starting from the wrapped value of its first sample.

A bag read only in part (truncated or damaged MCAP, see awd_sim.bag.reader) gives the table of what was
recovered: the reader's TruncatedBagWarning / DamagedBagWarning is re-issued, and the table's
``attrs["note"]`` says where reading stopped (``attrs["partial"]`` is True); a complete bag has no note.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pandas as pd

from awd_sim.bag import codec
from awd_sim.bag.errors import NoConventionTopicsError, TopicTypeMismatchError, TruncatedBagWarning
from awd_sim.bag.reader import read_bag, read_metadata
from awd_sim.conventions import TABLE_COLUMNS, conventions

__all__ = ["bag_to_table", "table_topics"]

_UNWRAPPED = tuple(s for s in TABLE_COLUMNS if codec.parse_field(s, conventions().signals[s].field).kind == "yaw")


def table_topics() -> tuple[str, ...]:
    """Convention topics carrying at least one table signal (``t`` included), in signals.yaml order."""
    conv = conventions()
    return tuple(t for t in conv.topics if any(s.name in TABLE_COLUMNS for s in conv.on_topic(t)))


def bag_to_table(bag_dir: str | Path) -> pd.DataFrame:
    """Canonical table of the bag at ``bag_dir`` (see module doc for rows, columns and ``yaw``)."""
    info = read_metadata(bag_dir)
    conv = conventions()
    present = [t for t in table_topics() if t in info.topics]
    if not present:
        raise NoConventionTopicsError(
            info.path,
            f"has topics {sorted(info.topics)}; expected at least one of {list(table_topics())} "
            "(msg_conventions/signals.yaml)",
        )
    for topic in present:
        if info.topics[topic] != conv.topics[topic].type:
            raise TopicTypeMismatchError(
                info.path / "metadata.yaml",
                f"topic {topic!r} has type {info.topics[topic]!r}; signals.yaml expects {conv.topics[topic].type!r}",
            )
    clock = conv.signals["t"].topic
    data_topics = [t for t in present if t != clock] or present
    wanted = {t: [s.name for s in conv.on_topic(t) if s.name in TABLE_COLUMNS and s.name != "t"] for t in data_topics}
    rows: dict[int, dict[str, float]] = {}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for topic, _, msg in read_bag(info.path, topics=data_topics):
            values = codec.decode(topic, msg)
            row = rows.setdefault(codec.stamp_ns(msg), {})
            for name in wanted[topic]:
                if name in values:
                    row[name] = values[name]
    notes = []
    for w in caught:
        if issubclass(w.category, TruncatedBagWarning):
            notes.append(str(w.message))
        warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    stamps = sorted(rows)
    found = {name for row in rows.values() for name in row}
    columns: dict[str, np.ndarray] = {"t": np.array([codec.ns_to_seconds(ns) for ns in stamps], dtype=np.float64)}
    for name in TABLE_COLUMNS:
        if name in found:
            col = np.array([rows[ns].get(name, np.nan) for ns in stamps], dtype=np.float64)
            if np.isnan(col).all():
                continue  # not measured (e.g. NaN-filled by table_to_bag)
            if name in _UNWRAPPED:
                ok = ~np.isnan(col)
                col[ok] = np.unwrap(col[ok])
            columns[name] = col
    table = pd.DataFrame(columns)
    if notes:
        table.attrs["partial"] = True
        table.attrs["note"] = f"partial table ({len(table)} rows): " + "; ".join(notes)
    return table
