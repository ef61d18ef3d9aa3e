"""Per-signal error metrics of a simulated signal against a measured one on a common uniform grid.

With y = measured, yhat = simulated, e = yhat - y over the N samples where both are finite:

* ``r``: Pearson correlation of y and yhat (the seed's validation criterion, r >= 0.99).
* ``nrmse``: sqrt(mean(e^2)) / (max(y) - min(y)) -- RMSE normalised by the *range of the measured* signal.
* ``fit_percent``: MATLAB ``compare`` NRMSE fit, 100 * (1 - ||y - yhat||_2 / ||y - mean(y)||_2); 100 is perfect,
  0 is no better than the measured mean, negative is worse.
* ``bias``: mean(yhat - y), same unit as the signal.
* ``max_abs_error``: max |e|, and ``t_max_error`` [s] its (first) time.
* ``iso18571``: ISO/TS 18571 rating (:mod:`awd_sim.workbench.residual.iso18571`), evaluated on the samples from the
  first to the last jointly finite one; interior NaN samples are bridged linearly for the ISO rating only.

Normalised metrics are NaN when undefined (constant measured signal).

Noise floor of a measured signal (:func:`noise_floor`), from the log itself: sigma_n = 1.4826 MAD(d) / sqrt(6),
where d_k = y_k - 2 y_{k+1} + y_{k+2} is the second difference of the signal's own samples (for white noise of
standard deviation sigma, var(d) = 6 sigma^2; the MAD ignores shifts, steps and dropout edges; a smooth signal
contributes ~ y'' dt^2, negligible at 100 Hz). Grid points that a resampler filled by linear interpolation or
hold (|d| ~ 0 to rounding) are removed first, so a signal logged at 50 Hz on a 100 Hz grid is judged on its
50 Hz samples. The noise is *measurable* when d looks like white noise: the lag-1 correlation of d (clipped to
5 MAD) is below -0.3 (white noise: -2/3; a smooth noise-free signal: about +1).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from awd_sim.workbench.residual.iso18571 import IsoParams, IsoRating, iso18571

__all__ = ["SignalMetrics", "NoiseFloor", "signal_metrics", "noise_floor", "pearson_r", "nrmse", "fit_percent"]

_NAN_ISO = IsoRating(*(float("nan"),) * 5)


@dataclass(frozen=True)
class SignalMetrics:
    """Metrics of one signal (units: those of the signal; ``t_max_error`` in s)."""

    r: float
    nrmse: float
    fit_percent: float
    bias: float
    max_abs_error: float
    t_max_error: float
    iso18571: IsoRating
    n_samples: int
    measured_range: float
    rmse: float = float("nan")


def pearson_r(y: np.ndarray, yhat: np.ndarray) -> float:
    """Pearson correlation coefficient; NaN if either signal is constant."""
    a, b = y - y.mean(), yhat - yhat.mean()
    den = np.sqrt(np.sum(a * a) * np.sum(b * b))
    return float(np.sum(a * b) / den) if den > 0 else float("nan")


def nrmse(y: np.ndarray, yhat: np.ndarray) -> float:
    """RMSE / (max(y) - min(y)); NaN for a constant measured signal."""
    rng = float(np.max(y) - np.min(y))
    return float(np.sqrt(np.mean((yhat - y) ** 2)) / rng) if rng > 0 else float("nan")


def fit_percent(y: np.ndarray, yhat: np.ndarray) -> float:
    """MATLAB ``compare`` fit: 100 * (1 - ||y - yhat|| / ||y - mean(y)||) [%]."""
    den = float(np.linalg.norm(y - y.mean()))
    return float(100.0 * (1.0 - np.linalg.norm(y - yhat) / den)) if den > 0 else float("nan")


def signal_metrics(
    t: np.ndarray, measured: np.ndarray, simulated: np.ndarray, iso_params: IsoParams | None = None
) -> SignalMetrics:
    """All metrics of ``simulated`` vs ``measured`` sampled at uniform times ``t`` [s] (NaN = masked)."""
    t = np.asarray(t, dtype=float)
    y_all = np.asarray(measured, dtype=float)
    s_all = np.asarray(simulated, dtype=float)
    ok = np.isfinite(y_all) & np.isfinite(s_all)
    n = int(ok.sum())
    if n < 2:
        nan = float("nan")
        return SignalMetrics(nan, nan, nan, nan, nan, nan, _NAN_ISO, n, nan)
    y, s = y_all[ok], s_all[ok]
    e = s - y
    k = int(np.argmax(np.abs(e)))
    idx = np.flatnonzero(ok)
    lo, hi = idx[0], idx[-1] + 1
    iso = _NAN_ISO
    if hi - lo >= 4:
        seg_t, seg_ok = t[lo:hi], ok[lo:hi]
        yc = np.interp(seg_t, seg_t[seg_ok], y_all[lo:hi][seg_ok])
        sc = np.interp(seg_t, seg_t[seg_ok], s_all[lo:hi][seg_ok])
        dt = float(np.median(np.diff(seg_t)))
        iso = iso18571(yc, sc, dt, iso_params or IsoParams())
    return SignalMetrics(
        r=pearson_r(y, s),
        nrmse=nrmse(y, s),
        fit_percent=fit_percent(y, s),
        bias=float(np.mean(e)),
        max_abs_error=float(np.abs(e[k])),
        t_max_error=float(t[idx[k]]),
        iso18571=iso,
        n_samples=n,
        measured_range=float(np.max(y) - np.min(y)),
        rmse=float(np.sqrt(np.mean(e * e))),
    )


#: lag-1 correlation of the second difference below which it is taken as noise (white noise: -2/3)
WHITE_LAG1_MAX = -0.3


@dataclass(frozen=True)
class NoiseFloor:
    """Noise standard deviation ``sigma`` (signal unit; 0 if none is found), whether it is ``measurable`` (white,
    module doc) and the number of samples used."""

    sigma: float
    measurable: bool
    n_used: int


def noise_floor(y: np.ndarray) -> NoiseFloor:
    """Noise floor of a measured signal from its own samples (module doc); NaN samples are skipped."""
    y = np.asarray(y, dtype=float)
    y = y[np.isfinite(y)]
    if y.size < 20 or np.all(y == np.round(y)):  # too short, or integer-valued (gear): no noise to estimate
        return NoiseFloor(0.0, False, int(y.size))
    tol = 1e-9 * max(float(np.max(np.abs(y))), 1e-300)
    d = y[:-2] - 2.0 * y[1:-1] + y[2:]
    filled = np.zeros(y.size, dtype=bool)
    filled[1:-1] = np.abs(d) <= tol  # interpolated or held by a resampler, not a sample of the sensor
    z = y[~filled]
    if z.size < 20:
        return NoiseFloor(0.0, False, int(z.size))
    d = z[:-2] - 2.0 * z[1:-1] + z[2:]
    med = float(np.median(d))
    mad = 1.4826 * float(np.median(np.abs(d - med)))
    if not mad > 0:
        return NoiseFloor(0.0, False, int(z.size))
    c = np.clip(d - med, -5.0 * mad, 5.0 * mad)
    lag1 = pearson_r(c[:-1], c[1:])
    return NoiseFloor(float(mad / np.sqrt(6.0)), bool(np.isfinite(lag1) and lag1 < WHITE_LAG1_MAX), int(z.size))
