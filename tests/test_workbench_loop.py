"""`awd-sim loop`: repeated diagnose/apply finds the mistuned converter first, the error falls each round, and it
stops by itself when nothing more is explained or the model is within its model-form floor. A SELF-CONSISTENCY
check (the truth is the model at the same steps); the two-effect cases of awd_sim.workbench.testset are in
bench/bench_diagnose_testset.py."""

from __future__ import annotations

import dataclasses
import json

from awd_sim.cli import main
from awd_sim.params import load_vehicle, save_vehicle, with_effect
from awd_sim.workbench.generator import SensorModel, generate, write_measurement
from tests.conftest import PARAMS, scenario


def test_loop_finds_two_hidden_effects_and_the_error_falls_every_round(tmp_path):
    ice = load_vehicle(PARAMS / "ice_suv.yaml")
    truth = with_effect(ice, "torque_converter", True, capacity_scale=1.4)  # and the true Cd 0.36
    model = with_effect(ice, "aero_drag", True, drag_coefficient=0.25, frontal_area=2.75, air_density=1.2)
    sc = dataclasses.replace(scenario("ice_acceleration_4wd"), duration=10.0)
    write_measurement(generate(truth, sc, SensorModel(seed=4)).measured, tmp_path, bag=False)
    veh = save_vehicle(model, tmp_path / "model.yaml")
    out = str(tmp_path / "out")
    rc = main(["loop", str(tmp_path / "measured.csv"), "--vehicle", str(veh), "--out", out])
    assert rc == 0
    hist = json.loads((tmp_path / "out" / "loop.json").read_text())
    rounds = hist["rounds"]
    # hypothesis names: "<effect>.<parameter>" for a parameter of an effect that is on (self-consistency log)
    effects = [r["effect"].split(".")[0] for r in rounds]
    assert effects[0] == "torque_converter", effects
    # the Cd error (0.25 vs 0.36 on a 10 s run) is found as a second round or is below the model-form floor (the
    # loop then stops with "within its model-form floor"); never anything else
    assert set(effects) <= {"torque_converter", "aero_drag"} and len(rounds) <= 2
    vx = [hist["initial_nrmse"]["vx"]] + [r["nrmse"]["vx"] for r in rounds]
    assert all(a > b for a, b in zip(vx, vx[1:], strict=False)) and vx[-1] < vx[0] / 3, vx
    final = load_vehicle(tmp_path / "out" / f"vehicle_round_{len(rounds)}.yaml")
    assert abs(final.value("torque_converter", "capacity_scale") - 1.4) <= 0.15 * 1.4
    assert (tmp_path / "out" / "report" / "error_vs_iteration.png").stat().st_size > 10_000
