"""Every workbench command answers an unreadable file (binary, not UTF-8, a directory) with exit 2 and a message
naming the file and what was expected, never a traceback."""

from __future__ import annotations

import pytest

from awd_sim.cli import main
from awd_sim.params import load_vehicle
from awd_sim.simulation import simulate
from awd_sim.table import save_csv
from tests.conftest import PARAMS, scenario

VEHICLE = str(PARAMS / "ice_suv.yaml")
COMMANDS = {
    "compare": [],
    "diagnose": [],
    "fit": ["--params", "tire.cornering_stiffness_front"],
    "loop": ["--out", "LOOP_OUT"],
}


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("bad")
    sc = scenario("ice_slalom_4wd", duration=3.0, internal_step=0.001)
    good = save_csv(simulate(load_vehicle(VEHICLE), sc).table, d / "good.csv")
    latin = d / "latin1.csv"
    latin.write_bytes(good.read_bytes().replace(b"vx", "v\u00e9x".encode("latin-1"), 1))
    blob = d / "blob.yaml"
    blob.write_bytes(bytes(range(256)) * 4)
    nonutf = d / "vehicle_latin1.yaml"
    nonutf.write_bytes("# f\u00fcr den Pr\u00fcfstand\n".encode("latin-1") + (PARAMS / "ice_suv.yaml").read_bytes())
    folder = d / "folder.yaml"
    folder.mkdir()
    return {"good": str(good), "latin": str(latin), "blob": str(blob), "nonutf": str(nonutf), "folder": str(folder)}


def _run(cmd, meas, tmp_path, *extra):
    args = [a.replace("LOOP_OUT", str(tmp_path / "loop")) for a in COMMANDS[cmd]]
    return main([cmd, meas, *extra, *args])


@pytest.mark.parametrize("cmd", sorted(COMMANDS))
def test_non_utf8_and_binary_logs_exit_2_naming_the_file(cmd, files, tmp_path, capsys):
    assert _run(cmd, files["latin"], tmp_path, "--vehicle", VEHICLE) == 2
    err = capsys.readouterr().err
    assert "latin1.csv: not UTF-8" in err and "CSV" in err and "Traceback" not in err
    assert _run(cmd, files["blob"], tmp_path, "--vehicle", VEHICLE) == 2
    assert "blob.yaml: binary file" in capsys.readouterr().err


@pytest.mark.parametrize("cmd", sorted(COMMANDS))
def test_unreadable_vehicle_files_exit_2_naming_the_file(cmd, files, tmp_path, capsys):
    for key, text in (("nonutf", "not UTF-8"), ("blob", "binary file"), ("folder", "is a directory")):
        assert _run(cmd, files["good"], tmp_path, "--vehicle", files[key]) == 2
        err = capsys.readouterr().err
        assert f"{files[key]}: {text}" in err and "params file" in err


def test_unreadable_thresholds_file_exits_2_naming_the_file(files, tmp_path, capsys):
    for key, text in (("blob", "binary file"), ("folder", "is a directory")):
        assert main(["compare", files["good"], "--vehicle", VEHICLE, "--thresholds", files[key]]) == 2
        err = capsys.readouterr().err
        assert f"{files[key]}: {text}" in err and "thresholds file" in err


def test_json_output_path_that_is_a_directory_exits_2(files, capsys):
    assert main(["compare", files["good"], "--vehicle", VEHICLE, "--json", files["folder"]]) == 2
    assert files["folder"] in capsys.readouterr().err


def test_log_whose_vx_has_no_samples_fails_with_exit_1_and_says_no_data(files, tmp_path, capsys):
    import pandas as pd

    tab = pd.read_csv(files["good"])
    tab["vx"] = float("nan")
    p = tmp_path / "no_vx.csv"
    tab.to_csv(p, index=False)
    report = tmp_path / "report"
    assert main(["compare", str(p), "--vehicle", VEHICLE, "--report", str(report)]) == 1
    out = capsys.readouterr().out
    vx_line = next(line for line in out.splitlines() if line.startswith("vx "))
    assert "no data" in vx_line and "FAIL (required signal)" in vx_line and "PASS" not in vx_line
    assert "required signal(s) without data: vx" in next(ln for ln in out.splitlines() if ln.startswith("overall:"))
    html = (report / "index.html").read_text()
    assert "no data" in html and "yes: FAIL" in html


def test_a_passing_report_lists_no_failing_windows(files, tmp_path, capsys):
    report = tmp_path / "report"
    assert main(["compare", files["good"], "--vehicle", VEHICLE, "--report", str(report)]) == 0
    html = (report / "index.html").read_text()
    assert "None: no signal fails." in html
    assert "<h2>Failing time windows (of the failing signals)</h2>\n<table" not in html
