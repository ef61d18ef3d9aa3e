"""rosbag2 MCAP bag I/O without ROS (no rclpy): writer, reader, table import/export, and the
signal <-> message-field codec driven by msg_conventions/signals.yaml."""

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
from awd_sim.bag.exporter import table_to_bag
from awd_sim.bag.importer import bag_to_table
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
