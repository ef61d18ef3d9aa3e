"""The Foxglove layout shipped as ``launch/foxglove_layout.json`` (for ``awd-sim run|replay --foxglove``).

Written in the structure the Foxglove app exports and imports (``Layouts > Import from file``): ``configById``
(one entry per panel, ids ``Plot!<name>``), ``globalVariables``, ``userNodes``, ``playbackConfig`` and the
``layout`` tree of ``{first, second, direction, splitPercentage}`` nodes whose leaves are panel ids. Every plot
series is a Foxglove message path built from msg_conventions/signals.yaml (``topic.field``; a JointState entry
is ``topic.array[i]`` at the index the publisher gives its joint, :func:`awd_sim.bag.codec.joint_names`), on
the messages' ``header.stamp`` (simulation time).

Regenerate after a change of signals.yaml: ``python -m awd_sim.foxglove_layout launch/foxglove_layout.json``
(``tests/test_foxglove_layout.py`` fails while the committed file differs).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

from awd_sim.bag import codec
from awd_sim.conventions import conventions

__all__ = ["PANELS", "layout", "message_path"]

#: panel name -> (title, signals plotted); ``path_xy`` plots y over x
PANELS: dict[str, tuple[str, tuple[str, ...]]] = {
    "vx": ("vx [m/s]", ("vx",)),
    "accel": ("ax, ay [m/s^2]", ("ax", "ay")),
    "yaw_rate": ("yaw rate [rad/s]", ("yaw_rate",)),
    "engine": ("engine speed [rad/s]", ("engine_speed",)),
    "gear": ("gear [1]", ("gear",)),
    "awd_pressure": ("AWD pressure: command and actual [Pa]", ("awd_pressure_cmd", "awd_pressure")),
    "awd_torque": ("AWD capacity and torque [N m]", ("awd_capacity", "awd_torque")),
    "wheels": ("wheel speeds [rad/s]", ("wheel_speed_fl", "wheel_speed_fr", "wheel_speed_rl", "wheel_speed_rr")),
    "path_xy": ("path: y over x [m]", ("y",)),
}
_ROWS = (("vx", "accel", "yaw_rate"), ("engine", "gear", "wheels"), ("awd_pressure", "awd_torque", "path_xy"))


def message_path(signal: str) -> str:
    """Foxglove message path of a canonical signal, e.g. ``/vehicle/twist.twist.linear.x``,
    ``/vehicle/wheels.velocity[2]``; ValueError for a signal that has none (yaw: a quaternion)."""
    sig = conventions().signals[signal]
    spec = codec.parse_field(signal, sig.field)
    if spec.kind == "path":
        return f"{sig.topic}.{'.'.join(spec.path)}"
    if spec.kind == "joint":
        return f"{sig.topic}.{spec.path[0]}[{codec.joint_names(sig.topic).index(spec.joint)}]"
    raise ValueError(f"signal {signal!r} (field {sig.field!r}) has no Foxglove message path")


def _series(signal: str) -> dict[str, Any]:
    unit = conventions().signals[signal].unit
    return {
        "value": message_path(signal),
        "enabled": True,
        "timestampMethod": "headerStamp",
        "label": f"{signal} [{unit}]",
    }


def _plot(name: str) -> dict[str, Any]:
    title, signals = PANELS[name]
    cfg: dict[str, Any] = {
        "paths": [_series(s) for s in signals],
        "showXAxisLabels": True,
        "showYAxisLabels": True,
        "showLegend": True,
        "legendDisplay": "floating",
        "showPlotValuesInLegend": True,
        "isSynced": True,
        "xAxisVal": "timestamp",
        "sidebarDimension": 240,
        "foxglovePanelTitle": title,
    }
    if name == "path_xy":
        cfg.update(xAxisVal="custom", xAxisPath={"value": message_path("x"), "enabled": True}, isSynced=False)
    return cfg


def _split(ids: list[Any], direction: str) -> Any:
    """A balanced tree of ``ids`` in ``direction``, equal shares (splitPercentage of the first part)."""
    if len(ids) == 1:
        return ids[0]
    first, rest = ids[0], ids[1:]
    return {
        "first": first,
        "second": _split(rest, direction),
        "direction": direction,
        "splitPercentage": round(100.0 / len(ids), 3),
    }


def layout() -> dict[str, Any]:
    """The layout document (a JSON object in Foxglove's export structure)."""
    config = {f"Plot!{name}": _plot(name) for name in PANELS}
    rows = [_split([f"Plot!{n}" for n in row], "row") for row in _ROWS]
    return {
        "configById": config,
        "globalVariables": {},
        "userNodes": {},
        "playbackConfig": {"speed": 1.0},
        "layout": _split(rows, "column"),
    }


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    text = json.dumps(layout(), indent=2) + "\n"
    if args:
        Path(args[0]).write_text(text)
    else:
        sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
