"""rosbag2 MCAP bag I/O without ROS (no rclpy): writer, reader, table import/export, and the
signal <-> message-field codec driven by msg_conventions/signals.yaml.

The table functions (:func:`bag_to_table`, :func:`table_to_bag`) are imported on first use: they need pandas, which
the nodes (codec and writer only) would otherwise import at start-up, ~0.2 s of every node process. So are the
reader and the writer (rosbags' type system and mcap, ~30 ms): a command on a CSV log needs neither."""

from typing import TYPE_CHECKING, Any

from awd_sim.bag.codec import decode, fill, ns_to_seconds, seconds_to_ns, seconds_to_stamp, stamp_to_seconds
from awd_sim.bag.errors import (
    BagError,
    CorruptBagError,
    DamagedBagWarning,
    MissingMetadataError,
    NoConventionTopicsError,
    TopicTypeMismatchError,
    TruncatedBagWarning,
    UnknownMessageTypeError,
)

if TYPE_CHECKING:
    from awd_sim.bag.reader import BagInfo, read_bag, read_metadata
    from awd_sim.bag.writer import BagWriter

__all__ = [
    "BagError",
    "BagInfo",
    "BagWriter",
    "CorruptBagError",
    "DamagedBagWarning",
    "MissingMetadataError",
    "NoConventionTopicsError",
    "TopicTypeMismatchError",
    "TruncatedBagWarning",
    "UnknownMessageTypeError",
    "bag_to_table",
    "decode",
    "fill",
    "ns_to_seconds",
    "read_bag",
    "read_metadata",
    "seconds_to_ns",
    "seconds_to_stamp",
    "stamp_to_seconds",
    "table_to_bag",
]

_LAZY = {
    "table_to_bag": "awd_sim.bag.exporter",
    "bag_to_table": "awd_sim.bag.importer",
    "BagInfo": "awd_sim.bag.reader",
    "read_bag": "awd_sim.bag.reader",
    "read_metadata": "awd_sim.bag.reader",
    "BagWriter": "awd_sim.bag.writer",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'awd_sim.bag' has no attribute {name!r}")
