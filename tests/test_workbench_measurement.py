"""Measured-log loading: structure errors, masking, gap-limited resampling, plausibility hints."""

from __future__ import annotations

import warnings

import numpy as np
import pandas as pd
import pytest

from awd_sim.conventions import INPUT_SIGNALS
from awd_sim.workbench.residual.measurement import (
    MeasurementError,
    MeasurementWarning,
    load_measurement,
    measurement_from_table,
)


def _log(n: int = 201, dt: float = 0.01) -> pd.DataFrame:
    t = np.arange(n) * dt
    d = {"t": t, **{c: np.full(n, 0.1) for c in INPUT_SIGNALS}}
    d["awd_pressure_cmd"] = np.full(n, 2.0e5)
    d["vx"] = 10.0 + t
    d["ay"] = np.sin(t)
    return pd.DataFrame(d)


def _write(tmp_path, df: pd.DataFrame, name: str = "log.csv"):
    p = tmp_path / name
    df.to_csv(p, index=False)
    return p


def test_clean_log_is_resampled_to_100hz_and_keeps_values(tmp_path):
    df = _log(n=101, dt=0.02)  # 50 Hz log
    m = load_measurement(_write(tmp_path, df))
    assert m.dt == pytest.approx(0.01)
    assert np.allclose(np.diff(m.table["t"]), 0.01)
    assert m.table["t"].iloc[-1] == pytest.approx(2.0)
    # vx = 10 + t is linear -> interpolation is exact
    assert np.allclose(m.table["vx"], 10.0 + m.table["t"])
    assert list(m.table.columns)[0] == "t"


def test_unknown_columns_are_ignored_with_a_warning_naming_them(tmp_path):
    df = _log()
    df["my_extra"] = 1.0
    with pytest.warns(MeasurementWarning, match="my_extra"):
        m = load_measurement(_write(tmp_path, df))
    assert "my_extra" not in m.table.columns
    assert m.ignored_columns == ["my_extra"]


def test_multirate_log_with_nan_rows_is_interpolated_per_signal():
    # ay logged at 100 Hz, vx only every 10th row (10 Hz): NaN in between
    df = _log(n=201)
    df.loc[df.index % 10 != 0, "vx"] = np.nan
    m = measurement_from_table(df, "multi.csv")
    assert np.isfinite(m.table["vx"]).all()
    assert np.allclose(m.table["vx"], 10.0 + m.table["t"])


def test_short_gap_is_bridged_but_long_gap_stays_masked():
    df = _log(n=1001)
    df.loc[100:104, "ay"] = np.nan  # 0.06 s between valid samples
    df.loc[500:599, "ay"] = np.nan  # 1.01 s gap
    m = measurement_from_table(df, "gaps.csv", max_gap_s=0.25)
    ay = m.table["ay"].to_numpy()
    t = m.table["t"].to_numpy()
    assert np.isfinite(ay[100:105]).all()
    assert np.allclose(ay[100:105], np.interp(t[100:105], [t[99], t[105]], [np.sin(t[99]), np.sin(t[105])]))
    assert np.isnan(ay[500:600]).all()
    assert np.isfinite(ay[499]) and np.isfinite(ay[600])


def test_max_gap_parameter_decides_bridging():
    df = _log(n=1001)
    df.loc[500:529, "ay"] = np.nan  # 0.31 s between valid samples
    assert np.isnan(measurement_from_table(df, "a", max_gap_s=0.25).table["ay"].iloc[515])
    assert np.isfinite(measurement_from_table(df, "a", max_gap_s=0.5).table["ay"].iloc[515])


def test_oversampled_noisy_signal_is_averaged_not_picked():
    rng = np.random.default_rng(3)
    t = np.arange(0, 2.0 + 1e-9, 0.001)  # 1 kHz
    df = pd.DataFrame({"t": t, **{c: np.zeros(t.size) for c in INPUT_SIGNALS}})
    df["ax"] = 1.0 + 0.5 * rng.standard_normal(t.size)
    m = measurement_from_table(df, "fast.csv")
    # bin means of 10 samples: std ~0.5/sqrt(10) = 0.16; picking would keep 0.5
    assert m.table["ax"].std() < 0.25
    assert abs(m.table["ax"].mean() - 1.0) < 0.05


def test_integer_gear_is_held_not_interpolated():
    df = _log(n=201, dt=0.05)
    df["gear"] = np.where(df["t"] < 5.0, 2.0, 3.0)
    m = measurement_from_table(df, "gear.csv")
    assert set(np.unique(m.table["gear"])) == {2.0, 3.0}


def test_speed_in_kmh_is_flagged_with_unit_hint():
    df = _log()
    df["vx"] = 100.0 + df["t"]  # 100 km/h logged as if m/s: outside [-5, 80]
    with pytest.warns(MeasurementWarning, match="km/h"):
        m = measurement_from_table(df, "kmh.csv")
    assert "vx" in m.implausible and "3.6" in m.implausible["vx"]


def test_steer_in_degrees_is_flagged_with_unit_hint():
    df = _log()
    df["steer"] = 20.0 * np.sin(df["t"] * 3)
    with pytest.warns(MeasurementWarning, match="deg"):
        m = measurement_from_table(df, "deg.csv")
    assert "steer" in m.implausible and "57.3" in m.implausible["steer"]


def test_pressure_in_bar_is_flagged_as_too_small():
    df = _log()
    df["awd_pressure_cmd"] = 20.0  # 20 bar logged as "Pa"
    with pytest.warns(MeasurementWarning, match="bar"):
        m = measurement_from_table(df, "bar.csv")
    assert "awd_pressure_cmd" in m.implausible and "1e-05" in m.implausible["awd_pressure_cmd"]


def test_plausible_log_gives_no_implausibility_warning():
    with warnings.catch_warnings():
        warnings.simplefilter("error", MeasurementWarning)
        m = measurement_from_table(_log(), "ok.csv")
    assert m.implausible == {}


def test_missing_required_input_is_an_error_naming_file_and_signal(tmp_path):
    p = _write(tmp_path, _log().drop(columns=["brake"]), "nobrake.csv")
    with pytest.raises(MeasurementError, match=r"nobrake\.csv.*brake"):
        load_measurement(p)


def test_required_input_set_is_a_parameter(tmp_path):
    p = _write(tmp_path, _log().drop(columns=["brake"]))
    m = load_measurement(p, required_inputs=["throttle", "steer"])
    assert "brake" not in m.table.columns


def test_file_without_output_signals_is_an_error(tmp_path):
    p = _write(tmp_path, _log().drop(columns=["vx", "ay"]), "inputs_only.csv")
    with pytest.raises(MeasurementError, match=r"inputs_only\.csv.*none of the output signals"):
        load_measurement(p)


def test_empty_file_is_an_error(tmp_path):
    p = tmp_path / "empty.csv"
    p.write_text("")
    with pytest.raises(MeasurementError, match=r"empty\.csv.*empty"):
        load_measurement(p)


def test_header_only_file_is_an_error(tmp_path):
    p = tmp_path / "header.csv"
    p.write_text("t,vx\n")
    with pytest.raises(MeasurementError, match="no data rows"):
        load_measurement(p)


def test_cut_last_line_is_reported_as_truncated(tmp_path):
    p = _write(tmp_path, _log(), "cut.csv")
    text = p.read_text()
    p.write_text(text[: text.rstrip("\n").rfind(",") - 3])  # cut inside the last line
    with pytest.raises(MeasurementError, match=r"cut\.csv.*truncated"):
        load_measurement(p)


def test_last_line_cut_at_a_comma_is_reported_as_truncated(tmp_path):
    p = _write(tmp_path, _log(), "cut2.csv")
    text = p.read_text().rstrip("\n")
    p.write_text(text[: text.rfind(",") + 1])
    with pytest.raises(MeasurementError, match="truncated"):
        load_measurement(p)


def test_duplicate_timestamps_are_an_error_naming_the_time(tmp_path):
    df = _log()
    df.loc[50, "t"] = df.loc[49, "t"]
    with pytest.raises(MeasurementError, match=r"dup\.csv.*duplicate timestamp t=0\.49"):
        load_measurement(_write(tmp_path, df, "dup.csv"))


def test_non_monotonic_timestamps_are_an_error(tmp_path):
    df = _log()
    df.loc[50, "t"] = 0.2
    with pytest.raises(MeasurementError, match=r"back\.csv.*not increasing"):
        load_measurement(_write(tmp_path, df, "back.csv"))


def test_missing_time_column_is_an_error(tmp_path):
    with pytest.raises(MeasurementError, match=r"notime\.csv.*'t'"):
        load_measurement(_write(tmp_path, _log().drop(columns=["t"]), "notime.csv"))


def test_non_numeric_value_is_an_error_naming_the_signal(tmp_path):
    df = _log().astype(object)
    df.loc[7, "ay"] = "abc"
    with pytest.raises(MeasurementError, match=r"'ay'.*'abc'"):
        load_measurement(_write(tmp_path, df, "text.csv"))


def test_measurement_error_is_a_value_error():
    assert issubclass(MeasurementError, ValueError)
