"""Shared lockstep helper for the awd_sim nodes (rclpy).

Every node is a thin adapter: it waits for the inputs of co-simulation step k (messages whose
``header.stamp`` is exactly t_k = k * cosim_step, compared as integer nanoseconds), calls its
component model, and publishes its outputs stamped t_k. Nothing here computes physics.

Parameters (ROS parameters of every node)

* ``--ros-args --params-file VEHICLE.yaml --params-file SCENARIO.yaml``: the same params files the
  in-process core loads. rcl parses them (so they are also visible as ROS parameters), and the node
  loads the very same files with :func:`awd_sim.params.load_vehicle` / ``load_scenario`` (a file is
  a vehicle file if its ``ros__parameters`` hold ``vehicle``, a scenario file if they hold
  ``scenario``). This keeps one loader with one set of checks and bitwise-identical values.
* ``step_timeout`` [s wall, default 10]: longest wait for one input of one step (step 0, which also
  waits for the peers' start-up and discovery, gets ``discovery_timeout + step_timeout``: a peer that started
  later may still be in its own discovery, and when that fails it, not this node, names what is missing);
  then the node
  exits with an error naming itself, the topic, the step time and the node expected to publish it.
* ``discovery_timeout`` [s wall, default 30]: longest wait for DDS discovery before step 0.
* ``with_recorder`` [bool, default true]: count the recorder among the readers to wait for.
* ``with_live_view`` [bool, default false]: count the ``live_view`` node (``awd-sim run --foxglove``) among the
  readers of every topic to wait for, so the viewer gets step 0 too.
* ``external_nodes`` [string, comma-separated, default empty]: graph nodes this run left out (``awd-sim run
  --exclude``) whose topics a node outside the run's namespace publishes (a user's controller).
* ``wait_for`` [string, comma-separated, default empty]: start barrier. Step 0 waits (within
  ``discovery_timeout``) until each ``NODE`` (a node name, or ``namespace/name``, without leading slash) is in
  the graph and each ``TOPIC[:count]`` has ``count`` (default 1) subscriptions from nodes outside the run.

Foreign participants. ``awd-sim run`` starts the nodes of one run in a namespace of their own
(:data:`RUN_NS_PREFIX` + run id; topics stay absolute, so names are unchanged). Every message taken is
checked against its publisher (``publisher_gid`` of the message info versus
``get_publishers_info_by_topic``): a node in a run namespace accepts only publishers of its namespace, or,
for the topics of ``external_nodes``, one publisher outside any run namespace; a node outside a run
namespace (``ros2 run``, a user's node) accepts one publisher per topic. Anything else is refused (never
taken into a step, never recorded) and the node fails with :class:`CollisionError` naming the foreign
node (exit code 2): another run, or another ROS graph, uses the same ROS domain. The same check runs
over publishers and subscriptions of the node's topics during discovery.

QoS of every topic comes from signals.yaml (``lockstep``: reliable, volatile, keep_all).
"""

from __future__ import annotations

import faulthandler
import gc
import importlib
import os
import sys
import threading
import time
import traceback
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

from awd_sim.bag import codec
from awd_sim.conventions import conventions
from awd_sim.nodes import graph
from awd_sim.params import ParamsError, Scenario, Vehicle, load_scenario, load_vehicle, load_yaml

__all__ = [
    "CollisionError",
    "GraphError",
    "PublisherGuard",
    "RUN_NS_PREFIX",
    "Lockstep",
    "params_files",
    "load_params_files",
    "message_class",
    "qos_profile",
    "run_main",
    "step_ns",
]

EXIT_ERROR = 1
EXIT_COLLISION = 2
#: namespace prefix of the nodes of one ``awd-sim run`` (``/awd_sim_run_<run id>``)
RUN_NS_PREFIX = "/awd_sim_run_"


class GraphError(RuntimeError):
    """A lockstep failure (timeout, missing peer, bad arguments); the message names node and topic."""


class CollisionError(GraphError):
    """A foreign participant (another run or graph on the same ROS domain) publishes or reads this run's topics."""


#: [s] how long discovery must stay complete, the graph scanned meanwhile, before step 0: a participant of another
#: run on the domain can match this node's endpoints a moment after its own nodes did (the collision test's second
#: run once published step 0 into the first run's AWD module, which then failed: CI 2026-12-25 12:56)
DISCOVERY_SETTLE_S = 0.3
RECORDER_NAME = "recorder"  # the recorder node's name (awd_sim.nodes.recorder), looked for by Lockstep.finish
_UNKNOWN_NAME = "_NODE_NAME_UNKNOWN_"  # rmw's node name of an endpoint whose participant info has not arrived


def _fqn(namespace: str, name: str) -> str:
    return f"{namespace.rstrip('/')}/{name}"


def _domain_note(node: Any) -> str:
    try:
        return f"ROS domain {node.context.get_domain_id()}"
    except Exception:  # pragma: no cover - older rclpy
        return "this ROS domain"


class PublisherGuard:
    """Which publishers of its topics a node accepts (see the module doc, "Foreign participants").

    ``accepted[topic]`` / ``refused[topic]`` map publisher gids (bytes) to node names; :meth:`allow` decides
    for one message, :meth:`scan` checks the graph (publishers and readers) of the node's topics.
    """

    def __init__(self, node: Any, external: Iterable[str] = ()) -> None:
        self.node = node
        self.ns = node.get_namespace()
        self.in_run = self.ns.startswith(RUN_NS_PREFIX)
        self.external = {e for e in external if e}
        self.accepted: dict[str, dict[bytes, str]] = {}
        self.refused: dict[str, dict[bytes, str]] = {}

    def _ours(self, topic: str, namespace: str) -> bool:
        if not self.in_run:
            return True  # decided by "one publisher per topic"
        if namespace == self.ns:
            return True
        if namespace.startswith(RUN_NS_PREFIX):
            return False
        std = conventions().topics[topic].publisher if topic in conventions().topics else None
        return std in self.external

    def _refresh(self, topic: str) -> None:
        acc = self.accepted.setdefault(topic, {})
        ref = self.refused.setdefault(topic, {})
        for info in self.node.get_publishers_info_by_topic(topic):
            gid = bytes(info.endpoint_gid)
            if gid in acc or gid in ref or info.node_name == _UNKNOWN_NAME:
                continue  # decided, or DDS knows the endpoint but not its node yet (graph information lags)
            who = _fqn(info.node_namespace, info.node_name)
            ok = self._ours(topic, info.node_namespace)
            if ok and acc and (not self.in_run or info.node_namespace != self.ns):
                ok = False  # a second publisher of one topic: two graphs on one domain
            (acc if ok else ref)[gid] = who

    def allow(self, topic: str, gid: bytes, settle_s: float = 2.0) -> bool:
        """True if the publisher ``gid`` of a message on ``topic`` is one of this run's; unknown gids wait up to
        ``settle_s`` [s] for the graph information (it can lag the first message)."""
        acc = self.accepted.get(topic)
        if acc is not None and gid in acc:
            return True
        deadline = time.monotonic() + settle_s
        while True:
            self._refresh(topic)
            if gid in self.accepted[topic]:
                return True
            if gid in self.refused[topic] or time.monotonic() > deadline:
                self.refused[topic].setdefault(gid, "<unidentified publisher>")
                return False
            time.sleep(0.01)

    def foreign(self, topics: Iterable[str]) -> list[str]:
        """``"<node> publishes <topic>"`` for every refused publisher seen on ``topics``."""
        return [f"{who} publishes {t}" for t in topics for who in sorted(set(self.refused.get(t, {}).values()))]

    def scan(self, inputs: Iterable[str], outputs: Iterable[str] = ()) -> list[str]:
        """Foreign endpoints in the graph now: refused publishers of ``inputs``; for a node in a run namespace
        also readers or writers of ``outputs`` in another run's namespace."""
        inputs = list(inputs)
        for t in inputs:
            self._refresh(t)
        out = self.foreign(inputs)
        if self.in_run:
            for t in outputs:
                infos = [*self.node.get_subscriptions_info_by_topic(t), *self.node.get_publishers_info_by_topic(t)]
                for info in infos:
                    ns = info.node_namespace
                    if ns.startswith(RUN_NS_PREFIX) and ns != self.ns:
                        out.append(f"{_fqn(ns, info.node_name)} uses {t}")
        return sorted(set(out))

    def error(self, who: str, found: Sequence[str]) -> CollisionError:
        mine = f"this run's nodes are in namespace {self.ns}" if self.in_run else f"{who} is in namespace {self.ns}"
        shown = "; ".join(found[:3]) + (f"; and {len(found) - 3} more" if len(found) > 3 else "")
        return CollisionError(
            f"{who}: foreign participant on {_domain_note(self.node)}: {shown} ({mine}); another awd_sim "
            "run or ROS graph uses the same domain: give another --domain-id (awd-sim run picks a free one when "
            "--domain-id is left out); messages of foreign publishers were not used or recorded"
        )


def step_ns(k: int, dt: float) -> int:
    """Stamp [ns] of co-simulation step k: the ns nearest to the double t_k = k * dt (awd_sim.bag.codec)."""
    return codec.seconds_to_ns(k * dt)


def params_files(argv: Sequence[str]) -> list[Path]:
    """Paths given as ``--params-file PATH`` (or ``--params-file=PATH``) after ``--ros-args``."""
    out: list[Path] = []
    in_ros = False
    it = iter(argv)
    for arg in it:
        if arg == "--ros-args":
            in_ros = True
        elif arg == "--":
            in_ros = False
        elif in_ros and arg == "--params-file":
            out.append(Path(next(it, "")))
        elif in_ros and arg.startswith("--params-file="):
            out.append(Path(arg.split("=", 1)[1]))
    return out


def load_params_files(node: str, files: Iterable[Path], need_vehicle: bool = True) -> tuple[Vehicle | None, Scenario]:
    """Vehicle and scenario from the ``--params-file`` files (classified by their top-level key)."""
    vehicle = scenario = None
    for f in files:
        try:
            data = load_yaml(f, "a ROS 2 params file (YAML)", ParamsError)
        except ParamsError as e:
            raise GraphError(f"{node}: cannot read params file: {e}") from e
        params = {}
        if isinstance(data, dict):
            for section in data.values():
                if isinstance(section, dict) and isinstance(section.get("ros__parameters"), dict):
                    params.update(section["ros__parameters"])
        if "vehicle" in params:
            vehicle = load_vehicle(f)
        elif "scenario" in params:
            scenario = load_scenario(f)
        else:
            raise GraphError(f"{node}: params file {f} holds neither 'vehicle' nor 'scenario' under ros__parameters")
    if scenario is None or (need_vehicle and vehicle is None):
        raise GraphError(
            f"{node}: expected --ros-args --params-file VEHICLE.yaml --params-file SCENARIO.yaml "
            f"(missing the {'scenario' if scenario is None else 'vehicle'} file)"
        )
    return vehicle, scenario


def message_class(topic: str) -> type:
    """rclpy message class of a convention topic (e.g. ``sensor_msgs.msg.JointState``)."""
    pkg, _, name = conventions().topics[topic].type.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


def qos_profile(topic: str, keep_all: bool = False):
    """rclpy QoSProfile of a convention topic from its signals.yaml ``qos`` entry (``keep_all``: history
    keep_all whatever the entry says; a reader's history does not affect QoS compatibility)."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    spec = conventions().qos[conventions().topics[topic].qos]
    history = HistoryPolicy.KEEP_ALL if keep_all or spec["history"] == "keep_all" else HistoryPolicy.KEEP_LAST
    return QoSProfile(
        history=history,
        depth=int(spec.get("depth", 1000)),
        reliability=ReliabilityPolicy.RELIABLE if spec["reliability"] == "reliable" else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.VOLATILE if spec["durability"] == "volatile" else DurabilityPolicy.TRANSIENT_LOCAL,
    )


def _seconds(node: Any, name: str, default: float) -> float:
    """A positive duration parameter [s]; integers accepted (``-p step_timeout:=3``)."""
    from rcl_interfaces.msg import ParameterDescriptor

    value = node.declare_parameter(name, default, ParameterDescriptor(dynamic_typing=True)).value
    if isinstance(value, bool) or not isinstance(value, int | float) or not value > 0:
        raise GraphError(f"{node.get_name()}: parameter {name} must be a positive number of seconds, got {value!r}")
    return float(value)


def _noop(msg: Any) -> None:
    """Subscription callback placeholder: messages are taken by Lockstep.spin, not by an executor."""


class Taker:
    """Subscriptions on ``topics`` read through one plain rcl wait set (no executor, no callbacks).

    An executor's ``spin_once`` costs ~200 us of Python per call and runs one callback; :meth:`take`
    waits once and takes every available message of every ready subscription. ``raw=True``: CDR bytes.
    """

    def __init__(
        self,
        node: Any,
        topics: Sequence[str],
        raw: bool = False,
        keep_all: bool = False,
        guard: PublisherGuard | None = None,
    ) -> None:
        from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

        self.raw = raw
        self.guard = guard
        self.refused = 0  # messages of foreign publishers dropped (see PublisherGuard)
        self.subs = {
            t: node.create_subscription(message_class(t), t, _noop, qos_profile(t, keep_all), raw=raw) for t in topics
        }
        self._wait_set = _rclpy.WaitSet(len(self.subs), 0, 0, 0, 0, 0, node.context.handle)
        self._handles = [sub.handle for sub in self.subs.values()]
        self._by_ptr = {sub.handle.pointer: (t, sub.handle, sub.msg_type) for t, sub in self.subs.items()}

    def take(self, timeout_s: float, wake_on: str | None = None) -> list[tuple[str, Any]]:
        """Wait up to ``timeout_s`` [s] for data; ``[(topic, message), ...]`` of everything available.

        ``wake_on``: wait for data on that topic only (arrivals on the others do not wake this thread),
        then take what every subscription holds. A lockstep node waiting for the causally last input of
        a step saves one wake-up (rmw wait + two context switches) per earlier input.
        With a ``guard``, messages of publishers it refuses are dropped and counted in ``refused``.
        """
        ws = self._wait_set
        ws.clear_entities()
        if wake_on is None:
            for handle in self._handles:
                ws.add_subscription(handle)
        else:
            ws.add_subscription(self.subs[wake_on].handle)
        ws.wait(int(timeout_s * 1e9))
        out = []
        raw = self.raw
        ready = ws.get_ready_entities("subscription") if wake_on is None else self._by_ptr
        guard = self.guard
        for ptr in ready:
            topic, handle, msg_type = self._by_ptr[ptr]
            ok = guard.accepted.get(topic, {}) if guard is not None else None
            while (got := handle.take_message(msg_type, raw)) is not None:
                if ok is not None:
                    gid = got[1]["publisher_gid"]["data"]
                    if gid not in ok and not guard.allow(topic, gid):
                        self.refused += 1
                        continue
                    ok = guard.accepted[topic]
                out.append((topic, got[0]))
        return out


def string_list(node: Any, name: str) -> list[str]:
    """A comma-separated string parameter (default empty) as a list of its non-empty items."""
    from rcl_interfaces.msg import ParameterDescriptor

    value = node.declare_parameter(name, "", ParameterDescriptor(dynamic_typing=True)).value
    if isinstance(value, list | tuple):
        return [str(v).strip() for v in value if str(v).strip()]
    return [v.strip() for v in str(value or "").split(",") if v.strip()]


def parse_wait_for(items: Iterable[str], where: str = "wait_for") -> list[tuple[str, int | None]]:
    """``NODE`` -> (NODE, None); ``TOPIC`` or ``TOPIC:count`` (a topic starts with ``/``) -> (TOPIC, count >= 1)."""
    out: list[tuple[str, int | None]] = []
    for item in items:
        if not item.startswith("/"):
            if not item or ":" in item or not all(c.isalnum() or c in "_/" for c in item):
                raise GraphError(f"{where}: {item!r} is neither a node name nor /topic[:count]")
            out.append((item, None))
            continue
        topic, sep, count = item.partition(":")
        if not sep:
            count = "1"
        if not count.isdigit() or int(count) < 1 or len(topic) < 2:
            raise GraphError(f"{where}: {item!r}: expected /topic or /topic:count with count >= 1")
        out.append((topic, int(count)))
    return out


def _usage(node: str, doc: str) -> str:
    return (
        f"usage: ros2 run awd_sim {node} --ros-args --params-file VEHICLE.yaml --params-file SCENARIO.yaml "
        "[-p step_timeout:=10.0] [-p discovery_timeout:=30.0] [-p wait_for:=NODE|TOPIC[:count],...]\n\n"
        + doc.strip()
        + "\n"
    )


class Lockstep:
    """One lockstep node: rclpy context + node + executor, inbox keyed by stamp, publishers.

    ``inputs`` are the topics waited for at every step; ``outputs`` the topics published.
    Attributes after construction: ``vehicle``, ``scenario``, ``dt`` [s], ``n_steps``.
    """

    def __init__(
        self,
        name: str,
        argv: Sequence[str],
        inputs: Sequence[str],
        outputs: Sequence[str],
        need_vehicle: bool = True,
    ) -> None:
        import rclpy
        from rclpy.node import Node
        from rclpy.signals import SignalHandlerOptions

        self.name = name
        self.vehicle, self.scenario = load_params_files(name, params_files(argv), need_vehicle)
        self.dt = self.scenario.cosim_step
        self.n_steps = int(round(self.scenario.duration / self.dt))
        self._ns = [step_ns(k, self.dt) for k in range(self.n_steps + 1)]
        self.context = rclpy.Context()
        rclpy.init(args=list(argv), context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = Node(name, context=self.context, start_parameter_services=False)
        self.step_timeout = _seconds(self.node, "step_timeout", 10.0)
        self.discovery_timeout = _seconds(self.node, "discovery_timeout", 30.0)
        self.with_recorder = bool(self.node.declare_parameter("with_recorder", True).value)
        self.with_live_view = bool(self.node.declare_parameter("with_live_view", False).value)
        self.guard = PublisherGuard(self.node, string_list(self.node, "external_nodes"))
        self.wait_for = parse_wait_for(string_list(self.node, "wait_for"), where=f"{name}: parameter wait_for")
        self._floor = -(1 << 62)  # messages stamped before the current step are dropped
        self.inbox: dict[str, dict[int, Any]] = {t: {} for t in inputs}
        self.taker = Taker(self.node, inputs, guard=self.guard)
        self.subs = self.taker.subs
        self.pubs = {t: self.node.create_publisher(message_class(t), t, qos_profile(t)) for t in outputs}
        self._msgs = {t: message_class(t)() for t in outputs}
        self._signals = {t: {s.name for s in conventions().on_topic(t)} for t in outputs}
        self._fillers: dict[str, Callable[[Any, dict[str, float], int], Any]] = {}
        self.wait_s = 0.0  # wall time spent waiting for inputs
        self._closed = False
        self.discovery_s = 0.0
        self._loop_t0 = time.monotonic()
        self._cpu_t0 = time.process_time()

    # -- setup ---------------------------------------------------------------------------------

    def spin(self, timeout_s: float, wake_on: str | None = None) -> int:
        """Wait up to ``timeout_s`` for input messages (on ``wake_on`` only, if given) and take all available
        into the inbox; returns count."""
        n = 0
        for topic, msg in self.taker.take(timeout_s, wake_on):
            ns = codec.stamp_ns(msg)
            if ns >= self._floor:
                self.inbox[topic][ns] = msg
            n += 1
        if self.taker.refused:
            raise self.guard.error(self.name, self.guard.foreign(self.inbox))
        return n

    def wait_discovery(self) -> float:
        """Block until every publisher has matched its expected readers and every input a writer.

        Returns the wall time waited [s]. GraphError naming the topic and the missing nodes on timeout.
        """
        t0 = time.monotonic()
        deadline = t0 + self.discovery_timeout
        complete_since: float | None = None
        while True:
            foreign = self.guard.scan(self.inbox, self.pubs)
            if foreign:
                raise self.guard.error(self.name, foreign)
            # a match (the DDS count) can precede the graph's record of the matched node, so the scan above may
            # not have seen a matched foreign endpoint yet: done only once the graph names every matched one, and
            # that has held for DISCOVERY_SETTLE_S
            missing = self._unmatched() + self._barrier() + self._unidentified()
            now = time.monotonic()
            complete_since = None if missing else (complete_since if complete_since is not None else now)
            if complete_since is not None and now - complete_since >= DISCOVERY_SETTLE_S:
                gc.freeze()  # set-up objects (models, imports) leave the collector's scans: no long pauses in the loop
                self.discovery_s = time.monotonic() - t0
                self._loop_t0 = time.monotonic()
                self._cpu_t0 = time.process_time()
                return self.discovery_s
            if missing and time.monotonic() > deadline:
                raise GraphError(
                    f"{self.name}: discovery timed out after {self.discovery_timeout:g} s: " + "; ".join(missing)
                )
            if self.subs:
                self.spin(0.02)
            else:
                time.sleep(0.02)

    def _unidentified(self) -> list[str]:
        """Topics with more matched endpoints than the graph has recorded yet (their nodes unknown to the scan)."""
        out = []
        for topic, pub in self.pubs.items():
            if pub.get_subscription_count() > len(self.node.get_subscriptions_info_by_topic(topic)):
                out.append(f"{topic}: a matched reader not yet in the graph")
        for topic, sub in self.subs.items():
            if sub.get_publisher_count() > len(self.node.get_publishers_info_by_topic(topic)):
                out.append(f"{topic}: a matched writer not yet in the graph")
        return out

    def _unmatched(self) -> list[str]:
        out = []
        for topic, pub in self.pubs.items():
            want = graph.expected_subscribers(topic, self.with_recorder, self.with_live_view)
            have = pub.get_subscription_count()
            if have < len(want):
                seen = sorted({i.node_name for i in self.node.get_subscriptions_info_by_topic(topic)})
                out.append(f"{topic} has {have} of {len(want)} expected readers {list(want)} (seen: {seen})")
        for topic, sub in self.subs.items():
            if sub.get_publisher_count() < 1:
                out.append(f"{topic} has no publisher (expected node {graph.publisher_of(topic)!r})")
        return out

    def _barrier(self) -> list[str]:
        """What the ``wait_for`` start barrier still waits for (empty: step 0 may start)."""
        out = []
        if not self.wait_for:
            return out
        names = {_fqn(ns, n).lstrip("/") for n, ns in self.node.get_node_names_and_namespaces()}
        names |= {n for n, _ in self.node.get_node_names_and_namespaces()}
        for what, count in self.wait_for:
            if count is None:
                if what not in names:
                    out.append(f"wait_for: node {what!r} is not in the graph")
                continue
            subs = self.node.get_subscriptions_info_by_topic(what)
            have = sum(1 for i in subs if not (self.guard.in_run and i.node_namespace == self.guard.ns))
            if what in self.pubs:  # matched readers: a reader counted here gets step 0
                matched = self.pubs[what].get_subscription_count()
                have = min(
                    have, matched - len(graph.expected_subscribers(what, self.with_recorder, self.with_live_view))
                )
            if have < count:
                out.append(f"wait_for: {what} has {max(have, 0)} of {count} subscriptions from outside the run")
        return out

    # -- per step ------------------------------------------------------------------------------

    def t(self, k: int) -> float:
        """Simulation time of step k [s], computed exactly as awd_sim.simulation does (k * dt)."""
        return k * self.dt

    def take(self, k: int, topics: Sequence[str] | None = None) -> dict[str, float]:
        """Wait for the messages of step k on ``topics`` (default: all inputs, in graph.INPUTS order); their
        decoded signals merged. Topics are waited for one at a time in that order, waking only on the one
        awaited (graph.INPUTS lists a node's causally last input first)."""
        want = self._ns[k]
        self._floor = want
        topics = tuple(self.inbox) if topics is None else topics
        t0 = time.monotonic()
        # step 0 waits for every peer's start-up and discovery (module doc), the others for one step
        limit = self.discovery_timeout + self.step_timeout if k == 0 else self.step_timeout
        deadline = t0 + limit
        spin = self.spin
        for topic in topics:
            box = self.inbox[topic]
            while want not in box:
                now = time.monotonic()
                if now > deadline:
                    raise GraphError(
                        f"{self.name}: no message on {topic} for t = {k * self.dt:.6f} s (step {k}) within "
                        f"{limit:g} s; expected from node {graph.publisher_of(topic)!r}"
                    )
                spin(min(deadline - now, 0.1), topic)
        if k == 0:  # step 0 waits for the slowest peer's start-up: not part of the stepping loop figures
            self._loop_t0, self._cpu_t0 = time.monotonic(), time.process_time()
        else:
            self.wait_s += time.monotonic() - t0
        values: dict[str, float] = {}
        for topic in topics:
            box = self.inbox[topic]
            values.update(codec.decode(topic, box.pop(want)))
            for old in [ns for ns in box if ns < want]:
                del box[old]
        return values

    def publish(self, topic: str, values: dict[str, float], k: int) -> None:
        """Publish the signals of ``values`` carried by ``topic`` stamped t_k.

        The signals of ``topic`` present in ``values`` at the first call are the ones published at every
        step (a model's outputs have a fixed set of names): the message object is reused and filled by a
        setter compiled once by :func:`awd_sim.bag.codec.compile_fill`.
        """
        setter = self._fillers.get(topic)
        if setter is None:
            sig = self._signals[topic]
            setter = self._fillers[topic] = codec.compile_fill(topic, [n for n in values if n in sig])
        self.pubs[topic].publish(setter(self._msgs[topic], values, self._ns[k]))

    def stats(self) -> dict[str, float]:
        """Wall-time figures [s] of this node: discovery, stepping loop (from the first input on), waiting for
        inputs in it, CPU time of the process (DDS threads included) in it; number of steps."""
        loop = time.monotonic() - self._loop_t0
        cpu = time.process_time() - self._cpu_t0
        return {
            "discovery_s": self.discovery_s,
            "loop_s": loop,
            "wait_s": self.wait_s,
            "cpu_s": cpu,
            "steps": self.n_steps + 1,
        }

    def _recorder_reads(self, topics: Iterable[str]) -> bool:
        """Whether a node named ``recorder`` still reads one of ``topics`` (a reader whose node DDS does not know
        yet counts as one: graph information lags). By name in any namespace: an external node (started outside
        the run, outside its namespace) feeds the run's recorder too."""
        return any(
            info.node_name in (RECORDER_NAME, _UNKNOWN_NAME)
            for t in topics
            for info in self.node.get_subscriptions_info_by_topic(t)
        )

    def _outside_readers(self, topics: Iterable[str]) -> list[str]:
        """Names of the nodes outside the standard graph (not a graph node, the recorder or the live view) that
        read one of ``topics``: a ``wait_for`` subscriber or a user's node, which the recorder's departure says
        nothing about (it may still miss messages that only a resend brings)."""
        known = {*graph.NODES, RECORDER_NAME, "live_view", _UNKNOWN_NAME}
        return sorted({info.node_name for t in topics for info in self.node.get_subscriptions_info_by_topic(t)} - known)

    def finish(self) -> None:
        """Keep the publishers alive until their data is delivered, log stats, shut down.

        Delivered means: every reader acknowledged every message (reliable QoS), or, when no node outside the
        standard graph reads (see :meth:`_outside_readers`; such a reader gets ``step_timeout`` to acknowledge,
        then a warning), the recorder left the graph (it leaves only after it has the final step of every
        lockstep topic, and every node published its final step only after taking the inputs it needed).
        The second condition avoids waiting for Fast DDS's periodic heartbeat (up to 3 s) that triggers the
        last acknowledgements.
        It asks for the recorder by name: a peer that closed first lowers a topic's reader count too, and
        taking that for the recorder's departure let a node close with messages the recorder had not yet
        received (lost for good: a bag with the driver's last rows missing from a run whose nodes all exited 0).
        """
        from rclpy.duration import Duration

        st = self.stats()
        sys.stderr.write(f"awd_sim {self.name}: stats " + " ".join(f"{k}={v:.6g}" for k, v in st.items()) + "\n")
        stage = ["delivering"]
        watchdog = threading.Timer(self.step_timeout + SHUTDOWN_GRACE_S, self._stuck, args=(stage,))
        watchdog.daemon = True
        watchdog.start()
        # the watchdog is a Python thread: a middleware call that blocks holding the GIL starves it too (seen once
        # on a starved machine: a node hung in the delivery check, no "delivered" line, the watchdog silent).
        # faulthandler's timer is a C thread: it dumps every thread's stack and exits 1 without the GIL
        faulthandler.dump_traceback_later(self.step_timeout + SHUTDOWN_GRACE_S + GIL_BACKSTOP_S, exit=True)
        t0 = time.monotonic()
        deadline = t0 + self.step_timeout
        now = Duration(seconds=0)
        while True:
            pending = [t for t, pub in self.pubs.items() if not pub.wait_for_all_acked(now)]
            if not pending:
                break
            outside = self._outside_readers(pending)
            if self.with_recorder and not outside and not self._recorder_reads(pending):
                break
            if time.monotonic() > deadline:
                if outside and not self._recorder_reads(pending):  # the run's own readers have it all
                    sys.stderr.write(
                        f"awd_sim {self.name}: warning: reader(s) {outside} outside the run did not acknowledge "
                        f"every message of {pending[0]} within {self.step_timeout:g} s; closing\n"
                    )
                    break
                raise GraphError(
                    f"{self.name}: readers of {pending[0]} did not acknowledge within {self.step_timeout:g} s"
                )
            time.sleep(0.005)
        t1 = time.monotonic()
        stage[0] = "closing"
        self.close()
        watchdog.cancel()
        faulthandler.cancel_dump_traceback_later()
        sys.stderr.write(
            f"awd_sim {self.name}: delivered in {t1 - t0:.3f} s, closed in {time.monotonic() - t1:.3f} s\n"
        )

    def _stuck(self, stage: list[str]) -> None:
        """The finish watchdog: the delivery loop has its own deadline, so only a call that never returns (in
        the middleware: seen once in a suite run, a node that had published every step never exited) gets here.
        Exit at once, 0 if everything was delivered and only the teardown hangs, else 1, saying which."""
        delivered = stage[0] == "closing"
        sys.stderr.write(
            f"awd_sim {self.name}: {'teardown' if delivered else 'delivery check'} did not return within "
            f"{self.step_timeout + SHUTDOWN_GRACE_S:g} s after the last step (stuck in the middleware); "
            f"exiting with {0 if delivered else 1}\n"
        )
        sys.stderr.flush()
        os._exit(0 if delivered else 1)

    def close(self) -> None:
        """Destroy the node and shut the context down (idempotent)."""
        if self._closed:
            return
        self._closed = True
        try:
            self.node.destroy_node()
        finally:
            if self.context.ok():
                self.context.shutdown()


#: [s] beyond step_timeout that finish() may take before its watchdog ends the process (Lockstep._stuck)
SHUTDOWN_GRACE_S = 10.0
#: [s] after the watchdog's time, the GIL-free backstop (faulthandler) ends a process whose watchdog could not run
GIL_BACKSTOP_S = 5.0


#: environment variable the launcher sets to its pid: a node it started ends when that process is gone
PARENT_PID_ENV = "AWD_SIM_LAUNCHER_PID"
PR_SET_PDEATHSIG = 1  # linux/prctl.h


def die_with_parent(parent_pid: int | None, poll_s: float = 0.5) -> None:
    """End this node (SIGINT: the recorder closes its bag, a lockstep node leaves its loop) when the launcher
    ``parent_pid`` dies, even by SIGKILL: the kernel's parent-death signal (prctl PR_SET_PDEATHSIG, Linux), and a
    watchdog thread on the parent pid as fallback (other systems; a launcher that died before prctl ran); if SIGINT
    does not end the process within :data:`SHUTDOWN_GRACE_S`, it exits."""
    import signal

    if parent_pid is None:
        return
    try:
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, int(signal.SIGINT), 0, 0, 0)
    except (OSError, AttributeError):  # not Linux: the watchdog alone
        pass

    def orphaned() -> bool:
        return os.getppid() != parent_pid

    def watch() -> None:
        while not orphaned():
            time.sleep(poll_s)
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(SHUTDOWN_GRACE_S)
        os._exit(EXIT_ERROR)

    threading.Thread(target=watch, name="parent-watchdog", daemon=True).start()


def run_block(name: str, argv: Sequence[str]) -> None:
    """The body of a simulation node: the block ``name`` (awd_sim.simulation.component_blocks) stepped in
    lockstep with the graph. At each t_k a feedthrough block first takes its inputs; it publishes its outputs
    stamped t_k (:func:`graph.publish_order`); then, but after the last step, it advances with its inputs of t_k
    held (a block without feedthrough takes them only now): the calls of awd_sim.models.interconnect.run."""
    from awd_sim.simulation import build_components, component_blocks

    order = graph.publish_order(name)
    ls = Lockstep(name, argv, graph.INPUTS[name], order)
    try:
        block = component_blocks(build_components(ls.vehicle, ls.scenario), ls.scenario.kind == "replay")[name]
        feedthrough = block.declaration.feedthrough
        ls.wait_discovery()
        for k in range(ls.n_steps + 1):
            t = ls.t(k)
            u = ls.take(k) if feedthrough else None
            y = block.output(t, u)
            for topic in order:
                ls.publish(topic, y, k)
            if k == ls.n_steps:
                break
            block.advance(t, u if u is not None else ls.take(k))
        ls.finish()
    finally:
        ls.close()


def run_main(name: str, doc: str, body: Callable[[Sequence[str]], None], argv: Sequence[str] | None = None) -> int:
    """Console entry point wrapper: ``--help``, clean error messages, exit codes (0 ok, 1 error, 2 foreign
    participant on the domain (:class:`CollisionError`), 130 SIGINT)."""
    from rclpy.executors import ExternalShutdownException

    argv = list(sys.argv if argv is None else argv)
    user = argv[1 : argv.index("--ros-args")] if "--ros-args" in argv else argv[1:]
    if "-h" in user or "--help" in user:
        sys.stdout.write(_usage(name, doc))
        return 0
    parent = os.environ.get(PARENT_PID_ENV, "")
    try:
        die_with_parent(int(parent) if parent.isdigit() else None)
        body(argv)
    except CollisionError as e:
        sys.stderr.write(f"awd_sim {name}: error: {str(e).removeprefix(name + ': ')}\n")
        return EXIT_COLLISION
    except (GraphError, ParamsError) as e:
        sys.stderr.write(f"awd_sim {name}: error: {str(e).removeprefix(name + ': ')}\n")
        return EXIT_ERROR
    except (KeyboardInterrupt, ExternalShutdownException):
        sys.stderr.write(f"awd_sim {name}: interrupted\n")
        return 130
    except Exception as e:  # a model error (e.g. NonFiniteStateError): name the node, keep the cause
        traceback.print_exc()
        sys.stderr.write(f"awd_sim {name}: error: {type(e).__name__}: {e}\n")
        return EXIT_ERROR
    return 0
