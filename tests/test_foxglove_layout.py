"""The shipped Foxglove layout: Foxglove's export structure, every plotted path resolves to its signal."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

from awd_sim.bag import codec
from awd_sim.bag.msgtypes import new_message
from awd_sim.conventions import conventions
from awd_sim.foxglove_layout import layout

LAYOUT = Path(__file__).resolve().parent.parent / "launch" / "foxglove_layout.json"
WANTED = (
    "vx ax ay yaw_rate engine_speed gear awd_pressure awd_capacity awd_torque "
    "wheel_speed_fl wheel_speed_fr wheel_speed_rl wheel_speed_rr x y"
).split()


def leaves(node) -> list[str]:
    if isinstance(node, str):
        return [node]
    assert set(node) == {"first", "second", "direction", "splitPercentage"}
    assert node["direction"] in ("row", "column") and 0 < node["splitPercentage"] < 100
    return leaves(node["first"]) + leaves(node["second"])


def resolve(msg, path: str) -> float:
    """Value of a Foxglove message path (``a.b.c`` or ``a.b[i]``, after the topic) on a message object."""
    value = msg
    for part in path.split("."):
        m = re.fullmatch(r"(\w+)(?:\[(\d+)\])?", part)
        value = getattr(value, m.group(1))
        if m.group(2) is not None:
            value = value[int(m.group(2))]
    return float(value)


def test_committed_layout_is_the_generated_one():
    assert json.loads(LAYOUT.read_text()) == layout()


def test_layout_has_foxglove_export_structure_with_every_panel_placed_once():
    doc = json.loads(LAYOUT.read_text())
    assert set(doc) == {"configById", "globalVariables", "userNodes", "playbackConfig", "layout"}
    placed = leaves(doc["layout"])
    assert sorted(placed) == sorted(doc["configById"]) and len(set(placed)) == len(placed)
    for pid, cfg in doc["configById"].items():
        assert pid.startswith("Plot!") and cfg["paths"]
        assert all(p["timestampMethod"] == "headerStamp" for p in cfg["paths"])  # simulation time


def test_every_plotted_path_reads_its_signal_from_the_published_message():
    conv = conventions()
    doc = json.loads(LAYOUT.read_text())
    series = [(p["value"], p["label"].split()[0]) for cfg in doc["configById"].values() for p in cfg["paths"]]
    series += [(cfg["xAxisPath"]["value"], "x") for cfg in doc["configById"].values() if "xAxisPath" in cfg]
    assert set(WANTED) <= {s for _, s in series}
    for path, signal in series:
        topic = conv.signals[signal].topic
        assert path.startswith(topic + ".")
        names = [
            s.name for s in conv.on_topic(topic) if s.name != "t" and codec.parse_field(s.name, s.field).kind != "yaw"
        ]
        values = {n: 10.0 + i for i, n in enumerate(names)}  # distinct per signal
        msg = codec.fill(new_message(conv.topics[topic].type), topic, values, 1.0)
        assert math.isclose(resolve(msg, path[len(topic) + 1 :]), values[signal]), (path, signal)
