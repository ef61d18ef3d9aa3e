"""Replay a bag: publish its convention topics (and /clock) at the recorded timing (``awd-sim replay``).

Message i is published at wall time ``t_start + (log_time_i - log_time_0) / rate``; topics keep the
type and QoS of signals.yaml; payloads are the recorded CDR bytes (published serialized, unchanged).
Topics of the bag that are not convention topics are skipped with a note on stderr. With a ``view``
(:class:`awd_sim.nodes.live_view.FoxgloveView`, ``awd-sim replay --foxglove``) every published message is also
offered to the Foxglove server (non-blocking: a full view queue drops it there, counted, never the replay).
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from awd_sim.bag import read_bag, read_metadata
from awd_sim.conventions import conventions
from awd_sim.nodes.lockstep import message_class, qos_profile

__all__ = ["replay"]


def replay(
    bag_dir: Path,
    rate: float = 1.0,
    domain_id: int | None = None,
    start_delay: float = 1.0,
    progress: Callable[[float], None] | None = None,
    view: Any = None,
) -> int:
    """Publish every message of ``bag_dir``; returns the number published. ``rate`` > 0 (2 = twice as fast).
    ``progress(fraction)`` about every 0.25 s [wall]: share of the bag's time span (metadata) published."""
    import rclpy
    from rclpy.node import Node
    from rclpy.signals import SignalHandlerOptions

    if not rate > 0:
        raise ValueError(f"replay rate must be > 0, got {rate!r}")
    info = read_metadata(bag_dir)
    span_ns = _span_ns(info.path)
    shown = 0.0
    conv = conventions()
    topics = [t for t in info.topics if t in conv.topics]
    skipped = sorted(set(info.topics) - set(topics))
    if skipped:
        sys.stderr.write(f"awd_sim replay: {info.path}: skipping non-convention topics {skipped}\n")
    ctx = rclpy.Context()
    kw = {} if domain_id is None else {"domain_id": int(domain_id)}
    if domain_id is None and os.environ.get("ROS_DOMAIN_ID", "").strip().isdigit():
        kw = {"domain_id": int(os.environ["ROS_DOMAIN_ID"])}
    rclpy.init(context=ctx, signal_handler_options=SignalHandlerOptions.NO, **kw)
    count = 0
    try:
        node = Node("awd_sim_replay", context=ctx, start_parameter_services=False)
        pubs = {t: node.create_publisher(message_class(t), t, qos_profile(t)) for t in topics}
        time.sleep(start_delay)
        t_wall0 = None
        t_log0 = 0
        for topic, log_ns, data in read_bag(info.path, topics, raw=True):
            if t_wall0 is None:
                t_wall0, t_log0 = time.monotonic(), log_ns
            delay = t_wall0 + (log_ns - t_log0) / 1e9 / rate - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            pubs[topic].publish(bytes(data))
            if view is not None:
                view.offer(topic, log_ns, data)
            count += 1
            if progress is not None and time.monotonic() - shown > 0.25 and span_ns:
                shown = time.monotonic()
                progress(min((log_ns - t_log0) / span_ns, 1.0))
        from rclpy.duration import Duration

        for pub in pubs.values():
            pub.wait_for_all_acked(Duration(seconds=1.0))
        node.destroy_node()
    finally:
        ctx.shutdown()
    return count


def _span_ns(bag_dir: Path) -> int:
    """Duration [ns] metadata.yaml gives the bag (0 if it gives none)."""
    import yaml

    try:
        meta = yaml.safe_load((bag_dir / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        return int(meta["duration"]["nanoseconds"])
    except (OSError, KeyError, TypeError, ValueError, yaml.YAMLError):
        return 0
