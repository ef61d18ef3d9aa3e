"""compare(): alignment, pass/fail against thresholds, JSON shape, thresholds-file validation."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from awd_sim.conventions import INPUT_SIGNALS, OUTPUT_SIGNALS
from awd_sim.workbench.residual.compare import compare
from awd_sim.workbench.residual.measurement import measurement_from_table
from awd_sim.workbench.residual.thresholds import ThresholdsError, load_thresholds

T = np.arange(0.0, 20.0, 0.01)


def _tables() -> tuple[pd.DataFrame, pd.DataFrame]:
    meas = pd.DataFrame(
        {
            "t": T,
            **{c: np.zeros_like(T) for c in INPUT_SIGNALS},
            "vx": 10 + 5 * np.sin(0.3 * T),
            "ax": 1.5 * np.cos(0.3 * T),
            "ay": 3 * np.sin(0.9 * T) * np.exp(-(((T - 10) / 6) ** 2)),
            "yaw_rate": 0.3 * np.sin(0.9 * T - 0.2) * np.exp(-(((T - 10) / 6) ** 2)),
        }
    )
    return meas, meas.drop(columns=list(INPUT_SIGNALS)).copy()


SIGNAL_KEYS = {"r", "nrmse", "fit_percent", "bias", "max_abs_error", "t_max_error", "iso18571", "pass", "verdict"} | {
    "rmse",
    "noise_floor",
    "error_to_noise",
    "excited",
    "status",
    "corridor",  # {half_width, centre, outside_fraction} of the failing windows (awd_sim.workbench.reporting.where)
}
ISO_KEYS = {"corridor", "phase", "magnitude", "slope", "total"}


def test_json_has_the_stable_shape():
    meas, sim = _tables()
    d = json.loads(compare(meas, sim).to_json())
    assert {"signals", "time_offset"} <= set(d)
    assert d["time_offset"] is None
    assert set(d["signals"]) == {"vx", "ax", "ay", "yaw_rate"}
    for entry in d["signals"].values():
        assert set(entry) == SIGNAL_KEYS
        assert set(entry["iso18571"]) == ISO_KEYS
        assert isinstance(entry["pass"], bool)


def test_identical_simulation_passes_every_signal():
    meas, sim = _tables()
    res = compare(meas, sim)
    assert res.passed
    for s in res.signals.values():
        assert s.metrics.r == pytest.approx(1.0)
        assert s.windows == []


def test_poor_signal_fails_alone_on_the_seed_correlation_criterion():
    meas, sim = _tables()
    rng = np.random.default_rng(5)
    sim["ay"] = sim["ay"] + 0.4 * rng.standard_normal(T.size)  # r drops below 0.99
    res = compare(meas, sim)
    assert res.signals["ay"].metrics.r < 0.99
    assert res.signals["ay"].checks["r_min"]["pass"] is False
    assert not res.signals["ay"].passed
    assert all(res.signals[c].passed for c in ("vx", "ax", "yaw_rate"))
    assert json.loads(res.to_json())["pass"] is False


def test_only_signals_present_in_both_are_compared():
    meas, sim = _tables()
    sim = sim.drop(columns=["yaw_rate"])
    sim["vy"] = 0.0
    res = compare(meas, sim)
    assert set(res.signals) == {"vx", "ax", "ay"}
    assert res.skipped == {"vy": "not measured", "yaw_rate": "not simulated"}


def test_comparison_uses_common_time_span_and_masks_gaps():
    meas, sim = _tables()
    sim = sim[(sim["t"] >= 2.0)].reset_index(drop=True)
    meas.loc[500:800, "vx"] = np.nan  # 3 s dropout
    sim.loc[:, "vx"] = sim["vx"] + np.where((sim["t"] > 5.5) & (sim["t"] < 7.5), 50.0, 0.0)  # error inside gap
    res = compare(meas, sim)
    assert res.t[0] == pytest.approx(2.0)
    assert res.signals["vx"].metrics.max_abs_error == pytest.approx(0.0, abs=1e-9)
    assert res.signals["vx"].metrics.n_samples == len(res.t) - 301


def test_auto_time_offset_is_reported_and_restores_correlation():
    meas, sim = _tables()
    tau = 0.25
    shifted = meas.copy()
    for c in ("vx", "ax", "ay", "yaw_rate"):
        shifted[c] = np.interp(T - tau, sim["t"], sim[c])  # measured(t) = sim(t - tau)
    plain = compare(shifted, sim)
    auto = compare(shifted, sim, time_offset="auto")
    assert auto.time_offset == pytest.approx(tau, abs=2e-3)
    assert json.loads(auto.to_json())["time_offset"] == pytest.approx(tau, abs=2e-3)
    assert auto.signals["ay"].metrics.nrmse < 0.2 * plain.signals["ay"].metrics.nrmse


def test_failing_window_is_located_where_the_error_was_injected():
    meas, sim = _tables()
    sim["vx"] = sim["vx"] + np.where((T >= 12.0) & (T <= 13.0), 3.0, 0.0)  # tolerance 0.1 * 15 = 1.5 m/s
    res = compare(meas, sim)
    (w,) = res.signals["vx"].windows
    assert w.t_start == pytest.approx(12.0) and w.t_end == pytest.approx(13.0)
    assert json.loads(res.to_json())["fail_windows"]["vx"][0]["t_start"] == pytest.approx(12.0)


def test_constant_measured_signal_passes_only_if_simulation_matches_it():
    meas, sim = _tables()
    meas["gear"] = 0.0
    sim["gear"] = 0.0
    assert compare(meas, sim).signals["gear"].passed
    sim["gear"] = 1.0
    res = compare(meas, sim)
    assert not res.signals["gear"].passed
    assert json.loads(res.to_json())["signals"]["gear"]["r"] is None


def test_measurement_object_is_accepted():
    meas, sim = _tables()
    res = compare(measurement_from_table(meas, "m.csv"), sim)
    assert res.passed


def test_per_signal_override_changes_the_verdict(tmp_path):
    meas, sim = _tables()
    sim["vx"] = sim["vx"] + 0.3  # bias 0.3 m/s, nrmse 0.03: passes the default file
    p = tmp_path / "th.yaml"
    p.write_text("signals:\n  vx: {bias_abs_max: 0.2}\n")
    assert compare(meas, sim).signals["vx"].passed
    res = compare(meas, sim, p)
    assert not res.signals["vx"].passed
    assert res.signals["vx"].checks["bias_abs_max"] == {"threshold": 0.2, "value": pytest.approx(0.3), "pass": False}


def test_default_file_sets_seed_correlation_for_vx_ax_ay_yaw_rate():
    th = load_thresholds()
    for s in ("vx", "ax", "ay", "yaw_rate"):
        assert th.for_signal(s).r_min == 0.99
    assert all(th.for_signal(s).r_min is None for s in OUTPUT_SIGNALS if s not in ("vx", "ax", "ay", "yaw_rate"))


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("default:\n  r_mim: 0.9\n", r"default.*'r_mim'"),
        ("signals:\n  vx: {nrmse: 0.1}\n", r"signals\.vx.*'nrmse'"),
        ("signals:\n  speed: {r_min: 0.9}\n", r"unknown signal 'speed'"),
        ("signals:\n  vx: {r_min: high}\n", r"signals\.vx\.r_min.*number"),
        ("tresholds: {}\n", r"top-level key 'tresholds'"),
        ("iso18571: {eps_q: 1}\n", r"iso18571.*'eps_q'"),
    ],
)
def test_bad_thresholds_file_names_file_and_key(tmp_path, text, match):
    p = tmp_path / "bad_thresholds.yaml"
    p.write_text(text)
    with pytest.raises(ThresholdsError, match=rf"bad_thresholds\.yaml.*{match}"):
        load_thresholds(p)


def test_tables_that_do_not_overlap_are_an_error():
    meas, sim = _tables()
    sim["t"] = sim["t"] + 100.0
    with pytest.raises(ValueError, match="do not overlap"):
        compare(meas, sim)


def test_messy_csv_log_loads_and_compares_end_to_end(tmp_path):
    meas, sim = _tables()
    log = meas.copy()
    log.loc[log.index % 5 != 0, "vx"] = np.nan  # vx logged at 20 Hz, others 100 Hz
    log.loc[900:1000, "ay"] = np.nan  # 1 s dropout, not bridged
    p = tmp_path / "run.csv"
    log.to_csv(p, index=False)
    from awd_sim.workbench.residual.measurement import load_measurement

    res = compare(load_measurement(p), sim)
    assert res.signals["vx"].metrics.r > 0.9999
    assert res.signals["ay"].metrics.n_samples == len(res.t) - 101
    assert res.passed


def test_compare_is_deterministic():
    meas, sim = _tables()
    sim["ay"] = sim["ay"] * 1.1
    assert compare(meas, sim, time_offset="auto").to_json() == compare(meas, sim, time_offset="auto").to_json()
