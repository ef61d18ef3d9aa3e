"""The params loader refuses an effect left out of a vehicle file; every shipped vehicle file still loads."""

from __future__ import annotations

import pytest
import yaml

from awd_sim.effects import CATALOGUE
from awd_sim.params import ParamsError, load_scenario, load_vehicle, save_vehicle
from tests.conftest import PARAMS


def _without(tmp_path, source: str, *effects: str):
    raw = yaml.safe_load((PARAMS / source).read_text())
    for e in effects:
        raw["/**"]["ros__parameters"]["effects"].pop(e)
    p = tmp_path / "partial.yaml"
    p.write_text(yaml.safe_dump(raw))
    return p


def test_a_deleted_effect_section_is_an_error_naming_the_file_the_effect_and_the_expected_entry(tmp_path):
    p = _without(tmp_path, "ice_suv.yaml", "aero_drag")
    with pytest.raises(ParamsError) as err:
        load_vehicle(p)
    msg = str(err.value)
    assert str(p) in msg and "aero_drag" in msg
    assert "enabled: true" in msg and "enabled: false" in msg and "parameters" in msg


def test_every_missing_effect_is_named_at_once(tmp_path):
    p = _without(tmp_path, "ice_suv.yaml", "road_grade", "shift_dynamics")
    with pytest.raises(ParamsError, match=r"road_grade.*shift_dynamics"):
        load_vehicle(p)


def test_an_ev_file_must_list_its_effects_but_not_the_ice_only_ones(tmp_path):
    ev_effects = [n for n, e in CATALOGUE.items() if "ev" in e.applies_to]
    ice_only = [n for n, e in CATALOGUE.items() if "ev" not in e.applies_to]
    assert ice_only, "the catalogue has ICE-only effects (converter, shifts, ...)"
    veh = load_vehicle(PARAMS / "vf8.yaml")  # lists no ICE-only effect
    assert all(not veh.on(n) for n in ice_only)
    with pytest.raises(ParamsError, match="aero_drag"):
        load_vehicle(_without(tmp_path, "vf8.yaml", "aero_drag"))
    assert "aero_drag" in ev_effects


@pytest.mark.parametrize("name", ["ice_suv.yaml", "vf8.yaml"])
def test_shipped_vehicle_files_load_and_round_trip_through_save_vehicle(name, tmp_path):
    veh = load_vehicle(PARAMS / name)
    back = load_vehicle(save_vehicle(veh, tmp_path / name))
    assert back.effects == veh.effects


def test_every_shipped_scenario_loads():
    files = sorted((PARAMS / "scenarios").glob("*.yaml"))
    assert len(files) >= 7
    for f in files:
        assert load_scenario(f).duration > 0
