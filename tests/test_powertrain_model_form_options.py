"""Model-form options the independent truth showed (issue 17, 7): the torque cut on upshifts only, and a gear
signal that reports the target gear from the start of a shift."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from awd_sim.models.powertrain_ice import IcePowertrainModel, _reduction
from awd_sim.params import with_effect
from awd_sim.simulation import simulate
from tests.conftest import scenario


def _factor(ice, downshift_dip: float, gear: int, target: int, frac: float = 0.5) -> float:
    veh = with_effect(ice, "shift_dynamics", True, downshift_dip=downshift_dip)
    pt = IcePowertrainModel(veh, 0.01, 0.0025)
    s = pt._s[0]
    duration = pt._p[0]["shift_duration"]
    s["gear"], s["target_gear"], s["shifting"], s["shift_duration"] = gear, target, True, duration
    return float(_reduction(pt._p[0], s, frac * duration))


def test_the_torque_cut_acts_on_upshifts_only_when_downshift_dip_is_zero(ice):
    dip = ice.value("shift_dynamics", "torque_dip")
    assert math.isclose(_factor(ice, 0.0, 2, 3), 1.0 - dip, rel_tol=1e-12)  # mid-upshift: sin(pi/2) = 1
    assert _factor(ice, 0.0, 3, 2) == 1.0  # a downshift: no cut
    assert math.isclose(_factor(ice, 1.0, 3, 2), 1.0 - dip, rel_tol=1e-12)  # the file's default: both


def test_a_vehicle_file_without_the_option_keeps_the_cut_on_every_shift(ice):
    assert ice.value("shift_dynamics", "downshift_dip") == 1.0


def test_a_target_gear_signal_changes_one_shift_time_before_the_engaged_one(ice):
    sc = dataclasses.replace(scenario("ice_acceleration_2wd"), duration=6.0)

    def first_second_gear(signal: str) -> float:
        tr = dataclasses.replace(ice.ice.transmission, gear_signal=signal)
        veh = dataclasses.replace(ice, ice=dataclasses.replace(ice.ice, transmission=tr))
        tab = simulate(veh, sc).table
        return float(tab["t"].to_numpy()[np.argmax(tab["gear"].to_numpy() >= 2)])

    shift_time = ice.value("shift_dynamics", "shift_time")
    lead = first_second_gear("engaged") - first_second_gear("target")
    assert abs(lead - shift_time) <= 0.011, lead  # the inertia phase in whole 10 ms steps
