"""rosbag2 MCAP bag reader without ROS, tolerant of truncated files.

The MCAP file is scanned record by record from the start (no summary needed), so a file whose
writer was killed is read up to its last complete chunk, with a :class:`TruncatedBagWarning`, and a
file damaged in the middle (a chunk whose CRC, compression or layout is broken) is read up to the
damage, with a :class:`DamagedBagWarning`. Both warnings say where reading stopped (byte offset),
how many messages were recovered per topic and the last log time; the same figures are in the
warning's ``recovered`` attribute (:class:`Recovered`). A file that is not MCAP at all (bad magic)
and a bad metadata.yaml raise :class:`CorruptBagError`. Messages come in file order, which is write
order for :class:`awd_sim.bag.writer.BagWriter`.
"""

from __future__ import annotations

import os
import struct
import warnings
from collections.abc import Collection, Iterator
from dataclasses import dataclass
from io import BytesIO
from pathlib import Path
from typing import Any

import yaml
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, Message, Schema
from mcap.stream_reader import breakup_chunk

from awd_sim.bag import msgtypes
from awd_sim.bag.errors import (
    CorruptBagError,
    DamagedBagWarning,
    MissingMetadataError,
    Recovered,
    TruncatedBagWarning,
    UnknownMessageTypeError,
)

__all__ = ["BagInfo", "read_metadata", "read_bag"]

MCAP_MAGIC = b"\x89MCAP0\r\n"
_HEAD = struct.Struct("<BQ")
_Loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


@dataclass(frozen=True)
class BagInfo:
    """What ``metadata.yaml`` says: bag directory, MCAP files, ``{topic: type}``, ``{topic: count}``."""

    path: Path
    files: tuple[Path, ...]
    topics: dict[str, str]
    message_counts: dict[str, int]
    version: int
    ros_distro: str


def read_metadata(bag_dir: str | Path) -> BagInfo:
    """Parse and check ``<bag_dir>/metadata.yaml`` (MCAP storage only)."""
    path = Path(bag_dir)
    meta = path / "metadata.yaml"
    if not meta.is_file():
        raise MissingMetadataError(meta, "does not exist; expected a rosbag2 bag directory with metadata.yaml")
    try:
        raw = yaml.load(meta.read_text(encoding="utf-8"), Loader=_Loader)
        info = raw["rosbag2_bagfile_information"]
        storage = info["storage_identifier"]
        rel = [str(p) for p in info["relative_file_paths"]]
        topics, counts = {}, {}
        for entry in info.get("topics_with_message_count") or []:
            tm = entry["topic_metadata"]
            topics[tm["name"]] = tm["type"]
            counts[tm["name"]] = int(entry.get("message_count", 0))
    except (yaml.YAMLError, KeyError, TypeError, ValueError, UnicodeDecodeError) as exc:
        raise CorruptBagError(meta, f"is not rosbag2 metadata (expected rosbag2_bagfile_information): {exc!r}") from exc
    if storage != "mcap":
        raise CorruptBagError(meta, f"storage_identifier is {storage!r}; expected 'mcap'")
    files = tuple(path / Path(p).name for p in rel)
    missing = [str(f) for f in files if not f.is_file()]
    if missing or not files:
        raise CorruptBagError(meta, f"relative_file_paths {rel} name missing MCAP files {missing}")
    return BagInfo(path, files, topics, counts, int(info.get("version", 0)), str(info.get("ros_distro", "")))


class _Truncated(Exception):
    def __init__(self, offset: int) -> None:
        self.offset = offset


class _Damaged(Exception):
    def __init__(self, offset: int, reason: str) -> None:
        self.offset, self.reason = offset, reason


def _parse(opcode: int, body: bytes, length: int) -> list[Schema | Channel | Message]:
    if opcode == Opcode.CHUNK:  # schemas, channels and messages, CRC checked
        return breakup_chunk(Chunk.read(ReadDataStream(BytesIO(body))), validate_crc=True)
    if opcode == Opcode.SCHEMA:
        return [Schema.read(ReadDataStream(BytesIO(body)))]
    if opcode == Opcode.CHANNEL:
        return [Channel.read(ReadDataStream(BytesIO(body)))]
    if opcode == Opcode.MESSAGE:
        return [Message.read(ReadDataStream(BytesIO(body)), length)]
    return []  # header, indexes, statistics, metadata, ...


def _records(path: Path) -> Iterator[Schema | Channel | Message]:
    """Schema, Channel and Message records of one MCAP file in file order; _Truncated at a cut end."""
    with path.open("rb") as f:
        size = os.fstat(f.fileno()).st_size
        magic = f.read(8)
        if magic != MCAP_MAGIC:
            what = "is empty" if size == 0 else "does not start with the MCAP magic"
            raise CorruptBagError(path, f"{what}; expected an MCAP file")
        while True:
            pos = f.tell()
            head = f.read(9)
            if len(head) < 9:
                raise _Truncated(pos)
            opcode, length = _HEAD.unpack(head)
            if length > size - pos - 9:
                raise _Truncated(pos)
            body = f.read(length)
            if opcode == Opcode.FOOTER:
                if f.read(8) != MCAP_MAGIC:
                    raise _Truncated(pos)
                return
            try:
                records = _parse(opcode, body, length)
            except Exception as exc:  # bad CRC, decompression, record layout
                raise _Damaged(pos, f"invalid MCAP record (opcode {opcode:#x}) at byte {pos}: {exc}") from exc
            yield from records


def read_bag(
    bag_dir: str | Path, topics: Collection[str] | None = None, *, raw: bool = False
) -> Iterator[tuple[str, int, Any]]:
    """Yield ``(topic, log_time_ns, message)`` for every message (of ``topics``, if given) in file order.

    ``message`` is a rosbags object (``raw=True``: the CDR bytes). A truncated MCAP yields its complete
    chunks and then warns :class:`TruncatedBagWarning`. Errors: :class:`MissingMetadataError`,
    :class:`CorruptBagError`, :class:`UnknownMessageTypeError` (for a selected topic).
    """
    info = read_metadata(bag_dir)
    wanted = set(info.topics) if topics is None else set(topics)
    if not raw:
        for topic in sorted(wanted & set(info.topics)):
            if not msgtypes.is_known(info.topics[topic]):
                raise UnknownMessageTypeError(info.path / "metadata.yaml", topic, info.topics[topic])
    for path in info.files:
        yield from _read_file(path, wanted, raw)


def _read_file(path: Path, wanted: set[str], raw: bool) -> Iterator[tuple[str, int, Any]]:
    schemas: dict[int, str] = {}
    channels: dict[int, tuple[str, str] | None] = {}
    count = 0
    per_topic: dict[str, int] = {}
    last = {"ns": None}

    def recovered(offset: int) -> Recovered:
        return Recovered(path, offset, count, dict(per_topic), last["ns"])

    try:
        for rec in _records(path):
            if isinstance(rec, Message):
                count += 1
                chan = channels.get(rec.channel_id)
                if chan is None:
                    if rec.channel_id not in channels:
                        raise CorruptBagError(path, f"message on undeclared channel {rec.channel_id}")
                    continue
                topic, msgtype = chan
                per_topic[topic] = per_topic.get(topic, 0) + 1
                if last["ns"] is None or rec.log_time > last["ns"]:
                    last["ns"] = rec.log_time
                if raw:
                    yield topic, rec.log_time, rec.data
                else:
                    try:
                        msg = msgtypes.deserialize(rec.data, msgtype)
                    except Exception as exc:
                        raise CorruptBagError(
                            path, f"message #{count} on {topic!r} is not valid {msgtype} CDR"
                        ) from exc
                    yield topic, rec.log_time, msg
            elif isinstance(rec, Schema):
                schemas[rec.id] = rec.name
            elif isinstance(rec, Channel):
                msgtype = schemas.get(rec.schema_id, "")
                if rec.message_encoding != "cdr":
                    raise CorruptBagError(
                        path, f"topic {rec.topic!r} has encoding {rec.message_encoding!r}; expected cdr"
                    )
                if rec.topic not in wanted:
                    channels[rec.id] = None
                    continue
                if not raw and not msgtypes.is_known(msgtype):
                    raise UnknownMessageTypeError(path, rec.topic, msgtype or "<no schema>")
                channels[rec.id] = (rec.topic, msgtype)
    except _Truncated as cut:
        rec = recovered(cut.offset)
        warnings.warn(
            TruncatedBagWarning(
                f"{path}: MCAP ends at byte {cut.offset} before its footer (writer interrupted?); "
                f"recovered {rec.describe()} from the complete chunks",
                rec,
            ),
            stacklevel=3,
        )
    except _Damaged as bad:
        rec = recovered(bad.offset)
        warnings.warn(
            DamagedBagWarning(f"{path}: damaged: {bad.reason}; read stopped there; recovered {rec.describe()}", rec),
            stacklevel=3,
        )
