"""ISO/TS 18571:2014 objective rating of a simulated signal T against a measured reference C.

Both signals are sampled on the same uniform grid (N samples, spacing dt). Scores are in [0, 1]:

* Corridor Z: inner/outer corridor half-widths ``delta_i = a0*y_norm``, ``delta_o = b0*y_norm`` with
  ``y_norm = max|C|``. Per sample: 1 if ``|C-T| < delta_i``, 0 if ``|C-T| > delta_o``, else
  ``((delta_o - |C-T|)/(delta_o - delta_i))**kz``; Z is the mean over all N samples (no shift).
* Phase E_P: T is shifted against C by ``m`` samples, ``|m| <= floor(eps_p*N)``; for every shift the
  Pearson correlation of the overlapping (truncated) parts is computed and the shift ``n_eps`` of maximal
  correlation is kept (ties: smallest |m|). With ``lim = eps_p*N`` (not rounded): ``E_P = 1`` if ``n_eps = 0``,
  0 if ``|n_eps| >= lim``, else ``((lim - |n_eps|)/lim)**k_p``.
* Magnitude E_M (EEARTH): on the phase-corrected, truncated pair (length n), dynamic time warping (step
  pattern (1,0),(0,1),(1,1), local cost ``(C_i - T_j)^2``, Sakoe-Chiba band ``|i - j| <= ceil(dtw_window*n) - 1``,
  dtw_window = 0.1) gives the warped pair C_w, T_w; ``eps_mag = ||T_w - C_w||_1 / ||C_w||_1``,
  ``E_M = ((eps_mag* - eps_mag)/eps_mag*)**k_m`` if ``eps_mag < eps_mag*`` else 0.
* Slope E_S: derivatives of the phase-corrected, truncated (not warped) pair by central differences, smoothed
  by a centred 9-point moving average (1/3/5/7 points at the ends) -- ``smoothed_derivative``;
  ``eps_slope = ||T' - C'||_1 / ||C'||_1``, ``E_S = ((eps_slope* - eps_slope)/eps_slope*)**k_s`` or 0.
* Total R = w_Z*Z + w_P*E_P + w_M*E_M + w_S*E_S (default 0.4/0.2/0.2/0.2).

Checked against the independent implementation objective-rating-metrics 1.3 (TU Graz / openvt,
tests/test_workbench_iso18571_reference.py): all sub-scores agree to round-off when both get the same samples
and ``dtw_max_samples=None``. Deliberate differences: (1) the DTW runs on the pair decimated by block means to
at most ``dtw_max_samples`` samples (default 1000; ``None`` = full resolution) to bound the cost, so for
longer signals E_M differs slightly from the reference (which warps at full resolution); (2) the reference
always uses exponent 1 in the slope score (ignores k_s) -- same result for the default k_s = 1; (3) among
warping paths of equal minimal cost (flat, identical signal stretches) the tie is broken differently, which
changes E_M slightly (0.0016 on a step with a 1 s flat start); (4) the standard assumes 10 kHz sampling;
here the signals are rated at their own rate, so the 9-point derivative smoothing spans 9 samples of that
rate (90 ms at 100 Hz), exactly as the reference does with the same samples.

Pre-filtering: the standard asks for both signals to be filtered identically before rating. With
``prefilter_hz`` set, both are low-pass filtered (2nd-order Butterworth, zero phase, forward-backward) at
that cut-off before every score; ``None`` (default here) rates the signals as given.

Undefined scores (constant reference, zero derivative) are NaN, and then the total is NaN.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from awd_sim.models.compiled import array_kernel
from awd_sim.workbench.residual.dsp import butter2_filtfilt, fftconvolve_full

__all__ = ["IsoParams", "IsoRating", "iso18571", "phase_shift", "dtw_path", "smoothed_derivative", "rating_class"]


@dataclass(frozen=True)
class IsoParams:
    """ISO/TS 18571 parameters (defaults are those of the standard)."""

    a0: float = 0.05
    b0: float = 0.5
    kz: float = 2.0
    eps_p: float = 0.2
    k_p: float = 1.0
    eps_mag: float = 0.5
    k_m: float = 1.0
    eps_slope: float = 2.0
    k_s: float = 1.0
    w_corridor: float = 0.4
    w_phase: float = 0.2
    w_magnitude: float = 0.2
    w_slope: float = 0.2
    dtw_window: float | None = 0.1
    dtw_max_samples: int | None = 1000
    prefilter_hz: float | None = None


@dataclass(frozen=True)
class IsoRating:
    """The four ISO/TS 18571 sub-scores and the weighted total, each in [0, 1] (NaN if undefined)."""

    corridor: float
    phase: float
    magnitude: float
    slope: float
    total: float
    shift_samples: int = 0

    def to_dict(self) -> dict[str, float]:
        d = asdict(self)
        d.pop("shift_samples")
        return d


def rating_class(total: float) -> str:
    """ISO/TS 18571 grade: excellent > 0.94, good > 0.80, fair > 0.58, else poor."""
    if not np.isfinite(total):
        return "undefined"
    return "excellent" if total > 0.94 else "good" if total > 0.8 else "fair" if total > 0.58 else "poor"


def _corridor(c: np.ndarray, t: np.ndarray, p: IsoParams) -> float:
    y_norm = float(np.max(np.abs(c)))
    err = np.abs(c - t)
    if y_norm == 0.0:
        return float(np.mean(err == 0.0))
    di, do = p.a0 * y_norm, p.b0 * y_norm
    score = np.clip((do - err) / (do - di), 0.0, 1.0) ** p.kz
    score[err < di] = 1.0
    return float(np.mean(score))


def phase_shift(c: np.ndarray, t: np.ndarray, max_shift: int) -> tuple[int, float]:
    """Shift ``m`` (|m| <= max_shift) maximising the Pearson correlation of C[i] with T[i+m].

    ``m > 0`` means T lags C by m samples (T[i+m] ~ C[i]). Returns (m, correlation at m).
    """
    n = c.size
    max_shift = int(min(max_shift, n - 2))
    lags = np.arange(-max_shift, max_shift + 1)
    # sum_i C[i] T[i+m] for every m via one FFT correlation; windowed sums via cumulative sums.
    full = fftconvolve_full(t, c[::-1])  # index n-1+m  ->  sum_i C[i] T[i+m]
    sct = full[n - 1 + lags]
    cc = np.concatenate([[0.0], np.cumsum(c)])
    cc2 = np.concatenate([[0.0], np.cumsum(c * c)])
    ct = np.concatenate([[0.0], np.cumsum(t)])
    ct2 = np.concatenate([[0.0], np.cumsum(t * t)])
    length = n - np.abs(lags)
    c0 = np.where(lags >= 0, 0, -lags)  # C window [c0, c0+length)
    t0 = np.where(lags >= 0, lags, 0)  # T window [t0, t0+length)
    sc = cc[c0 + length] - cc[c0]
    sc2 = cc2[c0 + length] - cc2[c0]
    st = ct[t0 + length] - ct[t0]
    st2 = ct2[t0 + length] - ct2[t0]
    cov = sct - sc * st / length
    var_c = np.maximum(sc2 - sc * sc / length, 0.0)
    var_t = np.maximum(st2 - st * st / length, 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        rho = cov / np.sqrt(var_c * var_t)
    rho = np.where(np.isfinite(rho), rho, -np.inf)
    best = np.max(rho)
    # ties (within round-off): smallest |m|
    cand = lags[rho >= best - 1e-12 * max(1.0, abs(best))]
    m = int(cand[np.argmin(np.abs(cand))])
    return m, float(rho[m + max_shift])


def _truncate(c: np.ndarray, t: np.ndarray, m: int) -> tuple[np.ndarray, np.ndarray]:
    n = c.size
    if m >= 0:
        return c[: n - m], t[m:]
    return c[-m:], t[: n + m]


def _decimate(x: np.ndarray, max_samples: int | None) -> np.ndarray:
    if max_samples is None or x.size <= max_samples:
        return x
    k = int(np.ceil(x.size / max_samples))
    n = (x.size // k) * k
    head = x[:n].reshape(-1, k).mean(axis=1)
    return head if n == x.size else np.append(head, x[n:].mean())


def dtw_path(c: np.ndarray, t: np.ndarray, window: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """DTW of C against T with local cost (C_i - T_j)^2; returns index arrays (i_k, j_k) of the optimal path.

    ``window`` = Sakoe-Chiba band half-width w in samples (path restricted to |i - j| <= w, widened to the
    length difference if needed); ``None`` = unconstrained. Row recursion D[i,j] = c_ij + min(D[i-1,j],
    D[i,j-1], D[i-1,j-1]) evaluated per row (inside the band) in closed form: with A_j = c_ij + min(D[i-1,j],
    D[i-1,j-1]) and S_j = sum_{l<=j} c_il, D[i,j] = S_j + min_{k<=j}(A_k - S_k).
    """
    n, m = c.size, t.size
    w = max(n, m) if window is None else max(int(window), abs(n - m))
    ii, jj = _dtw_kernel(np.ascontiguousarray(c, dtype=float), np.ascontiguousarray(t, dtype=float), int(w))
    return ii, jj


@array_kernel
def _dtw_kernel(c: np.ndarray, t: np.ndarray, w: int) -> tuple[np.ndarray, np.ndarray]:
    """:func:`dtw_path` compiled: the same operations in the same order as the row recursion written with
    numpy (cumsum and minimum.accumulate are sequential), so the path is the same to the last bit."""
    n, m = c.size, t.size
    d = np.full((n, m), np.inf)
    hi0 = min(m - 1, w)
    acc = 0.0
    for j in range(hi0 + 1):
        e = c[0] - t[j]
        acc = e * e if j == 0 else acc + e * e
        d[0, j] = acc
    for i in range(1, n):
        lo, hi = max(0, i - w), min(m - 1, i + w)
        s = 0.0
        best = np.inf
        for j in range(lo, hi + 1):
            e = c[i] - t[j]
            cost = e * e
            up = d[i - 1, j]
            diag = d[i - 1, j - 1] if j > 0 else np.inf
            a = cost + (up if up <= diag or np.isnan(up) else diag)
            s = cost if j == lo else s + cost
            x = a - s
            best = x if j == lo else (best if best <= x or np.isnan(best) else x)
            d[i, j] = s + best
    ii = np.empty(n + m, np.int64)
    jj = np.empty(n + m, np.int64)
    i, j, k = n - 1, m - 1, 0
    ii[0], jj[0] = i, j
    while i > 0 or j > 0:
        if i == 0:
            j -= 1
        elif j == 0:
            i -= 1
        else:
            diag_, up_, left = d[i - 1, j - 1], d[i - 1, j], d[i, j - 1]
            if diag_ <= up_ and diag_ <= left:
                i, j = i - 1, j - 1
            elif up_ <= left:
                i -= 1
            else:
                j -= 1
        k += 1
        ii[k], jj[k] = i, j
    return ii[: k + 1][::-1].copy(), jj[: k + 1][::-1].copy()


def smoothed_derivative(x: np.ndarray, dt: float) -> np.ndarray:
    """ISO/TS 18571 slope derivative [unit/s]: central differences (one-sided at the ends), then a centred
    9-point moving average whose window shrinks symmetrically to 1, 3, 5, 7 points at the first/last samples."""
    g = np.gradient(x, dt)
    n = g.size
    cs = np.concatenate([[0.0], np.cumsum(g)])
    idx = np.arange(n)
    half = np.minimum(np.minimum(idx, n - 1 - idx), 4)
    return (cs[idx + half + 1] - cs[idx - half]) / (2 * half + 1)


def _score(err: float, limit: float, k: float) -> float:
    if not np.isfinite(err):
        return float("nan")
    return float(((limit - err) / limit) ** k) if err < limit else 0.0


def iso18571(measured: np.ndarray, simulated: np.ndarray, dt: float, params: IsoParams = IsoParams()) -> IsoRating:
    """ISO/TS 18571 rating of ``simulated`` against reference ``measured`` (same uniform grid, spacing dt [s])."""
    c = np.asarray(measured, dtype=float)
    t = np.asarray(simulated, dtype=float)
    if c.shape != t.shape or c.ndim != 1:
        raise ValueError(f"measured and simulated must be 1-D of equal length, got {c.shape} and {t.shape}")
    if c.size < 4 or not (np.all(np.isfinite(c)) and np.all(np.isfinite(t))):
        raise ValueError("iso18571 needs at least 4 finite samples in both signals")
    p = params
    if p.prefilter_hz is not None and p.prefilter_hz < 0.5 / dt and c.size > 15:
        c, t = butter2_filtfilt(c, p.prefilter_hz, 1.0 / dt), butter2_filtfilt(t, p.prefilter_hz, 1.0 / dt)
    z = _corridor(c, t, p)
    lim = p.eps_p * c.size  # maximum allowable shift eps_p * N [samples], not rounded
    if np.ptp(c) == 0.0 or np.ptp(t) == 0.0:
        m, e_p = 0, float("nan")
    else:
        m, _ = phase_shift(c, t, int(np.floor(lim)))
        e_p = 1.0 if m == 0 else (0.0 if abs(m) >= lim else ((lim - abs(m)) / lim) ** p.k_p)
    cs, ts = _truncate(c, t, m)
    cd, td = _decimate(cs, p.dtw_max_samples), _decimate(ts, p.dtw_max_samples)
    band = None if p.dtw_window is None else int(np.ceil(p.dtw_window * cd.size)) - 1
    cw_i, tw_j = dtw_path(cd, td, band)
    cw, tw = cd[cw_i], td[tw_j]
    norm_c = float(np.sum(np.abs(cw)))
    eps_mag = float(np.sum(np.abs(tw - cw))) / norm_c if norm_c > 0 else float("nan")
    e_m = _score(eps_mag, p.eps_mag, p.k_m)
    dc, dtt = smoothed_derivative(cs, dt), smoothed_derivative(ts, dt)
    norm_dc = float(np.sum(np.abs(dc)))
    eps_slope = float(np.sum(np.abs(dtt - dc))) / norm_dc if norm_dc > 0 else float("nan")
    e_s = _score(eps_slope, p.eps_slope, p.k_s)
    total = p.w_corridor * z + p.w_phase * e_p + p.w_magnitude * e_m + p.w_slope * e_s
    return IsoRating(corridor=z, phase=float(e_p), magnitude=e_m, slope=e_s, total=float(total), shift_samples=m)
