"""A rolling start's initial speed is a nuisance (awd_sim.workbench.replay.openloop.fit_initial_speed): the logged vx
sample carries that sensor's scale error, and a replay started from it is off all log long. The other speed signals
(four wheel speeds, the engine speed), each with its own sensor, vote on the speed the car really had."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from awd_sim.params import load_vehicle
from awd_sim.workbench.generator import SensorModel, generate
from awd_sim.workbench.replay.openloop import fit_initial_speed, replay_scenario, simulate_open_loop
from awd_sim.workbench.testset import tip_in
from tests.conftest import ROOT

VX_SCALE_ERROR = 0.03  # the vx sensor reads 3 % high; every other sensor is exact


@functools.cache
def _tip_in_log():
    veh = load_vehicle(ROOT / "params" / "ice_suv.yaml")
    sc, inputs = tip_in(duration=6.0, v0=8.0)
    sensors = SensorModel(seed=3, noise_scale=0.5, bias_ratio=0.0, time_offset=0.0, dropouts_per_s=0.0)
    g = generate(veh, sc, sensors, inputs=inputs)
    meas = g.measured.copy()
    meas["vx"] = meas["vx"] * (1.0 + VX_SCALE_ERROR)
    return veh, meas, float(g.truth["vx"].iloc[0])


def test_a_vx_sensor_3_percent_high_does_not_start_the_replay_3_percent_fast():
    veh, meas, v_true = _tip_in_log()
    sc = replay_scenario(meas)
    assert sc.initial_speed == pytest.approx(v_true * (1.0 + VX_SCALE_ERROR), rel=0.005)  # what the log says
    fitted, table = fit_initial_speed(meas, veh, sc)
    assert table is not None
    # six sensors vote (vx, four wheel speeds, engine speed); the one wrong by 3 % moves their mean by a sixth of it
    assert abs(fitted.initial_speed / v_true - 1.0) < 0.3 * VX_SCALE_ERROR, (fitted.initial_speed, v_true)


def test_the_fitted_start_removes_the_speed_error_that_the_logged_start_carries_through_the_log():
    veh, meas, _ = _tip_in_log()
    logged = simulate_open_loop(meas, veh, initial_speed="logged")
    fitted = simulate_open_loop(meas, veh, initial_speed="fit")
    t = meas["t"].to_numpy()
    late = (t > 1.0) & np.isfinite(meas["wheel_speed_rl"].to_numpy())
    ref = meas["wheel_speed_rl"].to_numpy()[late]  # an exact sensor
    err_logged = np.sqrt(np.mean((np.interp(t[late], logged["t"], logged["wheel_speed_rl"]) - ref) ** 2))
    err_fitted = np.sqrt(np.mean((np.interp(t[late], fitted["t"], fitted["wheel_speed_rl"]) - ref) ** 2))
    assert err_fitted < 0.3 * err_logged, (err_fitted, err_logged)
    assert any("fitted to the speed signals" in n for n in fitted.attrs["replay_notes"])
    assert not any("fitted" in n for n in logged.attrs["replay_notes"])


def test_a_start_from_standstill_is_not_changed():
    veh = load_vehicle(ROOT / "params" / "ice_suv.yaml")
    sc, inputs = tip_in(duration=3.0, v0=0.0)
    meas = generate(veh, sc, SensorModel(seed=4), inputs=inputs).measured
    rsc = replay_scenario(meas)
    fitted, table = fit_initial_speed(meas, veh, rsc)
    assert fitted is rsc and table is None


def test_an_unknown_initial_speed_mode_is_refused():
    veh, meas, _ = _tip_in_log()
    with pytest.raises(ValueError, match="initial_speed"):
        simulate_open_loop(meas, veh, initial_speed="guess")


def test_compare_keeps_the_logged_start_unless_asked_to_fit_it(tmp_path, capsys):
    from awd_sim.cli import main

    veh, meas, v_true = _tip_in_log()
    csv = tmp_path / "tip_in.csv"
    meas.to_csv(csv, index=False)
    main(["compare", str(csv), "--vehicle", str(ROOT / "params" / "ice_suv.yaml"), "--quiet"])
    assert "fitted to the speed signals" not in capsys.readouterr().out
    main(["compare", str(csv), "--vehicle", str(ROOT / "params" / "ice_suv.yaml"), "--quiet", "--fit-initial-speed"])
    out = capsys.readouterr().out
    assert "fitted to the speed signals" in out, out[-1500:]
