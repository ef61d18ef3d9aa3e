"""MDF 3/4 logs (asammdf) with several rasters, vendor units and a gap come back as the canonical table through a
channel map: SI within the quantisation, gaps kept as NaN; a channel missing from the file is one clear error; our
own runs export to MDF 4 with their units in the channel metadata and read back without a map."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from asammdf import MDF, Signal

from awd_sim.cli import main
from awd_sim.table import save_csv
from awd_sim.workbench.cli_io import load_any_measurement
from awd_sim.workbench.formats import load_log_table

G0 = 9.80665  # standard gravity [m/s^2]
RATIO = 16.0
#: canonical signal -> (channel, rate [Hz], unit, quantum [unit], f(t) in the unit, SI per unit, max |f''| in SI/s^2)
CHANNELS = {
    "vx": ("VehSpd", 100.0, "km/h", 0.01, lambda t: 36 + 18 * np.sin(0.5 * t), 1 / 3.6, 18 * 0.25 / 3.6),
    "steer": ("SWA", 50.0, "deg", 0.1, lambda t: 30 * np.sin(0.8 * t), math.pi / 180 / RATIO, 1.0),
    "engine_speed": ("EngN", 20.0, "rpm", 0.78125, lambda t: 2000 + 500 * np.sin(0.3 * t), math.pi / 30, 5.0),
    "awd_pressure": ("CplgP", 10.0, "bar", 0.1, lambda t: 20 + 20 * np.sin(0.5 * t), 1e5, 5e5),
    "ax": ("AccX", 100.0, "g", 0.001, lambda t: 0.1 * np.sin(t), G0, 0.1 * G0),
    "throttle": ("Pedal", 50.0, "%", 0.5, lambda t: 50 + 40 * np.sin(0.4 * t), 0.01, 0.1),
}
GAP = (4.0, 5.0)  # [s] no CplgP sample inside: longer than max_gap_s, must stay NaN
SHORT_GAP_T = 7.0  # [s] one CplgP sample dropped: 0.2 s between neighbours, bridged (max_gap_s 0.25)

MAP = """
time_base: {rate_hz: fastest, span: overlap, max_gap_s: 0.25}
signals:
  vx: {channel: VehSpd, unit: km/h}
  steer: {channel: SWA, unit: deg, scale: 1/16}
  engine_speed: {channel: EngN, unit: rpm}
  awd_pressure: {channel: CplgP, unit: bar}
  ax: {channel: AccX, unit: g}
  throttle: {channel: Pedal, unit: "%"}
"""


def _write(path, version: str = "4.10") -> None:
    with MDF(version=version) as mdf:
        for name, rate, unit, q, f, _, _ in CHANNELS.values():
            t = np.arange(0.0, 10.0, 1.0 / rate)
            if name == "CplgP":
                keep = ~((t > GAP[0]) & (t < GAP[1])) & ~np.isclose(t, SHORT_GAP_T)
                t = t[keep]
            mdf.append([Signal(np.round(f(t) / q) * q, t, name=name, unit=unit)], comment=f"{rate:g} Hz raster")
        mdf.save(str(path), overwrite=True)


@pytest.fixture
def log(tmp_path):
    (tmp_path / "map.yaml").write_text(MAP)
    _write(tmp_path / "run.mf4")
    return tmp_path


@pytest.mark.parametrize("version, suffix", [("4.10", ".mf4"), ("3.30", ".mdf")])
def test_mdf_with_several_rasters_and_units_becomes_si_within_the_quantisation(tmp_path, version, suffix):
    (tmp_path / "map.yaml").write_text(MAP)
    _write(tmp_path / f"run{suffix}", version)
    table = load_log_table(tmp_path / f"run{suffix}", tmp_path / "map.yaml")
    t = table["t"].to_numpy()
    assert np.allclose(np.diff(t), 0.01)  # the fastest raster, 100 Hz
    assert t[-1] == pytest.approx(9.9, abs=1e-9)  # overlap: ends at the 10 Hz channel's last sample
    for sig, (_, rate, _, q, f, si, curv) in CHANNELS.items():
        y = table[sig].to_numpy()
        ok = np.isfinite(y)
        # half a quantum, plus the linear interpolation error h^2/8 max|f''| between samples h = 1/rate apart
        h = 0.2 if sig == "awd_pressure" else 1.0 / rate
        allowed = 0.5 * q * si + h * h / 8 * curv + 1e-9
        dev = np.max(np.abs(y[ok] - f(t[ok]) * si))
        assert dev <= allowed, f"{sig}: {dev:.3g} > {allowed:.3g}"


def test_a_gap_longer_than_max_gap_stays_nan_and_a_short_one_is_bridged(log):
    table = load_log_table(log / "run.mf4", log / "map.yaml")
    t, p = table["t"].to_numpy(), table["awd_pressure"].to_numpy()
    inside = (t > GAP[0] + 1e-9) & (t < GAP[1] - 1e-9)
    assert np.isnan(p[inside]).all() and inside.sum() == 99
    assert np.isfinite(p[~inside]).all()  # 6.9 .. 7.1 s (0.2 s without a sample) is interpolated
    assert np.isfinite(table["vx"]).all()  # a gap in one channel is not a gap in the others


def test_a_channel_missing_from_the_file_is_one_error_naming_it_and_the_map(log, capsys):
    bad = log / "bad.yaml"
    bad.write_text(MAP.replace("channel: EngN", "channel: EngSpeed"))
    code = main(["import", str(log / "run.mf4"), "--channels", str(bad), "--out", str(log / "x.csv")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert "'EngSpeed'" in err[0] and str(bad) in err[0] and "signals.engine_speed" in err[0]


def test_a_unit_of_the_wrong_dimension_names_the_signal_and_the_map(log, capsys):
    bad = log / "bad.yaml"
    bad.write_text(MAP.replace("unit: rpm", "unit: bar"))
    code = main(["import", str(log / "run.mf4"), "--channels", str(bad), "--out", str(log / "x.csv")])
    err = capsys.readouterr().err
    assert code == 2 and "signals.engine_speed" in err and "'bar'" in err and "rad/s" in err


def test_a_map_unit_that_contradicts_the_files_unit_is_an_error(log):
    bad = log / "bad.yaml"
    bad.write_text(MAP.replace("unit: km/h", "unit: m/s"))
    with pytest.raises(ValueError, match=r"signals.vx: unit 'm/s' but .* 'VehSpd' in 'km/h'"):
        load_log_table(log / "run.mf4", bad)


def test_export_writes_mdf4_with_si_units_and_reads_back_without_a_map(tmp_path, capsys):
    t = np.arange(0.0, 2.0, 0.01)
    table = pd.DataFrame({"t": t, "steer": 0.01 * np.sin(t), "vx": 10 + t, "engine_speed": np.nan})
    table.loc[::2, "engine_speed"] = 200.0 + t[::2]  # a slower raster: NaN between its samples
    csv, mf4 = save_csv(table, tmp_path / "run.csv"), tmp_path / "run.mf4"
    assert main(["export", str(csv), "--mf4", str(mf4)]) == 0
    with MDF(str(mf4)) as mdf:
        assert mdf.get("vx").unit == "m/s" and mdf.get("engine_speed").unit == "rad/s"
        assert len(mdf.get("engine_speed").samples) == 100 and len(mdf.get("vx").samples) == 200
        assert "CG" in mdf.get("vx").comment  # the description of msg_conventions/signals.yaml
    back = load_log_table(mf4)
    assert np.array_equal(back["t"], t) and np.array_equal(back["vx"], table["vx"])
    assert np.array_equal(back["engine_speed"][::2], table["engine_speed"][::2])
    meas = load_any_measurement(mf4)  # every workbench command reads it like a CSV
    assert meas.source == str(mf4) and np.isfinite(meas.table["vx"]).all()
