"""`awd-sim compare / diagnose / fit` run through awd_sim.cli.main on a measurement made from a simulated slalom."""

from __future__ import annotations

import dataclasses
import json

import pytest

from awd_sim.bag import bag_to_table, table_to_bag
from awd_sim.cli import main
from awd_sim.params import load_vehicle, save_vehicle
from awd_sim.simulation import simulate
from awd_sim.table import save_csv
from tests.conftest import PARAMS, scenario
from tests.test_workbench_compare import SIGNAL_KEYS  # the documented per-signal JSON keys, defined once

VEHICLE = str(PARAMS / "ice_suv.yaml")
TOP_KEYS = {
    "subsystems",  # the per-part table (awd_sim.workbench.replay.hierarchy), before the whole-vehicle signals
    "signals",
    "time_offset",
    "pass",
    "verdict",  # PASS | FAIL, the words of the CLI and the HTML report
    "checks",
    "fail_windows",
    "skipped_signals",
    "required_signals",
    "missing_required",
    "t_start",
    "t_end",
    "dt",
    "thresholds_source",
    "label",
}


@pytest.fixture(scope="module")
def truth():
    """6 s of the 4WD slalom on the reference SUV (internal step as the open loop uses: 1 ms)."""
    sc = scenario("ice_slalom_4wd", duration=6.0, internal_step=0.001)
    return simulate(load_vehicle(PARAMS / "ice_suv.yaml"), sc).table


@pytest.fixture(scope="module")
def meas_csv(truth, tmp_path_factory):
    return str(save_csv(truth, tmp_path_factory.mktemp("meas") / "slalom.csv"))


@pytest.fixture(scope="module")
def soft_front_vehicle(tmp_path_factory):
    """The SUV with 40 % less front cornering stiffness: a different, understeering car."""
    veh = load_vehicle(PARAMS / "ice_suv.yaml")
    tire = dataclasses.replace(veh.tire, cornering_stiffness_front=0.6 * veh.tire.cornering_stiffness_front)
    return str(save_vehicle(dataclasses.replace(veh, tire=tire), tmp_path_factory.mktemp("veh") / "soft.yaml"))


def test_compare_of_the_model_with_its_own_output_passes_with_r_near_1(meas_csv, tmp_path, capsys):
    out = tmp_path / "r.json"
    assert main(["compare", meas_csv, "--vehicle", VEHICLE, "--json", str(out)]) == 0
    d = json.loads(out.read_text())
    assert d["pass"] is True
    for name in ("vx", "ax", "ay", "yaw_rate"):
        # not exactly 1: the open loop starts from the median measured vx of the first 0.1 s, not vx(0)
        assert d["signals"][name]["r"] > 0.995
        assert d["signals"][name]["pass"] is True
    assert abs(d["time_offset"]) <= 0.02  # no delay between the model and its own output
    text = capsys.readouterr().out
    assert "overall: PASS" in text
    assert "time offset:" in text
    assert "yaw_rate" in text


def test_changed_cornering_stiffness_fails_with_exit_1_and_the_documented_json(
    meas_csv, soft_front_vehicle, tmp_path, capsys
):
    out, rep = tmp_path / "r.json", tmp_path / "report"
    rc = main(["compare", meas_csv, "--vehicle", soft_front_vehicle, "--json", str(out), "--report", str(rep)])
    assert rc == 1
    d = json.loads(out.read_text())
    assert set(d) == TOP_KEYS
    assert d["pass"] is False
    for entry in d["signals"].values():
        assert set(entry) == SIGNAL_KEYS
    # a softer front axle understeers: same yaw-rate shape, wrong magnitude -> the NRMSE check fails
    for name in ("ay", "yaw_rate"):
        assert d["signals"][name]["pass"] is False
        assert d["checks"][name]["nrmse_max"]["pass"] is False
    assert d["fail_windows"]["yaw_rate"], "a failing signal has at least one failing window"
    assert "FAIL" in capsys.readouterr().out
    assert json.loads((rep / "result.json").read_text()) == d
    assert "FAIL" in (rep / "index.html").read_text()


def test_csv_missing_an_input_column_exits_2_naming_the_signal(truth, tmp_path, capsys):
    bad = save_csv(truth.drop(columns=["steer"]), tmp_path / "no_steer.csv")
    assert main(["compare", str(bad), "--vehicle", VEHICLE]) == 2
    err = capsys.readouterr().err
    assert "steer" in err and "no_steer.csv" in err


def test_bag_as_measurement_passes_and_equals_its_csv_export(truth, tmp_path):
    bag = table_to_bag(truth, tmp_path / "bag")
    csv = save_csv(bag_to_table(bag), tmp_path / "from_bag.csv")
    j_bag, j_csv = tmp_path / "bag.json", tmp_path / "csv.json"
    assert main(["compare", str(bag), "--vehicle", VEHICLE, "--json", str(j_bag)]) == 0
    assert main(["compare", str(csv), "--vehicle", VEHICLE, "--json", str(j_csv)]) == 0
    d_bag, d_csv = json.loads(j_bag.read_text()), json.loads(j_csv.read_text())
    for name in ("vx", "ax", "ay", "yaw_rate"):
        assert d_bag["signals"][name]["r"] > 0.995
    assert d_bag["signals"] == d_csv["signals"]
    assert d_bag["time_offset"] == d_csv["time_offset"]


def test_directory_that_is_not_a_bag_exits_2_naming_it(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    assert main(["compare", str(tmp_path / "empty"), "--vehicle", VEHICLE]) == 2
    assert "empty" in capsys.readouterr().err


def test_missing_log_and_bad_vehicle_file_exit_2(meas_csv, tmp_path, capsys):
    assert main(["compare", str(tmp_path / "nope.csv"), "--vehicle", VEHICLE]) == 2
    assert "nope.csv" in capsys.readouterr().err
    bad = tmp_path / "bad.yaml"
    bad.write_text("/**:\n  ros__parameters:\n    vehicle: {name: x}\n")
    assert main(["compare", meas_csv, "--vehicle", str(bad)]) == 2
    assert "bad.yaml" in capsys.readouterr().err


def test_bad_thresholds_file_exits_2_naming_the_key(meas_csv, tmp_path, capsys):
    th = tmp_path / "th.yaml"
    th.write_text("default: {r_minimum: 0.9}\n")
    assert main(["compare", meas_csv, "--vehicle", VEHICLE, "--thresholds", str(th)]) == 2
    assert "r_minimum" in capsys.readouterr().err


def test_strict_thresholds_file_turns_the_verdict_into_fail(meas_csv, tmp_path):
    th = tmp_path / "th.yaml"
    th.write_text("signals:\n  vx: {nrmse_max: 1.0e-9}\n")
    out = tmp_path / "r.json"
    assert main(["compare", meas_csv, "--vehicle", VEHICLE, "--thresholds", str(th), "--json", str(out)]) == 1
    d = json.loads(out.read_text())
    assert d["signals"]["vx"]["pass"] is False
    assert d["thresholds_source"] == str(th)


def test_time_offset_none_is_null_in_the_json_and_a_bad_value_exits_2(meas_csv, tmp_path, capsys):
    out = tmp_path / "r.json"
    main(["compare", meas_csv, "--vehicle", VEHICLE, "--time-offset", "none", "--json", str(out)])
    assert json.loads(out.read_text())["time_offset"] is None
    assert main(["compare", meas_csv, "--vehicle", VEHICLE, "--time-offset", "soon"]) == 2
    assert "--time-offset" in capsys.readouterr().err


# --- diagnose / fit: a log of the SUV on a 3 % uphill grade (road_grade is off in params/ice_suv.yaml) ---

GRADE = 0.03  # rad


@pytest.fixture(scope="module")
def uphill_csv(tmp_path_factory):
    from awd_sim.params import with_effect
    from awd_sim.workbench.generator import SensorModel, generate, write_measurement

    truth_vehicle = with_effect(load_vehicle(PARAMS / "ice_suv.yaml"), "road_grade", True, grade_angle=GRADE)
    gen = generate(truth_vehicle, scenario("ice_slalom_4wd", duration=4.0), SensorModel(seed=3))
    return str(write_measurement(gen.measured, tmp_path_factory.mktemp("uphill"), bag=False)["csv"])


def _vx_nrmse(meas: str, vehicle: str, out) -> float:
    main(["compare", meas, "--vehicle", vehicle, "--json", str(out)])
    return json.loads(out.read_text())["signals"]["vx"]["nrmse"]


def test_diagnose_finds_the_hidden_grade_and_apply_makes_the_error_fall(uphill_csv, tmp_path, capsys):
    new, out = tmp_path / "applied.yaml", tmp_path / "diag.json"
    effects = "road_grade,aero_drag,tire_lateral_saturation"
    rc = main(
        ["diagnose", uphill_csv, "--vehicle", VEHICLE, "--effects", effects, "--json", str(out), "--apply", str(new)]
    )
    assert rc == 0
    out_text = capsys.readouterr().out
    assert "verdict: CONFIDENT - road_grade missing" in out_text
    d = json.loads(out.read_text())
    assert d["unexplained"] is False
    assert d["effects"][0]["name"] == "road_grade"
    veh = load_vehicle(new)
    assert veh.on("road_grade")
    assert veh.value("road_grade", "grade_angle") == pytest.approx(GRADE, abs=0.005)
    before = _vx_nrmse(uphill_csv, VEHICLE, tmp_path / "before.json")
    after = _vx_nrmse(uphill_csv, str(new), tmp_path / "after.json")
    assert after < 0.2 * before


def test_diagnose_that_cannot_explain_exits_1_and_applies_nothing(uphill_csv, tmp_path, capsys):
    new = tmp_path / "applied.yaml"
    # a lateral-only candidate cannot explain a longitudinal (grade) discrepancy: it must not be forced
    rc = main(
        ["diagnose", uphill_csv, "--vehicle", VEHICLE, "--effects", "tire_lateral_saturation", "--apply", str(new)]
    )
    assert rc == 1
    io = capsys.readouterr()
    assert "UNEXPLAINED" in io.out
    assert "nothing written" in io.err
    assert not new.exists()


def test_diagnose_with_an_unknown_effect_exits_2_naming_it(uphill_csv, capsys):
    assert main(["diagnose", uphill_csv, "--vehicle", VEHICLE, "--effects", "flux_capacitor"]) == 2
    assert "flux_capacitor" in capsys.readouterr().err


def test_fit_moves_a_wrong_cornering_stiffness_towards_the_truth(meas_csv, soft_front_vehicle, tmp_path):
    out, new = tmp_path / "fit.json", tmp_path / "fitted.yaml"
    path = "tire.cornering_stiffness_front"
    args = ["fit", meas_csv, "--vehicle", soft_front_vehicle, "--params", path, "--max-nfev", "4"]
    assert main([*args, "--json", str(out), "--apply", str(new)]) == 0
    d = json.loads(out.read_text())
    truth = load_vehicle(PARAMS / "ice_suv.yaml").tire.cornering_stiffness_front
    start = d["initial"][path]
    assert abs(d["params"][path] - truth) < 0.25 * abs(start - truth)
    assert d["cost_after"] < d["cost_before"]
    assert load_vehicle(new).tire.cornering_stiffness_front == pytest.approx(d["params"][path])


def test_fit_of_an_unknown_parameter_exits_2_naming_it(meas_csv, capsys):
    assert main(["fit", meas_csv, "--vehicle", VEHICLE, "--params", "tire.grip"]) == 2
    assert "tire.grip" in capsys.readouterr().err
