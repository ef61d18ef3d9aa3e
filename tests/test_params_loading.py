"""The params loader refuses what it cannot read as intended: an effect left out of a vehicle file, a file that is
not UTF-8 text, a directory; and every shipped vehicle file still loads."""

from __future__ import annotations

import pytest
import yaml

from awd_sim.effects import CATALOGUE
from awd_sim.params import ParamsError, load_scenario, load_vehicle, save_vehicle
from awd_sim.table import TableError, load_csv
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


def test_non_utf8_params_file_is_an_error_naming_the_file_and_utf8(tmp_path):
    p = tmp_path / "latin1.yaml"
    p.write_bytes("# Fahrzeug f\u00fcr Pr\u00fcfstand\n".encode("latin-1") + (PARAMS / "ice_suv.yaml").read_bytes())
    with pytest.raises(ParamsError) as err:
        load_vehicle(p)
    assert str(p) in str(err.value) and "UTF-8" in str(err.value) and "params file" in str(err.value)


def test_binary_params_file_and_a_directory_are_errors_naming_the_path(tmp_path):
    b = tmp_path / "blob.yaml"
    b.write_bytes(bytes(range(256)))
    with pytest.raises(ParamsError, match=r"blob\.yaml: binary file"):
        load_vehicle(b)
    d = tmp_path / "adir.yaml"
    d.mkdir()
    with pytest.raises(ParamsError, match=r"adir\.yaml: is a directory; expected a ROS 2 params file"):
        load_scenario(d)


def test_utf8_params_file_with_a_byte_order_mark_still_loads(tmp_path):
    p = tmp_path / "bom.yaml"
    p.write_bytes(b"\xef\xbb\xbf" + (PARAMS / "ice_suv.yaml").read_bytes())
    assert load_vehicle(p).name == load_vehicle(PARAMS / "ice_suv.yaml").name


def test_csv_loader_rejects_non_utf8_binary_and_non_numeric_naming_file_and_column(tmp_path):
    p = tmp_path / "latin1.csv"
    p.write_bytes("t,vx\n0.0,1.0\n0.1,\u00e9\n".encode("latin-1"))
    with pytest.raises(TableError, match=r"latin1\.csv: not UTF-8"):
        load_csv(p)
    b = tmp_path / "bin.csv"
    b.write_bytes(b"t,vx\n\x00\x01\x02\n")
    with pytest.raises(TableError, match=r"bin\.csv: binary file"):
        load_csv(b)
    n = tmp_path / "text.csv"
    n.write_text("t,vx\n0.0,fast\n")
    with pytest.raises(TableError, match=r"text\.csv: column 'vx' has a non-numeric value"):
        load_csv(n)
