"""The diagnosis' fast paths give what the plain code gives, bit for bit (issue 9 speed work).

References are computed here, independently of the code under test: scipy's ``filtfilt`` row by row (odd
padding of 3 max(len(a), len(b)) samples, the workbench's low-pass), ``np.interp`` over the finite samples of a
row (the workbench's gap fill), and the OpenBLAS thread count read back from the libraries.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import butter, filtfilt

from awd_sim.workbench.residual.lowpass import _fill, _fill_row, _lowpass_rows, aligned_lowpassed
from awd_sim.workbench.threads import _controls, single_blas_thread


def _rows(seed: int, k: int, n: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.cumsum(rng.normal(size=(k, n)), axis=1) * rng.uniform(0.01, 100.0)


@pytest.mark.parametrize(
    ("fs", "fc", "n"), [(100.0, 5.0, 2001), (100.0, 1.0, 16), (50.0, 10.0, 700), (200.0, 2.0, 999)]
)
def test_lowpass_rows_equals_scipy_filtfilt_per_row(fs, fc, n):
    y = _rows(int(fs + fc + n), 7, n)
    y[3, 10] = np.inf  # a non-finite sample propagates as in scipy
    b, a = butter(2, fc / (0.5 * fs))
    expected = np.vstack([filtfilt(b, a, row, padlen=min(9, n - 1)) for row in y])
    np.testing.assert_array_equal(_lowpass_rows(y, fs, fc), expected)


def test_lowpass_rows_above_nyquist_is_a_copy():
    y = _rows(1, 3, 100)
    out = _lowpass_rows(y, 10.0, 6.0)
    np.testing.assert_array_equal(out, y)
    assert out is not y


def test_the_gap_fills_equal_interpolation_over_the_finite_samples():
    y = _rows(2, 6, 300)
    y[1, :40] = np.nan  # leading gap
    y[2, -13:] = np.nan  # trailing gap
    y[3, [5, 6, 100, 299]] = np.nan  # inner and end gaps
    y[4, :] = np.nan  # nothing finite: zeros
    idx = np.arange(300)
    expected = []
    for row in y:
        ok = np.isfinite(row)
        expected.append(np.interp(idx, idx[ok], row[ok]) if ok.any() else np.zeros(300))
    compiled = np.empty(300)
    for row, want in zip(y, expected, strict=True):
        _fill_row(row, compiled)  # the aligned_lowpassed kernel's fill
        np.testing.assert_array_equal(compiled, want)
        np.testing.assert_array_equal(_fill(row), want)


def _reference_aligned_lowpassed(t, ts, y, fs, fc):
    """np.interp per row (NaN outside), np.interp over its finite samples, scipy's filtfilt, NaN where not finite."""
    out = []
    for row in y:
        al = np.interp(t, ts, row, left=np.nan, right=np.nan)
        ok = np.isfinite(al)
        idx = np.arange(t.size)
        filled = np.interp(idx, idx[ok], al[ok]) if ok.any() else np.zeros(t.size)
        if 0 < fc < 0.5 * fs and t.size >= 16:
            b, a = butter(2, fc / (0.5 * fs))
            filled = filtfilt(b, a, filled, padlen=min(9, t.size - 1))
        out.append(np.where(ok, filled, np.nan))
    return np.vstack(out)


@pytest.mark.parametrize(
    ("n", "m", "shift", "fs", "fc"),
    [(2001, 2001, 0.055, 100.0, 5.0), (2001, 2001, -0.3, 100.0, 5.0), (700, 3500, 0.0, 50.0, 10.0),
     (999, 400, 0.013, 200.0, 2.0), (12, 12, 0.01, 100.0, 5.0), (300, 300, 0.02, 10.0, 6.0), (50, 1, 0.0, 100.0, 5.0)],
)  # fmt: skip
def test_aligned_lowpassed_equals_interpolation_fill_and_filtfilt(n, m, shift, fs, fc):
    t = 3.0 + np.arange(n) / fs  # a log's time base; the simulation's own, shifted by the offset
    ts = (3.0 + np.linspace(0.0, (n - 1) / fs, m) if m > 1 else np.array([t[n // 2]])) + shift
    y = _rows(n + m, 5, m)
    if m > 20:
        y[1, 7:11] = np.nan  # a gap inside the simulated signal: interpolated over by the fill
        y[2, -3] = np.inf  # a non-finite sample
        y[3, :] = np.nan  # nothing finite
        y[4, 5] = y[4, 6]  # equal neighbours
    np.testing.assert_array_equal(aligned_lowpassed(t, ts, y, fs, fc), _reference_aligned_lowpassed(t, ts, y, fs, fc))


def test_single_blas_thread_sets_one_thread_and_restores():
    controls = _controls()
    if not controls:
        pytest.skip("no bundled OpenBLAS found (numpy/scipy not from the wheels)")
    before = [get() for _, get in controls]
    with single_blas_thread():
        assert [get() for _, get in controls] == [1] * len(controls)
        with single_blas_thread():  # nested: still one, and the outer exit restores
            assert [get() for _, get in controls] == [1] * len(controls)
        assert [get() for _, get in controls] == [1] * len(controls)
    assert [get() for _, get in controls] == before
