"""Strict input (issue 20): a duplicate YAML key, a name that is a path, a file that is not a regular file or is
too large, too deep a nesting are one-line errors naming the file (exit 2, no traceback), refused before reading
where reading could block or take minutes."""

from __future__ import annotations

import os
import threading
import time

import pytest

from awd_sim.cli import main
from awd_sim.params import MAX_YAML_BYTES, ParamsError, load_scenario, load_vehicle
from awd_sim.workbench.residual.thresholds import ThresholdsError, load_thresholds
from tests.conftest import PARAMS

SCENARIO = (PARAMS / "scenarios" / "ice_slalom_4wd.yaml").read_text()
VEHICLE = (PARAMS / "ice_suv.yaml").read_text()


def _write(tmp_path, name: str, text: str):
    p = tmp_path / name
    p.write_text(text)
    return p


def _one_line_exit_2(capsys, argv: list[str]) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "Traceback" not in err and len(err.splitlines()) == 1, err
    return err


def test_a_duplicate_scenario_key_is_an_error_naming_file_key_and_both_lines(tmp_path):
    text = SCENARIO.replace("      duration: 12.0\n", "      duration: 12.0\n      duration: 3.0\n")
    p = _write(tmp_path, "dup.yaml", text)
    with pytest.raises(ParamsError, match=r"dup\.yaml: line 7: duplicate key 'duration' \(first given on line 6\)"):
        load_scenario(p)


def test_a_duplicate_vehicle_section_is_an_error_not_the_last_one_winning(tmp_path):
    text = VEHICLE.replace("        mass:", "        mass: 5000.0\n        mass:", 1)
    with pytest.raises(ParamsError, match=r"duplicate key 'mass'"):
        load_vehicle(_write(tmp_path, "v.yaml", text))


def test_a_duplicate_threshold_key_is_an_error_naming_the_file(tmp_path):
    text = (PARAMS / "compare_thresholds.yaml").read_text()
    first = next(line for line in text.splitlines() if line and not line.startswith("#") and ":" in line)
    p = _write(tmp_path, "th.yaml", text + "\n" + first + "\n")
    with pytest.raises(ThresholdsError, match=r"th\.yaml: line \d+: duplicate key"):
        load_thresholds(p)


@pytest.mark.parametrize(
    "name, why",
    [
        ("../../escaped", "'/' not allowed"),
        ("a/b", "'/' not allowed"),
        ("", "empty"),
        ("two\nlines", "'\\\\n' not allowed"),
        ("..", "not allowed"),
        (".hidden", "not allowed"),
    ],
)
def test_a_scenario_name_that_is_not_an_identifier_is_refused(tmp_path, name, why):
    import yaml

    raw = yaml.safe_load(SCENARIO)
    raw["/**"]["ros__parameters"]["scenario"]["name"] = name
    p = _write(tmp_path, "s.yaml", yaml.safe_dump(raw))
    with pytest.raises(ParamsError, match=rf"key 'scenario.name'.*{why}"):
        load_scenario(p)


def test_a_vehicle_name_with_a_path_separator_is_refused_before_anything_is_written(tmp_path, capsys):
    v = _write(tmp_path, "v.yaml", VEHICLE.replace("name: ice_suv", "name: ../../up"))
    s = _write(tmp_path, "s.yaml", SCENARIO)
    out = str(tmp_path / "o")
    err = _one_line_exit_2(capsys, ["simulate", "--vehicle", str(v), "--scenario", str(s), "--out", out])
    assert "vehicle.name" in err
    assert not (tmp_path / "o").exists()


def test_a_fifo_as_params_file_is_refused_at_once_without_blocking(tmp_path, capsys):
    fifo = tmp_path / "fifo.yaml"
    os.mkfifo(fifo)
    result = {}

    def run():
        result["rc"] = main(["simulate", "--vehicle", str(fifo), "--scenario", str(fifo), "--out", str(tmp_path)])

    th = threading.Thread(target=run, daemon=True)
    th.start()
    th.join(5.0)
    if th.is_alive():  # unblock the reader so the test process can end
        fd = os.open(fifo, os.O_WRONLY | os.O_NONBLOCK)
        os.close(fd)
        pytest.fail("reading a FIFO params file blocked")
    assert result["rc"] == 2
    assert "not a regular file" in capsys.readouterr().err


def test_a_device_as_vehicle_file_is_refused_in_one_line(tmp_path, capsys):
    s = _write(tmp_path, "s.yaml", SCENARIO)
    err = _one_line_exit_2(capsys, ["simulate", "--vehicle", "/dev/zero", "--scenario", str(s), "--out", str(tmp_path)])
    assert "/dev/zero: not a regular file" in err


def test_a_params_file_over_the_size_limit_is_refused_before_parsing(tmp_path):
    p = tmp_path / "big.yaml"
    body = "".join(f"      k{i}: 1\n" for i in range(MAX_YAML_BYTES // 8))
    p.write_text("/**:\n  ros__parameters:\n    scenario:\n" + body)
    t0 = time.perf_counter()
    with pytest.raises(ParamsError, match=rf"larger than the limit of {MAX_YAML_BYTES} bytes"):
        load_scenario(p)
    assert time.perf_counter() - t0 < 1.0


def test_deep_nesting_is_an_error_naming_the_file_not_a_recursion_error(tmp_path, capsys):
    p = _write(tmp_path, "deep.yaml", "/**:\n  ros__parameters:\n    scenario: " + "[" * 900 + "]" * 900 + "\n")
    err = _one_line_exit_2(capsys, ["simulate", "--vehicle", str(p), "--scenario", str(p), "--out", str(tmp_path)])
    assert "deep.yaml" in err and "nested deeper than 64 levels" in err
