"""Canonical signal conventions, loaded from ``msg_conventions/signals.yaml``.

This module is the only reader of the conventions file. Everything that needs a signal
name, unit, plausible range, topic or message field asks it here, so the file stays the
single source of truth. It imports no ROS module.
"""

from __future__ import annotations

import functools
import os
import sys
from dataclasses import dataclass
from pathlib import Path

from awd_sim.yamlfile import load_yaml

__all__ = [
    "Signal",
    "Topic",
    "Conventions",
    "conventions",
    "data_dir",
    "TABLE_COLUMNS",
    "INPUT_SIGNALS",
    "OUTPUT_SIGNALS",
]


def data_dir(name: str) -> Path:
    """Directory of packaged data ``name`` (``msg_conventions`` or ``params``).

    Looks in the source tree first (editable installs, tests), then in the ament share
    directory of an installed package (``<prefix>/share/awd_sim/<name>``).
    """
    here = Path(__file__).resolve().parent.parent / name
    if here.is_dir():
        return here
    for prefix in [sys.prefix, *os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)]:
        candidate = Path(prefix) / "share" / "awd_sim" / name
        if prefix and candidate.is_dir():
            return candidate
    raise FileNotFoundError(f"awd_sim data directory {name!r} not found next to the package or in share/awd_sim")


@dataclass(frozen=True)
class Signal:
    """One canonical signal: name, kind, SI unit, plausible range and its topic field."""

    name: str
    kind: str  # time | input | output | exchange
    unit: str
    description: str
    topic: str
    field: str
    range: tuple[float, float] | None = None
    table: bool = False  # an exchange signal the canonical table carries too (a recorded model output)


@dataclass(frozen=True)
class Topic:
    """One topic of the node graph: name, ROS message type, QoS profile name, publisher."""

    name: str
    type: str
    qos: str
    publisher: str
    frame: str | None = None


@dataclass(frozen=True)
class Conventions:
    """The parsed conventions file."""

    signals: dict[str, Signal]
    topics: dict[str, Topic]
    qos: dict[str, dict]
    frames: dict[str, str]

    def table_columns(self) -> tuple[str, ...]:
        """Columns of the canonical time-series table, in file order (``t`` first): time, inputs, outputs and the
        exchange signals marked ``table: true``."""
        return tuple(n for n, s in self.signals.items() if s.kind in ("time", "input", "output") or s.table)

    def of_kind(self, kind: str) -> tuple[str, ...]:
        return tuple(n for n, s in self.signals.items() if s.kind == kind)

    def on_topic(self, topic: str) -> tuple[Signal, ...]:
        """Signals carried by ``topic``."""
        return tuple(s for s in self.signals.values() if s.topic == topic)


@functools.cache
def conventions(path: str | None = None) -> Conventions:
    """Load and validate the conventions file (cached)."""
    file = Path(path) if path else data_dir("msg_conventions") / "signals.yaml"
    raw = load_yaml(file, "the signal conventions (msg_conventions/signals.yaml layout)")
    topics = {n: Topic(name=n, **t) for n, t in raw["topics"].items()}
    signals = {}
    for name, s in raw["signals"].items():
        rng = s.pop("range", None)
        sig = Signal(name=name, range=tuple(rng) if rng else None, **s)
        if sig.topic not in topics:
            raise ValueError(f"{file}: signal {name!r} names unknown topic {sig.topic!r}")
        signals[name] = sig
    return Conventions(signals=signals, topics=topics, qos=raw["qos"], frames=raw["frames"])


TABLE_COLUMNS: tuple[str, ...] = conventions().table_columns()
INPUT_SIGNALS: tuple[str, ...] = conventions().of_kind("input")
OUTPUT_SIGNALS: tuple[str, ...] = conventions().of_kind("output")
