"""Errors and warnings of the bag layer. Every error names the bag file and what was expected."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

__all__ = [
    "BagError",
    "MissingMetadataError",
    "CorruptBagError",
    "UnknownMessageTypeError",
    "TopicTypeMismatchError",
    "NoConventionTopicsError",
    "TruncatedBagWarning",
    "DamagedBagWarning",
    "Recovered",
]


class BagError(Exception):
    """A rosbag2 bag could not be written or read; ``path`` is the offending file or directory."""

    def __init__(self, path: str | Path, message: str) -> None:
        self.path = Path(path)
        super().__init__(f"{self.path}: {message}")


class MissingMetadataError(BagError):
    """The bag directory has no ``metadata.yaml``."""


class CorruptBagError(BagError):
    """``metadata.yaml`` or the MCAP file is not what rosbag2 writes (bad magic, CRC, record, YAML)."""


class UnknownMessageTypeError(BagError):
    """A topic's message type is not in the ROS 2 Kilted type store."""

    def __init__(self, path: str | Path, topic: str, msgtype: str) -> None:
        self.topic = topic
        self.msgtype = msgtype
        super().__init__(path, f"topic {topic!r} has message type {msgtype!r}, which is not a known ROS 2 Kilted type")


class TopicTypeMismatchError(BagError):
    """A convention topic is recorded with another message type than msg_conventions/signals.yaml says."""


class NoConventionTopicsError(BagError):
    """The bag contains none of the topics of msg_conventions/signals.yaml."""


@dataclass(frozen=True)
class Recovered:
    """What a partial read recovered: file, byte offset where reading stopped, messages (all and per topic, of
    the topics read) and the last log time [ns] (None if no message)."""

    path: Path
    offset: int
    messages: int
    per_topic: dict[str, int] = field(default_factory=dict)
    last_ns: int | None = None

    def describe(self) -> str:
        topics = ", ".join(f"{t} {n}" for t, n in sorted(self.per_topic.items())) or "none"
        last = "no message" if self.last_ns is None else f"last log time {self.last_ns / 1e9:.6f} s"
        return f"{self.messages} messages ({last}; per topic: {topics})"


class TruncatedBagWarning(UserWarning):
    """The MCAP file ends before its footer (writer killed); only the complete records were read.
    ``recovered``: :class:`Recovered` (None if raised without figures)."""

    def __init__(self, message: str, recovered: Recovered | None = None) -> None:
        super().__init__(message)
        self.recovered = recovered


class DamagedBagWarning(TruncatedBagWarning):
    """A record in the middle of the MCAP file is damaged (bad CRC, compression or layout); the messages before
    it were read, nothing after it. A subclass of TruncatedBagWarning: both mean "partial read"."""
