"""``awd-sim calibrate`` (the lateral calibration) as a user runs it: on a multi-rate log (channels without a
sample on some rows, as the diagnosis test set writes them) and on a log that is not steered."""

from __future__ import annotations

import json
import math
import warnings

from awd_sim.cli import main
from awd_sim.params import save_vehicle
from awd_sim.table import save_csv
from awd_sim.workbench.testset import cases, make_case


def test_calibrate_on_a_multi_rate_slalom_log_agrees_on_the_understeer_both_ways(tmp_path):
    case = next(c for c in cases() if c.name == "control/slalom")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        made = make_case(case)
    log = save_csv(made.generated.measured, tmp_path / "slalom.csv")
    assert made.generated.measured["steer"].isna().any()  # the multi-rate rows the understeer regression must bridge
    veh = save_vehicle(case.model, tmp_path / "v.yaml")
    out = tmp_path / "cal.json"
    assert main(["calibrate", str(log), "--vehicle", str(veh), "--quiet", "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    (k_stiff, s_stiff), (k_data, s_data) = doc["k_us_from_stiffness"], doc["k_us_from_data"]
    assert all(math.isfinite(x) for x in (k_stiff, s_stiff, k_data, s_data)) and s_data > 0
    # the fitted C_f, C_r and the steady-state regression are two estimates of one understeer gradient
    assert abs(k_stiff - k_data) <= 2.0 * math.hypot(s_stiff, s_data)


def test_calibrate_on_a_log_without_steering_says_it_needs_a_steered_one(tmp_path, capsys):
    case = next(c for c in cases(short=True) if c.name == "aero_drag/coast")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        made = make_case(case)
    log = save_csv(made.generated.measured, tmp_path / "coast.csv")
    veh = save_vehicle(case.model, tmp_path / "v.yaml")
    assert main(["calibrate", str(log), "--vehicle", str(veh), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "coast.csv" in err and "not steered" in err and "--params" in err and "Traceback" not in err
