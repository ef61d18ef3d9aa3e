"""Reports read at a glance (issue 19, 5), each checked by reading the written HTML/JSON back: the diagnosis
report's verdict, every 95 % interval and the residual signature; failing windows where the residual leaves its
corridor, not over a log that fails everywhere by an offset; no heat map for a one-regime log and a colour-bar
label inside its figure; one PASS/FAIL vocabulary in the CLI, the JSON and the HTML."""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from awd_sim.cli import main
from awd_sim.params import load_vehicle, with_effect
from awd_sim.workbench.cli_format import _interval_rows, format_result
from awd_sim.workbench.generator import SensorModel, generate, write_measurement
from awd_sim.workbench.reporting import report as wb_report
from awd_sim.workbench.reporting.report import write_report
from awd_sim.workbench.residual.compare import compare
from awd_sim.workbench.residual.thresholds import ThresholdsError, thresholds_from_mapping
from tests.conftest import PARAMS, scenario
from tests.html_tables import read_page

T = np.arange(0.0, 10.0, 0.01)


def _num(cell: str) -> float:
    return float(cell)


@pytest.fixture(scope="module")
def diagnosed(tmp_path_factory):
    """diagnose --report --json on a 4 s slalom of the SUV on a 0.03 rad grade the model does not have."""
    tmp = tmp_path_factory.mktemp("diag")
    truth = with_effect(load_vehicle(PARAMS / "ice_suv.yaml"), "road_grade", True, grade_angle=0.03)
    gen = generate(truth, scenario("ice_slalom_4wd", duration=4.0), SensorModel(seed=5))
    csv = write_measurement(gen.measured, tmp, bag=False)["csv"]
    rc = main(["diagnose", str(csv), "--vehicle", str(PARAMS / "ice_suv.yaml"), "--effects", "road_grade,aero_drag",
               "--quiet", "--report", str(tmp / "rep"), "--json", str(tmp / "diag.json")])  # fmt: skip
    assert rc == 0
    return read_page(tmp / "rep" / "index.html"), json.loads((tmp / "diag.json").read_text())


def test_diagnose_report_opens_with_the_verdict_of_the_diagnosis(diagnosed):
    page, diag = diagnosed
    assert diag["verdict"] == "confident"
    verdict = page.index("p", "Verdict:")
    assert verdict >= 0 and page.blocks[verdict][1] == "Verdict: CONFIDENT"
    assert verdict < page.index("h2", "Summary (the whole vehicle)")  # before the comparison's tables
    claim = page.index("li", "verdict: CONFIDENT - road_grade missing")
    assert claim > verdict
    # the comparison's line says what it judges: the starting model, not the diagnosis
    assert page.index("p", "The starting model against the log: FAIL") >= 0 and page.index("p", "Overall") < 0


def test_diagnose_report_lists_every_95_percent_interval_of_the_diagnosis(diagnosed):
    page, diag = diagnosed
    rows = {(r["effect"], r["parameter"]): r for r in page.table("95 % intervals")}
    expected = {(e["name"], k): v for e in diag["effects"] for k, v in e["interval95"].items()}
    assert len(expected) >= 2 and set(rows) == set(expected)  # not only the best candidate's
    for key, (lo, hi) in expected.items():
        assert _num(rows[key]["95 % low"]) == pytest.approx(lo, rel=1e-3)
        assert _num(rows[key]["95 % high"]) == pytest.approx(hi, rel=1e-3)
    assert rows[("road_grade", "grade_angle")]["unit"] == "rad"
    lo, hi = expected[("road_grade", "grade_angle")]
    assert lo < 0.03 < hi  # the hidden grade


def test_diagnose_report_shows_the_residual_signature_of_the_starting_model(diagnosed):
    page, diag = diagnosed
    sig = diag["residual_signature"]
    corr = {r["signal"]: r for r in page.table("Residual signature: correlation")}
    assert set(corr) == set(sig["correlation"])
    for signal, row in sig["correlation"].items():
        for regressor, r in row.items():
            assert _num(corr[signal][regressor]) == pytest.approx(r, rel=1e-3, abs=1e-4)
    lags = {r["signal"]: r for r in page.table("Residual signature: lag")}
    assert set(lags) == set(sig["lag_s"])
    for signal, lag in sig["lag_s"].items():
        assert _num(lags[signal]["lag [s]"]) == pytest.approx(lag, rel=1e-3, abs=1e-6)
        assert lags[signal]["delayed"] == ("yes" if signal in sig["delayed_signals"] else "no")


def test_an_applied_pair_has_its_intervals_in_the_report():
    one = SimpleNamespace(name="a", interval={}, values={}, hypothesis=SimpleNamespace(params=()))
    diag = SimpleNamespace(effects=[one], pair={"names": ["a", "b"], "values": {"effects.a.k": 2.0},
                                                "intervals": {"effects.a.k": (1.5, 2.5)}, "applied": True})  # fmt: skip
    (row,) = _interval_rows(diag)
    assert (row["effect"], row["parameter"], row["95 % low"], row["95 % high"]) == ("a + b", "effects.a.k", 1.5, 2.5)


def _log(vx: np.ndarray, ay: np.ndarray, gear: float = 3.0) -> pd.DataFrame:
    return pd.DataFrame({"t": T, "vx": vx, "ay": ay, "gear": np.full(T.size, gear)})


def test_a_log_failing_everywhere_by_an_offset_has_its_window_where_the_residual_leaves_its_corridor(tmp_path):
    meas = _log(np.full(T.size, 20.0), 3.0 * np.sin(T))  # noise-free: corridor +-0.1 max|ay| = +-0.3 m/s^2
    bump = (T >= 4.0) & (T < 5.0)
    sim = meas.assign(ay=meas["ay"] + 0.5 + 1.0 * bump)  # 0.5 m/s^2 off everywhere, 1.5 for one second
    write_report(compare(meas, sim), tmp_path / "rep")
    doc = json.loads((tmp_path / "rep" / "result.json").read_text())
    assert doc["signals"]["ay"]["verdict"] == "FAIL"
    cor = doc["signals"]["ay"]["corridor"]
    assert cor["outside_fraction"] == 1.0 and cor["centre"] == pytest.approx(0.5)
    (w,) = doc["fail_windows"]["ay"]  # was one window over the whole log, 0 .. 9.99 s
    assert (w["t_start"], w["t_end"]) == pytest.approx((4.0, 4.99)) and w["peak_abs_error"] == pytest.approx(1.5)
    page = read_page(tmp_path / "rep" / "index.html")
    (row,) = page.table("Failing time windows")
    assert _num(row["t_start"]) == pytest.approx(4.0) and _num(row["corridor centre"]) == pytest.approx(0.5)
    assert page.index("li", "ay: outside its corridor (+-0.3 m/s^2) over 100 % of the log") >= 0


def test_a_whole_log_fraction_outside_0_1_is_refused_naming_its_key():
    with pytest.raises(ThresholdsError, match=r"x.yaml: windows.whole_log_fraction: expected a fraction 0 .. 1"):
        thresholds_from_mapping({"windows": {"whole_log_fraction": 1.5}}, "x.yaml")


def test_a_failure_that_is_no_offset_keeps_its_corridor_about_zero():
    meas = _log(np.full(T.size, 20.0), 3.0 * np.sin(T))
    res = compare(meas, meas.assign(ay=1.5 * meas["ay"]))  # a gain: outside +-0.3 over 87 % of the log
    ay = res.signals["ay"]
    assert ay.outside_fraction > 0.5 and ay.centre == 0.0
    # one window per half-wave of sin(t), from where |1.5 sin(t)| exceeds 0.3 m/s^2
    starts = [w.t_start for w in ay.windows]
    assert starts == pytest.approx([np.arcsin(0.2) + k * np.pi for k in range(4)], abs=0.011)


def test_one_regime_log_gets_no_heat_map_but_a_log_with_several_does(tmp_path):
    one = _log(np.full(T.size, 20.0), 0.3 * np.sin(T))  # speed [15, 25) m/s, gear 3, |ay| < 1 m/s^2 throughout
    write_report(compare(one, one.assign(ay=one["ay"] * 1.1)), tmp_path / "one")
    assert not (tmp_path / "one" / "regimes.png").exists()
    page = read_page(tmp_path / "one" / "index.html")
    assert page.index("p", "One regime per kind only (speed: [15, 25) m/s, gear: gear 3") >= 0
    assert (tmp_path / "one" / "regimes.csv").exists()
    many = _log(5.0 + 2.5 * T, 0.3 * np.sin(T))  # 5 .. 30 m/s: four speed bands
    write_report(compare(many, many.assign(ay=many["ay"] * 1.1)), tmp_path / "many")
    assert (tmp_path / "many" / "regimes.png").exists()


def test_the_heat_maps_colour_bar_label_lies_inside_its_figure(tmp_path, monkeypatch):
    figures = []
    monkeypatch.setattr(wb_report.plt, "close", figures.append)
    for n_rows in (2, 4, 12):
        br = pd.DataFrame([{"regime_kind": "speed", "regime": f"band {i}", "signal": s, "n": 10, "rmse": 1.0,
                            "bias": 0.0, "nrmse": 0.1 * i} for i in range(n_rows) for s in ("vx", "ay")])  # fmt: skip
        wb_report.plot_regime_heatmap(br, tmp_path / f"map_{n_rows}.png")
        fig = figures[-1]
        (label,) = [a.yaxis.label for a in fig.axes if a.yaxis.label.get_text().startswith("NRMSE")]
        box = label.get_window_extent(fig.canvas.get_renderer())
        assert fig.bbox.x0 <= box.x0 and box.x1 <= fig.bbox.x1 and fig.bbox.y0 <= box.y0 and box.y1 <= fig.bbox.y1
    for fig in figures:
        wb_report.plt.figure(fig.number)
    wb_report.plt.close("all")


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
