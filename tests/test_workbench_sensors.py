"""Sensor calibration of the logger setup (issue 19, 3): a strict sensors file, applied to the measured log by
every workbench command; on a model-made log with known sensor errors, the file takes them out again."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from awd_sim.cli import main
from awd_sim.params import ParamsError, load_vehicle
from awd_sim.simulation import simulate
from awd_sim.table import save_csv
from awd_sim.workbench.cli_io import load_any_measurement
from awd_sim.workbench.residual.sensors import SensorCorrection, Sensors, compose, load_sensors, write_sensors
from tests.conftest import PARAMS, scenario

VEHICLE = str(PARAMS / "ice_suv.yaml")
#: the sensor errors put into the model-made log: logged steer = 1.25 x road-wheel angle, gyro +0.02 rad/s,
#: accelerometer a_y -0.3 m/s^2 and 2 % high
STEER_SCALE, YAW_BIAS, AY_BIAS, AY_SCALE = 1.25, 0.02, -0.3, 1.02
SENSORS_TEXT = f"""# the logger of the test car
sensors:
  steer: {{scale: {STEER_SCALE}}}
  yaw_rate: {{bias: {YAW_BIAS}}}   # rad/s
  ay: {{scale: {AY_SCALE}, bias: {AY_BIAS}}}
"""


def _write(path, text: str):
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    """(clean log, the same log as the faulty sensors read it, the true table): 6 s of the 4WD slalom."""
    truth = simulate(load_vehicle(VEHICLE), scenario("ice_slalom_4wd", duration=6.0, internal_step=0.001)).table
    d = tmp_path_factory.mktemp("sensors")
    faulty = truth.copy()
    faulty["steer"] = STEER_SCALE * truth["steer"]
    faulty["yaw_rate"] = truth["yaw_rate"] + YAW_BIAS
    faulty["ay"] = AY_SCALE * truth["ay"] + AY_BIAS
    (d / "campaign").mkdir()
    return save_csv(truth, d / "clean.csv"), save_csv(faulty, d / "campaign" / "faulty.csv"), truth


def test_a_correction_is_true_equals_measured_minus_bias_over_scale():
    c = SensorCorrection(scale=1.25, bias=0.05)
    assert c.correct(np.array([0.25, 0.05, np.nan]))[:2] == pytest.approx([0.16, 0.0])
    assert np.isnan(c.correct(np.array([np.nan]))[0])
    first = Sensors({"ay": SensorCorrection(scale=1.1, bias=0.2)})
    then = {"ay": SensorCorrection(scale=0.9, bias=-0.05), "steer": SensorCorrection(scale=1.2)}
    both = compose(first, then)
    y = np.array([-1.0, 0.3, 2.0])
    assert both.signals["ay"].correct(y) == pytest.approx(then["ay"].correct(first.signals["ay"].correct(y)))
    assert both.signals["steer"] == SensorCorrection(scale=1.2)


def test_a_sensors_file_reads_back_as_written(tmp_path):
    s = Sensors({"steer": SensorCorrection(scale=1 / 0.881156), "yaw_rate": SensorCorrection(bias=-0.00626545)})
    back = load_sensors(write_sensors(s, tmp_path / "s.yaml", ["header line"]))
    assert back.signals == s.signals and (tmp_path / "s.yaml").read_text().startswith("# header line\n")


@pytest.mark.parametrize(
    "text, key",
    [("sensors:\n  ay: {bias: 0.1}\n  ay: {bias: 0.2}\n", "duplicate key 'ay'"),
     ("sensors:\n  ay: {bias: 0.1, bias: 0.2}\n", "duplicate key 'bias'"),
     ("sensors: {yawrate: {bias: 0.01}}\n", "sensors.yawrate"),
     ("sensors: {gear: {scale: 1.0}}\n", "sensors.gear"),
     ("sensors: {ay: {offset: 0.1}}\n", "sensors.ay.offset"),
     ("sensors: {ay: {}}\n", "sensors.ay"),
     ("sensors: {ay: 0.1}\n", "sensors.ay"),
     ("sensors: {steer: {scale: 0.0}}\n", "sensors.steer.scale"),
     ("sensors: {steer: {scale: -1.0}}\n", "sensors.steer.scale"),
     ("sensors: {yaw_rate: {bias: .nan}}\n", "sensors.yaw_rate.bias"),
     ("sensors: {yaw_rate: {bias: '0.01'}}\n", "sensors.yaw_rate.bias"),
     ("sensors: {yaw_rate: {bias: 5.0}}\n", "sensors.yaw_rate.bias"),
     ("ay: {bias: 0.1}\n", "'sensors:'")],
)  # fmt: skip
def test_a_bad_sensors_file_names_the_file_and_the_key(tmp_path, text, key):
    path = _write(tmp_path / "sensors.yaml", text)
    with pytest.raises(ParamsError, match=f"{path}.*{key}"):
        load_sensors(path)


def test_a_bad_sensors_file_is_one_line_exit_2_from_every_command(logs, tmp_path, capsys):
    bad = _write(tmp_path / "bad.yaml", "sensors: {ay: {offset: 0.1}}\n")
    for cmd in (["compare"], ["diagnose"], ["fit", "--params", "tire.cornering_stiffness_front"], ["calibrate"]):
        assert main([*cmd, str(logs[1]), "--vehicle", VEHICLE, "--sensors", str(bad)]) == 2, cmd
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and str(bad) in err and "sensors.ay.offset" in err, (cmd, err)


def test_the_loader_takes_the_known_sensor_errors_out_of_the_log(logs, tmp_path):
    _, faulty, truth = logs
    sens = load_sensors(_write(tmp_path / "s.yaml", SENSORS_TEXT))
    raw = load_any_measurement(faulty).table
    fixed = load_any_measurement(faulty, sensors=sens).table
    t = fixed["t"].to_numpy()
    for name in ("steer", "yaw_rate", "ay"):
        true = np.interp(t, truth["t"].to_numpy(), truth[name].to_numpy())
        assert np.max(np.abs(fixed[name].to_numpy() - true)) < 1e-5, name  # the CSV's 6 significant digits
        assert np.max(np.abs(raw[name].to_numpy() - true)) > 1e-2, name  # and the errors were there
    assert (fixed["vx"].to_numpy() == raw["vx"].to_numpy()).all()  # a signal the file does not name is untouched


def _compare(log, tmp_path, *extra) -> dict:
    out = tmp_path / "cmp.json"
    main(["compare", str(log), "--vehicle", VEHICLE, "--quiet", "--json", str(out), *extra])
    return json.loads(out.read_text())["signals"]


def test_compare_with_the_sensors_file_sees_the_clean_log(logs, tmp_path, capsys):
    clean, faulty, _ = logs
    sens = _write(tmp_path / "logger.yaml", SENSORS_TEXT)
    ref = _compare(clean, tmp_path)
    bad = _compare(faulty, tmp_path)
    good = _compare(faulty, tmp_path, "--sensors", str(sens))
    assert f"note: sensors ({sens}): steer scale 1.25" in capsys.readouterr().out
    for s in ("yaw_rate", "ay"):
        assert abs(good[s]["nrmse"] - ref[s]["nrmse"]) < 1e-3 and abs(good[s]["bias"]) < 1e-3, (s, good[s])
        assert bad[s]["nrmse"] > 5 * ref[s]["nrmse"] + 0.02, (s, bad[s], ref[s])
    assert abs(bad["yaw_rate"]["bias"]) > 0.5 * YAW_BIAS  # the replay with the scaled steer shifts the mean too
    # the campaign's file: sensors.yaml in the log's folder is found without --sensors
    shutil.copy(sens, faulty.parent / "sensors.yaml")
    try:
        found = _compare(faulty, tmp_path)
        assert f"note: sensors ({faulty.parent / 'sensors.yaml'})" in capsys.readouterr().out
    finally:
        (faulty.parent / "sensors.yaml").unlink()
    assert found["yaw_rate"]["nrmse"] == good["yaw_rate"]["nrmse"]
