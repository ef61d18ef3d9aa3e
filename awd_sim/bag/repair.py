"""Close a bag whose writer was killed (``awd-sim bag repair BAG``), without ROS.

A writer killed hard (SIGKILL, power loss) leaves an MCAP without summary and footer, which rosbag2 and the
``rosbags`` reader refuse, and a ``metadata.yaml`` of its last refresh (its counts may lag what is in the file).
:func:`close_bag` rewrites the MCAP from what :mod:`awd_sim.bag.reader` recovers (every complete chunk: the
schemas, channels with their QoS metadata, and messages in file order) into a complete file (chunks, indexes,
summary, footer, the ``rosbag2`` metadata record), replaces the old one atomically (temp file + rename), and
writes ``metadata.yaml`` from the recovered channels: each topic's offered QoS is the channel's own (the
``rosbags`` reader reads zero messages of a topic whose two QoS disagree) and its count is the number of
messages in the new file. A bag whose MCAP holds no message at all (its writer died at once) becomes a closed,
empty bag. A complete bag is left untouched; a bag damaged in the middle (bad CRC, not a cut end) is refused,
since rewriting it would drop what follows the damage.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from mcap.records import Channel, Message, Schema
from mcap.writer import CompressionType, Writer

from awd_sim.bag import msgtypes
from awd_sim.bag.errors import BagError, CorruptBagError, MissingMetadataError, UnknownMessageTypeError
from awd_sim.bag.reader import MCAP_MAGIC, _Damaged, _records, _Truncated
from awd_sim.bag.writer import bag_metadata, metadata_yaml, write_metadata_file

__all__ = ["Repaired", "close_bag", "is_closed", "mcap_file"]


@dataclass(frozen=True)
class Repaired:
    """What :func:`close_bag` did: the bag, whether it rewrote it (False: it was complete already), the
    messages kept per topic, and the bytes of the cut-off tail that were dropped (an incomplete chunk)."""

    path: Path
    repaired: bool
    per_topic: dict[str, int] = field(default_factory=dict)
    dropped_bytes: int = 0

    @property
    def messages(self) -> int:
        """Messages in the bag (all topics)."""
        return sum(self.per_topic.values())


def mcap_file(bag_dir: str | Path) -> Path | None:
    """The bag's MCAP file: the one ``metadata.yaml`` names, else ``<name>_0.mcap``; None if there is none."""
    path = Path(bag_dir)
    try:
        info = yaml.safe_load((path / "metadata.yaml").read_text(encoding="utf-8"))
        names = [Path(p).name for p in info["rosbag2_bagfile_information"]["relative_file_paths"]]
    except (OSError, yaml.YAMLError, KeyError, TypeError):
        names = []
    for name in [*names, f"{path.name}_0.mcap"]:
        if (path / name).is_file():
            return path / name
    return None


def is_closed(mcap: Path) -> bool:
    """True if the MCAP file ends with its footer and closing magic (as a writer's ``finish`` leaves it)."""
    with mcap.open("rb") as f:
        size = f.seek(0, os.SEEK_END)
        if size < 8 + 9 + 20 + 8:
            return False
        f.seek(size - 8)
        return f.read(8) == MCAP_MAGIC


def close_bag(bag_dir: str | Path) -> Repaired:
    """Finish the bag at ``bag_dir`` if its MCAP has no footer (see the module doc); returns what it did.
    Errors: :class:`MissingMetadataError` (no bag there), :class:`CorruptBagError` (not MCAP, or damaged in the
    middle), :class:`UnknownMessageTypeError` (a channel of a type outside the ROS 2 Kilted type store)."""
    path = Path(bag_dir)
    mcap = mcap_file(path)
    if mcap is None:
        raise MissingMetadataError(path, "has no MCAP file; expected a rosbag2 bag directory (metadata.yaml + MCAP)")
    (path / "metadata.yaml.tmp").unlink(missing_ok=True)  # left by a writer killed while refreshing it
    if is_closed(mcap):
        return Repaired(path, False)
    schemas, channels, messages, dropped = _recover(mcap)
    for c in channels.values():  # metadata.yaml needs each type's hash: only known types can be closed
        if not msgtypes.is_known(schemas[c.schema_id].name):
            raise UnknownMessageTypeError(mcap, c.topic, schemas[c.schema_id].name)
    tmp = mcap.with_name(mcap.name + ".repair")
    tmp.unlink(missing_ok=True)  # left by a repair that was itself interrupted
    try:
        per_topic, span = _rewrite(tmp, schemas, channels, messages)
        os.replace(tmp, mcap)
    finally:
        tmp.unlink(missing_ok=True)
    topics = [(c.topic, schemas[c.schema_id].name, _qos(c), per_topic[c.topic]) for c in channels.values()]
    write_metadata_file(path, bag_metadata(mcap.name, topics, *span))
    return Repaired(path, True, per_topic, dropped)


def _recover(mcap: Path) -> tuple[dict[int, Schema], dict[int, Channel], list[Message], int]:
    """Schemas, channels and messages of the complete records of ``mcap``, and the bytes cut off its end."""
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    messages: list[Message] = []
    size = mcap.stat().st_size
    if size < len(MCAP_MAGIC) and MCAP_MAGIC.startswith(mcap.read_bytes()):
        return schemas, channels, messages, size  # killed before the magic reached the file: an empty bag
    try:
        for rec in _records(mcap):
            if isinstance(rec, Message):
                if rec.channel_id not in channels:
                    raise CorruptBagError(mcap, f"message on undeclared channel {rec.channel_id}; not repaired")
                messages.append(rec)
            elif isinstance(rec, Channel):
                if rec.schema_id not in schemas:
                    raise CorruptBagError(mcap, f"channel {rec.topic!r} names undeclared schema {rec.schema_id}")
                channels.setdefault(rec.id, rec)
            elif isinstance(rec, Schema):
                schemas.setdefault(rec.id, rec)
    except _Truncated as cut:
        return schemas, channels, messages, size - cut.offset
    except _Damaged as bad:
        raise CorruptBagError(
            mcap, f"damaged in the middle ({bad.reason}); not repaired (rewriting would drop what follows)"
        ) from None
    raise BagError(mcap, "has a footer but no closing magic; not repaired")  # _records read up to a footer


def _rewrite(
    target: Path, schemas: dict[int, Schema], channels: dict[int, Channel], messages: list[Message]
) -> tuple[dict[str, int], tuple[int | None, int | None]]:
    """Write a complete MCAP at ``target``; returns messages per topic and the (first, last) log time [ns]."""
    per_topic = {c.topic: 0 for c in channels.values()}
    first = last = None
    with target.open("xb") as f:
        out = Writer(f, compression=CompressionType.ZSTD)
        out.start(profile="ros2", library="awd_sim.bag.repair (mcap-python)")
        schema_ids = {sid: out.register_schema(s.name, s.encoding, s.data) for sid, s in schemas.items()}
        channel_ids = {
            cid: out.register_channel(c.topic, c.message_encoding, schema_ids[c.schema_id], dict(c.metadata))
            for cid, c in channels.items()
        }
        for m in messages:
            out.add_message(channel_ids[m.channel_id], m.log_time, m.data, m.publish_time, m.sequence)
            per_topic[channels[m.channel_id].topic] += 1
            first = m.log_time if first is None else min(first, m.log_time)
            last = m.log_time if last is None else max(last, m.log_time)
        topics = [(c.topic, schemas[c.schema_id].name, _qos(c), per_topic[c.topic]) for c in channels.values()]
        info = bag_metadata(target.name.removesuffix(".repair"), topics, first, last)
        out.add_metadata("rosbag2", {"serialized_metadata": metadata_yaml(info, wrapped=False)})
        out.finish()
        f.flush()
        os.fsync(f.fileno())
    return per_topic, (first, last)


def _qos(channel: Channel) -> list[dict[str, Any]]:
    """The channel's offered QoS profiles (the YAML list rosbag2 keeps in its metadata), [] if it has none."""
    text = channel.metadata.get("offered_qos_profiles", "")
    profiles = yaml.safe_load(text) if text else []
    return profiles if isinstance(profiles, list) else []
