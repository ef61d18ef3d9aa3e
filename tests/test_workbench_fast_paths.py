"""The diagnosis' fast paths give what the plain code gives, bit for bit (issue 9 speed work).

References are computed here, independently of the code under test: scipy's ``filtfilt`` row by row (odd
padding of 3 max(len(a), len(b)) samples, the workbench's low-pass), ``np.interp`` over the finite samples of a
row (the workbench's gap fill), and the OpenBLAS thread count read back from the libraries.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import butter, filtfilt

from awd_sim.workbench.estimators.fit import _fill_rows, _lowpass_rows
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


def test_fill_rows_equals_interpolation_over_the_finite_samples():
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
    np.testing.assert_array_equal(_fill_rows(y), np.vstack(expected))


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
