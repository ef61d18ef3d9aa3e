"""diagnose/loop on a control run (the model's own output seen through noise): nothing is claimed, loop exits 1,
no per-signal lag is reported; --rank 0 forces the best candidate; candidates with parameters never show
'(no parameter)'."""

from __future__ import annotations

import pytest

from awd_sim.cli import main
from awd_sim.params import load_vehicle
from awd_sim.workbench.cli_format import _candidate_params
from awd_sim.workbench.diagnosis import Candidate
from awd_sim.workbench.generator import SensorModel, generate, write_measurement
from tests.conftest import PARAMS, scenario

VEHICLE = str(PARAMS / "ice_suv.yaml")


@pytest.fixture(scope="module")
def control_csv(tmp_path_factory):
    gen = generate(load_vehicle(VEHICLE), scenario("ice_slalom_4wd", duration=4.0), SensorModel(seed=5))
    return str(write_measurement(gen.measured, tmp_path_factory.mktemp("control"), bag=False)["csv"])


def test_control_run_is_unexplained_with_no_significant_offset_and_rank_0_forces_the_best(
    control_csv, tmp_path, capsys
):
    new = tmp_path / "forced.yaml"
    args = ["diagnose", control_csv, "--vehicle", VEHICLE, "--effects", "road_grade,aero_drag", "--quiet"]
    assert main([*args, "--apply", str(new), "--rank", "0"]) == 0  # consistent (exit 0), written as forced
    out = capsys.readouterr().out
    assert "CONSISTENT" in out  # the model's own output: within the model-form floor, nothing claimed
    assert "no significant offset" in out and "lags the model" not in out
    assert "forced by --rank" in out and new.exists()
    assert main([*args, "--apply", str(tmp_path / "not.yaml")]) == 0  # consistent: without --rank nothing written
    assert not (tmp_path / "not.yaml").exists()


def test_loop_that_explains_nothing_exits_1(control_csv, tmp_path, capsys):
    out = tmp_path / "loop"
    assert main(["loop", control_csv, "--vehicle", VEHICLE, "--out", str(out), "--rounds", "1", "--quiet"]) == 1
    assert "nothing explained in round 1" in capsys.readouterr().out
    assert not (out / "vehicle_round_1.yaml").exists()


def test_an_effect_with_parameters_that_were_not_fitted_shows_them_not_no_parameter():
    c = Candidate("road_grade", ("grade_angle",), False, {"grade_angle": 0.0}, values={"grade_angle": 0.0})
    text = _candidate_params(c, {"grade_angle": "rad"})
    assert "(no parameter)" not in text and "grade_angle=0" in text and "not fitted" in text
    assert _candidate_params(Candidate("load_transfer", (), False, {}), {}) == "(no parameter)"


def test_every_workbench_help_lists_exit_codes(capsys):
    for cmd in ("compare", "diagnose", "loop", "fit"):
        with pytest.raises(SystemExit):
            main([cmd, "--help"])
        text = " ".join(capsys.readouterr().out.split())  # argparse wraps the epilog anywhere
        assert "exit codes: 0" in text and "2 bad input" in text and "--quiet" in text
