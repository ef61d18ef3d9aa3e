"""Campaign diagnosis on logs of the independent truth (truthsim, written without reading awd_sim; issue 18, 1).

A grade belongs to the test, rolling resistance to the car: one launch cannot tell them apart, the same car on a
road of known grade (its sidecar states grade_angle 0) can. Expected values are truthsim's (cases.yaml), scored
strictly: confident, the right hypothesis, within 15 % of the truth."""

from __future__ import annotations

import json

import pytest
import yaml

from awd_sim.cli import main
from awd_sim.params import load_vehicle

CASES = ("alike_grade", "alike_rolling", "control_launch_flat", "alike_rolling_launch_flat")


@pytest.fixture(scope="module")
def truth(tmp_path_factory):
    from truthsim.make_cases import main as make

    out = tmp_path_factory.mktemp("truthsim")
    make([str(out), "--only", *CASES])  # full length: the short alike_grade is not even ambiguous on its own
    manifest = {c["name"]: c for c in yaml.safe_load((out / "cases.yaml").read_text())["cases"]}
    return out, manifest


def _expected(manifest: dict, case: str) -> tuple[str, float]:
    (e,) = manifest[case]["expected"]
    return e["parameter"], e["value"]


def _diagnose(args: list[str], tmp_path, capsys) -> tuple[int, dict, str]:
    out = tmp_path / "d.json"
    code = main(["diagnose", *args, "--quiet", "--processes", "1", "--json", str(out)])
    text = capsys.readouterr().out
    return code, json.loads(out.read_text()), text


def test_one_launch_leaves_grade_and_rolling_resistance_ambiguous_and_names_the_known_grade_log(truth, tmp_path,
                                                                                                capsys):  # fmt: skip
    # the baseline the campaign improves on: one launch on a 3 % grade, diagnosed alone
    d, _ = truth
    code, doc, _ = _diagnose([str(d / "alike_grade.csv"), "--vehicle", str(d / "alike_grade.vehicle.yaml")],
                             tmp_path, capsys)  # fmt: skip
    assert code == 1 and doc["verdict"] == "ambiguous", doc["verdict"]
    assert {"road_grade", "rolling_resistance.coefficient"} <= set(doc["ambiguous"])
    assert "known grade" in doc["separating_manoeuvre"]  # the manoeuvre the campaign below adds


def test_a_campaign_with_the_car_on_a_known_flat_road_finds_the_grade_in_its_own_log(truth, tmp_path, capsys):
    # truth: a 3 % grade on alike_grade only; control_launch_flat is the same car on a surveyed flat road (control)
    d, manifest = truth
    path, value = _expected(manifest, "alike_grade")
    report = tmp_path / "report"
    logs = [str(d / "alike_grade.csv"), str(d / "control_launch_flat.csv")]
    args = [*logs, "--vehicle", str(d / "alike_grade.vehicle.yaml"), "--report", str(report)]
    code, doc, text = _diagnose(args, tmp_path, capsys)
    assert code == 0 and doc["verdict"] == "confident", text[-2500:]
    best = doc["results"][0]
    assert best["name"] == "road_grade" and path == "effects.road_grade.grade_angle"
    got = best["per_log"]["alike_grade"]["grade_angle"]
    assert abs(got - value) <= 0.15 * abs(value), got
    assert "control_launch_flat" not in best["per_log"]  # its sidecar states the grade: held there
    assert doc["evidence_in"] == ["alike_grade"]  # the control carries no evidence
    assert "evidence in alike_grade" in text
    rolling = next(r for r in doc["results"] if r["name"] == "rolling_resistance.coefficient")
    assert best["criterion"] + 10.0 <= rolling["criterion"]  # the shared alternative loses clearly
    # the one-page report: per log and per part, before and after
    page = (report / "index.html").read_text()
    for word in ("alike_grade", "control_launch_flat", "hydraulics", "powertrain", "floors before", "floors after"):
        assert word in page, word


def test_a_campaign_folder_finds_the_cars_rolling_resistance_and_writes_it(truth, tmp_path, capsys):
    # truth: rolling resistance 0.042 on the car (file 0.012); two launches, one on a road of known grade
    d, manifest = truth
    path, value = _expected(manifest, "alike_rolling")
    folder = tmp_path / "campaign"
    folder.mkdir()
    for case in ("alike_rolling", "alike_rolling_launch_flat"):
        for f in d.glob(f"{case}.*"):
            (folder / f.name).write_bytes(f.read_bytes())
    new = tmp_path / "fixed.yaml"
    code, doc, text = _diagnose([str(folder), "--vehicle", str(d / "alike_rolling.vehicle.yaml"), "--apply",
                                 str(new)], tmp_path, capsys)  # fmt: skip
    assert code == 0 and doc["verdict"] == "confident", text[-2500:]
    assert doc["logs"] == ["alike_rolling", "alike_rolling_launch_flat"]
    best = doc["results"][0]
    assert best["name"] == "rolling_resistance.coefficient" and best["scope"] == "shared"
    got = best["values"]["coefficient"]
    assert abs(got - value) <= 0.15 * value, got
    assert path == "effects.rolling_resistance.coefficient"
    assert load_vehicle(new).value("rolling_resistance", "coefficient") == pytest.approx(got)
    grade = next(r for r in doc["results"] if r["name"] == "road_grade")
    assert not grade["reaches_floor_per_log"]["alike_rolling_launch_flat"]  # a grade cannot act on the flat log


def test_campaign_bad_input_is_one_line_naming_the_file(truth, tmp_path, capsys):
    d, _ = truth
    empty = tmp_path / "empty"
    empty.mkdir()
    veh = str(d / "alike_grade.vehicle.yaml")
    assert main(["diagnose", str(d / "alike_grade.csv"), str(empty), "--vehicle", veh, "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(empty) in err[0] and "Traceback" not in err[0]
    missing = tmp_path / "nope.csv"
    assert main(["diagnose", str(d / "alike_grade.csv"), str(missing), "--vehicle", veh, "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(missing) in err[0]
    assert main(["diagnose", str(d / "alike_grade.csv"), str(d / "alike_rolling.csv"), "--vehicle", veh,
                 "--by-part", "--quiet"]) == 2  # fmt: skip
    assert "--by-part" in capsys.readouterr().err


def test_calibrate_a_campaign_folder_replays_each_log_under_its_own_conditions(truth, tmp_path, capsys):
    # alike_grade's slope surveyed (its sidecar states the truth's grade) and the car's launch on the flat: the
    # car's rolling resistance is then the datasheet's; without the survey the grade leaks into it
    d, manifest = truth
    _, grade = _expected(manifest, "alike_grade")
    truth_rr = load_vehicle(d / "control_launch_flat.vehicle.yaml").value("rolling_resistance", "coefficient")
    folder = tmp_path / "campaign"
    folder.mkdir()
    for case in ("alike_grade", "control_launch_flat"):
        for f in d.glob(f"{case}.*"):
            (folder / f.name).write_bytes(f.read_bytes())
    veh = str(d / "alike_grade.vehicle.yaml")
    rr = "effects.rolling_resistance.coefficient"

    def calibrated() -> float:
        out = tmp_path / "c.json"
        code = main(["calibrate", str(folder), "--vehicle", veh, "--params", rr, "--quiet", "--processes", "1",
                     "--json", str(out)])  # fmt: skip
        assert code == 0, capsys.readouterr().out[-2000:]
        doc = json.loads(out.read_text())
        assert [p.split("/")[-1] for p in doc["logs"]] == ["alike_grade.csv", "control_launch_flat.csv"]
        return doc["params"][rr]

    leaked = calibrated()
    (folder / "alike_grade.conditions.yaml").write_text(f"conditions:\n  grade_angle: {grade!r}\n")
    surveyed = calibrated()
    assert abs(surveyed - truth_rr) <= 0.15 * truth_rr, surveyed
    assert leaked > truth_rr * 1.5, leaked  # the grade taken for rolling resistance


def test_loop_on_a_campaign_writes_the_found_grade_as_its_logs_sidecar(truth, tmp_path, capsys):
    # the grade is the test's: loop does not put it in the vehicle, it writes alike_grade's conditions sidecar
    d, manifest = truth
    _, value = _expected(manifest, "alike_grade")
    out = tmp_path / "loop"
    code = main(["loop", str(d / "alike_grade.csv"), str(d / "control_launch_flat.csv"), "--vehicle",
                 str(d / "alike_grade.vehicle.yaml"), "--out", str(out), "--rounds", "1", "--quiet",
                 "--processes", "1"])  # fmt: skip
    assert code == 0, capsys.readouterr().out[-2500:]
    side = yaml.safe_load((out / "alike_grade.conditions.yaml").read_text())["conditions"]
    assert set(side) == {"grade_angle"} and abs(side["grade_angle"] - value) <= 0.15 * value
    assert not (out / "control_launch_flat.conditions.yaml").exists() and not list(out.glob("vehicle_round_*"))
    rounds = json.loads((out / "loop.json").read_text())["rounds"]
    assert [r["hypothesis"] for r in rounds] == ["road_grade"] and (out / "report" / "index.html").is_file()


def test_a_flat_log_that_does_not_state_its_grade_leaves_the_pair_ambiguous_and_says_what_separates_it(
    truth, tmp_path, capsys
):
    # the same two rolling-resistance launches, but the flat one's sidecar left out: a grade of its own on each log
    # fits as well as the car's rolling resistance. Hypotheses restricted to the pair and the mass (test time)
    d, _ = truth
    logs = [str(d / "alike_rolling.csv"), str(tmp_path / "flat.csv")]
    (tmp_path / "flat.csv").write_bytes((d / "alike_rolling_launch_flat.csv").read_bytes())
    args = [*logs, "--vehicle", str(d / "alike_rolling.vehicle.yaml"), "--effects",
            "road_grade,rolling_resistance,body.mass"]  # fmt: skip
    code, doc, text = _diagnose(args, tmp_path, capsys)
    assert code == 1 and doc["verdict"] == "ambiguous", text[-2500:]
    assert set(doc["ambiguous"]) == {"road_grade", "rolling_resistance.coefficient"}
    assert "states its grade_angle" in doc["separating_manoeuvre"]
