"""``live_view`` node: the run's topics served over the Foxglove WebSocket protocol as they are produced.

``awd-sim run --foxglove [PORT]`` starts it beside the recorder; open Foxglove, connect to
``ws://127.0.0.1:PORT`` (Foxglove WebSocket, subprotocol ``foxglove.sdk.v1`` of foxglove-sdk) and load
``launch/foxglove_layout.json``. Every convention topic of msg_conventions/signals.yaml is one channel with
its ROS 2 schema (schema encoding ``ros2msg``, the full message definition with its dependencies, as rosbag2
writes it to MCAP) and the recorded CDR bytes as messages (message encoding ``cdr``); a message's log time is
its ``header.stamp`` (``clock`` for /clock), i.e. simulation time, and the server announces the latest stamp
as its time (capability ``time``).

The viewer never slows the lockstep. The node takes what DDS delivers exactly as the recorder does (raw CDR,
history keep_all, one wait set) and only appends it to a bounded queue (:data:`QUEUE_SIZE` messages); a
sender thread hands the queue to the WebSocket server, which buffers per client (``message_backlog_size``).
When the queue is full (a slow viewer, a starved sender) the message is dropped in the view only, counted
per topic, and reported in the closing line (``awd_sim live_view: served N ... dropped D ...``), which
``awd-sim run`` prints. The bag is never affected. The node runs at the recorder's lower CPU priority.

Parameters: ``port`` (int, default 8765; 0 picks a free one), ``host`` (default 127.0.0.1), ``wait_client``
(bool, default false: before subscribing to DDS, wait within 0.9 ``discovery_timeout`` for a client to subscribe
to a channel, then ``settle_s``; the simulation nodes wait for this node's readers, so step 0 waits too),
``linger_s`` [s wall, default 3.0] the server stays up after the last message (for its writer to flush every
client's frames; 1.0 lost a run's last 11 steps once in a clean-clone CI), ``drain_s`` as the recorder's.
With the scenario given (``--params-file``) it ends by itself like the recorder, on SIGINT/SIGTERM early.
"""

from __future__ import annotations

import os
import queue
import signal
import sys
import threading
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

from awd_sim.conventions import conventions

NAME = "live_view"
#: [s wall] the server stays up this long after the last message, by default (module doc)
LINGER_S = 3.0
NICE = 5
QUEUE_SIZE = 20_000  # messages: 1.5 s of a 10 ms run's 13 topics
DEFAULT_PORT = 8765
SUMMARY_PREFIX = f"awd_sim {NAME}: served "


class LiveViewError(RuntimeError):
    """The Foxglove server could not start (port in use, bad host)."""


@dataclass
class ViewStats:
    """Messages offered to the view, sent to the server and dropped (queue full), per topic."""

    offered: dict[str, int] = field(default_factory=dict)
    sent: dict[str, int] = field(default_factory=dict)
    dropped: dict[str, int] = field(default_factory=dict)

    def line(self, url: str) -> str:
        """The closing summary line (``awd-sim run`` prints it)."""
        drops = sum(self.dropped.values())
        where = ", ".join(f"{t} {n}" for t, n in sorted(self.dropped.items()) if n) or "none"
        return (
            f"{SUMMARY_PREFIX}{sum(self.sent.values())} of {sum(self.offered.values())} messages on "
            f"{len(self.offered)} topics at {url}; dropped {drops} in the view (queue full: {where})"
        )


class FoxgloveView:
    """A Foxglove WebSocket server with one ros2msg/cdr channel per topic, fed through a bounded queue.

    :meth:`offer` never blocks (the producer's cost is one ``put_nowait``); the sender thread logs the
    messages on their channels with log time = the message's stamp [ns] (simulation time).
    """

    def __init__(
        self, topics: Iterable[str], port: int = DEFAULT_PORT, host: str = "127.0.0.1", queue_size: int = QUEUE_SIZE
    ) -> None:
        import foxglove
        from foxglove.websocket import Capability

        from awd_sim.bag.msgtypes import msgdef

        self.topics = list(topics)
        self._ctx = foxglove.Context()
        conv = conventions()
        self.channels = {}
        for t in self.topics:  # every channel before the server: a client that subscribes to a channel advertised
            msgtype = conv.topics[t].type  # while the server was adding it got "unknown channel" (all of it lost)
            schema = foxglove.Schema(name=msgtype, encoding="ros2msg", data=msgdef(msgtype).encode())
            self.channels[t] = foxglove.Channel(t, schema=schema, message_encoding="cdr", context=self._ctx)
        try:
            self.server = foxglove.start_server(
                name="awd_sim",
                host=host,
                port=port,
                capabilities=[Capability.Time],
                context=self._ctx,
                message_backlog_size=queue_size,
            )
        except Exception as e:  # noqa: BLE001 - the SDK raises its own RuntimeError type
            raise LiveViewError(f"cannot serve Foxglove on {host}:{port}: {e}") from None
        self.url = f"ws://{host}:{self.server.port}"
        self.stats = ViewStats({t: 0 for t in self.topics}, {t: 0 for t in self.topics}, {t: 0 for t in self.topics})
        self._queue: queue.Queue = queue.Queue(maxsize=queue_size)
        self._sender = threading.Thread(target=self._send, name="live_view_sender", daemon=True)
        self._sender.start()

    def offer(self, topic: str, stamp_ns: int, data: bytes | memoryview) -> None:
        """Queue one message for the view; a full queue drops it (counted in ``stats.dropped``)."""
        self.stats.offered[topic] += 1
        try:
            self._queue.put_nowait((topic, stamp_ns, bytes(data)))
        except queue.Full:
            self.stats.dropped[topic] += 1

    def _send(self) -> None:
        latest = -1
        while True:
            item = self._queue.get()
            if item is None:
                return
            topic, ns, data = item
            self.channels[topic].log(data, log_time=ns)
            self.stats.sent[topic] += 1
            if ns > latest:
                latest = ns
                self.server.broadcast_time(ns)

    def subscribed(self) -> bool:
        """True once a client subscribes to any channel."""
        return any(ch.has_sinks() for ch in self.channels.values())

    def wait_client(self, timeout_s: float, settle_s: float = 1.0) -> bool:
        """Wait up to ``timeout_s`` [s wall] for a client's subscription, then ``settle_s`` for the rest of its
        subscriptions (a layout subscribes panel by panel); False on timeout."""
        deadline = time.monotonic() + timeout_s
        while not self.subscribed():
            if time.monotonic() > deadline:
                return False
            time.sleep(0.02)
        time.sleep(settle_s)
        return True

    def close(self, linger_s: float = LINGER_S) -> ViewStats:
        """Send what is queued, keep the server up ``linger_s`` [s wall] for the clients to receive it, stop it."""
        self._queue.put(None)
        self._sender.join()
        time.sleep(linger_s)
        self.server.stop()
        return self.stats


def run(argv: Sequence[str]) -> None:
    import rclpy
    from rclpy.node import Node
    from rclpy.signals import SignalHandlerOptions

    from awd_sim.nodes.lockstep import GraphError, PublisherGuard, Taker, string_list
    from awd_sim.nodes.recorder import cdr_stamp_ns

    os.nice(NICE)
    ctx = rclpy.Context()
    rclpy.init(args=list(argv), context=ctx, signal_handler_options=SignalHandlerOptions.NO)
    node = Node(NAME, context=ctx, start_parameter_services=False)
    p = {k: node.declare_parameter(k, v).value for k, v in _PARAMS.items()}
    stop = {"flag": False}
    signal.signal(signal.SIGINT, lambda *_: stop.update(flag=True))
    signal.signal(signal.SIGTERM, lambda *_: stop.update(flag=True))
    conv = conventions()
    try:
        view = FoxgloveView(conv.topics, port=int(p["port"]), host=str(p["host"]))
    except LiveViewError as e:
        node.destroy_node()
        ctx.shutdown()
        raise GraphError(f"{NAME}: {e}") from None
    sys.stderr.write(f"awd_sim {NAME}: Foxglove WebSocket at {view.url}\n")
    linger = float(p["linger_s"])
    try:
        limit = 0.9 * float(p["discovery_timeout"])  # before the nodes waiting for this one give up: it names the cause
        if p["wait_client"] and not view.wait_client(limit, float(p["settle_s"])):
            linger = 0.0
            raise GraphError(f"{NAME}: no Foxglove client subscribed at {view.url} within {limit:g} s")
        guard = PublisherGuard(node, string_list(node, "external_nodes"))
        taker = Taker(node, tuple(conv.topics), raw=True, keep_all=True, guard=guard)
        _pump(taker, view, _final_ns(argv), stop, float(p["drain_s"]), cdr_stamp_ns)
    finally:
        stats = view.close(linger)
        node.destroy_node()
        ctx.shutdown()
        sys.stderr.write(stats.line(view.url) + "\n")


_PARAMS: dict[str, object] = {
    "port": DEFAULT_PORT,
    "host": "127.0.0.1",
    "wait_client": False,
    "settle_s": 1.0,
    "linger_s": LINGER_S,
    "drain_s": 0.3,
    "discovery_timeout": 30.0,
}


def _final_ns(argv: Sequence[str]) -> tuple[int | None, set[str]]:
    """Stamp [ns] of the scenario's final step and the lockstep topics that must deliver it (None: no scenario)."""
    from awd_sim.nodes.lockstep import load_params_files, params_files, step_ns

    if not params_files(argv):
        return None, set()
    _, scenario = load_params_files(NAME, params_files(argv), need_vehicle=False)
    conv = conventions()
    final = step_ns(int(round(scenario.duration / scenario.cosim_step)), scenario.cosim_step)
    return final, {t for t, tp in conv.topics.items() if conv.qos[tp.qos]["history"] == "keep_all"}


def _pump(taker, view: FoxgloveView, final: tuple[int | None, set[str]], stop: dict, drain_s: float, stamp) -> None:
    """Take every message DDS delivers into the view until the final step arrived on every lockstep topic (or a
    signal), then until nothing arrived for ``drain_s`` [s wall]."""
    final_ns, waiting = final
    quiet_since = None
    while not stop["flag"]:
        got = taker.take(0.1 if quiet_since is None else 0.02)
        for topic, data in got:
            ns = stamp(data)
            view.offer(topic, ns, data)
            if ns == final_ns:
                waiting.discard(topic)
        if taker.refused:
            raise taker.guard.error(NAME, taker.guard.foreign(conventions().topics))
        if quiet_since is None and final_ns is not None and not waiting:
            quiet_since = time.monotonic()
        elif quiet_since is not None and got:
            quiet_since = time.monotonic()
        elif quiet_since is not None and time.monotonic() - quiet_since > drain_s:
            return


def main(argv: Sequence[str] | None = None) -> int:
    from awd_sim.nodes.lockstep import run_main

    return run_main(NAME, __doc__, run, argv)


if __name__ == "__main__":
    raise SystemExit(main())
