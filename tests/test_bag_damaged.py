"""A bag damaged in the middle: everything before the damage is recovered, with a warning saying where it stopped."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from mcap.reader import make_reader

from awd_sim.bag import DamagedBagWarning, bag_to_table, read_bag, table_to_bag
from awd_sim.conventions import TABLE_COLUMNS


@pytest.fixture(scope="module")
def table() -> pd.DataFrame:
    """12 s at 10 ms of every table signal (random values; yaw left out: the importer unwraps it)."""
    rng = np.random.default_rng(7)
    t = np.round(np.arange(1201) * 0.01, 10)
    cols = {"t": t} | {c: rng.normal(size=len(t)) for c in TABLE_COLUMNS if c not in ("t", "yaw")}
    return pd.DataFrame(cols)


def damaged_bag(table: pd.DataFrame, bag: Path, n_bytes: int = 64):
    """The table as a bag of 64 KiB chunks, with ``n_bytes`` overwritten by 0x5A in the middle of the chunk
    that holds the file's middle byte; returns (bag, that chunk's index entry)."""
    table_to_bag(table, bag, chunk_size=1 << 16)
    (mcap,) = bag.glob("*.mcap")
    with mcap.open("rb") as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    data = bytearray(mcap.read_bytes())
    middle = len(data) // 2
    chunk = next(c for c in chunks if c.chunk_start_offset <= middle < c.chunk_start_offset + c.chunk_length)
    at = chunk.chunk_start_offset + chunk.chunk_length // 2
    data[at : at + n_bytes] = b"\x5a" * n_bytes
    mcap.write_bytes(bytes(data))
    return bag, chunk, len(chunks)


def test_corrupt_chunk_in_the_middle_recovers_every_message_before_it_and_says_where_it_stopped(table, tmp_path):
    bag, chunk, n_chunks = damaged_bag(table, tmp_path / "bag")
    assert n_chunks >= 5  # the damage is in the middle, not at an end
    with pytest.warns(DamagedBagWarning) as caught:
        got = list(read_bag(bag, raw=True))
    rec = caught[0].message.recovered
    message = str(caught[0].message)
    # every message before the damaged chunk, in order, and none of it or after it
    assert got and max(ns for _, ns, _ in got) < chunk.message_start_time + 1
    assert max(ns for _, ns, _ in got) <= chunk.message_start_time
    stamps_before = {ns for _, ns, _ in got}
    expected_steps = int(np.sum(table["t"].to_numpy() * 1e9 < chunk.message_start_time - 0.5))
    assert len(stamps_before) >= expected_steps
    assert rec.messages == len(got) == sum(rec.per_topic.values())
    assert rec.offset == chunk.chunk_start_offset
    assert rec.last_ns == max(ns for _, ns, _ in got)
    assert f"at byte {chunk.chunk_start_offset}" in message and "read stopped there" in message
    assert f"last log time {rec.last_ns / 1e9:.6f} s" in message and "/vehicle/twist" in message


def test_importer_returns_the_rows_before_the_damage_with_a_note(table, tmp_path):
    bag, chunk, _ = damaged_bag(table, tmp_path / "bag")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        part = bag_to_table(bag)
    assert any(issubclass(w.category, DamagedBagWarning) for w in caught)
    assert part.attrs["partial"] is True and "damaged" in part.attrs["note"]
    assert f"partial table ({len(part)} rows)" in part.attrs["note"]
    complete = part.dropna()
    n = len(complete)
    assert n >= len(part) - 1  # at most the step cut by the chunk boundary lacks some topics
    assert 0.2 * len(table) < n < 0.8 * len(table)
    cols = list(part.columns)
    pd.testing.assert_frame_equal(complete.reset_index(drop=True), table.loc[: n - 1, cols].reset_index(drop=True))


def test_a_complete_bag_imports_without_a_note(table, tmp_path):
    table_to_bag(table.iloc[:50], tmp_path / "bag")
    assert "note" not in bag_to_table(tmp_path / "bag").attrs
