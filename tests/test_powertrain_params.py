"""Powertrain vehicle parameters: defaults keep the schedule, bad downshift lists name file and key."""

from __future__ import annotations

import pytest
import yaml

from awd_sim.params import ParamsError, load_vehicle
from tests.conftest import PARAMS


def _write(tmp_path, **transmission):
    raw = yaml.safe_load((PARAMS / "ice_suv.yaml").read_text())
    raw["/**"]["ros__parameters"]["vehicle"]["ice"]["transmission"].update(transmission)
    path = tmp_path / "v.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path


def test_downshift_speed_at_or_above_the_upshift_speed_is_rejected_naming_file_and_key(tmp_path):
    path = _write(tmp_path, downshift_speed_low_throttle=[1.0, 7.5, 6.0, 10.0, 14.0])
    with pytest.raises(
        ParamsError, match=r"v\.yaml: key 'vehicle\.ice\.transmission\.downshift_speed_low_throttle\[1\]'"
    ):
        load_vehicle(path)


def test_downshift_list_of_the_wrong_length_is_rejected(tmp_path):
    with pytest.raises(ParamsError, match=r"downshift_speed_full_throttle': expected 5 values"):
        load_vehicle(_write(tmp_path, downshift_speed_full_throttle=[1.0, 2.0]))


def test_listed_downshift_speeds_move_the_downshift(tmp_path, ice):
    from awd_sim.models.powertrain_ice import IcePowertrainModel

    default = IcePowertrainModel(ice, 0.01, 0.0025)
    tr = ice.ice.transmission
    assert default._downshift_speed(2, 0.0) == tr.upshift_speed_low_throttle[1] - tr.downshift_hysteresis
    listed = load_vehicle(_write(tmp_path, downshift_speed_low_throttle=[1.0, 5.0, 6.0, 10.0, 14.0]))
    assert IcePowertrainModel(listed, 0.01, 0.0025)._downshift_speed(2, 0.0) == 5.0
