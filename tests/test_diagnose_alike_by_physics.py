"""Rolling resistance and a grade are one constant force once the car rolls: a log without a roll-away (standstill,
brakes and throttle released) or a run in both directions cannot separate them, whatever the criterion gap a
model-form difference at the launch leaves (issue 17: truthsim's alike pair, written without reading awd_sim)."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from awd_sim.cli import main
from awd_sim.workbench.verdict import ROLL_AWAY_S, separable_on

PAIR = {"rolling_resistance.coefficient", "road_grade"}


def _table(vx: np.ndarray, brake: np.ndarray, yaw: np.ndarray | None = None) -> pd.DataFrame:
    t = np.arange(len(vx)) * 0.01
    tab = pd.DataFrame({"t": t, "vx": vx, "brake": brake, "throttle": np.zeros_like(vx)})
    if yaw is not None:
        tab["yaw"] = yaw
    return tab


def test_a_launch_from_held_brakes_does_not_separate_a_grade_from_rolling_resistance():
    vx = np.r_[np.zeros(100), np.linspace(0, 10, 400)]
    assert not separable_on(PAIR, _table(vx, np.r_[np.full(100, 0.6), np.zeros(400)]))


def test_a_roll_away_or_a_run_both_ways_separates_them():
    n_still = int(ROLL_AWAY_S / 0.01) + 5
    vx = np.r_[np.zeros(n_still), np.linspace(0, 10, 400)]
    assert separable_on(PAIR, _table(vx, np.zeros(len(vx))))  # standstill, brakes released
    vx = np.full(600, 10.0)
    assert separable_on(PAIR, _table(vx, np.zeros(600), yaw=np.linspace(0, np.pi, 600)))  # a U-turn
    assert separable_on({"aero_drag.drag_coefficient", "road_grade"}, _table(vx, np.zeros(600)))  # another pair


@pytest.fixture(scope="module")
def truth_logs(tmp_path_factory):
    from truthsim.make_cases import main as make

    out = tmp_path_factory.mktemp("truthsim")
    make([str(out), "--short", "--only", "alike_grade"])
    return out


def test_a_grade_on_a_launch_is_ambiguous_with_rolling_resistance_through_the_cli(truth_logs, tmp_path):
    # truth: a 3 % uphill grade the vehicle file does not know; the model's best fit was rolling resistance
    # 0.0446, 25 ahead of the grade in the criterion (a model-form difference at the brake release)
    out = tmp_path / "d.json"
    log, veh = truth_logs / "alike_grade.csv", truth_logs / "alike_grade.vehicle.yaml"
    code = main(["diagnose", str(log), "--vehicle", str(veh), "--quiet", "--json", str(out)])
    d = json.loads(out.read_text())
    assert code == 1 and d["verdict"] == "ambiguous"
    assert set(d["ambiguous"]) == PAIR and "roll-away" in d["separating_manoeuvre"]


def test_two_fits_that_predict_the_same_to_a_tenth_of_the_floor_are_alike_whatever_their_gap():
    from awd_sim.workbench.verdict import ALIKE_SHARE, indistinguishable

    n_eff = 400.0  # per signal: the floor limit is 1 + 3 sqrt(2 / 400) = 1.21
    assert indistinguishable({"vx": (0.0024, n_eff), "ax": (0.001, n_eff)})
    assert not indistinguishable({"vx": (0.0024, n_eff), "ax": (0.066, n_eff)})  # one signal tells them apart
    assert not indistinguishable({"vx": (2.0 * ALIKE_SHARE, n_eff)})


@pytest.fixture(scope="module")
def road_load_logs(tmp_path_factory):
    from truthsim.make_cases import main as make

    out = tmp_path_factory.mktemp("truthsim_road_load")
    make([str(out), "--short", "--only", "foreign_rear_drag", "missing_aero_drag"])
    return out


def _diagnosed(logs, case: str, tmp_path) -> tuple[int, dict]:
    out = tmp_path / f"{case}.json"
    log, veh = logs / f"{case}.csv", logs / f"{case}.vehicle.yaml"
    code = main(["diagnose", str(log), "--vehicle", str(veh), "--quiet", "--json", str(out)])
    return code, json.loads(out.read_text())


def test_a_foreign_driveline_drag_on_a_narrow_speed_coast_is_not_claimed_as_aero_drag(road_load_logs, tmp_path):
    """truthsim's rear-axle drag 10 N m + 0.25 N m s/rad (no such effect in the catalogue) on a coast at 18-20 m/s.
    Before: confident "drag coefficient 24 % low" (0.473 for the truth's 0.36), 43 ahead of rolling resistance in
    the criterion, though the two fits differ by 0.0024 of the floor: ambiguous now, and the named manoeuvre is the
    one that separates v^2 from a constant force."""
    code, d = _diagnosed(road_load_logs, "foreign_rear_drag", tmp_path)
    assert code == 1 and d["verdict"] == "ambiguous", d["verdict"]
    assert {"aero_drag.drag_coefficient", "rolling_resistance.coefficient"} <= set(d["ambiguous"])
    assert "two speeds" in d["separating_manoeuvre"]


def test_a_missing_aero_drag_whose_fit_differs_from_rolling_resistance_is_still_found(road_load_logs, tmp_path):
    """The same rule on truthsim's car without aero drag at 25-29 m/s: the rolling-resistance fit differs from the
    drag's by 0.38 of the floor (not alike), so the drag is claimed, within 15 % of the truth."""
    code, d = _diagnosed(road_load_logs, "missing_aero_drag", tmp_path)
    assert code == 0 and d["verdict"] == "confident", d["verdict"]
    best = d["effects"][0]
    assert best["name"] == "aero_drag"
    assert best["parameters"]["drag_coefficient"] == pytest.approx(0.36, rel=0.15)
