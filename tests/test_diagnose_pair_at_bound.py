"""A pair whose member is fitted at its bound is not applied (it wants a value outside its range and stands in for
something else), on a log of CommonRoad's multi-body model (a third-party truth, its tyre with the sign(camber)
force): the file's rear cornering stiffness is 20 % low; fitted alone it comes out at the truth's value, and paired
with the mass the mass went to its lower bound (0.8 x the file's) and the pair was claimed."""

from __future__ import annotations

from tests.conftest import diagnose_truth_case

CASE = "cr_foreign_camber_cornering_stiffness_rear"


def test_a_pair_with_the_mass_at_its_bound_is_not_claimed(tmp_path, capsys):
    _, d = diagnose_truth_case(tmp_path, CASE)
    assert not d["pair"].get("applied"), d["pair"]
    rear = next(e for e in d["effects"] if e["name"] == "tire.cornering_stiffness_rear")
    assert abs(rear["parameters"]["cornering_stiffness_rear"] / 1.068e5 - 1.0) < 0.05  # alone: the truth's value
    if d["verdict"] == "confident":
        assert d["effects"][0]["name"] == "tire.cornering_stiffness_rear"
