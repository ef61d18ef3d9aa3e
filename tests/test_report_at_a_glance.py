"""Reports read at a glance (issue 19, 5), each checked by reading the written HTML/JSON back: one PASS/FAIL vocabulary
in the CLI, the JSON and the HTML."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd

from awd_sim.workbench.cli import format_result
from awd_sim.workbench.compare import compare
from awd_sim.workbench.report import write_report
from tests.html_tables import read_page

T = np.arange(0.0, 10.0, 0.01)


def _num(cell: str) -> float:
    return float(cell)


def _log(vx: np.ndarray, ay: np.ndarray, gear: float = 3.0) -> pd.DataFrame:
    return pd.DataFrame({"t": T, "vx": vx, "ay": ay, "gear": np.full(T.size, gear)})


def _noisy_pass() -> tuple[pd.DataFrame, pd.DataFrame]:
    """ay within its noise (passes) while its r, NRMSE and fit miss their checks, which do not decide in the noise
    regime; vx 1 m/s off (fails)."""
    rng = np.random.default_rng(0)
    clean = 0.25 * np.sin(2.0 * T)
    meas = _log(np.full(T.size, 20.0), clean + rng.normal(0.0, 0.05, T.size))
    return meas, meas.assign(ay=clean, vx=21.0)


def test_cli_json_and_html_use_the_same_pass_fail_words(tmp_path):
    meas, sim = _noisy_pass()
    res = compare(meas, sim)
    ay = res.signals["ay"]
    assert ay.status == "within noise" and ay.passed and not ay.checks["nrmse_max"]["pass"]
    write_report(res, tmp_path / "rep")
    doc = json.loads((tmp_path / "rep" / "result.json").read_text())
    assert (doc["verdict"], doc["signals"]["ay"]["verdict"], doc["signals"]["vx"]["verdict"]) == (
        "FAIL",
        "PASS",
        "FAIL",
    )
    page = read_page(tmp_path / "rep" / "index.html")
    rows = {r["signal"]: r for r in page.table("Summary")}
    assert "pass" not in rows["ay"]  # the old column name beside a PASS/FAIL verdict column of its own
    assert rows["ay"]["verdict"] == "PASS" and rows["vx"]["verdict"] == "FAIL"
    assert rows["ay"]["failed decisive checks"] == ""  # was 'failed checks: r_min, nrmse_max, ...' beside PASS
    assert "nrmse_max" in rows["ay"]["failed, not decisive (noise regime)"]
    assert page.index("p", "Overall: FAIL") >= 0
    text = {line.split()[0]: line for line in format_result(res).splitlines()}
    assert "PASS" in text["ay"] and "nrmse_max" not in text["ay"] and text["overall:"].startswith("overall: FAIL")
