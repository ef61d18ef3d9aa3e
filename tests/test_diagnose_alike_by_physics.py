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
