"""The real comma2k19 RAV4 log (../shared/realdata, not part of the repo; CI has it, so a missing file fails):
speed-following replay tracks the measured speed, and the lateral calibration improves a_y and yaw rate with
physically plausible, finite-interval parameters and an understeer gradient that agrees two ways."""

from __future__ import annotations

import json
import re

import numpy as np
import pandas as pd
import pytest

from awd_sim.cli import main
from awd_sim.params import load_vehicle
from awd_sim.workbench.cli import load_any_measurement
from awd_sim.workbench.lateral import calibrate_lateral, log_steer_ratio, write_calibrated_vehicle
from tests.conftest import PARAMS, ROOT

REALDATA = ROOT.parent / "shared" / "realdata" / "comma2k19"  # = Path(__file__).resolve().parents[2] / "shared/..."
LOG = REALDATA / "rav4_2017_seg40_canonical.csv"
VEHICLE = PARAMS / "rav4_2017.yaml"


def test_the_real_log_is_present():
    assert LOG.is_file(), f"{LOG}: the real RAV4 log must be present (CI provides ../shared/realdata)"


def test_log_steer_is_the_road_wheel_angle_at_the_ratio_its_meta_states():
    meta = json.loads(LOG.with_suffix(".meta.json").read_text())
    assert "road-wheel angle" in meta["columns"]["steer"]
    stated = float(re.search(r"steering-wheel angle / ([0-9.]+)", meta["columns"]["steer"]).group(1))
    log = pd.read_csv(LOG)
    extra = pd.read_csv(REALDATA / "rav4_2017_seg40_canonical_extra.csv")
    big = log["steer"].abs() > 1e-4
    ratio = float(np.median(extra["steering_wheel_angle_rad"][big] / log["steer"][big]))
    assert ratio == pytest.approx(stated, rel=1e-3) and stated == pytest.approx(16.88)
    assert log_steer_ratio(LOG) == pytest.approx(stated)


def test_compare_follows_the_measured_speed_and_says_so(tmp_path, capsys):
    out = tmp_path / "cmp.json"
    main(["compare", str(LOG), "--vehicle", str(VEHICLE), "--json", str(out)])
    text = capsys.readouterr().out
    assert "longitudinal: following measured vx" in text and "throttle/brake not compared" in text
    assert "gear: not in the log" in text  # a missing channel is a note, not an error
    vx = json.loads(out.read_text())["signals"]["vx"]
    # the log goes 8 -> 20 m/s under adaptive cruise with the pedal at 0; the model must follow it
    assert vx["r"] > 0.99 and vx["nrmse"] < 0.03


@pytest.fixture(scope="module")
def calibration():
    meas = load_any_measurement(LOG)
    return meas, calibrate_lateral(meas, load_vehicle(VEHICLE), log_ratio=log_steer_ratio(LOG))


def test_calibration_improves_ay_and_yaw_rate_over_the_datasheet_vehicle(calibration):
    _, res = calibration
    for s in ("ay", "yaw_rate"):
        before, after = res.metrics_before[s], res.metrics_after[s]
        assert after["r_lp"] > before["r_lp"] and after["nrmse_lp"] < 0.5 * before["nrmse_lp"], s
        assert after["nrmse"] < before["nrmse"], s
    # Ceiling from the data: the log's own a_y and v * yaw_rate agree only to r = 0.85 at 1 Hz (meta.json checks;
    # road bank, body roll, sensor noise), and the yaw rate is quantised at 0.0043 rad/s against a 0.0044 rad/s
    # spread. Reached: a_y 0.87, yaw rate 0.92 (1 Hz low-passed).
    assert res.metrics_after["ay"]["r_lp"] > 0.84 and res.metrics_after["yaw_rate"]["r_lp"] > 0.90


def test_calibrated_parameters_are_physically_plausible_with_finite_intervals(calibration):
    _, res = calibration
    m, big_l, lf = 1600.0, 2.66, 1.064  # the vehicle file's mass, wheelbase, l_f
    axle_load = {"front": m * 9.81 * (big_l - lf) / big_l, "rear": m * 9.81 * lf / big_l}  # [N]
    for axle, load in axle_load.items():
        c = res.values[f"cornering_stiffness_{axle}"]
        # passenger-car tyres: cornering stiffness 5..30 x the axle load per rad (0.09..0.5 per degree)
        assert 5 * load < c < 30 * load, (axle, c, c / load)
    iz = res.values["yaw_inertia"]
    assert 0.5 * m * lf * (big_l - lf) < iz < 1.5 * m * lf * (big_l - lf)  # yaw radius ratio k^2/(l_f l_r) ~ 1
    assert 12.0 < res.steering_ratio < 25.0  # road car: 12..25 end to end (Toyota quotes ~14.5, openpilot 16.88)
    assert abs(res.values["yaw_rate_bias"]) < 0.02 and abs(res.values["ay_bias"]) < 0.3  # a gyro / a bank
    for k, s in res.sigma.items():
        lo, hi = res.interval95(k)
        assert np.isfinite(s) and s > 0 and lo < res.values[k] < hi, k


def test_understeer_gradient_from_stiffnesses_agrees_with_the_data(calibration):
    _, res = calibration
    (k_fit, s_fit), (k_data, s_data) = res.k_us_fit, res.k_us_data
    assert abs(k_fit - k_data) < 1.96 * np.hypot(s_fit, s_data)
    assert k_data - 1.96 * s_data > 0.0  # the data alone show understeer, as for any production car


def test_calibrated_vehicle_file_reads_back_with_the_fitted_values(calibration, tmp_path):
    meas, res = calibration
    path = write_calibrated_vehicle(res, tmp_path / "rav4_calibrated.yaml", meas.source)
    veh = load_vehicle(path)
    assert veh.tire.cornering_stiffness_front == pytest.approx(res.values["cornering_stiffness_front"])
    assert veh.body.yaw_inertia == pytest.approx(res.values["yaw_inertia"])
    assert "steering ratio" in path.read_text().splitlines()[7]
