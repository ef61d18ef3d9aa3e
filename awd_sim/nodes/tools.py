"""``awd-sim topic echo`` / ``awd-sim topic hz``: watch a convention topic of a running graph (rclpy).

Both subscribe with the topic's signals.yaml type and QoS (history keep_all) on ``domain_id`` (default: the
environment's ROS_DOMAIN_ID, else 0) and the environment's discovery range. ``echo`` prints one block per
message: its stamp [s] and the decoded signals (awd_sim.bag.codec.decode). ``hz`` prints, about once a
second [wall], the receive rate over the last ``window`` messages: mean rate [Hz], min/max/std of the
periods [s], like ``ros2 topic hz``.
"""

from __future__ import annotations

import math
import os
import sys
import time
from collections import deque
from typing import Any

from awd_sim.bag import codec
from awd_sim.conventions import conventions
from awd_sim.nodes.lockstep import GraphError, Taker

__all__ = ["echo", "hz"]


def _node(topic: str, domain_id: int | None, name: str) -> tuple[Any, Any, Taker]:
    import rclpy
    from rclpy.node import Node
    from rclpy.signals import SignalHandlerOptions

    if topic not in conventions().topics:
        raise GraphError(f"{topic!r} is not a convention topic; expected one of {list(conventions().topics)}")
    if domain_id is None:
        env = os.environ.get("ROS_DOMAIN_ID", "").strip()
        domain_id = int(env) if env.isdigit() else 0
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
    node = Node(name, context=ctx, start_parameter_services=False)
    return ctx, node, Taker(node, [topic], keep_all=True)


def echo(topic: str, count: int | None = None, domain_id: int | None = None, timeout: float | None = None) -> int:
    """Print messages of ``topic`` until ``count`` (None: until Ctrl-C) or ``timeout`` [s wall]; returns count."""
    ctx, node, taker = _node(topic, domain_id, "awd_sim_topic_echo")
    n = 0
    deadline = None if timeout is None else time.monotonic() + timeout
    try:
        while count is None or n < count:
            if deadline is not None and time.monotonic() > deadline:
                break
            for _, msg in taker.take(0.1):
                values = codec.decode(topic, msg)
                lines = [f"stamp: {codec.stamp_ns(msg) / 1e9:.9f}"]
                lines += [f"{k}: {v!r}" for k, v in values.items() if k != "t"]
                sys.stdout.write("\n".join(lines) + "\n---\n")
                n += 1
                if count is not None and n >= count:
                    break
            sys.stdout.flush()
    finally:
        node.destroy_node()
        ctx.shutdown()
    return n


def hz(topic: str, window: int = 1000, duration: float | None = None, domain_id: int | None = None) -> int:
    """Print the receive rate of ``topic`` about every second until ``duration`` [s wall] (None: Ctrl-C);
    returns the number of messages received."""
    ctx, node, taker = _node(topic, domain_id, "awd_sim_topic_hz")
    arrivals: deque[float] = deque(maxlen=window + 1)
    n = 0
    t0 = shown = time.monotonic()
    try:
        while duration is None or time.monotonic() - t0 < duration:
            got = taker.take(0.05)
            now = time.monotonic()
            for _ in got:
                arrivals.append(now)
            n += len(got)
            if now - shown >= 1.0:
                shown = now
                sys.stdout.write(_rate_line(arrivals) + "\n")
                sys.stdout.flush()
        sys.stdout.write(_rate_line(arrivals) + "\n")
    finally:
        node.destroy_node()
        ctx.shutdown()
    return n


def _rate_line(arrivals: deque[float]) -> str:
    if len(arrivals) < 2:
        return "no new messages"
    a = list(arrivals)
    periods = [b - c for b, c in zip(a[1:], a[:-1], strict=True)]
    mean = sum(periods) / len(periods)
    std = math.sqrt(sum((p - mean) ** 2 for p in periods) / len(periods))
    rate = 1.0 / mean if mean > 0 else float("inf")
    return (
        f"average rate: {rate:.3f}\n\tmin: {min(periods):.6f}s max: {max(periods):.6f}s std dev: {std:.6f}s "
        f"window: {len(a)}"
    )
