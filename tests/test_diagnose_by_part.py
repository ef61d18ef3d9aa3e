"""Diagnosis part by part on logs of the independent truth (truthsim, written without reading awd_sim): each
failing part's hypotheses are fitted in its own replay on the measured boundary (issue 17, 4 and 7)."""

from __future__ import annotations

import json

import pytest

from awd_sim.cli import main
from awd_sim.params import load_vehicle


@pytest.fixture(scope="module")
def truth_logs(tmp_path_factory):
    from truthsim.make_cases import main as make

    out = tmp_path_factory.mktemp("truthsim")
    make([str(out), "--short", "--only", "missing_hydraulic_lag"])
    return out


def test_a_hidden_hydraulic_lag_is_found_in_the_hydraulics_with_its_dead_time(truth_logs, tmp_path, capsys):
    # truth: tau 0.12 s and a dead time of 0.03 s; the model file has no lag at all
    log, veh = truth_logs / "missing_hydraulic_lag.csv", truth_logs / "missing_hydraulic_lag.vehicle.yaml"
    out = tmp_path / "d.json"
    code = main(["diagnose", str(log), "--vehicle", str(veh), "--by-part", "--quiet", "--json", str(out),
                 "--apply", str(tmp_path / "fixed.yaml")])  # fmt: skip
    assert code == 0, capsys.readouterr().out[-3000:]
    d = json.loads(out.read_text())
    assert d["verdict"] == "confident"
    (hyd,) = [p for p in d["part_verdicts"] if p["subsystem"] == "hydraulics"]
    assert hyd["verdict"] == "confident" and hyd["fits"][0]["hypothesis"] == "hydraulic_lag"
    assert min(hyd["held_out_gains"]) > 100.0  # fitted on either half, it predicts the other far better
    vals = hyd["fits"][0]["values"]
    assert abs(vals["effects.hydraulic_lag.time_constant"] - 0.12) <= 0.15 * 0.12
    assert abs(vals["effects.hydraulic_lag.dead_time"] - 0.03) <= 0.01
    # no other part is blamed, and the whole vehicle claims nothing else
    assert [p["subsystem"] for p in d["part_verdicts"]] == ["hydraulics"]
    assert d["system"] is None or d["system"]["verdict"] in ("consistent", "unexplained")
    fixed = load_vehicle(tmp_path / "fixed.yaml")
    assert fixed.on("hydraulic_lag") and fixed.value("hydraulic_lag", "time_constant") == pytest.approx(
        vals["effects.hydraulic_lag.time_constant"]
    )


def test_a_part_claim_that_does_not_predict_the_other_half_of_the_log_is_not_made(tmp_path, capsys):
    """Issue 17, 5: a confident claim must predict data it was not fitted on. On truthsim's flat-road launch (the
    datasheet car: nothing to find) the powertrain part fails on the truth's shift law, and an engine inertia
    brought it within its floors on the whole log; fitted on either half it predicts the other worse than the
    file's value, so the part is unexplained and nothing is claimed about the car."""
    from truthsim.make_cases import main as make

    make([str(tmp_path), "--short", "--only", "control_launch_flat"])
    out = tmp_path / "d.json"
    log, veh = tmp_path / "control_launch_flat.csv", tmp_path / "control_launch_flat.vehicle.yaml"
    main(["diagnose", str(log), "--vehicle", str(veh), "--by-part", "--quiet", "--json", str(out)])
    d = json.loads(out.read_text())
    (pt,) = [p for p in d["part_verdicts"] if p["subsystem"] == "powertrain"]
    assert pt["verdict"] == "unexplained" and pt["held_out_gains"], pt
    assert min(pt["held_out_gains"]) <= 0.0
    assert d["verdict"] != "confident"
