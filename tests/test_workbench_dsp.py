"""awd_sim.workbench.residual.dsp equals the scipy.signal routines it stands in for, bit for bit (issue 18,
start-up)."""

from __future__ import annotations

import numpy as np
import pytest

from awd_sim.workbench.residual import dsp

signal = pytest.importorskip("scipy.signal")


def _bitwise(x: np.ndarray, y: np.ndarray) -> bool:
    x, y = np.asarray(x), np.asarray(y)
    return x.shape == y.shape and x.dtype == y.dtype and x.tobytes() == y.tobytes()


@pytest.mark.parametrize("wn", [1e-4, 0.01, 0.02, 0.1, 0.2, 1 / 3, 0.5, 0.75, 0.999, *np.geomspace(1e-3, 0.99, 97)])
def test_butter2_and_its_initial_conditions_equal_scipy_bitwise(wn):
    b, a = dsp.butter2(float(wn))
    b_ref, a_ref = signal.butter(2, float(wn))
    assert _bitwise(b, b_ref) and _bitwise(a, a_ref)
    assert _bitwise(dsp.lfilter_zi(b, a), signal.lfilter_zi(b_ref, a_ref))


def test_lfilter_zi_of_an_unnormalised_filter_equals_scipy_bitwise():
    b, a = np.array([0.3, 0.5, 0.2]), np.array([2.0, -0.7, 0.11])
    assert _bitwise(dsp.lfilter_zi(b, a), signal.lfilter_zi(b, a))


@pytest.mark.parametrize(
    ("n", "fc", "fs"),
    [(2301, 10.0, 100.0), (16, 10.0, 100.0), (601, 3.0, 100.0), (1200, 49.0, 100.0), (5000, 60.0, 1e3)],
)
def test_iso_prefilter_equals_scipy_sosfiltfilt_bitwise(n, fc, fs):
    rng = np.random.default_rng(n)
    x = np.cumsum(rng.normal(size=n)) + 5.0 * np.sin(np.arange(n) / 20.0)
    ref = signal.sosfiltfilt(signal.butter(2, fc, fs=fs, output="sos"), x)
    assert _bitwise(dsp.butter2_filtfilt(x, fc, fs), ref)


@pytest.mark.parametrize(("n1", "n2"), [(2301, 2301), (1000, 37), (7, 1201), (1, 9), (9, 1), (97, 97), (2, 3)])
def test_fftconvolve_full_equals_scipy_bitwise(n1, n2):
    rng = np.random.default_rng(n1 * 1000 + n2)
    a, b = rng.normal(size=n1), rng.normal(size=n2) * 1e3
    assert _bitwise(dsp.fftconvolve_full(a, b), signal.fftconvolve(a, b, mode="full"))
    m = (rng.random(n1) > 0.3).astype(float)  # the 0/1 masks of the time-offset correlation
    assert _bitwise(dsp.fftconvolve_full(m, b[::-1]), signal.fftconvolve(m, b[::-1], mode="full"))


@pytest.mark.parametrize(("shape", "size", "axis"), [((2301,), 61, -1), ((13, 2000), 31, 1), ((5, 40), 101, 1),
                                                     ((7, 3), 1, 0), ((40, 6), 9, 0), ((1,), 5, -1)])  # fmt: skip
def test_moving_max_equals_scipy_maximum_filter1d_bitwise(shape, size, axis):
    ndimage = pytest.importorskip("scipy.ndimage")
    rng = np.random.default_rng(size)
    x = np.abs(rng.normal(size=shape)) * np.where(rng.random(shape) > 0.7, 1e3, 1.0)
    assert _bitwise(dsp.moving_max(x, size, axis=axis), ndimage.maximum_filter1d(x, size=size, axis=axis))


def test_moving_max_refuses_an_even_window():
    with pytest.raises(ValueError, match="odd"):
        dsp.moving_max(np.zeros(5), 4)


def test_bad_cut_off_is_refused():
    with pytest.raises(ValueError, match="0 < Wn < 1"):
        dsp.butter2(1.0)
    with pytest.raises(ValueError, match="0 < Wn < 1"):
        dsp.butter2(60.0, fs=100.0)
