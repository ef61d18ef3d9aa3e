"""The powertrain replayed in the logged gear (issue 17, 2: "optionally with the logged gear as an input"): the
shift schedule's decisions are taken from the log, so a schedule that differs from the car's no longer shows as an
engine, converter or shift-execution fault, and the part table says which of the two fails."""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest

from awd_sim.params import load_scenario, load_vehicle
from awd_sim.simulation import simulate
from awd_sim.workbench.estimators.hypotheses import set_value
from awd_sim.workbench.replay.hierarchy import compare_subsystems
from awd_sim.workbench.replay.subsystems import replay_subsystem
from awd_sim.workbench.residual.measurement import measurement_from_table
from awd_sim.workbench.testset import by_name, make_case
from tests.conftest import diagnose_truth_case


def _with_gear_signal(v, convention: str):
    tr = dataclasses.replace(v.ice.transmission, gear_signal=convention)
    return dataclasses.replace(v, ice=dataclasses.replace(v.ice, transmission=tr))


@pytest.mark.parametrize("convention", ["engaged", "target"])
def test_in_its_logged_gear_the_powertrain_replays_the_models_own_run_bit_for_bit(convention):
    """Whether the gear signal reports a shift's target from its start or the engaged gear from its end, each
    shift begins at the step the model's own run began it (the 1-2 and 2-3 upshifts of a full-throttle launch)."""
    v = _with_gear_signal(load_vehicle("params/ice_suv.yaml"), convention)
    log = simulate(v, load_scenario("params/scenarios/ice_acceleration_4wd.yaml")).table
    assert np.count_nonzero(np.diff(log["gear"].to_numpy())) == 2
    r = replay_subsystem("powertrain_in_gear", log, v)
    assert np.array_equal(r["engine_speed"].to_numpy(), log["engine_speed"].to_numpy())


def test_a_shift_schedule_20_percent_late_moves_the_scheduled_replay_but_not_the_one_in_the_logged_gear():
    v = load_vehicle("params/ice_suv.yaml")
    log = simulate(v, load_scenario("params/scenarios/ice_acceleration_4wd.yaml")).table
    late = set_value(v, "ice.transmission.shift_speed_scale", 1.2)
    we = log["engine_speed"].to_numpy()
    sched = replay_subsystem("powertrain", log, late)["engine_speed"].to_numpy()
    in_gear = replay_subsystem("powertrain_in_gear", log, late)["engine_speed"].to_numpy()
    assert np.sqrt(np.mean((sched - we) ** 2)) > 50.0  # [rad/s] each upshift ~20 % of the speed late
    assert np.array_equal(in_gear, we)  # the schedule is not in this replay at all


def test_the_part_table_names_the_schedule_not_the_engine_when_only_the_schedule_is_wrong():
    """The test set's control launch (the model's truth variant, sensor noise, scale errors and latency); the model
    file's shift speeds 15 % high: the powertrain fails its replay, the powertrain in the logged gear does not."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        made = make_case(by_name("control/accel", short=True))
    meas = measurement_from_table(made.generated.measured, "control")
    late = set_value(made.case.model, "ice.transmission.shift_speed_scale", 1.15)
    status = {r.subsystem.name: r.status for r in compare_subsystems(meas, late)}
    assert status["powertrain"] == "failing" and status["powertrain_in_gear"] == "consistent", status
    right = {r.subsystem.name: r.status for r in compare_subsystems(meas, made.case.model)}
    assert right["powertrain"] == right["powertrain_in_gear"] == "consistent", right


def test_an_independent_truths_longer_shift_is_found_in_the_logged_gear(tmp_path):
    """truthsim's launch (its own TCU, converter and shift law: a ratio blend, the gear reported at a shift's
    start) with a shift time of 0.6 s for the model file's 0.4: with the schedule in the replay no hypothesis
    explains the powertrain (its shift points and the shift law's error mix); in the logged gear the shift time
    is found within 15 %, through the CLI (diagnose --by-part)."""
    _, d = diagnose_truth_case(tmp_path, "param_shift_dynamics", "--by-part")
    parts = {p["subsystem"]: p for p in d["part_verdicts"]}
    in_gear = parts["powertrain_in_gear"]
    assert in_gear["verdict"] == "confident", in_gear["verdict"]
    best = in_gear["fits"][0]
    assert best["hypothesis"] == "shift_dynamics.shift_time"
    assert best["values"]["effects.shift_dynamics.shift_time"] == pytest.approx(0.6, rel=0.15)
