"""Diagnosis part by part on logs of the independent truth (truthsim, written without reading awd_sim): each
failing part's hypotheses are fitted in its own replay on the measured boundary (issue 17, 4 and 7)."""

from __future__ import annotations

import json

import pytest

from awd_sim.cli import main
from awd_sim.params import load_vehicle
from tests.conftest import diagnose_truth_case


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


def test_a_lag_that_only_half_of_the_log_shows_does_not_predict_the_other_half():
    """Issue 17, 5: a claim must predict data it was not fitted on. A hydraulics log whose first half has a lag
    of 0.12 s and whose second half has none: fitted on either half, the lag predicts the other no better than the
    file's value (the test that kept an engine inertia standing in for a foreign shift law from being claimed)."""
    import numpy as np
    import pandas as pd

    from awd_sim.params import with_effect
    from awd_sim.workbench.estimators.hypotheses import hypotheses
    from awd_sim.workbench.estimators.part_diagnosis import held_out_gains
    from awd_sim.workbench.replay.subsystems import replay_subsystem, subsystem

    vehicle = with_effect(load_vehicle("params/ice_suv.yaml"), "hydraulic_lag", False)  # the file: no lag
    t = np.round(np.arange(0.0, 8.0, 0.01), 10)
    cmd = np.where((t % 1.0) < 0.5, 2.0e6, 2.0e5)  # Pa, a step every 0.5 s
    tab = pd.DataFrame({"t": t, "awd_pressure_cmd": cmd})
    lagged = with_effect(vehicle, "hydraulic_lag", True, time_constant=0.12, dead_time=0.0)
    p_lag = replay_subsystem("hydraulics", tab.assign(awd_pressure=0.0), lagged)["awd_pressure"].to_numpy()
    p_none = replay_subsystem("hydraulics", tab.assign(awd_pressure=0.0), vehicle)["awd_pressure"].to_numpy()
    tab["awd_pressure"] = np.where(t < 4.0, p_lag, p_none)
    (lag,) = [h for h in hypotheses(vehicle, only=["hydraulic_lag"]) if h.name == "hydraulic_lag"]
    whole = held_out_gains(subsystem("hydraulics"), tab.assign(awd_pressure=p_lag), vehicle, lag, ["awd_pressure"], {})
    assert min(whole) > 100.0  # a lag the whole log shows carries over both ways
    gains = held_out_gains(subsystem("hydraulics"), tab, vehicle, lag, ["awd_pressure"], {})
    assert gains[0] < -min(whole)  # the first half's lag makes the lag-free second half worse
    assert gains[1] < 0.01 * min(whole)  # the second half finds no lag: the first half predicted as by the file


def test_a_part_lead_that_does_not_carry_over_is_not_claimed_and_the_whole_vehicle_finds_the_yaw_inertia(tmp_path):
    """Issue 17, 4 and 5. CommonRoad's multi-body BMW 320i (a third-party truth; its tyre's sign(camber) force kept,
    a foreign effect) with the model file's yaw inertia 25 % high: the lateral part, on its boundary, fits a rear
    cornering stiffness best, but fitted on one half of the log it does not predict the other half better than the
    yaw inertia does, so the part is ambiguous and the whole vehicle finds the yaw inertia (truth 1792 kg m^2)."""
    pytest.importorskip("vehiclemodels")
    _, d = diagnose_truth_case(tmp_path, "cr_foreign_camber_yaw_inertia", "--by-part")
    (lat,) = [p for p in d["part_verdicts"] if p["subsystem"] == "lateral"]
    assert lat["verdict"] == "ambiguous", lat["verdict"]
    assert set(lat["ambiguous"]) == {"tire.cornering_stiffness_rear", "body.yaw_inertia"}
    assert min(lat["rival_held_out_gains"]) <= 0.0 < min(lat["held_out_gains"])
    best = d["system"]["effects"][0]
    assert d["verdict"] == "confident" and best["name"] == "body.yaw_inertia"
    assert best["parameters"]["yaw_inertia"] == pytest.approx(1792.0, rel=0.15)


def test_a_part_claim_the_whole_log_does_not_confirm_becomes_ambiguous_with_the_systems_pick(tmp_path):
    """Issue 17, 4: the system-level run confirms a part's finding. On the same log the part's rear cornering
    stiffness taken as its confident claim (the carry-over rule above catches it first): the whole-vehicle run,
    weighing it against the part's runners-up on the whole log, confidently prefers the yaw inertia, and the
    part becomes ambiguous between the two with the yaw inertia as the system's pick."""
    import dataclasses

    from awd_sim.workbench.diagnose_hierarchy import _confirmed_by_system
    from awd_sim.workbench.estimators.part_diagnosis import diagnose_part
    from awd_sim.workbench.replay.hierarchy import compare_subsystems
    from awd_sim.workbench.residual.measurement import load_measurement
    from truthsim.make_cases import main as make

    pytest.importorskip("vehiclemodels")
    make([str(tmp_path), "--short", "--only", "cr_foreign_camber_yaw_inertia"])
    meas = load_measurement(tmp_path / "cr_foreign_camber_yaw_inertia.csv")
    veh = load_vehicle(tmp_path / "cr_foreign_camber_yaw_inertia.vehicle.yaml")
    (row,) = [r for r in compare_subsystems(meas, veh) if r.subsystem.name == "lateral"]
    pv = diagnose_part(row, meas, veh)
    assert pv.best.hypothesis.name == "tire.cornering_stiffness_rear"
    claimed = dataclasses.replace(pv, verdict="confident", ambiguous=[], rival_gains=[])
    out = _confirmed_by_system(claimed, meas, veh, 2, {})
    assert out.verdict == "ambiguous" and out.system_pick == "body.yaw_inertia"
    assert out.ambiguous == ["tire.cornering_stiffness_rear", "body.yaw_inertia"]
