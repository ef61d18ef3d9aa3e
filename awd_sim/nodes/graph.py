"""The static node graph: which node publishes and which node reads each convention topic.

Publishers come from ``msg_conventions/signals.yaml`` (``topics.<name>.publisher``); the topics each node
reads follow from the signals its block declares (``awd_sim.models.interconnect``: :data:`INPUTS`, in the
order the node waits for them, derived from the schedule). Every node waits, before its first message, until
each of its publishers has matched at least :func:`expected_subscribers` readers, so no message of step 0 is
lost to DDS discovery.
"""

from __future__ import annotations

from awd_sim.conventions import conventions
from awd_sim.models.interconnect import NODE_BLOCKS, wait_topics

__all__ = ["NODES", "SIM_NODES", "INPUTS", "outputs_of", "publish_order", "expected_subscribers", "publisher_of"]

SIM_NODES: tuple[str, ...] = NODE_BLOCKS
NODES: tuple[str, ...] = (*SIM_NODES, "recorder")

#: topics each lockstep node waits for at every step k (stamp == t_k), in the order it waits for them: the
#: causally last first (the chassis' torque comes after the driver command it depends on; the powertrain's
#: command after the wheel speeds the chassis publishes first), so the earlier ones are there when it wakes
INPUTS: dict[str, tuple[str, ...]] = wait_topics(SIM_NODES)


def outputs_of(node: str) -> tuple[str, ...]:
    """Convention topics published by ``node`` (signals.yaml order)."""
    return tuple(t for t, tp in conventions().topics.items() if tp.publisher == node)


def publish_order(node: str) -> tuple[str, ...]:
    """``node``'s topics in the order it publishes them at t_k: first those another node reads at t_k (they
    start its readers' step), then the rest; each group in signals.yaml order."""
    read = {t for ins in INPUTS.values() for t in ins}
    out = outputs_of(node)
    return (*[t for t in out if t in read], *[t for t in out if t not in read])


def publisher_of(topic: str) -> str:
    """Name of the node that publishes ``topic`` in the standard graph."""
    return conventions().topics[topic].publisher


def expected_subscribers(topic: str, recorder: bool = True, live_view: bool = False) -> tuple[str, ...]:
    """Nodes of the standard graph that read ``topic`` (the recorder, and the live view when it runs, read every
    topic)."""
    readers = tuple(n for n, ins in INPUTS.items() if topic in ins)
    return (*readers, *(("recorder",) if recorder else ()), *(("live_view",) if live_view else ()))
