"""Report writing: files, relative links, JSON, extra sections, error-vs-iteration plot."""

from __future__ import annotations

import json
import re

import matplotlib.image as mpimg
import numpy as np
import pandas as pd
import pytest

from awd_sim.workbench.reporting.report import ReportSection, plot_error_vs_iteration, write_report
from awd_sim.workbench.residual.compare import compare

T = np.arange(0.0, 10.0, 0.01)


def _result(err: float = 0.0, label: str = ""):
    meas = pd.DataFrame(
        {
            "t": T,
            "vx": 10 + 3 * np.sin(0.5 * T),
            "ay": 2 * np.sin(1.3 * T),
            "gear": np.where(T < 5, 2.0, 3.0),
            "awd_pressure": np.where(T > 3, 4e5, 0.0),
        }
    )
    sim = meas.copy()
    sim["ay"] = sim["ay"] + err * np.where((T > 6) & (T < 7), 1.0, 0.0)
    return compare(meas, sim, label=label)


def test_report_writes_linked_pngs_json_and_html(tmp_path):
    res = _result(err=1.5)
    index = write_report(res, tmp_path / "rep")
    page = index.read_text()
    links = re.findall(r"(?:src|href)='([^']+)'", page)
    assert "result.json" in links and "signal_ay.png" in links and "regimes.png" in links
    for link in links:
        assert not link.startswith(("/", "http")), link
        assert (index.parent / link).is_file(), link
    img = mpimg.imread(index.parent / "signal_ay.png")
    assert img.ndim == 3 and img.shape[0] > 200
    assert json.loads((index.parent / "result.json").read_text()) == json.loads(res.to_json())
    assert "FAIL" in page  # ay fails with the injected error
    assert "6." in page  # failing window start time in the table


def test_extra_sections_add_tables_and_figures(tmp_path):
    results = [_result(e, f"it{k}") for k, e in enumerate((1.0, 0.5, 0.0))]
    sec = ReportSection(
        "Ranked effects",
        html="<p>diagnosis text</p>",
        tables=[("effects", pd.DataFrame({"effect": ["mass"], "score": [0.7]}))],
        figures=[("iterations.png", lambda p: plot_error_vs_iteration(results, p))],
    )
    index = write_report(results[-1], tmp_path, [sec], regimes=False)
    page = index.read_text()
    assert "Ranked effects" in page and "diagnosis text" in page and "mass" in page
    assert "src='iterations.png'" in page and (tmp_path / "iterations.png").is_file()
    assert "regimes.png" not in page


def test_error_vs_iteration_plot_rejects_unknown_metric(tmp_path):
    with pytest.raises(ValueError, match="unknown metric 'rmse_x'"):
        plot_error_vs_iteration([_result()], tmp_path / "x.png", metric="rmse_x")


def test_error_vs_iteration_plot_is_written_for_each_metric(tmp_path):
    results = [_result(e) for e in (1.0, 0.0)]
    for metric in ("nrmse", "r", "fit_percent", "iso"):
        p = plot_error_vs_iteration(results, tmp_path / f"{metric}.png", metric=metric, signals=["ay"])
        assert mpimg.imread(p).shape[1] > 300


def test_figure_names_must_stay_inside_the_report(tmp_path):
    sec = ReportSection("bad", figures=[("../escape.png", lambda p: None)])
    with pytest.raises(ValueError, match="plain file name"):
        write_report(_result(), tmp_path, [sec], regimes=False)


def test_signal_plots_on_forked_processes_are_the_same_files_as_in_one_process(tmp_path):
    """plot_signals splits the signals over forked processes when there are enough of them: every PNG and the
    page are byte for byte those of the one-process report (each plot is its own figure; nothing shared)."""
    meas = pd.DataFrame(
        {"t": T, **{f"wheel_speed_{w}": 30 + np.sin(T + k) for k, w in enumerate(("fl", "fr", "rl", "rr"))}}
    )
    meas = meas.assign(vx=10 + T, vy=0.1 * np.sin(T), ax=np.cos(T), ay=np.sin(2 * T), yaw_rate=0.2 * np.sin(T))
    sim = meas.copy()
    sim["ay"] += 0.3 * np.where(T > 6, 1.0, 0.0)
    res = compare(meas, sim)
    assert len(res.signals) >= 8  # 2 processes of at least PLOTS_PER_PROCESS plots each
    one = write_report(res, tmp_path / "one", processes=1)
    two = write_report(res, tmp_path / "two", processes=2)
    assert one.read_text() == two.read_text()
    pngs = sorted(p.name for p in one.parent.glob("signal_*.png"))
    assert pngs == sorted(p.name for p in two.parent.glob("signal_*.png")) and len(pngs) == len(res.signals)
    for name in pngs:
        assert (one.parent / name).read_bytes() == (two.parent / name).read_bytes(), name
