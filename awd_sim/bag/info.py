"""``awd-sim bag info BAG``: what ``ros2 bag info`` shows, without ROS.

Storage, files and size, the time span (start, end, duration [s] of the log times), and per topic: type,
message count, rate [Hz] = (count - 1) / (last - first log time), and the offered QoS (reliability,
durability, history, depth) from metadata.yaml, and the node that publishes it in the node graph (``publisher`` of
msg_conventions/signals.yaml; a bag does not record publishers, so a topic outside the conventions shows ``-``).
Counts and times come from reading the MCAP (so a truncated
or damaged bag shows what is recoverable, with a ``damaged`` line); ``metadata_count`` is metadata.yaml's.
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any

import yaml

from awd_sim.bag.errors import TruncatedBagWarning
from awd_sim.bag.reader import read_bag, read_metadata
from awd_sim.conventions import conventions

__all__ = ["bag_info", "format_bag_info"]


def _qos(entry: dict[str, Any]) -> str:
    profiles = entry.get("offered_qos_profiles") or []
    if isinstance(profiles, str):  # older rosbag2 metadata keep them as a YAML string
        profiles = yaml.safe_load(profiles) or []
    if not profiles:
        return "-"
    q = profiles[0]
    history = q.get("history", "?")
    depth = f" depth {q.get('depth')}" if history == "keep_last" else ""
    return f"{q.get('reliability', '?')}, {q.get('durability', '?')}, {history}{depth}"


def bag_info(bag_dir: str | Path) -> dict[str, Any]:
    """The figures of the module doc as a dict (times in ns and s; ``topics``: name -> dict)."""
    info = read_metadata(bag_dir)
    raw = yaml.safe_load((info.path / "metadata.yaml").read_text(encoding="utf-8"))["rosbag2_bagfile_information"]
    qos = {e["topic_metadata"]["name"]: _qos(e["topic_metadata"]) for e in raw.get("topics_with_message_count") or []}
    first: dict[str, int] = {}
    last: dict[str, int] = {}
    count: dict[str, int] = {}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for topic, ns, _ in read_bag(info.path, raw=True):
            count[topic] = count.get(topic, 0) + 1
            first.setdefault(topic, ns)
            last[topic] = ns
    damaged = [str(w.message) for w in caught if issubclass(w.category, TruncatedBagWarning)]
    start = min(first.values(), default=None)
    end = max(last.values(), default=None)
    topics = {}
    for name, msgtype in info.topics.items():
        n = count.get(name, 0)
        span = (last[name] - first[name]) / 1e9 if n > 1 else 0.0
        topics[name] = {
            "type": msgtype,
            "count": n,
            "metadata_count": info.message_counts.get(name, 0),
            "rate_hz": (n - 1) / span if span > 0 else None,
            "qos": qos.get(name, "-"),
            "publisher": conventions().topics[name].publisher if name in conventions().topics else "-",
        }
    return {
        "path": info.path,
        "storage": str(raw.get("storage_identifier", "")),
        "files": [f.name for f in info.files],
        "size_bytes": sum(f.stat().st_size for f in info.files),
        "ros_distro": info.ros_distro,
        "version": info.version,
        "start_ns": start,
        "end_ns": end,
        "duration_s": (end - start) / 1e9 if start is not None else 0.0,
        "messages": sum(count.values()),
        "topics": topics,
        "damaged": damaged,
    }


def format_bag_info(d: dict[str, Any]) -> str:
    """``bag_info`` as the text ``awd-sim bag info`` prints."""
    lines = [
        f"Files:         {', '.join(d['files'])}",
        f"Bag size:      {d['size_bytes'] / 1e6:.3f} MB",
        f"Storage id:    {d['storage']} (rosbag2 metadata v{d['version']}, {d['ros_distro'] or '?'})",
        f"Duration:      {d['duration_s']:.6f} s",
    ]
    if d["start_ns"] is not None:
        lines += [f"Start:         {d['start_ns'] / 1e9:.6f} s", f"End:           {d['end_ns'] / 1e9:.6f} s"]
    lines.append(f"Messages:      {d['messages']}")
    lines.append("Topics:")
    width = max((len(t) for t in d["topics"]), default=5)
    for name, t in d["topics"].items():
        rate = f"{t['rate_hz']:.2f} Hz" if t["rate_hz"] is not None else "-"
        note = "" if t["count"] == t["metadata_count"] else f" (metadata.yaml: {t['metadata_count']})"
        lines.append(
            f"  {name:<{width}}  {t['type']:<32} count {t['count']:>7}{note}  rate {rate:>11}  "
            f"publisher {t['publisher']:<14}  qos {t['qos']}"
        )
    for note in d["damaged"]:
        lines.append(f"Damaged:       {note}")
    return "\n".join(lines)
