"""The static node graph: which node publishes and which node reads each convention topic.

Publishers come from ``msg_conventions/signals.yaml`` (``topics.<name>.publisher``); the inputs of
each node are listed here once (they follow from the exchange order of ``awd_sim.simulation``).
Every node waits, before its first message, until each of its publishers has matched at least
:func:`expected_subscribers` readers, so no message of step 0 is lost to DDS discovery.
"""

from __future__ import annotations

from awd_sim.conventions import conventions

__all__ = ["NODES", "SIM_NODES", "INPUTS", "outputs_of", "expected_subscribers", "publisher_of"]

SIM_NODES: tuple[str, ...] = ("chassis", "awd_module", "driver", "awd_controller", "powertrain")
NODES: tuple[str, ...] = (*SIM_NODES, "recorder")

#: topics each lockstep node waits for at every step k (stamp == t_k), in the order it waits for them: the
#: causally last first (the chassis' torque comes after the driver command it depends on; the powertrain's
#: command after the wheel speeds the chassis publishes first), so the earlier ones are there when it wakes
INPUTS: dict[str, tuple[str, ...]] = {
    "driver": ("/vehicle/twist",),
    "awd_controller": ("/vehicle/wheels",),
    "powertrain": ("/driver/command", "/vehicle/wheels"),
    "awd_module": ("/awd/pressure_cmd",),
    "chassis": ("/powertrain/axle_torque", "/driver/command", "/awd/capacity"),
}


def outputs_of(node: str) -> tuple[str, ...]:
    """Convention topics published by ``node`` (signals.yaml order)."""
    return tuple(t for t, tp in conventions().topics.items() if tp.publisher == node)


def publisher_of(topic: str) -> str:
    """Name of the node that publishes ``topic`` in the standard graph."""
    return conventions().topics[topic].publisher


def expected_subscribers(topic: str, recorder: bool = True, live_view: bool = False) -> tuple[str, ...]:
    """Nodes of the standard graph that read ``topic`` (the recorder, and the live view when it runs, read every
    topic)."""
    readers = tuple(n for n, ins in INPUTS.items() if topic in ins)
    return (*readers, *(("recorder",) if recorder else ()), *(("live_view",) if live_view else ()))
