"""The user's path: a rolling log whose logged gear differs from the shift schedule's is replayed in the logged
gear, with the logged coupling pressure, by ``awd-sim compare`` and the other workbench commands (issue 17, 1).

The log is written by hand from kinematics, not by the model: 14 m/s cruise in 4th with the converter locked,
engine speed = v / r * i_final * i_4. At throttle 0.2 the schedule holds 3rd at 14 m/s (3->4 upshift at
11 + 0.2 (34 - 11) = 15.6 m/s), whose engine speed is 32 % higher (i_3 / i_4 = 1.84 / 1.39).
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd

from awd_sim.cli import main
from awd_sim.models.powertrain_ice import IcePowertrainModel
from awd_sim.params import load_vehicle
from tests.conftest import PARAMS

V, THROTTLE, P0 = 14.0, 0.2, 5.6e5  # [m/s], [1], [Pa] (a 5.6 bar preload held from before the log)


def _cruise_log(path, gear: int = 4) -> tuple[pd.DataFrame, float]:
    ice = load_vehicle(PARAMS / "ice_suv.yaml")
    r, nf = ice.wheels.radius, ice.driveline.final_drive_ratio
    omega_e = V / r * nf * ice.ice.transmission.gear_ratios[gear - 1]
    t = np.arange(0.0, 4.0 + 1e-9, 0.01)
    one = np.ones_like(t)
    log = pd.DataFrame(
        {"t": t + 100.0, "throttle": THROTTLE * one, "brake": 0 * one, "steer": 0 * one, "awd_pressure_cmd": P0 * one,
         "vx": V * one, "ax": 0 * one, "ay": 0 * one, "yaw_rate": 0 * one, "gear": gear * one,
         "engine_speed": omega_e * one, "awd_pressure": P0 * one,
         **{f"wheel_speed_{w}": V / r * one for w in ("fl", "fr", "rl", "rr")}}
    )  # fmt: skip
    log.to_csv(path, index=False)
    return log, omega_e


def test_the_schedule_alone_would_start_this_log_in_third(ice):
    pt = IcePowertrainModel(ice, 0.01, 0.0025)
    pt.start_rolling(V, THROTTLE)
    assert pt.state.gear == 3


def test_compare_replays_a_rolling_log_in_its_logged_gear_and_coupling_pressure(tmp_path, capsys):
    log, omega_e = _cruise_log(tmp_path / "cruise_4th.csv")
    out = tmp_path / "cmp.json"
    args = ["compare", str(tmp_path / "cruise_4th.csv"), "--vehicle", str(PARAMS / "ice_suv.yaml"), "--quiet"]
    main([*args, "--time-offset", "none", "--json", str(out)])
    text = capsys.readouterr().out
    signals = json.loads(out.read_text())["signals"]
    # in 3rd the engine would run 0.32 * omega_e = 56 rad/s fast from the first sample on
    assert signals["engine_speed"]["rmse"] < 0.1 * omega_e, signals["engine_speed"]
    assert signals["awd_pressure"]["rmse"] < 0.02 * P0, signals["awd_pressure"]
    assert "gear 4 (logged)" in text and "coupling pressure 560000 Pa (logged)" in text, text[-2000:]


def test_the_start_state_is_read_from_the_first_finite_samples_of_slower_rasters():
    from awd_sim.workbench.replay.openloop import replay_scenario

    t = np.arange(0.0, 1.0, 0.01)
    gear = np.where(np.arange(t.size) % 10 == 3, 4.0, np.nan)  # a 10 Hz gear channel on the 100 Hz grid
    log = pd.DataFrame({"t": t, "throttle": 0.2, "brake": 0.0, "steer": 0.0, "vx": V, "gear": gear,
                        "engine_speed": 173.0, "awd_pressure": np.r_[np.nan, np.full(t.size - 1, P0)]})  # fmt: skip
    sc = replay_scenario(log)
    assert (sc.initial_gear, sc.initial_engine_speed, sc.initial_awd_pressure) == (4, 173.0, P0)
