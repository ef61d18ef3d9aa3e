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


# Foxglove's layout types, as the open-source Foxglove Studio (github.com/foxglove/studio, packages/studio-base)
# declares them: LayoutData (context/CurrentLayoutContext/actions.ts), PlotConfig / PlotPath / PlotXAxisVal
# (panels/Plot/config.ts), TimestampMethod (util/time.ts), PANEL_TITLE_CONFIG_KEY (util/layout.ts), PlaybackConfig
# (providers/CurrentLayoutProvider/reducers.ts). {key: (JSON types, required)}; an enumeration as a tuple of values.
NUMBER = (int, float)
LAYOUT_DATA = {"configById": (dict, True), "globalVariables": (dict, True), "userNodes": (dict, True),
               "layout": ((str, dict), False), "playbackConfig": (dict, False), "version": (int, False)}  # fmt: skip
PLOT_PATH = {"value": (str, True), "enabled": (bool, True), "timestampMethod": (("receiveTime", "headerStamp"), True),
             "color": (str, False), "label": (str, False), "showLine": (bool, False),
             "lineSize": (NUMBER, False)}  # fmt: skip
PLOT_CONFIG = {
    "paths": (list, True), "showLegend": (bool, True), "legendDisplay": (("floating", "top", "left", "none"), True),
    "showPlotValuesInLegend": (bool, True), "showXAxisLabels": (bool, True), "showYAxisLabels": (bool, True),
    "isSynced": (bool, True), "xAxisVal": (("timestamp", "index", "custom", "currentCustom"), True),
    "sidebarDimension": (NUMBER, True), "xAxisPath": (dict, False), "minXValue": (NUMBER, False),
    "maxXValue": (NUMBER, False), "minYValue": ((str, *NUMBER), False), "maxYValue": ((str, *NUMBER), False),
    "followingViewWidth": (NUMBER, False), "foxglovePanelTitle": (str, False),
}  # fmt: skip


def conforms(obj: dict, spec: dict, where: str) -> None:
    """``obj`` has every required key of ``spec``, no other key, and each value of its declared type or values."""
    assert isinstance(obj, dict), where
    assert set(obj) <= set(spec), f"{where}: keys Foxglove does not know: {sorted(set(obj) - set(spec))}"
    for key, (kind, required) in spec.items():
        if key not in obj:
            assert not required, f"{where}: {key} missing"
            continue
        value = obj[key]
        if isinstance(kind, tuple) and all(isinstance(k, str) for k in kind):
            assert value in kind, f"{where}.{key} = {value!r}, not one of {kind}"
        else:
            kinds = kind if isinstance(kind, tuple) else (kind,)
            ok = isinstance(value, kinds) and (bool in kinds or not isinstance(value, bool))  # True is no number
            assert ok, f"{where}.{key} = {value!r}, not {kind}"


def test_layout_has_the_fields_foxglove_declares_for_a_layout_and_its_plot_panels():
    doc = json.loads(LAYOUT.read_text())
    conforms(doc, LAYOUT_DATA, "layout")
    assert doc["playbackConfig"] == {"speed": 1.0}  # Foxglove's default PlaybackConfig
    for pid, cfg in doc["configById"].items():
        assert pid.split("!")[0] == "Plot"  # panel id = <panel type>!<id>
        conforms(cfg, PLOT_CONFIG, pid)
        for i, path in enumerate(cfg["paths"]):
            conforms(path, PLOT_PATH, f"{pid}.paths[{i}]")
        if cfg["xAxisVal"] == "custom":  # x from a message path: BasePlotPath {value, enabled}
            conforms(cfg["xAxisPath"], {"value": (str, True), "enabled": (bool, True)}, f"{pid}.xAxisPath")
