"""Test conditions travel with the log, not in the vehicle file (issue 17, 6)."""

from __future__ import annotations

import json

import pytest

from awd_sim.cli import main
from awd_sim.params import ParamsError, load_vehicle
from awd_sim.workbench.replay.conditions import apply_conditions, load_conditions, remove_conditions, sidecar_for
from tests.conftest import PARAMS


def _write(path, text: str):
    path.write_text(text)
    return path


def test_a_sidecar_sets_road_friction_grade_payload_and_air_density_and_comes_off_again(tmp_path):
    ice = load_vehicle(PARAMS / "ice_suv.yaml")
    c = load_conditions(_write(tmp_path / "c.yaml", "conditions: {road_friction: 0.4, grade_angle: 0.03, "
                               "payload: 150.0, air_density: 1.1}\n"))  # fmt: skip
    v = apply_conditions(ice, c)
    assert v.tire.peak_friction == 0.4 and v.on("road_grade") and v.value("road_grade", "grade_angle") == 0.03
    assert v.body.mass == ice.body.mass + 150.0 and v.value("aero_drag", "air_density") == 1.1
    back = remove_conditions(v, ice, c)
    assert back.tire.peak_friction == ice.tire.peak_friction and not back.on("road_grade")
    assert back.body.mass == ice.body.mass and back.value("aero_drag", "air_density") == 1.2


@pytest.mark.parametrize(
    "text, key",
    [("conditions: {road_friction: 3.0}\n", "conditions.road_friction"),
     ("conditions: {mu: 0.4}\n", "conditions.mu"),
     ("road_friction: 0.4\n", "conditions")],
)  # fmt: skip
def test_a_bad_conditions_file_names_the_file_and_the_key(tmp_path, text, key):
    path = _write(tmp_path / "run.conditions.yaml", text)
    with pytest.raises(ParamsError, match=key):
        load_conditions(path)


def test_compare_replays_a_low_friction_log_on_its_road_from_the_sidecar(tmp_path, capsys):
    # the independent truth (truthsim) launches on mu 0.4; the vehicle file is the dry-road car
    from truthsim.make_cases import main as make

    make([str(tmp_path), "--short", "--only", "control_low_mu"])
    log = tmp_path / "control_low_mu.csv"
    assert sidecar_for(log).is_file()
    veh = tmp_path / "control_low_mu.vehicle.yaml"

    def slip_rmse(*extra) -> float:
        out = tmp_path / "cmp.json"
        main(["compare", str(log), "--vehicle", str(veh), "--quiet", "--json", str(out), *extra])
        sig = json.loads(out.read_text())["signals"]
        return max(sig[f"wheel_slip_{w}"]["rmse"] for w in ("fl", "fr", "rl", "rr"))

    with_sidecar = slip_rmse()
    assert "conditions" in capsys.readouterr().out
    dry = slip_rmse("--conditions", str(_write(tmp_path / "dry.yaml", "conditions: {road_friction: 1.0}\n")))
    # a 0.27 g launch stays below both roads' limits, but the wheels slip as the surface says: on the logged
    # mu 0.4 the model's slips are closer to the log's than on a dry road (measured 0.037 vs 0.060)
    assert with_sidecar < 0.8 * dry, (with_sidecar, dry)


def test_a_surveyed_grade_is_not_a_hypothesis_and_never_reaches_the_vehicle_file(ice, tmp_path):
    """A grade the log's sidecar states is measured, not diagnosed: no road_grade hypothesis on that log, and a
    vehicle written after it carries neither the grade nor the mark."""
    from awd_sim.params import load_vehicle, save_vehicle
    from awd_sim.workbench.estimators.hypotheses import hypotheses
    from awd_sim.workbench.replay.conditions import Conditions, apply_conditions, remove_conditions

    cond = Conditions(grade_angle=0.0)
    on_log = apply_conditions(ice, cond)
    assert not [h for h in hypotheses(on_log) if h.name.startswith("road_grade")]
    assert [h for h in hypotheses(ice) if h.name.startswith("road_grade")]
    back = remove_conditions(on_log, ice, cond)
    assert back.stated == () and back.on("road_grade") == ice.on("road_grade")
    assert load_vehicle(save_vehicle(back, tmp_path / "v.yaml")).stated == ()
