"""One output option across calibrate's modes (--apply; --out a deprecated alias) and no Python hints in CLI text."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import pytest

from awd_sim import cli
from awd_sim.workbench.diagnosis import Diagnosis, apply

ROOT = Path(__file__).resolve().parent.parent
VEHICLE = str(ROOT / "params" / "ice_suv.yaml")


def test_calibrate_help_names_apply_for_both_modes_and_out_as_its_deprecated_alias(capsys):
    with pytest.raises(SystemExit):
        cli.main(["calibrate", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "--apply NEW_PARAMS write the calibrated vehicle file to NEW_PARAMS (both modes)" in text
    assert "--out NEW_PARAMS deprecated alias of --apply" in text


def test_calibrate_out_still_works_but_warns_that_it_is_deprecated(tmp_path, capsys):
    missing = str(tmp_path / "missing.csv")  # the run stops at the input check, after the option is read
    code = cli.main(["calibrate", missing, "--vehicle", VEHICLE, "--params", "body.mass", "--out", "x.yaml"])
    err = capsys.readouterr().err
    assert code == 2
    assert "warning: calibrate --out is deprecated; use --apply NEW_PARAMS" in err
    assert "missing.csv" in err


def test_calibrate_out_and_apply_naming_two_files_is_one_line_of_bad_input(tmp_path, capsys):
    code = cli.main(["calibrate", "m.csv", "--vehicle", VEHICLE, "--out", "a.yaml", "--apply", "b.yaml"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert "--out a.yaml and --apply b.yaml name two files" in err[0]


def test_apply_of_an_unexplained_diagnosis_says_so_without_a_python_hint():
    diag = Diagnosis(
        signals={}, time_offset=0.0, effects=[SimpleNamespace(name="aero_drag")], unexplained=True, threshold=0.0,
        baseline_ssr=0.0, used_signals=[], residual_signature={}, confirmed={}, n_simulations=0, verdict="ambiguous",
    )  # fmt: skip
    with pytest.raises(ValueError) as err:
        apply(diag, vehicle=None)
    assert "ambiguous, not confident" in str(err.value) and "aero_drag" in str(err.value)
    assert "force" not in str(err.value)
