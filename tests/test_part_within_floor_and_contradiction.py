"""A part within its floors still holds a finding, and a whole-vehicle claim its part contradicts is not made
(issue 17, 4 and 5), on truthsim's lag + dead time + return spring log (truth tau 0.10 s, dead time 0.04 s, preload
2600 N; the model file 0.06 s, 0.02 s, 1500 N). truthsim was written without reading awd_sim."""

from __future__ import annotations

import json

import pytest

from awd_sim.cli import main
from awd_sim.params import load_vehicle
from awd_sim.workbench.estimators.hypotheses import hypotheses
from awd_sim.workbench.estimators.part_diagnosis import FLOOR_TIGHT, diagnose_part, joint
from awd_sim.workbench.replay.hierarchy import compare_subsystems
from awd_sim.workbench.residual.measurement import load_measurement
from tests.conftest import diagnose_truth_case

CASE = "two_effect_lag_spring"


@pytest.fixture(scope="module")
def case(tmp_path_factory):
    from truthsim.make_cases import main as make

    out = tmp_path_factory.mktemp("truthsim")
    make([str(out), "--short", "--only", CASE])
    return out / f"{CASE}.csv", out / f"{CASE}.vehicle.yaml"


def test_joint_hypothesis_sets_every_parameter_of_both(ice):
    hs = {h.name: h for h in hypotheses(ice)}
    a, b = hs["hydraulic_lag.time_constant"], hs["hydraulic_lag.dead_time"]
    j = joint(a, b)
    veh = j.vehicle(ice, [0.11, 0.045])
    assert veh.value("hydraulic_lag", "time_constant") == 0.11 and veh.value("hydraulic_lag", "dead_time") == 0.045
    assert set(j.observables) == set(a.observables) | set(b.observables)


def test_hydraulics_within_its_floors_is_explained_by_time_constant_and_dead_time_together(case):
    log, veh_file = case
    meas, veh = load_measurement(log), load_vehicle(veh_file)
    (row,) = [r for r in compare_subsystems(meas, veh) if r.subsystem.name == "hydraulics"]
    assert row.status == "consistent" and row.worst()[1] > FLOOR_TIGHT  # within 3 floors, not within 1
    pv = diagnose_part(row, meas, veh)
    assert pv.verdict == "confident", pv.text()
    vals = pv.best.values
    # each alone takes up the other: tau alone 0.12 s, dead time alone 0.064 s; together the truth's values
    assert vals["effects.hydraulic_lag.time_constant"] == pytest.approx(0.10, rel=0.05)
    assert vals["effects.hydraulic_lag.dead_time"] == pytest.approx(0.04, rel=0.10)
    assert pv.best.worst <= FLOOR_TIGHT and min(pv.held_out) > 0.0


def test_whole_vehicle_dead_time_alone_is_not_claimed_when_the_hydraulics_part_says_otherwise(case, tmp_path, capsys):
    # the whole vehicle once claimed "dead time 0.098 s" alone; with the truth's shift form in the model its lead
    # over the time constant is 6.5 in the criterion, so the log itself leaves them ambiguous; the part check that
    # caught it is asserted directly below
    log, veh_file = case
    out = tmp_path / "d.json"
    code = main(["diagnose", str(log), "--vehicle", str(veh_file), "--quiet", "--json", str(out)])
    d = json.loads(out.read_text())
    text = capsys.readouterr().out
    assert d["verdict"] == "ambiguous", text[-2000:]
    assert code != 0
    assert "hydraulic_lag.dead_time" in d["ambiguous"] and "hydraulic_lag.time_constant" in d["ambiguous"]


def test_a_dead_time_alone_is_contradicted_by_the_hydraulics_part_explained_by_both(case):
    from awd_sim.workbench.diagnosis.part_check import part_contradiction

    log, veh_file = case
    pc = part_contradiction(load_measurement(log), load_vehicle(veh_file), ["hydraulic_lag.dead_time"])
    assert pc["kind"] == "contradicted" and pc["part"] == "hydraulics", pc
    assert set(pc["found"]) == {"hydraulic_lag.time_constant", "hydraulic_lag.dead_time"}
    assert pc["values"]["effects.hydraulic_lag.time_constant"] == pytest.approx(0.10, rel=0.05)


def test_by_part_finds_the_lag_in_the_hydraulics_although_the_part_is_within_its_floors(case, tmp_path):
    log, veh_file = case
    out = tmp_path / "d.json"
    main(["diagnose", str(log), "--vehicle", str(veh_file), "--by-part", "--quiet", "--json", str(out)])
    d = json.loads(out.read_text())
    (hyd,) = [p for p in d["part_verdicts"] if p["subsystem"] == "hydraulics"]
    assert hyd["verdict"] == "confident"
    vals = hyd["fits"][0]["values"]
    assert vals["effects.hydraulic_lag.time_constant"] == pytest.approx(0.10, rel=0.05)
    assert vals["effects.hydraulic_lag.dead_time"] == pytest.approx(0.04, rel=0.10)


def test_a_part_that_cannot_separate_two_hypotheses_leaves_them_to_the_whole_vehicle(tmp_path):
    """truthsim's road friction 0.85 (model file 1.0) on a slalom with a launch: on the lateral part's boundary
    (steer and measured vx) a road friction and a lateral friction scale explain it alike; the whole log (the
    longitudinal slip too) separates them, so both stay in the whole-vehicle search and the road friction is found."""
    _, d = diagnose_truth_case(tmp_path, "param_peak_friction", "--by-part")
    (lat,) = [p for p in d["part_verdicts"] if p["subsystem"] == "lateral"]
    assert lat["verdict"] == "ambiguous"
    assert {"tire.peak_friction", "tire_lateral_saturation.lateral_friction_scale"} <= set(lat["ambiguous"])
    assert "ay" not in d["excluded_signals"]  # an ambiguous part is explained: its outputs stay
    best = d["system"]["effects"][0]
    assert d["system"]["verdict"] == "confident" and best["name"] == "tire.peak_friction", d["system"]["verdict"]
    assert best["parameters"]["peak_friction"] == pytest.approx(0.85, rel=0.05)


def test_a_whole_vehicle_claim_its_observing_part_does_not_support_is_not_made(tmp_path):
    """truthsim's rolling 4th-gear control at full length (the datasheet car: nothing to find) with a vehicle file
    that leaves out the truth's shift form (no torque phase, a linear speed blend, a lock-up waiting for speed ratio
    0.9): the whole vehicle took up the two shift and lock-up laws with a converter capacity, its evidence mostly on
    engine_speed, the output of the powertrain parts; fitted in the smallest of them on its measured boundary (the
    powertrain in the logged gear: throttle, wheel speeds and gear in) the same hypothesis gains little over the
    file's value (0.1; 2.4 in the powertrain part with its own schedule), so the claim is unsupported: unexplained.
    With the file as truthsim states its shift form, the control is consistent."""
    from truthsim.make_cases import main as make

    make([str(tmp_path), "--only", "control_rolling_4th"])
    out = tmp_path / "d.json"
    log, veh = tmp_path / "control_rolling_4th.csv", tmp_path / "control_rolling_4th.vehicle.yaml"
    main(["diagnose", str(log), "--vehicle", str(veh), "--quiet", "--json", str(out)])
    assert json.loads(out.read_text())["verdict"] == "consistent"
    text = veh.read_text().replace("torque_phase_time: 0.08", "torque_phase_time: 0.0")
    text = text.replace("speed_blend: 1.0", "speed_blend: 0.0")
    old = tmp_path / "old_form.vehicle.yaml"
    old.write_text(text.replace("lockup_gear: 3", "lockup_gear: 3\n          lockup_min_speed_ratio: 0.9"))
    main(["diagnose", str(log), "--vehicle", str(old), "--quiet", "--json", str(out)])
    d = json.loads(out.read_text())
    assert d["verdict"] == "unexplained", d["effects"][0]
    pc = d["part_check"]
    assert pc["kind"] == "unsupported" and pc["part"] == "powertrain_in_gear", pc
    assert pc["gain"] < 10.0 and pc["observed_share"] >= 0.5


def test_a_claim_its_part_cannot_tell_from_another_is_ambiguous_naming_both(tmp_path):
    """CommonRoad's multi-body BMW 320i (a third-party truth, not our model; its tyre's sign(camber) force kept, a
    foreign effect) on steer steps, the model file's CG 0.15 m further back than the truth's: the whole vehicle
    took a rear cornering stiffness 17 % high (C_r leads the CG position by 12.6). The lateral part, replayed on
    its measured boundary (steer and vx in), explains ay, yaw_rate and vy by either alike, and those carry most
    of the claim's evidence (62 %): the claim is not confident, both are named."""
    pytest.importorskip("vehiclemodels")
    code, d = diagnose_truth_case(tmp_path, "cr_foreign_camber_cg_position")
    assert code == 1 and d["verdict"] == "ambiguous", d["verdict"]
    assert {"tire.cornering_stiffness_rear", "body.cg_to_front_axle"} <= set(d["ambiguous"])
    pc = d["part_check"]
    assert pc["kind"] == "alike" and pc["part"] == "lateral" and "body.cg_to_front_axle" in pc["found"]
    assert pc["observed_share"] >= 0.5


def test_a_part_lead_that_does_not_carry_over_to_the_other_half_is_ambiguous_and_not_claimed(tmp_path):
    """The same CommonRoad log at full length (steer steps for 20 s): the lateral part takes the rear cornering
    stiffness ahead of the CG position on the whole log, and the whole vehicle once claimed it (C_r +21 %, a false
    claim: the file's error is the CG). Fitted on either half, C_r must predict the other half better than the CG
    position fitted on the same half; on the second half it does not, so the part is ambiguous between the two and
    the whole vehicle names both instead of claiming C_r."""
    pytest.importorskip("vehiclemodels")
    code, d = diagnose_truth_case(tmp_path, "cr_foreign_camber_cg_position", short=False)
    assert d["verdict"] != "confident", d["effects"][0]
    meas = load_measurement(tmp_path / "cr_foreign_camber_cg_position.csv")
    veh = load_vehicle(tmp_path / "cr_foreign_camber_cg_position.vehicle.yaml")
    (row,) = [r for r in compare_subsystems(meas, veh) if r.subsystem.name == "lateral"]
    pv = diagnose_part(row, meas, veh)
    assert pv.verdict == "ambiguous", pv.text()
    assert set(pv.ambiguous) == {"tire.cornering_stiffness_rear", "body.cg_to_front_axle"}
    assert len(pv.rival_gains) == 2 and min(pv.rival_gains) <= 0.0 < min(pv.held_out), pv.text()
