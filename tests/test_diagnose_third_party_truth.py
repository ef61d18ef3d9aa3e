"""On CommonRoad's multi-body BMW 320i (a third-party truth: its own PAC2002 tyre without the sign(camber) force,
roll, pitch and suspension compliance; truthsim/commonroad.py), driven through the CLI as a user would: a control,
whose vehicle file is the datasheet translated, is consistent, and a CG position 0.15 m wrong in the file is found
(issue 17's done-when: the control consistent, 0 wrong confident claims, on logs our model did not make)."""

from __future__ import annotations

import pytest

from tests.conftest import diagnose_truth_case


def _diagnose(tmp_path, case: str) -> tuple[int, dict]:
    pytest.importorskip("vehiclemodels")
    return diagnose_truth_case(tmp_path, case)


def test_a_step_steer_control_of_a_third_party_car_is_consistent(tmp_path):
    code, d = _diagnose(tmp_path, "cr_control_step")
    assert d["verdict"] == "consistent" and code == 0, d["verdict"]


def test_a_third_party_cars_cg_position_wrong_in_its_file_is_found(tmp_path):
    code, d = _diagnose(tmp_path, "cr_param_cg_position")
    assert d["verdict"] == "confident" and code == 0, d["verdict"]
    best = d["effects"][0]
    assert best["name"] == "body.cg_to_front_axle"
    from vehiclemodels.parameters_vehicle2 import parameters_vehicle2

    truth = parameters_vehicle2().a  # the MB's sprung-mass CG behind the front axle; the file has it + 0.15 m
    assert best["parameters"]["cg_to_front_axle"] == pytest.approx(truth, rel=0.05)
