"""The verdict when the starting model is within its floor, on logs of the independent truth (truthsim, written
without reading awd_sim; issue 17, 5): a clear hit is claimed, a lead that lives in a part failing on its own
boundary, or that model-form error at the floor could cause, is not."""

from __future__ import annotations

import json

import pytest

from awd_sim.cli import main


@pytest.fixture(scope="module")
def truth_logs(tmp_path_factory):
    from truthsim.make_cases import main as make

    out = tmp_path_factory.mktemp("truthsim")
    for case in ("control_rolling_4th", "control_low_mu", "missing_tire_relaxation", "control_launch_flat"):
        make([str(out), "--short", "--only", case])
    return out


def _diagnose(truth_logs, tmp_path, case: str) -> tuple[int, dict]:
    out = tmp_path / f"{case}.json"
    log, veh = truth_logs / f"{case}.csv", truth_logs / f"{case}.vehicle.yaml"
    code = main(["diagnose", str(log), "--vehicle", str(veh), "--quiet", "--json", str(out)])
    return code, json.loads(out.read_text())


def test_a_missing_tyre_relaxation_within_the_floor_is_claimed(truth_logs, tmp_path):
    code, d = _diagnose(truth_logs, tmp_path, "missing_tire_relaxation")
    assert code == 0 and d["verdict"] == "confident" and d["start_within_floor"]
    best = d["effects"][0]
    assert best["name"] == "tire_relaxation"  # the missing effect switched on
    assert abs(best["parameters"]["relaxation_length_lat"] - 0.6) <= 0.15 * 0.6  # truth 0.6 m


def test_the_rolling_control_is_consistent_although_its_powertrain_part_fails(truth_logs, tmp_path):
    # the truth's shift and lock-up law differed from the model's: a converter capacity 1.22 led by 16 in the
    # criterion with the start at 0.12 of its floor, the powertrain part failing on its own boundary (4 floors)
    code, d = _diagnose(truth_logs, tmp_path, "control_rolling_4th")
    assert code == 0 and d["verdict"] == "consistent", d["verdict"]


def test_the_low_mu_control_is_consistent(truth_logs, tmp_path):
    # a return-spring preload 2148 N for 1500 led the criterion: 648 N from the start, its model-form bound 474 N
    code, d = _diagnose(truth_logs, tmp_path, "control_low_mu")
    assert code == 0 and d["verdict"] == "consistent", d["verdict"]


def test_a_control_whose_best_fit_cannot_pin_its_size_is_consistent(truth_logs, tmp_path):
    # the flat-road launch: "driveline compliance missing, stiffness 4590 N m/rad" led the criterion with a 95 %
    # statistical sd of 4132 N m/rad: a size the log does not pin is no finding (rules._pinned)
    code, d = _diagnose(truth_logs, tmp_path, "control_launch_flat")
    assert code == 0 and d["verdict"] == "consistent", d["verdict"]
