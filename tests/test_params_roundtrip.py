"""A calibration's --apply writes the user's own vehicle file with new numbers: comments, key order and the keys
the file leaves to defaults stay as they were, and a plug-in path still points at the plug-in from the new folder."""

from __future__ import annotations

import dataclasses
import os

from awd_sim.params import load_vehicle
from awd_sim.params_roundtrip import save_vehicle_like_source
from tests.conftest import PARAMS, ROOT


def test_a_changed_value_keeps_its_comment_and_the_rest_of_the_file_is_unchanged(tmp_path):
    src = PARAMS / "rav4_2017.yaml"
    veh = load_vehicle(src)
    new = dataclasses.replace(veh, tire=dataclasses.replace(veh.tire, cornering_stiffness_front=147700.5))
    out = save_vehicle_like_source(new, tmp_path / "cal" / "rav4.yaml")
    before, after = src.read_text().splitlines(), out.read_text().splitlines()
    changed = [(a, b) for a, b in zip(before, after, strict=False) if a != b]
    assert changed[0][1].strip().startswith("cornering_stiffness_front: 147700.5  # N/rad per axle, ASSUMPTION")
    assert after[:8] == before[:8]  # the header comment block
    assert "pitch_time_constant" not in out.read_text()  # a loader default the file leaves out stays out
    back = load_vehicle(out)
    assert dataclasses.replace(back, source="") == dataclasses.replace(new, source="")


def test_a_plugin_path_is_rewritten_relative_to_the_new_file(tmp_path, catalogue_restored):
    plugin = ROOT / "examples" / "effects" / "side_wind.py"
    a = tmp_path / "a"
    a.mkdir()
    entry = f"      side_wind: {{plugin: {os.path.relpath(plugin, a)}, enabled: true, force: 300.0, lever_arm: 0.8}}\n"
    text = (PARAMS / "ice_suv.yaml").read_text().replace("    effects:\n", "    effects:\n" + entry, 1)
    (a / "veh.yaml").write_text(text)
    veh = load_vehicle(a / "veh.yaml")
    new = dataclasses.replace(veh, body=dataclasses.replace(veh.body, mass=veh.body.mass + 10.0))
    out = save_vehicle_like_source(new, tmp_path / "b" / "deeper" / "veh.yaml")
    written = out.read_text()
    assert f"plugin: {os.path.relpath(plugin, out.parent)}," in written and str(tmp_path) not in written
    back = load_vehicle(out)
    assert back.effects["side_wind"].plugin == str(plugin.resolve()) and back.body.mass == veh.body.mass + 10.0
