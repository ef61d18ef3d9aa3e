"""The scipy.signal routines a diagnosis needs, without importing scipy.signal (issue 18, start-up), and the
moving maximum of scipy.ndimage (``maximum_filter1d``; importing scipy.ndimage cost 0.1 s of every diagnosis).

``import scipy.signal`` costs 0.5-0.8 s (it imports scipy.stats, scipy.interpolate, scipy.spatial and the window
functions): a tenth of a cached ``awd-sim diagnose``, for a 2nd-order Butterworth design, its steady-state initial
conditions, its zero-phase filter (the ISO 18571 prefilter) and one FFT convolution. These are the same
operations in the same order as scipy 1.17's ``butter(2, wn)`` (buttap, lp2lp_zpk, bilinear_zpk, zpk2tf; its
'sos' form is the same single section), ``lfilter_zi(b, a)``, ``sosfiltfilt(butter(2, wn, output="sos"), x)`` and
``fftconvolve(a, b, mode="full")`` on 1-D real arrays, so the results are equal bit for bit
(tests/test_workbench_dsp.py checks it against scipy.signal over a range of inputs: run it after a scipy update).
"""

from __future__ import annotations

import numpy as np

from awd_sim.models.compiled import array_kernel

__all__ = ["butter2", "lfilter_zi", "butter2_filtfilt", "fftconvolve_full", "moving_max"]


def _poly(roots: np.ndarray) -> np.ndarray:
    """Polynomial coefficients from its roots (scipy.signal._polyutils.poly, 1-D)."""
    a = np.ones((1,), dtype=roots.dtype)
    one = np.ones_like(roots[0])
    for zero in roots:
        a = np.convolve(a, np.stack((one, -zero)), mode="full")
    if np.iscomplexobj(a):
        r = np.asarray(roots, dtype=np.complex128)
        if np.all(np.sort(np.imag(r)) == np.sort(np.imag(np.conj(r)))):
            a = np.array(np.real(a), copy=True)
    return a


def butter2(wn: float, fs: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(b, a) of the digital 2nd-order Butterworth low-pass at cut-off ``wn`` (normalised, 1 = Nyquist; or [Hz]
    with the sampling rate ``fs`` [Hz]): ``scipy.signal.butter(2, wn, fs=fs)``."""
    w = np.asarray(wn, dtype=np.float64)
    if fs is not None:
        w = w / (float(fs) / 2)
    if not 0.0 < float(w) < 1.0:
        raise ValueError(f"Digital filter critical frequencies must be 0 < Wn < 1, got {float(w)}")
    n_order = 2
    z = np.asarray([], dtype=np.float64)  # buttap(2)
    m = np.arange(-n_order + 1, n_order, 2, dtype=np.float64)
    p = -np.exp(1j * np.pi * m / (2 * n_order))
    k = 1.0
    fs_d = 2.0
    wo = float(2 * fs_d * np.tan(np.pi * w / fs_d))  # pre-warped; lp2lp_zpk
    degree = p.shape[0] - z.shape[0]
    z, p, k = wo * z, wo * p, k * wo**degree
    fs2 = 2.0 * fs_d  # bilinear_zpk
    z_z = (fs2 + z) / (fs2 - z)
    p_z = (fs2 + p) / (fs2 - p)
    z_z = np.concatenate((z_z, -np.ones(degree)))
    k_z = k * np.real(np.prod(fs2 - z) / np.prod(fs2 - p))
    kk = np.atleast_1d(np.asarray(k_z, dtype=np.result_type(np.real(z_z), np.real(p_z), k_z)))  # zpk2tf
    return np.multiply(kk, _poly(z_z)), np.atleast_1d(_poly(p_z))


def lfilter_zi(b: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Steady-state initial conditions of ``lfilter(b, a)`` for a unit step (``scipy.signal.lfilter_zi``; ``a`` and
    ``b`` of one length, ``a[0] != 0``)."""
    b, a = np.atleast_1d(np.asarray(b)), np.atleast_1d(np.asarray(a))
    if a.shape[0] != b.shape[0] or a[0] == 0.0:
        raise ValueError("lfilter_zi here takes a and b of one length and a[0] != 0")
    if a[0] != 1.0:
        b, a = b / a[0], a / a[0]
    n = a.shape[0]
    first_row = -a[1:] / (1.0 * a[0:1])  # scipy.linalg.companion(a)
    companion = np.zeros((n - 1, n - 1), dtype=first_row.dtype)
    companion[0, :] = first_row
    companion[np.arange(1, n - 1), np.arange(0, n - 2)] = 1
    i_minus_a = np.asarray(np.eye(n - 1) - companion.T, dtype=np.result_type(a, b))
    return np.linalg.solve(i_minus_a, b[1:] - a[1:] * b[0])


@array_kernel
def _biquad(s: np.ndarray, x: np.ndarray, z0: float, z1: float) -> np.ndarray:
    """One second-order section (b0 b1 b2 1 a1 a2), transposed direct form II from state (z0, z1): sosfilt."""
    y = np.empty_like(x)
    b0, b1, b2, a1, a2 = s[0], s[1], s[2], s[4], s[5]
    for n in range(x.size):
        xc = x[n]
        xn = b0 * xc + z0
        z0 = b1 * xc - a1 * xn + z1
        z1 = b2 * xc - a2 * xn
        y[n] = xn
    return y


def butter2_filtfilt(x: np.ndarray, wn: float, fs: float) -> np.ndarray:
    """Zero-phase 2nd-order Butterworth low-pass of the 1-D ``x`` at ``wn`` [Hz], sampled at ``fs`` [Hz]:
    ``scipy.signal.sosfiltfilt(butter(2, wn, fs=fs, output="sos"), x)`` (odd extension of 9 samples)."""
    b, a = butter2(wn, fs)
    sos = np.concatenate((b, a))
    x = np.asarray(x, dtype=np.float64)
    edge = 9  # 3 x (2 x 1 section + 1) taps
    if x.ndim != 1 or x.shape[0] <= edge:
        raise ValueError(f"The length of the input vector x must be greater than padlen, which is {edge}.")
    ext = np.concatenate((2 * x[0:1] - x[edge:0:-1], x, 2 * x[-1:] - x[-2 : -(edge + 2) : -1]))
    zi = 1.0 * lfilter_zi(b, a)  # sosfilt_zi of one section
    y = _biquad(sos, np.ascontiguousarray(ext), zi[0] * ext[0], zi[1] * ext[0])
    y = _biquad(sos, np.ascontiguousarray(y[::-1]), zi[0] * y[-1], zi[1] * y[-1])[::-1]
    return np.array(y[edge:-edge], copy=True)


def fftconvolve_full(in1: np.ndarray, in2: np.ndarray) -> np.ndarray:
    """Full linear convolution of two 1-D real arrays by FFT (``scipy.signal.fftconvolve(in1, in2, "full")``)."""
    from scipy import fft as sp_fft  # light, unlike scipy.signal

    in1, in2 = np.asarray(in1), np.asarray(in2)
    if in1.ndim != 1 or in2.ndim != 1 or np.iscomplexobj(in1) or np.iscomplexobj(in2):
        raise ValueError("fftconvolve_full takes 1-D real arrays")
    if in1.size == 0 or in2.size == 0:
        return np.asarray([])
    if in1.shape[0] == 1 or in2.shape[0] == 1:
        return np.array(in1 * in2, copy=True)
    in1 = in1.astype(np.float64) if np.issubdtype(in1.dtype, np.integer) else in1
    in2 = in2.astype(np.float64) if np.issubdtype(in2.dtype, np.integer) else in2
    n = in1.shape[0] + in2.shape[0] - 1
    f = sp_fft.next_fast_len(n, True)
    ret = sp_fft.irfftn(sp_fft.rfftn(in1, [f], axes=[0]) * sp_fft.rfftn(in2, [f], axes=[0]), [f], axes=[0])
    return np.array(ret[:n], copy=True)


def moving_max(x: np.ndarray, size: int, axis: int = -1) -> np.ndarray:
    """The maximum of ``x`` over a centred window of ``size`` samples (odd) along ``axis``, the window cut at the
    array's ends: ``scipy.ndimage.maximum_filter1d(x, size, axis)`` (its default 'reflect' mode repeats only values
    that the cut window holds already) for finite ``x``, bit for bit (tests/test_workbench_dsp.py)."""
    if size < 1 or size % 2 == 0:
        raise ValueError(f"moving_max: size must be odd and >= 1, got {size}")
    a = np.moveaxis(np.asarray(x), axis, -1)
    w = size // 2
    pad = [(0, 0)] * (a.ndim - 1) + [(w, w)]
    out = np.lib.stride_tricks.sliding_window_view(np.pad(a, pad, mode="edge"), size, axis=-1).max(axis=-1)
    return np.moveaxis(out, -1, axis)
