"""Where it fails, part by part (issue 17, 2-3): each subsystem replayed on the log's measured boundary signals.

The logs come from the test set's truth (awd_sim.workbench.testset: the model at finer steps, a body/tyre variant,
imperfect sensors with noise, scale, bias, 20 ms output latency), each with one effect hidden from the model.
What is asserted is the physics of the hierarchy: a part whose model lacks the effect fails its own replay, and a
part that does not contain it stays consistent, because its boundary inputs are measured, not simulated.
"""

from __future__ import annotations

import json
import warnings

import pytest

from awd_sim.params import save_vehicle
from awd_sim.workbench.generator import write_measurement
from awd_sim.workbench.replay.hierarchy import FLOOR_OK, compare_subsystems
from awd_sim.workbench.replay.subsystems import SUBSYSTEMS, replay_subsystem, replayable, subsystem
from awd_sim.workbench.residual.measurement import measurement_from_table
from awd_sim.workbench.testset import by_name, make_case


@pytest.fixture(scope="module")
def lag_case():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return make_case(by_name("hydraulic_lag/pressure-steps", short=True))


def _status(rows) -> dict[str, str]:
    return {r.subsystem.name: r.status for r in rows}


def test_every_subsystem_declares_canonical_inputs_and_outputs_and_the_hierarchy_reads_components_first():
    levels = [s.level for s in SUBSYSTEMS]
    assert levels == sorted(levels, key=("component", "subsystem", "system").index)
    assert subsystem("hydraulics").inputs == ("awd_pressure_cmd",)
    assert subsystem("hydraulics").outputs == ("awd_pressure",)


def test_a_hidden_hydraulic_lag_fails_the_hydraulics_and_no_other_part(lag_case):
    meas = measurement_from_table(lag_case.generated.measured, "lag")
    model = _status(compare_subsystems(meas, lag_case.case.model))
    assert model["hydraulics"] == "failing"
    assert model["clutch_pack"] == "consistent" and model["powertrain"] == "consistent", model
    assert model["powertrain_in_gear"] == "consistent", model
    assert model["lateral"] in ("consistent", "not excited")
    truth = compare_subsystems(meas, lag_case.case.truth)
    assert all(r.status in ("consistent", "not excited") for r in truth if r.subsystem.level != "system"), [
        (r.subsystem.name, r.worst()) for r in truth
    ]


def test_the_hydraulics_replay_is_the_first_order_lag_of_the_measured_command(lag_case):
    # tau dp/dt = p_cmd(t - T_d) - p: after a step held for 5 tau the pressure is within 1 % of the command
    truth = lag_case.case.truth
    tau = truth.value("hydraulic_lag", "time_constant") + truth.value("hydraulic_lag", "dead_time")
    sim = replay_subsystem("hydraulics", lag_case.generated.measured, truth)
    t = sim["t"].to_numpy()
    p = sim["awd_pressure"].to_numpy()
    # pressure_steps: 2 MPa from 1.5 s to 3.0 s
    i = int((abs(t - (t[0] + 1.5 + 5 * tau))).argmin())
    assert abs(p[i] - 2.0e6) < 0.01 * 2.0e6, p[i]


def test_a_part_whose_boundary_is_not_logged_is_not_testable_and_says_which_signal(lag_case):
    log = lag_case.generated.measured.drop(columns=["awd_pressure_cmd"])
    assert "awd_pressure_cmd" in replayable(subsystem("hydraulics"), log, lag_case.case.model)


def test_compare_prints_the_part_table_first_and_writes_it_to_json_and_the_report(lag_case, tmp_path, capsys):
    from awd_sim.cli import main

    paths = write_measurement(lag_case.generated.measured, tmp_path)
    veh = save_vehicle(lag_case.case.model, tmp_path / "model.yaml")
    out = tmp_path / "cmp.json"
    code = main(["compare", str(paths["csv"]), "--vehicle", str(veh), "--quiet", "--json", str(out),
                 "--report", str(tmp_path / "rep")])  # fmt: skip
    text = capsys.readouterr().out
    assert code == 1
    assert text.index("first failing part: hydraulics") < text.index("the whole vehicle, signal by signal")
    parts = {p["subsystem"]: p for p in json.loads(out.read_text())["subsystems"]}
    assert parts["hydraulics"]["failing_signals"] == ["awd_pressure"]
    assert parts["hydraulics"]["floor_ratio"]["awd_pressure"]["ratio"] > FLOOR_OK
    html = (tmp_path / "rep" / "index.html").read_text()
    assert html.index("Where it fails, part by part") < html.index("Summary (the whole vehicle)")
    assert (tmp_path / "rep" / "part_hydraulics.png").stat().st_size > 1000
