"""Time offset between a measured log and a simulation, by cross-correlation.

Sign convention (used everywhere in the workbench)::

    measured(t) ~= simulated(t - offset)

A positive ``offset`` [s] means the measurement lags the simulation (e.g. sensor / logging delay).
:func:`apply_time_offset` shifts the simulated table so that it lines up with the measurement:
``t_sim_new = t_sim + offset``.

Estimation: both tables are put on a common uniform grid; each chosen signal is de-meaned and
zero-filled where masked; for every lag k the Pearson correlation of the
valid pairs ``(m[n+k], s[n])`` is computed (FFT-based windowed sums), averaged over the signals, the integer lag
with the largest mean within ``|k*dt| <= max_offset_s`` is refined to sub-sample precision by fitting a
parabola through the peak and its two neighbours.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from awd_sim.conventions import OUTPUT_SIGNALS
from awd_sim.workbench.residual.dsp import fftconvolve_full
from awd_sim.workbench.residual.measurement import resample_table, uniform_grid

__all__ = ["OffsetEstimate", "estimate_time_offset", "apply_time_offset", "DEFAULT_OFFSET_SIGNALS"]

#: signals used by default (those the seed validates on), if present in both tables
DEFAULT_OFFSET_SIGNALS: tuple[str, ...] = tuple(s for s in OUTPUT_SIGNALS if s in ("vx", "ax", "ay", "yaw_rate"))


@dataclass(frozen=True)
class OffsetEstimate:
    """Estimated offset [s] (convention in the module doc), signals used, peak mean Pearson correlation.

    ``at_limit``: the peak lies on the search limit, so the true offset may be larger than ``max_offset_s``.
    """

    offset: float
    signals: tuple[str, ...]
    peak_correlation: float
    dt: float
    at_limit: bool = False


def _xcorr(m: np.ndarray, s: np.ndarray, max_lag: int) -> np.ndarray:
    """Pearson correlation of the valid pairs (m[n+k], s[n]) for every lag k in [-max_lag, max_lag]."""
    mv, sv = np.isfinite(m), np.isfinite(s)
    m0 = np.where(mv, m - np.nanmean(m), 0.0)
    s0 = np.where(sv, s - np.nanmean(s), 0.0)
    mvf, svf = mv.astype(float), sv.astype(float)
    n = m.size
    idx = n - 1 + np.arange(-max_lag, max_lag + 1)

    def corr(a: np.ndarray, b: np.ndarray) -> np.ndarray:  # sum_n a[n+k] b[n]
        return fftconvolve_full(a, b[::-1])[idx]

    cnt = np.maximum(np.round(corr(mvf, svf)), 1.0)
    sm, ss = corr(m0, svf), corr(mvf, s0)
    cov = corr(m0, s0) - sm * ss / cnt
    var_m = np.maximum(corr(m0 * m0, svf) - sm * sm / cnt, 0.0)
    var_s = np.maximum(corr(mvf, s0 * s0) - ss * ss / cnt, 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        rho = cov / np.sqrt(var_m * var_s)
    return np.where(np.isfinite(rho), rho, 0.0)


def estimate_time_offset(
    measured: pd.DataFrame,
    simulated: pd.DataFrame,
    signals: Sequence[str] | None = None,
    *,
    max_offset_s: float = 1.0,
    dt: float | None = None,
    max_gap_s: float = 0.25,
) -> OffsetEstimate:
    """Estimate ``offset`` [s] with measured(t) ~= simulated(t - offset) (see module doc)."""
    if signals is None:
        signals = [c for c in DEFAULT_OFFSET_SIGNALS if c in measured and c in simulated]
        if not signals:
            signals = [c for c in OUTPUT_SIGNALS if c in measured and c in simulated]
    missing = [c for c in signals if c not in measured or c not in simulated]
    if missing or not signals:
        raise ValueError(f"time offset: signals {missing or list(signals)} not present in both tables")
    if dt is None:
        dt = float(np.median(np.diff(measured["t"].to_numpy(dtype=float))))
    t0 = min(measured["t"].iloc[0], simulated["t"].iloc[0])
    t1 = max(measured["t"].iloc[-1], simulated["t"].iloc[-1])
    grid = uniform_grid(float(t0), float(t1), dt)
    mg = resample_table(measured[["t", *signals]], grid, max_gap_s)
    sg = resample_table(simulated[["t", *signals]], grid, max_gap_s)
    max_lag = int(min(np.floor(max_offset_s / dt + 1e-6), grid.size - 2))
    total = np.zeros(2 * max_lag + 1)
    used = []
    for c in signals:
        m, s = mg[c].to_numpy(), sg[c].to_numpy()
        if np.nanstd(m) > 0 and np.nanstd(s) > 0:
            total += _xcorr(m, s, max_lag)
            used.append(c)
    if not used:
        raise ValueError(f"time offset: all of {list(signals)} are constant; cannot correlate")
    total /= len(used)
    k = int(np.argmax(total))
    frac = 0.0
    if 0 < k < total.size - 1:
        a, b, c3 = total[k - 1], total[k], total[k + 1]
        den = a - 2 * b + c3
        if den < 0:
            frac = float(np.clip(0.5 * (a - c3) / den, -0.5, 0.5))
    return OffsetEstimate(
        offset=float((k - max_lag + frac) * dt),
        signals=tuple(used),
        peak_correlation=float(total[k]),
        dt=dt,
        at_limit=k in (0, total.size - 1),
    )


def apply_time_offset(simulated: pd.DataFrame, offset: float) -> pd.DataFrame:
    """Copy of ``simulated`` with ``t`` shifted by ``+offset`` [s], so it lines up with the measurement."""
    out = simulated.copy()
    out["t"] = out["t"].to_numpy(dtype=float) + float(offset)
    return out
