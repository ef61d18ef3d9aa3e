"""A change within a parameter's tolerance is no finding, and a pair must show each change it claims (issue 17:
no wrong confident claim on logs our model did not make). Both on CommonRoad's multi-body BMW 320i (a third-party
truth: its own PAC2002 tyre, roll and pitch) with the package's tyre as it is (``cr_foreign_camber_*``), whose
vehicle file is its datasheet translated: nothing is wrong in it, and the model form differs (the tyre's
sign(camber) terms give ~5 % more yaw gain in a steady turn than the translated stiffnesses)."""

from __future__ import annotations

import pytest

from awd_sim.params import load_vehicle
from awd_sim.workbench.diagnosis.constants import CORNERING_TOLERANCE
from awd_sim.workbench.diagnosis.rules import tolerated
from awd_sim.workbench.estimators.hypotheses import hypotheses
from tests.conftest import diagnose_truth_case


def test_a_cornering_stiffness_within_its_tolerance_is_a_tolerance_not_a_finding(ice):
    (h,) = [h for h in hypotheses(ice) if h.name == "tire.cornering_stiffness_front"]
    c0 = ice.tire.cornering_stiffness_front
    assert tolerated(h, 1.048 * c0) == pytest.approx(0.048)
    assert tolerated(h, (1.0 - CORNERING_TOLERANCE) * c0 * 0.999) is None  # beyond it: a finding may be made
    assert tolerated(h, 0.75 * c0) is None  # the test set's -25 % front stiffness is found


def test_a_step_steer_of_a_third_party_car_whose_file_is_right_claims_no_cornering_stiffness(tmp_path):
    """Before: confident "C_f +4.8 % with the CG position". C_f's best fit is within its tolerance: no finding."""
    pytest.importorskip("vehiclemodels")
    code, d = diagnose_truth_case(tmp_path, "cr_foreign_camber_step")
    assert d["verdict"] != "confident" and code != 0, d["verdict"]
    best = d["effects"][0]
    assert best["name"] == "tire.cornering_stiffness_front"
    change = best["parameters"]["cornering_stiffness_front"] / best["start"]["cornering_stiffness_front"] - 1.0
    assert 0.0 < change <= CORNERING_TOLERANCE  # the third-party tyre's ~5 % more yaw gain, taken up by C_f
    assert not d["pair"].get("applied")


def test_a_pair_that_does_not_show_its_best_members_change_claims_nothing(tmp_path, capsys):
    """CommonRoad's steering sweep (its tyre's sign(camber) force, the file right): the whole vehicle fitted a mass
    19 % low alone (the best) and, better by 24 in the criterion, "that mass with C_f" together; the pair's mass 95 %
    interval holds the file's 1093 kg, so the pair does not show the change and the mass alone compensates for the
    partner: unexplained, and said why."""
    pytest.importorskip("vehiclemodels")
    code, d = diagnose_truth_case(tmp_path, "cr_foreign_camber_sweep")
    assert d["verdict"] == "unexplained" and code != 0, d["verdict"]
    pair, m0 = d["pair"], load_vehicle(tmp_path / "cr_foreign_camber_sweep.vehicle.yaml").body.mass
    assert d["effects"][0]["name"] == "body.mass" and d["effects"][0]["parameters"]["mass"] < 0.85 * m0
    assert pair["names"][0] == "body.mass" and not pair["applied"]
    lo, hi = pair["intervals"]["body.mass"]
    assert lo <= m0 <= hi and "body.mass" in pair["refused"]
    text = capsys.readouterr().out
    assert "the log does not show that change" in text
    # the total is within the floor (one signal is not): no "0 % of the excess over the floor", which has none
    assert "% of the excess over the floor" not in text and "the total is within the floor" in text
