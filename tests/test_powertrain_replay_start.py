"""Open-loop replay starts in the logged gear (issue 7 D)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pandas as pd

from awd_sim.simulation import build_components
from tests.conftest import scenario


def _log(**first_row) -> pd.DataFrame:
    t = np.arange(0.0, 2.0 + 1e-9, 0.01)
    table = pd.DataFrame({"t": t, "throttle": 0.1 + 0 * t, "brake": 0 * t, "steer": 0 * t, "vx": 25.0 + 0 * t})
    for k, v in first_row.items():
        table[k] = v
    return table


def _start_gear(ice, table) -> int:
    sc = dataclasses.replace(scenario("ice_slalom_2wd"), kind="replay", duration=2.0, replay_file="")
    return build_components(ice, sc, table).powertrain.state.gear


def test_replay_starts_in_the_logged_gear(ice):
    # at 25 m/s and throttle 0.1 the schedule holds 6th (upshift 5->6 at 19 + 0.1 * 41 = 23.1 m/s)
    assert _start_gear(ice, _log()) == 6
    assert _start_gear(ice, _log(gear=4.0)) == 4


def test_replay_without_gear_picks_the_gear_whose_turbine_speed_matches_the_logged_engine_speed(ice):
    ratios, nf, r = ice.ice.transmission.gear_ratios, ice.driveline.final_drive_ratio, ice.wheels.radius
    omega_4th = 25.0 / r * nf * ratios[3]  # turbine speed in 4th [rad/s]
    assert _start_gear(ice, _log(engine_speed=omega_4th * 1.03, gear=np.nan)) == 4


def test_replay_without_gear_and_engine_speed_uses_the_schedule_at_the_logged_throttle(ice):
    # full throttle at 25 m/s: upshift 2->3 at 24 m/s, 3->4 at 37 m/s -> 3rd
    assert _start_gear(ice, _log(throttle=1.0)) == 3
