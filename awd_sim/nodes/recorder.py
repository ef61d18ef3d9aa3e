"""``recorder`` node: every convention topic, serialized (raw CDR), into a rosbag2 MCAP bag.

Parameter ``bag_dir`` (required): a new or empty directory. Writing uses awd_sim.bag.BagWriter
(QoS metadata from signals.yaml). A message's log time is its own stamp (``header.stamp``, or
``clock`` for /clock), i.e. simulation time, read from the CDR bytes without deserializing.

Given the scenario (``--ros-args --params-file ... SCENARIO.yaml``, as for every node) the recorder
ends by itself once every lockstep topic (history keep_all in signals.yaml) delivered its message of the
final step t_N. On SIGINT or SIGTERM it ends early. Either way it keeps taking what DDS delivers until
nothing arrived for ``drain_s`` [s wall, default 0.3], then closes the bag (MCAP footer, final
metadata.yaml) and exits 0. Its readers use history keep_all on every topic (so /clock's keep_last 1
does not drop samples at the reader); the bag records the offered QoS of signals.yaml.

Only messages of this run's publishers are recorded (:class:`awd_sim.nodes.lockstep.PublisherGuard`, parameter
``external_nodes`` as for the lockstep nodes): a message of a foreign publisher (another run on the same ROS
domain) is dropped, the bag is closed and the recorder exits 2 naming the foreign node.

Progress: about every 0.5 s [wall] it logs ``awd_sim recorder: progress t = <s>`` (every topic seen so far is
written up to t: the minimum over topics of the latest stamp written),
which ``awd-sim run`` reads to show progress.

The recorder is off the lockstep's critical path (no node waits for it within a step), so it runs at a
lower CPU priority (niceness +:data:`NICE`, set before its DDS threads start): on a loaded machine a
message arriving at the recorder does not preempt a lockstep node; the recorder catches up while the
nodes wait for each other (its keep_all readers queue what it has not taken yet).
"""

from __future__ import annotations

import os
import signal
import struct
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from awd_sim.conventions import conventions
from awd_sim.nodes.lockstep import (
    RECORDER_NAME,
    GraphError,
    PublisherGuard,
    Taker,
    load_params_files,
    params_files,
    run_main,
    step_ns,
    string_list,
)

NAME = RECORDER_NAME
NICE = 5
_LE, _BE = struct.Struct("<iI"), struct.Struct(">iI")


def cdr_stamp_ns(data: bytes) -> int:
    """Stamp [ns] of a serialized message whose first field is a builtin_interfaces/Time
    (std_msgs/Header.stamp, or rosgraph_msgs/Clock.clock): bytes 4..12 after the CDR encapsulation."""
    sec, nsec = (_LE if data[1] & 1 else _BE).unpack_from(data, 4)
    return sec * 1_000_000_000 + nsec


def run(argv: Sequence[str]) -> None:
    import rclpy
    from rclpy.node import Node
    from rclpy.signals import SignalHandlerOptions

    from awd_sim.bag import BagWriter

    os.nice(NICE)  # threads started from here on (DDS) inherit it
    ctx = rclpy.Context()
    rclpy.init(args=list(argv), context=ctx, signal_handler_options=SignalHandlerOptions.NO)
    node = Node(NAME, context=ctx, start_parameter_services=False)
    bag_dir = str(node.declare_parameter("bag_dir", "").value)
    drain_s = float(node.declare_parameter("drain_s", 0.3).value)
    if not bag_dir:
        node.destroy_node()
        ctx.shutdown()
        raise GraphError(f"{NAME}: parameter bag_dir is required (-p bag_dir:=PATH, a new or empty directory)")
    stop = {"flag": False}

    def on_signal(signum: int, frame: object) -> None:
        stop["flag"] = True

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    writer = BagWriter(Path(bag_dir))
    conv = conventions()
    guard = PublisherGuard(node, string_list(node, "external_nodes"))
    taker = Taker(node, tuple(conv.topics), raw=True, keep_all=True, guard=guard)
    final_ns, waiting = None, set()
    if params_files(argv):
        _, scenario = load_params_files(NAME, params_files(argv), need_vehicle=False)
        final_ns = step_ns(int(round(scenario.duration / scenario.cosim_step)), scenario.cosim_step)
        waiting = {t for t, tp in conv.topics.items() if conv.qos[tp.qos]["history"] == "keep_all"}
    count = 0
    cpu0 = time.process_time()
    latest: dict[str, int] = {}  # the latest stamp written per topic [ns]
    shown_at = time.monotonic()
    try:
        while not stop["flag"] and (final_ns is None or waiting):
            for topic, data in taker.take(0.1):
                ns = cdr_stamp_ns(data)
                writer.write_cdr(topic, ns, data)
                count += 1
                latest[topic] = max(ns, latest.get(topic, ns))
                if ns == final_ns:
                    waiting.discard(topic)
            if taker.refused:
                raise guard.error(NAME, guard.foreign(conv.topics))
            if latest and time.monotonic() - shown_at > 0.5:  # every topic written up to t (the slowest one's)
                sys.stderr.write(f"awd_sim {NAME}: progress t = {min(latest.values()) / 1e9:.6f}\n")
                shown_at = time.monotonic()
        quiet_since = time.monotonic()
        while time.monotonic() - quiet_since < drain_s:
            got = taker.take(0.02)
            for topic, data in got:
                writer.write_cdr(topic, cdr_stamp_ns(data), data)
            if got:
                count += len(got)
                quiet_since = time.monotonic()
            if taker.refused:
                raise guard.error(NAME, guard.foreign(conv.topics))
    finally:
        writer.close()
        node.destroy_node()
        ctx.shutdown()
    sys.stderr.write(f"awd_sim {NAME}: wrote {count} messages to {bag_dir} (cpu_s={time.process_time() - cpu0:.6g})\n")


def main(argv: Sequence[str] | None = None) -> int:
    return run_main(NAME, __doc__, run, argv)


if __name__ == "__main__":
    raise SystemExit(main())
