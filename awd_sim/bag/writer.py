"""rosbag2 bag writer (MCAP storage) without ROS.

A bag is a directory ``<bag_dir>/`` with ``metadata.yaml`` (rosbag2 metadata version 9, as
Jazzy/Kilted write it) and one MCAP file ``<name>_0.mcap`` (profile ``ros2``, schema encoding
``ros2msg`` with the full concatenated definition, message encoding ``cdr``, chunked and
compressed). Both ``ros2 bag`` and the ``rosbags`` reader read it.

Robustness:

- ``write_cdr`` only appends to a queue (one atomic ``deque.append``); a background thread does all
  MCAP and file work. Signal handlers and the exceptions they raise (KeyboardInterrupt,
  SystemExit) run in the main thread, so they can never interrupt a half-written record.
- Small chunks: the chunk in progress is finished and handed to the OS (``write`` + ``flush``, no
  fsync) every ``chunk_messages`` messages and every ``flush_interval_s`` of wall time, whichever comes
  first, so a process killed hard loses at most the messages of one chunk (256 messages by default,
  about 20 steps of the 13 convention topics).
- ``metadata.yaml`` is written when the bag is opened, when a topic is added, every
  ``flush_interval_s`` of wall time (right after the pending chunk is flushed to the file, so its
  counts never exceed what is on disk; between two refreshes the file may hold more than it says)
  and on close; always atomically (temp file + rename).
- :meth:`BagWriter.close` is idempotent and safe to call from a SIGINT/SIGTERM handler (it only
  sets a flag and waits for the thread). It is also registered with ``atexit``.
- A process killed hard (SIGKILL) leaves an MCAP without footer; :func:`awd_sim.bag.reader.read_bag`
  recovers every complete chunk (at most one chunk is lost), and :func:`awd_sim.bag.repair.close_bag`
  finishes such a bag (footer, summary, ``metadata.yaml`` from what was recovered) so that rosbag2 and
  ``rosbags`` open it too.
"""

from __future__ import annotations

import atexit
import os
import threading
import time
from collections import deque
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml
from mcap.writer import CompressionType, Writer

from awd_sim.bag import msgtypes
from awd_sim.bag.errors import BagError, TopicTypeMismatchError, UnknownMessageTypeError
from awd_sim.bag.qos import DEFAULT_QOS, offered_qos_profiles, qos_yaml, topic_qos
from awd_sim.conventions import conventions

__all__ = ["BagWriter", "CHUNK_MESSAGES", "FLUSH_INTERVAL_S", "METADATA_VERSION", "bag_metadata", "metadata_yaml"]

METADATA_VERSION = 9
_COMPRESSION = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}
_Dumper = getattr(yaml, "CSafeDumper", yaml.SafeDumper)
_MAX_PENDING = 200_000  # queued messages before write_cdr waits for the writer thread
#: messages per chunk at most (a killed writer loses at most one chunk): about 20 steps of the 13 convention topics
CHUNK_MESSAGES = 256
#: [s wall] between chunk flushes and metadata.yaml refreshes
FLUSH_INTERVAL_S = 0.5


@dataclass
class _Topic:
    name: str
    msgtype: str
    qos: list[dict[str, Any]]
    channel_id: int = 0  # set by the writer thread
    count: int = 0  # messages handed to the MCAP writer (writer thread only)


class BagWriter:
    """Write a rosbag2 MCAP bag into the new (or empty) directory ``bag_dir``.

    ``compression``: chunk compression ``zstd`` | ``lz4`` | ``none``; ``chunk_size`` [bytes] of
    uncompressed chunk data at most; ``chunk_messages``: messages per chunk at most (``None``: no
    limit); ``flush_interval_s`` [s wall time] between chunk flushes and ``metadata.yaml`` refreshes
    (``None``: only on close). Thread-safe; messages are written in the order ``write_cdr`` is called.
    """

    def __init__(
        self,
        bag_dir: str | Path,
        *,
        compression: str = "zstd",
        chunk_size: int = 1 << 20,
        chunk_messages: int | None = CHUNK_MESSAGES,
        flush_interval_s: float | None = FLUSH_INTERVAL_S,
    ) -> None:
        self.path = Path(bag_dir)
        if compression not in _COMPRESSION:
            raise ValueError(f"compression {compression!r}; expected one of {sorted(_COMPRESSION)}")
        if self.path.exists() and (not self.path.is_dir() or any(self.path.iterdir())):
            raise BagError(self.path, "exists and is not an empty directory; expected a new bag directory")
        self.path.mkdir(parents=True, exist_ok=True)
        self.mcap_path = self.path / f"{self.path.name}_0.mcap"
        self.metadata_path = self.path / "metadata.yaml"
        self._flush_interval = flush_interval_s
        self._chunk_messages = chunk_messages if chunk_messages and chunk_messages > 0 else 0
        self._next_flush = float("inf")
        self._in_chunk = 0  # messages in the chunk in progress (writer thread only)
        self._lock = threading.Lock()  # guards topic registration by callers
        self._queue: deque = deque()
        self._stop = threading.Event()
        self._closing = False
        self._error: BaseException | None = None
        self._topics: dict[str, _Topic] = {}
        self._schemas: dict[str, int] = {}
        self._start_ns: int | None = None
        self._end_ns: int | None = None
        self._file = self.mcap_path.open("xb")
        self._mcap = Writer(self._file, chunk_size=chunk_size, compression=_COMPRESSION[compression])
        self._mcap.start(profile="ros2", library="awd_sim.bag (mcap-python)")
        self._file.flush()  # magic and header on disk: even a writer killed now leaves an MCAP prefix
        self._write_metadata()
        self._thread = threading.Thread(target=self._run, name=f"BagWriter {self.path.name}", daemon=True)
        self._thread.start()
        atexit.register(self.close)

    # -- public API ---------------------------------------------------------------------------

    def add_topic(self, topic: str, msg_type: str | None = None, qos: dict[str, Any] | None = None) -> None:
        """Register ``topic``. Convention topics take their type and QoS from signals.yaml
        (``msg_type`` must then match); other topics need ``msg_type`` and take ``qos``
        (signals.yaml qos syntax) or reliable/volatile/keep_last 10. Re-adding the same type is a no-op."""
        self._check_open()
        with self._lock:
            self._add_topic(topic, msg_type, qos)

    def write_cdr(self, topic: str, log_time_ns: int, cdr: bytes | memoryview) -> None:
        """Queue one serialized (CDR) message received at ``log_time_ns`` [ns]. Convention topics
        are added on first use; other topics must be added first."""
        entry = self._topics.get(topic)
        if entry is None or self._closing or self._error is not None:
            self._check_open()
            with self._lock:
                entry = self._topics.get(topic)
                if entry is None:
                    if topic not in conventions().topics:
                        raise BagError(self.path, f"topic {topic!r} was not added; call add_topic(topic, msg_type)")
                    entry = self._add_topic(topic, None, None)
        if len(self._queue) > _MAX_PENDING:
            while len(self._queue) > _MAX_PENDING // 2 and self._thread.is_alive():
                time.sleep(0.001)
        self._queue.append((entry, int(log_time_ns), cdr if isinstance(cdr, bytes) else bytes(cdr)))

    def write(self, topic: str, log_time_ns: int, msg: Any) -> None:
        """Serialize the rosbags message object ``msg`` and queue it (see :meth:`write_cdr`).
        (rclpy messages: take raw bytes with a ``raw=True`` subscription and use :meth:`write_cdr`.)"""
        entry = self._topics.get(topic)
        conv_topic = conventions().topics.get(topic)
        msgtype = entry.msgtype if entry else conv_topic.type if conv_topic else None
        if msgtype is None:
            raise BagError(self.path, f"topic {topic!r} was not added; call add_topic(topic, msg_type) first")
        if getattr(msg, "__msgtype__", None) != msgtype:
            raise BagError(self.path, f"topic {topic!r} expects a rosbags {msgtype} object, got {type(msg).__name__}")
        self.write_cdr(topic, log_time_ns, msgtypes.serialize(msg, msgtype))

    def flush(self) -> None:
        """Write everything queued so far to the file and refresh ``metadata.yaml`` (blocks)."""
        self._check_open()
        done = threading.Event()
        self._queue.append((None, "flush", done))
        while not done.wait(0.05):
            if not self._thread.is_alive():
                self._check_open()

    def close(self) -> None:
        """Write what is queued, finish the MCAP (summary, footer) and the final ``metadata.yaml``.
        Idempotent; safe from signal handlers and other threads. BagError if writing had failed."""
        self._closing = True
        self._stop.set()
        if threading.current_thread() is not self._thread:
            self._thread.join()
        atexit.unregister(self.close)
        if self._error is not None:
            raise BagError(self.path, f"writing the bag failed: {self._error!r}") from self._error

    @property
    def closed(self) -> bool:
        """True once :meth:`close` was called (no more writes accepted)."""
        return self._closing

    @property
    def message_counts(self) -> dict[str, int]:
        """Messages written to the MCAP so far per topic (all queued ones after close)."""
        return {t.name: t.count for t in list(self._topics.values())}

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- caller side --------------------------------------------------------------------------

    def _check_open(self) -> None:
        if self._error is not None:
            raise BagError(self.path, f"writing the bag failed: {self._error!r}") from self._error
        if self._closing:
            raise BagError(self.path, "bag writer is closed")

    def _add_topic(self, topic: str, msg_type: str | None, qos: dict[str, Any] | None) -> _Topic:
        conv_topic = conventions().topics.get(topic)
        if conv_topic is not None:
            if msg_type is not None and msg_type != conv_topic.type:
                raise TopicTypeMismatchError(
                    self.path, f"topic {topic!r} given type {msg_type!r}; signals.yaml says {conv_topic.type!r}"
                )
            msg_type = conv_topic.type
            profiles = topic_qos(topic)
        elif msg_type is None:
            raise BagError(self.path, f"topic {topic!r} is not a convention topic; expected a msg_type")
        else:
            profiles = offered_qos_profiles(qos or DEFAULT_QOS, where=f"QoS of topic {topic!r}")
        if topic in self._topics:
            if self._topics[topic].msgtype != msg_type:
                raise BagError(self.path, f"topic {topic!r} already added with type {self._topics[topic].msgtype!r}")
            return self._topics[topic]
        if not msgtypes.is_known(msg_type):
            raise UnknownMessageTypeError(self.path, topic, msg_type)
        entry = _Topic(topic, msg_type, profiles)
        self._queue.append((None, "add", entry))  # registered in the MCAP by the writer thread
        self._topics[topic] = entry
        return entry

    # -- writer thread ------------------------------------------------------------------------

    def _run(self) -> None:
        queue, mcap = self._queue, self._mcap
        self._next_flush = time.monotonic() + self._flush_interval if self._flush_interval else float("inf")
        per_chunk = self._chunk_messages
        try:
            while True:
                if queue:
                    entry, arg, data = queue.popleft()
                    if entry is None:
                        self._control(arg, data)
                        continue
                    mcap.add_message(entry.channel_id, arg, data, arg, entry.count)
                    entry.count += 1
                    self._in_chunk += 1
                    if self._in_chunk == per_chunk:  # finish the chunk: on disk, safe from a SIGKILL
                        mcap.flush()
                        self._in_chunk = 0
                    if self._start_ns is None or arg < self._start_ns:
                        self._start_ns = arg
                    if self._end_ns is None or arg > self._end_ns:
                        self._end_ns = arg
                elif self._stop.is_set():
                    break
                else:
                    self._stop.wait(0.002)
                if time.monotonic() >= self._next_flush:
                    self._flush()
            mcap.add_metadata("rosbag2", {"serialized_metadata": self._metadata_yaml(wrapped=False)})
            mcap.finish()
            self._file.close()
            self._write_metadata()
        except BaseException as exc:  # keep the error for the caller; leave a readable prefix
            self._error = exc
            self._closing = True
            try:
                self._file.close()
                self._write_metadata()
            except Exception:
                pass

    def _control(self, kind: str, payload: Any) -> None:
        if kind == "add":
            self._register(payload)
        elif kind == "flush":
            self._flush()
            payload.set()

    def _register(self, entry: _Topic) -> None:
        msgtype = entry.msgtype
        if msgtype not in self._schemas:
            self._schemas[msgtype] = self._mcap.register_schema(
                name=msgtype, encoding="ros2msg", data=msgtypes.msgdef(msgtype).encode()
            )
        entry.channel_id = self._mcap.register_channel(
            topic=entry.name,
            message_encoding="cdr",
            schema_id=self._schemas[msgtype],
            metadata={"offered_qos_profiles": qos_yaml(entry.qos), "topic_type_hash": msgtypes.type_hash(msgtype)},
        )
        self._write_metadata()

    def _flush(self) -> None:
        self._mcap.flush()
        self._in_chunk = 0
        self._write_metadata()
        if self._flush_interval:
            self._next_flush = time.monotonic() + self._flush_interval

    def _metadata(self) -> dict[str, Any]:
        topics = [(t.name, t.msgtype, t.qos, t.count) for t in list(self._topics.values()) if t.channel_id]
        return bag_metadata(self.mcap_path.name, topics, self._start_ns, self._end_ns)

    def _metadata_yaml(self, wrapped: bool = True) -> str:
        return metadata_yaml(self._metadata(), wrapped)

    def _write_metadata(self) -> None:
        write_metadata_file(self.path, self._metadata())


def bag_metadata(
    mcap_name: str,
    topics: list[tuple[str, str, list[dict[str, Any]], int]],
    start_ns: int | None,
    end_ns: int | None,
) -> dict[str, Any]:
    """rosbag2 metadata (version 9) of one MCAP file ``mcap_name``: ``topics`` as ``(name, type, offered QoS
    profiles, message count)``, ``start_ns`` / ``end_ns`` [ns] the first and last log time (None: no message)."""
    count = sum(t[3] for t in topics)
    start = start_ns or 0
    duration = (end_ns - start_ns) if start_ns is not None and end_ns is not None else 0
    return {
        "version": METADATA_VERSION,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": duration},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": count,
        "topics_with_message_count": [
            {
                "topic_metadata": {
                    "name": name,
                    "type": msgtype,
                    "serialization_format": "cdr",
                    "offered_qos_profiles": qos,
                    "type_description_hash": msgtypes.type_hash(msgtype),
                },
                "message_count": n,
            }
            for name, msgtype, qos, n in topics
        ],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [mcap_name],
        "files": [
            {
                "path": mcap_name,
                "starting_time": {"nanoseconds_since_epoch": start},
                "duration": {"nanoseconds": duration},
                "message_count": count,
            }
        ],
        "custom_data": None,
        "ros_distro": msgtypes.ROS_DISTRO,
    }


def metadata_yaml(info: dict[str, Any], wrapped: bool = True) -> str:
    """``info`` (:func:`bag_metadata`) as the YAML text of metadata.yaml (``wrapped``: under
    ``rosbag2_bagfile_information``) or, unwrapped, of the MCAP's ``rosbag2`` metadata record."""
    data = {"rosbag2_bagfile_information": info} if wrapped else info
    return yaml.dump(data, Dumper=_Dumper, default_flow_style=False, sort_keys=False)


def write_metadata_file(bag_dir: Path, info: dict[str, Any]) -> None:
    """Write ``<bag_dir>/metadata.yaml`` atomically (temp file + rename)."""
    tmp = bag_dir / "metadata.yaml.tmp"
    tmp.write_text(metadata_yaml(info), encoding="utf-8")
    os.replace(tmp, bag_dir / "metadata.yaml")
