"""Per-signal metrics and the ISO/TS 18571 rating, checked against hand-computed cases."""

from __future__ import annotations

import math

import numpy as np
import pytest

from awd_sim.workbench.residual.iso18571 import IsoParams, dtw_path, iso18571, rating_class
from awd_sim.workbench.residual.metrics import signal_metrics

DT = 0.01
T = np.arange(0.0, 10.0, DT)  # 1000 samples, 10 s


def pulse(t: np.ndarray) -> np.ndarray:
    """Non-periodic test signal (a windowed oscillation), so a time shift has one best alignment."""
    return np.exp(-(((t - 5.0) / 1.2) ** 2)) * np.sin(2 * np.pi * 0.8 * t)


def test_identical_signals_are_perfect():
    y = pulse(T)
    m = signal_metrics(T, y, y.copy())
    assert m.r == pytest.approx(1.0, abs=1e-12)
    assert m.fit_percent == pytest.approx(100.0, abs=1e-9)
    assert m.nrmse == 0.0 and m.bias == 0.0 and m.max_abs_error == 0.0
    iso = m.iso18571
    assert (iso.corridor, iso.phase, iso.magnitude, iso.slope, iso.total) == pytest.approx((1, 1, 1, 1, 1))


def test_shifted_sine_with_bias_matches_hand_computed_metrics():
    # y = A sin(wt), yhat = A sin(w(t - phi)) + b over 5 whole periods (0.5 Hz, 10 s at 100 Hz).
    # e = -2A sin(w phi/2) cos(wt - w phi/2) + b  ->  mean(e) = b,  mean(e^2) = 2 A^2 sin^2(w phi/2) + b^2,
    # range(y) = 2A (peaks at t = 0.5 + 2k are sampled), corr = cos(w phi), ||y - mean y|| = A sqrt(N/2).
    a, w, phi, b = 2.0, 2 * np.pi * 0.5, 0.1, 0.3
    y = a * np.sin(w * T)
    yhat = a * np.sin(w * (T - phi)) + b
    m = signal_metrics(T, y, yhat)
    rmse = math.sqrt(2 * a**2 * math.sin(w * phi / 2) ** 2 + b**2)
    assert m.bias == pytest.approx(b, abs=1e-12)
    assert m.nrmse == pytest.approx(rmse / (2 * a), rel=1e-9)
    assert m.r == pytest.approx(math.cos(w * phi), rel=1e-9)
    assert m.fit_percent == pytest.approx(100 * (1 - rmse / (a / math.sqrt(2))), rel=1e-9)


def test_max_error_and_its_time_are_found():
    y = np.sin(T)
    yhat = y.copy()
    yhat[321] += 0.7
    yhat[600] -= 0.4
    m = signal_metrics(T, y, yhat)
    assert m.max_abs_error == pytest.approx(0.7)
    assert m.t_max_error == pytest.approx(3.21)


def test_nan_samples_are_masked_out():
    y = np.sin(T)
    yhat = y + 0.1
    y_holes = y.copy()
    yhat_holes = yhat.copy()
    y_holes[100:150] = np.nan
    yhat_holes[400] = np.nan
    yhat_holes[401] = 1e6  # would dominate if measured were NaN here; it is not -> counts
    yhat_holes[120] = 1e6  # measured NaN here -> must be ignored
    yhat_holes[401] = yhat[401]
    m = signal_metrics(T, y_holes, yhat_holes)
    assert m.n_samples == 1000 - 50 - 1
    assert m.bias == pytest.approx(0.1)
    assert m.max_abs_error == pytest.approx(0.1)


def test_constant_measured_signal_gives_undefined_normalised_metrics():
    m = signal_metrics(T, np.zeros_like(T), 0.01 * np.sin(T))
    assert math.isnan(m.r) and math.isnan(m.nrmse) and math.isnan(m.fit_percent)
    assert m.measured_range == 0.0
    assert m.max_abs_error == pytest.approx(0.01, rel=1e-3)


def test_pure_time_shift_lowers_phase_by_the_hand_computed_amount_but_not_magnitude():
    # shift of 50 samples, search limit eps_p * N = 200 samples -> E_P = (200 - 50) / 200
    c = pulse(T)
    t_shifted = pulse(T - 50 * DT)
    r = iso18571(c, t_shifted, DT)
    assert r.shift_samples == 50
    assert r.phase == pytest.approx(0.75)
    assert r.magnitude > 0.99
    assert r.slope > 0.99
    assert r.corridor < 0.9  # unshifted pointwise comparison does see the shift


def test_time_shift_beyond_search_limit_gives_zero_phase():
    bump = lambda t: np.exp(-(((t - 3.0) / 0.5) ** 2))  # noqa: E731  single bump, no periodic alias
    r = iso18571(bump(T), bump(T - 2.5), DT)  # 250 samples > limit of 200
    assert abs(r.shift_samples) == 200
    assert r.phase == 0.0


def test_scaling_lowers_magnitude_not_phase_and_more_scaling_lowers_it_more():
    c = pulse(T)
    r12 = iso18571(c, 1.2 * c, DT)
    r14 = iso18571(c, 1.4 * c, DT)
    assert r12.phase == 1.0 and r14.phase == 1.0
    assert r12.magnitude < 0.95
    assert r14.magnitude < r12.magnitude


def test_noise_lowers_slope_much_more_than_magnitude():
    # white noise is amplified by differentiation (even after the standard's 9-point derivative smoothing)
    rng = np.random.default_rng(0)
    c = np.sin(2 * np.pi * 0.3 * T)
    r = iso18571(c, c + 0.1 * rng.standard_normal(T.size), DT)
    assert 1.0 - r.slope > 2.0 * (1.0 - r.magnitude)
    assert r.slope < 0.7
    assert r.phase == 1.0


def test_prefilter_recovers_slope_on_noisy_signal():
    rng = np.random.default_rng(0)
    c = np.sin(2 * np.pi * 0.3 * T)
    noisy = c + 0.1 * rng.standard_normal(T.size)
    raw = iso18571(c, noisy, DT)
    filt = iso18571(c, noisy, DT, IsoParams(prefilter_hz=2.0))
    assert filt.slope > raw.slope + 0.2


@pytest.mark.parametrize(
    ("offset_frac", "expected"),
    [
        (0.02, 1.0),  # inside the inner corridor (0.05 * max|C|)
        (0.2, ((0.5 - 0.2) / (0.5 - 0.05)) ** 2),  # between the corridors, kz = 2
        (0.6, 0.0),  # outside the outer corridor (0.5 * max|C|)
    ],
)
def test_corridor_score_of_constant_offset_matches_hand_computation(offset_frac, expected):
    c = np.sin(2 * np.pi * 0.5 * T)  # max|C| = 1 (sampled at the peaks)
    r = iso18571(c, c + offset_frac, DT)
    assert r.corridor == pytest.approx(expected, abs=1e-12)


def test_weights_define_the_total():
    c = pulse(T)
    tt = 1.1 * pulse(T - 0.2)
    only_corridor = iso18571(c, tt, DT, IsoParams(w_corridor=1.0, w_phase=0, w_magnitude=0, w_slope=0))
    only_phase = iso18571(c, tt, DT, IsoParams(w_corridor=0, w_phase=1.0, w_magnitude=0, w_slope=0))
    assert only_corridor.total == pytest.approx(only_corridor.corridor)
    assert only_phase.total == pytest.approx(only_phase.phase)
    std = iso18571(c, tt, DT)
    expected = 0.4 * std.corridor + 0.2 * std.phase + 0.2 * std.magnitude + 0.2 * std.slope
    assert std.total == pytest.approx(expected)


def test_local_time_warp_is_absorbed_by_dtw_magnitude():
    # T is C with a non-uniform local time distortion: DTW re-aligns it, so magnitude stays high
    c = pulse(T)
    warped = pulse(T + 0.08 * np.sin(2 * np.pi * T / 10.0))
    r = iso18571(c, warped, DT)
    assert r.magnitude > 0.95
    assert r.corridor < 0.98


def test_dtw_path_of_repeated_sample_has_zero_cost():
    c = np.array([0.0, 1.0, 2.0, 3.0, 2.0, 1.0])
    t = np.array([0.0, 1.0, 2.0, 2.0, 3.0, 2.0, 1.0])
    i, j = dtw_path(c, t)
    assert np.all(c[i] == t[j])
    assert (i[0], j[0]) == (0, 0) and (i[-1], j[-1]) == (c.size - 1, t.size - 1)
    assert np.all(np.diff(i) >= 0) and np.all(np.diff(j) >= 0)


def test_rating_classes_follow_the_standard_boundaries():
    assert rating_class(0.95) == "excellent"
    assert rating_class(0.94) == "good"
    assert rating_class(0.81) == "good"
    assert rating_class(0.8) == "fair"
    assert rating_class(0.58) == "poor"
