"""The real comma2k19 RAV4 log (../shared/realdata, not part of the repo; CI has it, so a missing file fails):
speed-following replay tracks the measured speed, and the lateral calibration improves a_y and yaw rate with
physically plausible, finite-interval parameters and an understeer gradient that agrees two ways."""

from __future__ import annotations

import contextlib
import dataclasses
import io
import json
import os
import re

import numpy as np
import pandas as pd
import pytest

from awd_sim.cli import main
from awd_sim.params import load_vehicle
from awd_sim.workbench.cli_io import load_any_measurement
from awd_sim.workbench.estimators.lateral import calibrate_lateral, log_steer_ratio, write_calibrated_vehicle
from awd_sim.workbench.residual.sensors import load_sensors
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


def _main_text(argv: list[str]) -> tuple[int, str]:
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = main(argv)
    return code, buf.getvalue()


def _printed(text: str, signal: str) -> tuple[float, float]:
    """(r, NRMSE) of ``signal`` as compare prints them in its signal table."""
    m = re.search(rf"^{signal} +(-?[0-9.]+) +([0-9.]+) ", text, re.M)
    assert m, f"no {signal} row in compare's output:\n{text}"
    return float(m.group(1)), float(m.group(2))


@pytest.fixture(scope="module")
def closed_loop(tmp_path_factory):
    """compare -> calibrate --apply -> compare with the calibrated vehicle and its sensors file, through the CLI."""
    d = tmp_path_factory.mktemp("loop")
    cal, sens = d / "rav4_calibrated.yaml", d / "rav4_calibrated.sensors.yaml"
    _, before = _main_text(["compare", str(LOG), "--vehicle", str(VEHICLE), "--quiet", "--json", str(d / "0.json")])
    code, calib = _main_text(["calibrate", str(LOG), "--vehicle", str(VEHICLE), "--apply", str(cal)])
    assert code == 0, calib
    argv = ["compare", str(LOG), "--vehicle", str(cal), "--sensors", str(sens), "--quiet", "--json", str(d / "1.json")]
    _, after = _main_text(argv)
    docs = [json.loads((d / f"{k}.json").read_text())["signals"] for k in (0, 1)]
    return {"before": before, "calibrate": calib, "after": after, "json": docs, "vehicle": cal, "sensors": sens}


def test_calibrate_then_compare_shows_the_calibrated_yaw_rate_in_compare(closed_loop):
    # issue 19, 3: what calibrate fits for the sensors and the steering reaches compare
    assert f"sensor calibration: {closed_loop['sensors']}" in closed_loop["calibrate"]
    r0, nrmse0 = _printed(closed_loop["before"], "yaw_rate")
    r1, nrmse1 = _printed(closed_loop["after"], "yaw_rate")
    assert nrmse0 > 0.1  # the datasheet car with the sensors as logged (measured 0.1416)
    assert nrmse1 <= 0.06, closed_loop["after"]  # the target; calibrate itself reports 0.051
    assert r1 > r0 - 0.005  # a bias and a steer scale move the level; the shape is kept
    assert f"note: sensors ({closed_loop['sensors']}): steer scale" in closed_loop["after"]
    before, after = closed_loop["json"]
    assert after["ay"]["nrmse"] < 0.9 * before["ay"]["nrmse"]  # a_y (not excited beyond noise, so not printed)
    assert abs(after["yaw_rate"]["bias"]) < 0.2 * abs(before["yaw_rate"]["bias"])


def test_calibrating_again_on_the_corrected_log_finds_nothing_more(closed_loop, tmp_path):
    # the written sensors file, given back to calibrate, is applied first and composed with what is found
    again = tmp_path / "again.yaml"
    argv = ["calibrate", str(LOG), "--vehicle", str(closed_loop["vehicle"]), "--sensors", str(closed_loop["sensors"]),
            "--apply", str(again), "--json", str(tmp_path / "again.json")]  # fmt: skip
    code, text = _main_text(argv)
    assert code == 0, text
    values = json.loads((tmp_path / "again.json").read_text())["values"]
    assert values["steer_gain"] == pytest.approx(1.0, abs=0.02)
    assert abs(values["yaw_rate_bias"]) < 5e-4 and abs(values["ay_bias"]) < 0.01  # first: -0.0063, +0.090
    first, second = load_sensors(closed_loop["sensors"]), load_sensors(tmp_path / "again.sensors.yaml")
    assert second.signals["steer"].scale == pytest.approx(first.signals["steer"].scale, rel=0.02)
    assert second.signals["yaw_rate"].bias == pytest.approx(first.signals["yaw_rate"].bias, abs=5e-4)


def test_calibrate_apply_keeps_the_vehicle_files_comments_and_layout(closed_loop):
    # --apply goes through the ruamel round trip (awd_sim.params_roundtrip): below its header comment the written
    # file is the source line for line but for the three fitted numbers (their comments kept) and the flow list
    # map_torque, which the source writes over five lines and ruamel on one
    src: list[str] = []
    for line in VEHICLE.read_text().splitlines():
        if src and src[-1].endswith(",") and line.strip()[:1] in "-0123456789":
            src[-1] += " " + line.strip()  # the continuation of a flow list
        else:
            src.append(line)
    out = closed_loop["vehicle"].read_text().splitlines()
    body = out[out.index(src[0]) :]
    assert len(body) == len(src)
    changed = [(a, b) for a, b in zip(src, body, strict=True) if a != b]
    fitted = ("yaw_inertia:", "cornering_stiffness_front:", "cornering_stiffness_rear:")
    assert sorted(a.split(":")[0].strip() + ":" for a, _ in changed) == sorted(fitted), changed
    for a, b in changed:
        assert b.split("#", 1)[1] == a.split("#", 1)[1], (a, b)  # a number's comment stays with it


def test_the_calibrated_vehicle_writer_keeps_a_relative_plugin_path(calibration, tmp_path, catalogue_restored):
    _, res = calibration
    plugin = ROOT / "examples" / "effects" / "side_wind.py"
    a = tmp_path / "a"
    a.mkdir()
    entry = f"      side_wind: {{plugin: {os.path.relpath(plugin, a)}, enabled: true, force: 300.0, lever_arm: 0.8}}\n"
    (a / "rav4.yaml").write_text(VEHICLE.read_text().replace("    effects:\n", "    effects:\n" + entry, 1))
    veh = load_vehicle(a / "rav4.yaml")
    tire = dataclasses.replace(veh.tire, cornering_stiffness_front=res.values["cornering_stiffness_front"])
    out = write_calibrated_vehicle(dataclasses.replace(res, vehicle=dataclasses.replace(veh, tire=tire)),
                                   tmp_path / "b" / "deeper" / "rav4_calibrated.yaml")  # fmt: skip
    assert f"plugin: {os.path.relpath(plugin, out.parent)}," in out.read_text()
    assert load_vehicle(out).effects["side_wind"].plugin == str(plugin.resolve())
