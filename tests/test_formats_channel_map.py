"""The channel map: a restricted expression language that runs no code, pint conversions to the canonical SI units,
a common time base that keeps gaps as NaN, and one clear error per bad key naming the map file."""

from __future__ import annotations

import math

import numpy as np
import pytest

from awd_sim.cli import main
from awd_sim.workbench.formats.align import Series, common_grid, to_grid
from awd_sim.workbench.formats.channel_map import load_channel_map
from awd_sim.workbench.formats.errors import FormatError
from awd_sim.workbench.formats.expr import ExpressionError, parse_expression


@pytest.mark.parametrize(
    "text",
    [
        "__import__('os').system('true')",
        "A.B.__class__()",
        "(lambda: 1)()",
        "A if B else C",
        "A[0]",
        "open('x')",
        "mean(A, axis=0)",
        "A ** 2",
        "'text'",
    ],
)
def test_an_expression_outside_the_grammar_is_rejected_before_anything_runs(text):
    with pytest.raises(ExpressionError):
        parse_expression(text)


def test_an_expression_combines_dotted_and_quoted_channels_elementwise():
    e = parse_expression("mean(MSG.A, `Wheel speed [km/h]`) - 2 * abs(B) / 4 + -min(B, 0)")
    assert e.names == ("MSG.A", "Wheel speed [km/h]", "B")
    a, w, b = np.array([1.0, 3.0, np.nan]), np.array([3.0, 5.0, 1.0]), np.array([-2.0, 4.0, 0.0])
    got = e.evaluate({"MSG.A": a, "Wheel speed [km/h]": w, "B": b})
    assert got[:2].tolist() == [(1 + 3) / 2 - 1 + 2, (3 + 5) / 2 - 2 - 0] and np.isnan(got[2])


def _map(tmp_path, body: str):
    p = tmp_path / "map.yaml"
    p.write_text("signals:\n" + body)
    return load_channel_map(p)


@pytest.mark.parametrize(
    "sig, unit, scale, value, expected",
    [
        ("vx", "km/h", "1", 36.0, 10.0),
        ("steer", "deg", "1/16.88", 16.88, math.pi / 180),
        ("engine_speed", "rpm", "1", 3000.0, 3000 * 2 * math.pi / 60),
        ("awd_pressure", "bar", "1", 12.5, 12.5e5),
        ("ax", "g", "-1", 0.5, -0.5 * 9.80665),
        ("wheel_speed_fl", "km/h", "1/(0.35 m)", 36.0, 10.0 / 0.35),
        ("throttle", "%", "1", 40.0, 0.4),
        ("yaw_rate", "deg/s", "1", 90.0, math.pi / 2),
    ],
)
def test_units_convert_to_the_canonical_si_unit_through_pint(tmp_path, sig, unit, scale, value, expected):
    cmap = _map(tmp_path, f"  {sig}: {{channel: X, unit: '{unit}', scale: '{scale}'}}\n")
    a, b = cmap.signals[sig].conversion(None, "here")
    assert a * value + b == pytest.approx(expected, rel=1e-12)


def test_an_offset_with_a_unit_is_converted_and_a_plain_one_is_si(tmp_path):
    body = "  steer: {channel: X, unit: deg, offset: 1 deg}\n  vx: {channel: Y, unit: km/h, offset: 0.5}\n"
    cmap = _map(tmp_path, body)
    a, b = cmap.signals["steer"].conversion(None, "here")
    assert b == pytest.approx(math.pi / 180)
    assert cmap.signals["vx"].conversion(None, "here")[1] == 0.5


@pytest.mark.parametrize(
    "body, words",
    [
        ("  vx: {channel: X, unit: rpm}\n", ["signals.vx", "'rpm'", "'m/s'"]),
        ("  wheel_speed_fl: {channel: X, unit: km/h, scale: 1/0.35}\n", ["signals.wheel_speed_fl", "rad/s"]),
        ("  vx: {channel: X, unit: furlongs_per_blink}\n", ["signals.vx.unit", "furlongs_per_blink"]),
        ("  speed: {channel: X, unit: m/s}\n", ["signals.speed", "not a canonical table signal"]),
        ("  vx: {channel: X, expr: Y, unit: m/s}\n", ["signals.vx", "exactly one of"]),
        ("  vx: {expr: 'os.system(1)', unit: m/s}\n", ["signals.vx.expr", "not allowed"]),
        ("  vx: {channel: X, unit: m/s, interpolation: cubic}\n", ["signals.vx.interpolation", "'linear'"]),
        ("  vx: {channel: X, unit: m/s, gain: 2}\n", ["signals.vx", "unknown key", "gain"]),
    ],
)
def test_a_bad_map_key_is_one_error_naming_the_file_and_the_key(tmp_path, body, words):
    with pytest.raises(FormatError) as e:
        _map(tmp_path, body)
    text = str(e.value)
    assert text.startswith(str(tmp_path / "map.yaml")) and "\n" not in text
    for w in words:
        assert w in text


def test_a_bad_time_base_is_named(tmp_path):
    p = tmp_path / "map.yaml"
    p.write_text("time_base: {rate_hz: -5}\nsignals:\n  vx: {channel: X, unit: m/s}\n")
    with pytest.raises(FormatError, match=r"map.yaml: time_base.rate_hz: -5"):
        load_channel_map(p)


def test_a_missing_map_file_is_exit_2_naming_it(tmp_path, capsys):
    code = main(["import", str(tmp_path / "x.mf4"), "--channels", str(tmp_path / "nomap.yaml"), "--out", "o.csv"])
    assert code == 2 and "error:" in capsys.readouterr().err


def test_gaps_longer_than_the_limit_stay_nan_and_shorter_ones_are_interpolated():
    t = np.array([0.0, 0.1, 0.2, 0.6, 0.7])  # 0.4 s gap between 0.2 and 0.6
    s = Series("x", t, np.array([0.0, 1.0, 2.0, 6.0, 7.0]))
    grid = np.arange(0.0, 0.75, 0.05)
    y = to_grid(s, grid, max_gap_s=0.25)
    assert np.allclose(y[:5], [0.0, 0.5, 1.0, 1.5, 2.0]) and np.allclose(y[12:], [6.0, 6.5, 7.0])
    assert np.isnan(y[5:12]).all()
    assert np.isfinite(to_grid(s, grid, max_gap_s=0.5)).all()  # a longer limit bridges it


def test_previous_holds_the_earlier_sample_and_nan_samples_are_gaps():
    s = Series("flag", np.array([0.0, 0.1, 0.2, 0.3]), np.array([0.0, 1.0, np.nan, 0.0]))
    y = to_grid(s, np.array([0.0, 0.05, 0.1, 0.15, 0.25, 0.3]), max_gap_s=0.15, interpolation="previous")
    # the NaN sample at 0.2 s leaves 0.2 s between 0.1 and 0.3 s, more than max_gap_s: 0.15 and 0.25 s are a gap
    assert y[:3].tolist() == [0.0, 0.0, 1.0] and np.isnan(y[3:5]).all() and y[5] == 0.0


def test_the_grid_spans_the_overlap_or_the_union_at_the_fastest_raster():
    fast = Series("a", np.arange(1.0, 5.0, 0.01), np.zeros(400))
    slow = Series("b", np.arange(0.0, 4.0, 0.1), np.zeros(40))
    t0, dt, n = common_grid([fast, slow], "fastest", "overlap")
    assert (t0, dt) == (1.0, 0.01) and t0 + dt * (n - 1) == pytest.approx(3.9)
    t0, dt, n = common_grid([fast, slow], 50.0, "union")
    assert (t0, dt) == (0.0, 0.02) and t0 + dt * (n - 1) == pytest.approx(4.98)


def test_a_csv_with_its_own_channel_names_is_read_through_the_map(tmp_path):
    from awd_sim.workbench.formats import load_log_table

    t = np.arange(0.0, 1.0, 0.01)
    csv = tmp_path / "bench.csv"
    csv.write_text("t,Speed [km/h],SWA_deg\n" + "".join(f"{a!r},{36.0 + a!r},{16.0 * a!r}\n" for a in t.tolist()))
    (tmp_path / "map.yaml").write_text(
        "time_base: {rate_hz: 100, t0: log}\nsignals:\n"
        "  vx: {expr: '`Speed [km/h]` - 36', unit: km/h}\n  steer: {channel: SWA_deg, unit: deg, scale: 1/16}\n"
    )
    table = load_log_table(csv, tmp_path / "map.yaml")
    assert np.allclose(table["t"], t) and np.allclose(table["vx"], t / 3.6)
    assert np.allclose(table["steer"], np.radians(t))
