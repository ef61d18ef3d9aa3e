"""A measured log is checked before any fit (issue 20): signals that disagree by a unit factor are an exit-2 line
naming the signal and the likely unit; infinite samples are gaps; a BOM/CRLF CSV reads, a ';' one is refused, a
one-row log is one line; diagnose's exit codes separate consistent (0), unexplained (1) and diverged (3); a fitted
value at its bound is never exit 0."""

from __future__ import annotations

import types

import numpy as np
import pytest

from awd_sim.cli import main
from awd_sim.params import load_vehicle
from awd_sim.simulation import simulate
from awd_sim.table import save_csv
from awd_sim.workbench.residual.measurement import (
    MeasurementError,
    check_consistency,
    load_measurement,
    measurement_from_table,
)
from tests.conftest import PARAMS, scenario

VEHICLE = str(PARAMS / "ice_suv.yaml")


@pytest.fixture(scope="module")
def slalom():
    return simulate(load_vehicle(VEHICLE), scenario("ice_slalom_4wd", duration=5.0)).table


@pytest.fixture(scope="module")
def launch():
    return simulate(load_vehicle(VEHICLE), scenario("ice_acceleration_2wd", duration=6.0)).table


def _scaled(table, factor: float, *cols: str):
    t = table.copy()
    for c in cols:
        t[c] = t[c] * factor
    return t


def _check(table) -> None:
    with pytest.warns():  # the range hints may warn too
        meas = measurement_from_table(table, "log.csv")
    check_consistency(meas, load_vehicle(VEHICLE))


WHEELS = ("wheel_speed_fl", "wheel_speed_fr", "wheel_speed_rl", "wheel_speed_rr")


def test_the_models_own_logs_pass_the_consistency_check(slalom, launch):
    for tb in (slalom, launch):
        check_consistency(measurement_from_table(tb, "log.csv"), load_vehicle(VEHICLE))


@pytest.mark.parametrize(
    "log, factor, cols, message",
    [
        ("slalom", 3.6, ("vx",), r"vx looks like km/h: vx is 3.\d+x the wheel speeds"),
        ("launch", 2.23694, ("vx",), r"vx looks like mph"),
        ("slalom", 60 / (2 * np.pi), WHEELS, r"the wheel speeds look like rpm"),
        ("launch", 60 / (2 * np.pi), ("engine_speed",), r"engine_speed looks like rpm"),
        ("launch", 1 / 9.80665, ("ax",), r"ax looks like g"),
        ("launch", -1.0, ("ax",), r"ax has the opposite sign"),
        ("slalom", 1 / 9.80665, ("ay",), r"ay looks like g"),
        ("slalom", 180 / np.pi, ("yaw_rate",), r"yaw_rate looks like deg/s"),
        ("slalom", 180 / np.pi, ("steer",), r"steer looks like deg"),
    ],
)
def test_a_unit_mistake_is_named_with_the_signal_and_the_likely_unit(request, log, factor, cols, message):
    tb = _scaled(request.getfixturevalue(log), factor, *cols)
    with pytest.raises(MeasurementError, match=rf"log\.csv: {message}"):
        try:
            check_consistency(measurement_from_table(tb, "log.csv"), load_vehicle(VEHICLE))
        except MeasurementError:
            raise
        except Exception as e:  # pragma: no cover - a crash is a failure of the check, not a pass
            pytest.fail(f"crashed: {e!r}")


def test_km_h_speed_without_wheel_speeds_is_caught_through_the_engine_speed(launch):
    tb = _scaled(launch, 3.6, "vx").drop(columns=[*WHEELS])
    with pytest.raises(MeasurementError, match=r"vx looks like km/h: engine_speed is 0.\d+x the speed"):
        check_consistency(measurement_from_table(tb, "log.csv"), load_vehicle(VEHICLE))


def test_km_h_speed_without_wheel_or_engine_speeds_is_caught_through_ax(launch):
    tb = _scaled(launch, 3.6, "vx").drop(columns=[*WHEELS, "engine_speed"])
    with pytest.raises(MeasurementError, match=r"vx looks like km/h: ax is 0.2\d+x d\(vx\)/dt"):
        check_consistency(measurement_from_table(tb, "log.csv"), load_vehicle(VEHICLE))


def _one_line(capsys, argv: list[str], code: int) -> str:
    assert main(argv) == code
    err = capsys.readouterr().err
    errors = [line for line in err.splitlines() if line.startswith("error:")]
    assert "Traceback" not in err and len(errors) == 1, err
    return errors[0]


@pytest.mark.parametrize("cmd", ["compare", "calibrate"])
def test_compare_and_calibrate_refuse_a_km_h_log_with_exit_2(slalom, tmp_path, capsys, cmd):
    csv = save_csv(_scaled(slalom, 3.6, "vx"), tmp_path / "kmh.csv")
    extra = ["--params", "body.mass"] if cmd == "calibrate" else []
    assert "vx looks like km/h" in _one_line(capsys, [cmd, str(csv), "--vehicle", VEHICLE, *extra], 2)


def test_an_absurd_vx_is_an_error_not_a_clipped_initial_speed(slalom, tmp_path, capsys):
    csv = save_csv(_scaled(slalom, 1e12, "vx").drop(columns=[*WHEELS]), tmp_path / "huge.csv")
    err = _one_line(capsys, ["calibrate", str(csv), "--vehicle", VEHICLE, "--params", "body.mass"], 2)
    assert "'vx' reaches" in err and "more than 1000x its plausible range" in err


def test_infinite_vx_samples_are_gaps_with_a_warning(slalom, tmp_path, capsys):
    tb = slalom.copy()
    tb.loc[100:110, "vx"] = np.inf
    csv = save_csv(tb, tmp_path / "inf.csv")
    with pytest.warns(UserWarning, match=r"signal 'vx': 11 infinite sample\(s\).*treated as gaps"):
        meas = load_measurement(csv)
    vx = meas.table["vx"].to_numpy()
    assert np.isfinite(vx).all() and np.abs(vx).max() < 20.0  # bridged by interpolation, no inf left


def test_a_csv_with_bom_and_crlf_reads_like_the_plain_one(slalom, tmp_path):
    plain = save_csv(slalom, tmp_path / "plain.csv")
    bom = tmp_path / "bom.csv"
    bom.write_bytes(b"\xef\xbb\xbf" + plain.read_bytes().replace(b"\n", b"\r\n"))
    a, b = load_measurement(plain).table, load_measurement(bom).table
    assert list(a.columns) == list(b.columns)
    assert np.array_equal(a.to_numpy(), b.to_numpy(), equal_nan=True)


def test_a_semicolon_separated_csv_is_refused_naming_the_separator(slalom, tmp_path, capsys):
    p = tmp_path / "semi.csv"
    p.write_text(save_csv(slalom.iloc[:50], tmp_path / "x.csv").read_text().replace(",", ";"))
    assert "';'-separated" in _one_line(capsys, ["compare", str(p), "--vehicle", VEHICLE], 2)


@pytest.mark.parametrize("cmd", ["compare", "diagnose", "calibrate"])
def test_a_one_row_log_is_a_one_line_error(slalom, tmp_path, capsys, cmd):
    csv = save_csv(slalom.iloc[:1], tmp_path / "one.csv")
    assert "1 data row(s); expected at least 10" in _one_line(capsys, [cmd, str(csv), "--vehicle", VEHICLE], 2)


def test_diagnose_exits_0_when_the_model_is_consistent_with_the_log(tmp_path, capsys):
    sc = scenario("ice_slalom_4wd", duration=4.0, internal_step=0.001)
    csv = save_csv(simulate(load_vehicle(VEHICLE), sc).table, tmp_path / "own.csv")
    assert main(["diagnose", str(csv), "--vehicle", VEHICLE, "--processes", "1"]) == 0
    assert "consistent" in capsys.readouterr().out.lower()


def test_diagnose_exits_3_when_the_model_run_diverges(slalom, tmp_path, capsys, monkeypatch):
    import awd_sim.workbench.diagnosis as dg

    def diverge(*a, **k):
        raise RuntimeError("the starting vehicle diverged at t = 1.2 s")

    monkeypatch.setattr(dg, "diagnose", diverge)
    csv = save_csv(slalom, tmp_path / "s.csv")
    assert "diverged" in _one_line(capsys, ["diagnose", str(csv), "--vehicle", VEHICLE], 3)


def test_a_fit_at_its_bound_is_exit_1_and_writes_no_vehicle(slalom, tmp_path, capsys, monkeypatch):
    import awd_sim.workbench.estimators.fit as ft

    veh = load_vehicle(VEHICLE)
    res = types.SimpleNamespace(
        params={"body.mass": 10000.0}, bounds={"body.mass": (300.0, 10000.0)}, initial={"body.mass": 1900.0},
        uncertainty={"body.mass": 49.0}, signals=["vx"], time_offset=0.0, cost_before=1.0, cost_after=0.5,
        explained_fraction=0.5, n_simulations=3, success=True, message="ok", vehicle=veh, to_dict=lambda: {},
    )  # fmt: skip
    monkeypatch.setattr(ft, "fit", lambda *a, **k: res)
    csv = save_csv(slalom, tmp_path / "s.csv")
    out = tmp_path / "fitted.yaml"
    argv = ["fit", str(csv), "--vehicle", VEHICLE, "--params", "body.mass", "--apply", str(out)]
    assert "body.mass = 10000 at its bound of [300, 10000]" in _one_line(capsys, argv, 1)
    assert not out.exists()
