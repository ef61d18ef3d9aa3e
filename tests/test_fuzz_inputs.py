"""Fuzz of the CLI's input handling (issue 20): random corruptions of a vehicle file, a scenario and a measured CSV.
Every outcome is exit 0 with a result, exit 1 (a diverged run or a failing comparison) with the reason, or exit 2
with one ``error:`` line; never a traceback. main() is called in-process on tiny runs (0.3 s scenario, 1.5 s log)."""

from __future__ import annotations

import contextlib
import io
import warnings

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from awd_sim.cli import main
from awd_sim.params import load_vehicle
from awd_sim.simulation import simulate
from awd_sim.table import save_csv
from tests.conftest import PARAMS, scenario

VEHICLE_TEXT = (PARAMS / "ice_suv.yaml").read_text()
SCENARIO_TEXT = (
    "/**:\n  ros__parameters:\n    scenario:\n      name: tiny\n      kind: slalom\n      duration: 0.3\n"
    "      awd_mode: 4wd\n      initial_speed: 10.0\n      target_speed: 10.0\n      steer_start: 0.1\n"
)
TOKENS = ["nan", "inf", "-1e300", "1e300", "0", "-1", "[", "]", "{", "}", "~", "''", "'x'", ":", "- ", "&a", "*a",
          "\t", "\n", "\r\n", "\ufeff", "\x00", "é", "..", "/", ",", ";", "#", "!!python/object:os.system",
          "<<"]  # fmt: skip


@st.composite
def corrupted(draw, text: str) -> str:
    """``text`` after 1-3 edits: delete a span, insert a token, duplicate or drop a line, replace a token."""
    for _ in range(draw(st.integers(1, 3))):
        op = draw(st.sampled_from(["delete", "insert", "dup_line", "drop_line", "replace"]))
        i = draw(st.integers(0, max(len(text) - 1, 0)))
        lines = text.splitlines(keepends=True)
        k = draw(st.integers(0, max(len(lines) - 1, 0)))
        if op == "delete":
            text = text[:i] + text[i + draw(st.integers(1, 40)) :]
        elif op == "insert":
            text = text[:i] + draw(st.sampled_from(TOKENS)) + text[i:]
        elif op == "dup_line" and lines:
            text = "".join(lines[: k + 1] + lines[k:])
        elif op == "drop_line" and lines:
            text = "".join(lines[:k] + lines[k + 1 :])
        elif op == "replace":
            text = text[:i] + draw(st.sampled_from(TOKENS)) + text[i + draw(st.integers(1, 8)) :]
    return text


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("fuzz")
    (d / "s.yaml").write_text(SCENARIO_TEXT)
    log = simulate(load_vehicle(PARAMS / "ice_suv.yaml"), scenario("ice_slalom_4wd", duration=1.5)).table
    csv = save_csv(log, d / "log.csv")
    return d, csv.read_text()


def _outcome(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            code = main(argv)
        except SystemExit as e:  # argparse only
            code = e.code
    return code, out.getvalue(), err.getvalue()


def _judge(code: int, out: str, err: str) -> None:
    assert "Traceback" not in err and "Traceback" not in out, err
    assert code in (0, 1, 2), (code, err)
    errors = [line for line in err.splitlines() if line.startswith("error:")]
    if code == 2:
        assert len(errors) == 1, err
    if code == 1:
        assert errors or "FAIL" in out, (out, err)


FUZZ = settings(max_examples=110, deadline=None, suppress_health_check=list(HealthCheck), derandomize=True)


@FUZZ
@given(text=corrupted(VEHICLE_TEXT))
def test_a_corrupted_vehicle_file_is_a_result_or_one_line(files, text):
    d, _ = files
    (d / "v.yaml").write_text(text.replace("name: ice_suv", "name: " + text[-5:].strip()), errors="surrogatepass")
    before = {p.name for p in d.iterdir()}
    code, out, err = _outcome(["simulate", "--vehicle", str(d / "v.yaml"), "--scenario", str(d / "s.yaml"),
                               "--out", str(d / "o"), "--quiet"])  # fmt: skip
    _judge(code, out, err)
    assert {p.name for p in d.iterdir()} <= before | {"o"}  # nothing written beside --out (a name is no path)
    if code == 0:
        assert "-> " in out and (d / "o" / "tiny.summary.json").is_file()


@FUZZ
@given(text=corrupted(SCENARIO_TEXT))
def test_a_corrupted_scenario_is_a_result_or_one_line(files, text):
    d, _ = files
    p = d / "sc.yaml"
    p.write_text(text.replace("duration: 3", "duration: 0.3"))
    from awd_sim.params import ParamsError, load_scenario

    try:  # keep every simulation tiny: a corruption may make the run long (not an input error)
        sc = load_scenario(p)
        if sc.duration / sc.cosim_step > 200 or sc.cosim_step / sc.internal_step > 50:
            return
    except ParamsError:
        pass
    code, out, err = _outcome(["simulate", "--vehicle", str(PARAMS / "ice_suv.yaml"), "--scenario", str(p),
                               "--out", str(d / "o2"), "--quiet"])  # fmt: skip
    _judge(code, out, err)


@FUZZ
@given(text=corrupted(""))
def test_a_corrupted_measured_csv_is_a_result_or_one_line(files, text):
    d, base = files
    # corrupt the real log, not the empty string: the strategy's edits are applied to it here
    import random

    rnd = random.Random(hash(text) & 0xFFFF)
    lines = base.splitlines(keepends=True)
    for _ in range(1 + len(text) % 3):
        k = rnd.randrange(len(lines))
        col = rnd.randrange(max(lines[k].count(","), 1))
        cells = lines[k].rstrip("\r\n").split(",")
        cells[min(col, len(cells) - 1)] = rnd.choice(TOKENS + ["", "1e12", "-0", "abc"])
        lines[k] = ",".join(cells) + "\n"
        if rnd.random() < 0.2:
            lines = lines[: rnd.randrange(1, len(lines))]
    if len(text) % 5 == 0:  # a log cut to its header and a row or two
        lines = lines[: 2 + len(text) % 2]
    p = d / "m.csv"
    p.write_text("".join(lines) + text[:10], encoding="utf-8", errors="surrogatepass")
    code, out, err = _outcome(["compare", str(p), "--vehicle", str(PARAMS / "ice_suv.yaml"), "--quiet"])
    _judge(code, out, err)
    if code in (0, 1) and "error:" not in err:
        assert "overall:" in out
