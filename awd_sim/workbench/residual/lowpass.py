"""A run's signals on the log's time base, gap-filled and low-passed: the zero-phase 2nd-order Butterworth filter of
the workbench (:func:`_lowpass_rows`, equal to scipy's ``filtfilt``), the gap fill (:func:`_fill`, :func:`_fill_row`,
``np.interp`` over the finite samples) and both with the alignment in one compiled pass (:func:`aligned_lowpassed`,
what the diagnosis' Evaluator and the calibration's Objective evaluate every run with). Equalities checked in
tests/test_workbench_fast_paths.py."""

from __future__ import annotations

import functools

import numpy as np

from awd_sim.models.compiled import array_kernel
from awd_sim.workbench.residual.dsp import butter2, lfilter_zi

__all__ = ["aligned_lowpassed"]


@functools.lru_cache(maxsize=64)
def _butter2(wn: float) -> tuple[np.ndarray, np.ndarray]:
    """Second-order Butterworth low-pass (b, a) at normalised cut-off ``wn`` (designed once: a diagnosis filters
    thousands of signals at the same few cut-offs)."""
    return butter2(wn)  # scipy.signal.butter(2, wn) bit for bit, without importing scipy.signal (dsp)


def _lowpass(y: np.ndarray, fs: float, fc: float) -> np.ndarray:
    """Zero-phase 2nd-order Butterworth low-pass of one signal at ``fc`` [Hz] (:func:`_lowpass_rows`)."""
    return _lowpass_rows(np.asarray(y, dtype=float)[None, :], fs, fc)[0]


@functools.lru_cache(maxsize=64)
def _butter2_zi(wn: float) -> np.ndarray:
    """Steady-state initial conditions of :func:`_butter2` (``lfilter_zi``), shape (1, order)."""
    b, a = _butter2(wn)
    return lfilter_zi(b, a).reshape(1, -1)


def _lowpass_rows(y: np.ndarray, fs: float, fc: float) -> np.ndarray:
    """Zero-phase 2nd-order Butterworth low-pass at ``fc`` [Hz] of every row of ``y`` (signals x samples at
    ``fs`` [Hz]); a copy when ``fc`` is not below Nyquist or a row has fewer than 16 samples.

    Equal bit for bit to ``scipy.signal.filtfilt(b, a, row, padlen=min(9, n - 1))`` per row (odd extension,
    forward and backward ``lfilter`` started from ``lfilter_zi`` scaled by the first sample; checked in
    tests/test_workbench_fast_paths.py), with the initial conditions solved for once per cut-off and the
    recursion compiled: a diagnosis filters some thousand signal matrices."""
    n = y.shape[-1]
    if fc <= 0 or fc >= 0.5 * fs or n < 16:
        return y.copy()
    wn = fc / (0.5 * fs)
    b, a = _butter2(wn)
    zi = _butter2_zi(wn)
    edge = min(3 * max(len(a), len(b)), n - 1)
    x = np.asarray(y, dtype=float)
    ext = np.concatenate((2 * x[:, :1] - x[:, edge:0:-1], x, 2 * x[:, -1:] - x[:, -2 : -(edge + 2) : -1]), axis=-1)
    b, a = b / a[0], a / a[0]  # what lfilter does first (a[0] is 1 here)
    f = _lfilter2_rows(b, a, ext, zi * ext[:, :1])
    r = _lfilter2_rows(b, a, np.ascontiguousarray(f[:, ::-1]), zi * f[:, -1:])
    return r[:, ::-1][:, edge:-edge] if edge > 0 else r[:, ::-1]


@array_kernel
def _lfilter2_rows(b: np.ndarray, a: np.ndarray, x: np.ndarray, z0: np.ndarray) -> np.ndarray:
    """``scipy.signal.lfilter(b, a, x[i], zi=z0[i])[0]`` for every row of ``x``, for a second-order filter
    (b, a normalised by a[0]): :func:`_lfilter2` row by row."""
    out = np.empty_like(x)
    for i in range(x.shape[0]):
        _lfilter2(b, a, x[i], z0[i, 0], z0[i, 1], out[i], False)
    return out


@array_kernel
def _lfilter2(b: np.ndarray, a: np.ndarray, x: np.ndarray, z1: float, z2: float, out: np.ndarray, back: bool) -> None:
    """``out = scipy.signal.lfilter(b, a, x, zi=[z1, z2])[0]`` for a second-order filter (b, a normalised by a[0]),
    over ``x`` reversed when ``back`` (out then in x's order): the transposed direct form II of scipy's C loop,
    the same products and sums in the same order (y = z1 + b0 x; z1 = (z2 + x b1) - y a1; z2 = x b2 - y a2), so
    equal to it bit for bit."""
    b0, b1, b2, a1, a2 = b[0], b[1], b[2], a[1], a[2]
    n = x.size
    for q in range(n):
        k = n - 1 - q if back else q
        xn = x[k]
        yn = z1 + b0 * xn
        z1 = z2 + xn * b1 - yn * a1
        z2 = xn * b2 - yn * a2
        out[k] = yn


def aligned_lowpassed(t: np.ndarray, ts: np.ndarray, y: np.ndarray, fs: float, fc: float) -> np.ndarray:
    """Every row of ``y`` (signals x samples at the times ``ts`` [s], increasing) interpolated onto ``t`` (NaN
    outside ``ts``), its gaps filled and low-passed at ``fc`` [Hz] (``t`` sampled at ``fs`` [Hz]), NaN where the
    interpolation is not finite: in one compiled pass, equal bit for bit to ``np.interp(t, ts, row, left=nan,
    right=nan)`` per row, then :func:`_fill`, :func:`_lowpass_rows` and the mask (checked in
    tests/test_workbench_fast_paths.py). A diagnosis evaluates some thousand runs, and the four numpy steps cost
    about half an evaluation."""
    n = t.size
    y = np.ascontiguousarray(y, dtype=float)
    if fc <= 0 or fc >= 0.5 * fs or n < 16:
        return _align_fill_filter(t, ts, y, np.zeros(3), np.zeros(3), np.zeros((1, 2)), 0, False)
    wn = fc / (0.5 * fs)
    b, a = _butter2(wn)
    edge = min(3 * max(len(a), len(b)), n - 1)
    return _align_fill_filter(t, ts, y, b / a[0], a / a[0], _butter2_zi(wn), edge, True)


@array_kernel
def _interp_nan(x: np.ndarray, xp: np.ndarray, fp: np.ndarray, out: np.ndarray) -> None:
    """``out[:] = np.interp(x, xp, fp, left=nan, right=nan)`` for increasing ``x`` and ``xp``: numpy's C loop
    (the last ``j`` with xp[j] <= x; x on xp[j] or on the last point: fp[j]; else the slope from the left point,
    from the right one if that is NaN)."""
    m = xp.size
    j = 0
    for i in range(x.size):
        xv = x[i]
        if m == 1:
            out[i] = fp[0] if xv == xp[0] else np.nan
            continue
        if xv < xp[0] or xv > xp[m - 1] or np.isnan(xv):
            out[i] = np.nan
            continue
        while j + 1 < m and xp[j + 1] <= xv:
            j += 1
        while j > 0 and xp[j] > xv:
            j -= 1
        if j == m - 1 or xp[j] == xv:
            out[i] = fp[j]
            continue
        slope = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j])
        v = slope * (xv - xp[j]) + fp[j]
        if np.isnan(v):
            v = slope * (xv - xp[j + 1]) + fp[j + 1]
            if np.isnan(v) and fp[j] == fp[j + 1]:
                v = fp[j]
        out[i] = v


@array_kernel
def _fill_row(a: np.ndarray, out: np.ndarray) -> None:
    """``out[:] = _fill(a)``: ``np.interp`` over the finite samples (their index as x), zeros if none."""
    n = a.size
    first, last, count = -1, -1, 0
    for k in range(n):
        if np.isfinite(a[k]):
            if first < 0:
                first = k
            last = k
            count += 1
    if count == 0:
        out[:] = 0.0
        return
    prev = first
    for k in range(n):
        if k <= first:
            out[k] = a[first]
        elif k >= last:
            out[k] = a[last]
        elif np.isfinite(a[k]):
            out[k] = a[k]
            prev = k
        else:
            nxt = k + 1
            while not np.isfinite(a[nxt]):
                nxt += 1
            slope = (a[nxt] - a[prev]) / float(nxt - prev)
            v = slope * float(k - prev) + a[prev]
            if np.isnan(v):
                v = slope * float(k - nxt) + a[nxt]
                if np.isnan(v) and a[prev] == a[nxt]:
                    v = a[prev]
            out[k] = v


@array_kernel
def _align_fill_filter(
    t: np.ndarray, ts: np.ndarray, y: np.ndarray, b: np.ndarray, a: np.ndarray, zi: np.ndarray, edge: int,
    lowpass: bool,
) -> np.ndarray:  # fmt: skip
    """:func:`aligned_lowpassed` once the filter is designed (``lowpass`` False: interpolation and mask only)."""
    k, n = y.shape[0], t.size
    out = np.empty((k, n))
    al = np.empty(n)
    filled = np.empty(n)
    ext = np.empty(n + 2 * edge)
    fwd = np.empty(n + 2 * edge)
    for i in range(k):
        _interp_nan(t, ts, y[i], al)
        if not lowpass:
            for q in range(n):
                out[i, q] = al[q] if np.isfinite(al[q]) else np.nan
            continue
        _fill_row(al, filled)
        for q in range(edge):  # odd extension, as _lowpass_rows
            ext[q] = 2 * filled[0] - filled[edge - q]
            ext[n + edge + q] = 2 * filled[n - 1] - filled[n - 2 - q]
        ext[edge : edge + n] = filled
        _lfilter2(b, a, ext, zi[0, 0] * ext[0], zi[0, 1] * ext[0], fwd, False)
        last = fwd[ext.size - 1]
        _lfilter2(b, a, fwd, zi[0, 0] * last, zi[0, 1] * last, ext, True)  # the backward pass, back into ext
        for q in range(n):
            out[i, q] = ext[edge + q] if np.isfinite(al[q]) else np.nan
    return out


def _fill(y: np.ndarray) -> np.ndarray:
    ok = np.isfinite(y)
    if ok.all() or not ok.any():
        return np.where(ok, y, 0.0)
    idx = np.arange(y.size)
    return np.interp(idx, idx[ok], y[ok])
