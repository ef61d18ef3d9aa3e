"""The worked example of docs/VALIDATION.md stays runnable and keeps its claims: on a case of the diagnosis test set
(truth at finer steps with a tyre/body variant, sensor errors; SHORT=1 CI lengths) calibrate -> compare ->
diagnose -> apply -> compare names the model's 25 % too high rear cornering stiffness and the error falls."""

from __future__ import annotations

import json
import os
import subprocess
import sys

from tests.conftest import ROOT


def test_validation_loop_example_names_the_wrong_rear_cornering_stiffness_and_the_error_falls(tmp_path):
    env = dict(os.environ, PY=sys.executable, PYTHONPATH=str(ROOT), SHORT="1")
    out = tmp_path / "validation"
    proc = subprocess.run(
        [str(ROOT / "examples" / "validation_loop.sh"), str(out)], cwd=ROOT, env=env, capture_output=True, text=True
    )
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    truth = json.loads((out / "truth.json").read_text())
    cal = json.loads((out / "calibration.json").read_text())
    assert abs(cal["params"]["body.mass"] - truth["truth_mass"]) < 0.02 * truth["truth_mass"]
    diag = json.loads((out / "diagnosis.json").read_text())
    best = diag["effects"][0]
    assert diag["verdict"] == "confident" and best["name"] == "tire.cornering_stiffness_rear", diag["verdict"]
    true_cr = truth["expected"][0]["value"]
    assert abs(best["parameters"]["cornering_stiffness_rear"] - true_cr) < 0.15 * true_cr
    before = json.loads((out / "before.json").read_text())["signals"]
    after = json.loads((out / "after.json").read_text())["signals"]
    for s in ("ay", "yaw_rate"):
        assert after[s]["nrmse"] < before[s]["nrmse"] / 3, (s, before[s]["nrmse"], after[s]["nrmse"])
