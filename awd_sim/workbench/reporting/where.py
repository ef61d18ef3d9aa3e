"""Where the model fails: time windows outside the tolerance corridor, and error per operating regime.

Failing windows: the residual e = sim - meas leaves its corridor when ``|e - c| > tolerance`` (signal unit),
where the centre c is 0, or the median of e (a log-wide offset) when e is outside ``+-tolerance`` over more than
``whole_log_fraction`` of its valid samples but outside ``median +- tolerance`` over at most that fraction: the log
fails everywhere by that offset, and a window over the whole log would tell nothing (:func:`corridor_windows`).
Runs of such samples closer than ``merge_gap_s`` are merged; merged windows shorter than ``min_duration_s`` are
dropped. A window spans from its first to its last failing sample (duration >= one sample spacing); its peak is
the largest |e| in it.

Regimes (classified from the *measured* signals, falling back to the simulated ones if a signal was not
measured; bands are half-open ``[lo, hi)``):

* ``speed``: |vx| [m/s] bands; ``gear``: rounded gear number; ``ax`` [m/s^2] bands (signed);
  ``ay``: |ay| [m/s^2] bands; ``slip``: max over the four wheels of |wheel_slip| [-] bands.
* ``coupling``: ``engaged`` if awd_pressure > ``p_engaged`` [Pa] or |awd_torque| > ``torque_engaged`` [N m]
  (either signal suffices). Not engaged -> ``open``. Engaged and
  ``|dw| <= max(dw_lock_abs, dw_lock_rel * mean|w|)`` -> ``locked``, else ``slipping``, where
  ``dw = mean(w_fl, w_fr) - mean(w_rl, w_rr)`` [rad/s] is the front-rear wheel speed difference and
  ``mean|w|`` the mean absolute wheel speed (the relative term tolerates the cornering kinematics of a locked
  coupling). Without wheel speeds an engaged coupling is labelled ``engaged``.

Per regime and signal: sample count, RMSE, bias (mean of sim - meas) and NRMSE = RMSE / range of the
measured signal over the whole run (one normalisation for every regime, so regimes are comparable).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from awd_sim.conventions import OUTPUT_SIGNALS
from awd_sim.models.chassis import carrier_speeds

__all__ = [
    "FailWindow",
    "Corridor",
    "failing_windows",
    "corridor_windows",
    "RegimeBands",
    "classify_regimes",
    "regime_breakdown",
]


@dataclass(frozen=True)
class FailWindow:
    """A time window [t_start, t_end] [s] where |sim - meas| exceeds the tolerance; peak |error| at t_peak."""

    signal: str
    t_start: float
    t_end: float
    peak_abs_error: float
    t_peak: float

    def to_dict(self) -> dict[str, float | str]:
        return dict(self.__dict__)


def failing_windows(
    t: np.ndarray,
    residual: np.ndarray,
    tolerance: float,
    *,
    signal: str = "",
    merge_gap_s: float = 0.2,
    min_duration_s: float = 0.1,
    centre: float = 0.0,
) -> list[FailWindow]:
    """Windows where ``|residual - centre| > tolerance`` (NaN samples never fail), merged and filtered (module
    doc)."""
    t = np.asarray(t, dtype=float)
    r = np.asarray(residual, dtype=float)
    e = np.abs(r)
    bad = np.nan_to_num(np.abs(r - centre), nan=0.0) > tolerance
    if not bad.any():
        return []
    idx = np.flatnonzero(bad)
    breaks = np.flatnonzero(np.diff(idx) > 1)
    starts = np.concatenate([[idx[0]], idx[breaks + 1]])
    ends = np.concatenate([idx[breaks], [idx[-1]]])
    merged: list[list[int]] = []
    for s, en in zip(starts, ends, strict=True):
        if merged and t[s] - t[merged[-1][1]] <= merge_gap_s:
            merged[-1][1] = en
        else:
            merged.append([s, en])
    dt = float(np.median(np.diff(t))) if t.size > 1 else 0.0
    out = []
    for s, en in merged:
        if t[en] - t[s] + dt < min_duration_s:
            continue
        seg = np.nan_to_num(e[s : en + 1], nan=-1.0)
        k = s + int(np.argmax(seg))
        out.append(FailWindow(signal, float(t[s]), float(t[en]), float(e[k]), float(t[k])))
    return out


@dataclass(frozen=True)
class Corridor:
    """Where a residual fails: ``windows`` outside ``centre +- half_width``; ``outside_fraction`` of the valid
    samples outside ``+-half_width`` (the corridor about 0) [-]."""

    half_width: float
    centre: float
    outside_fraction: float
    windows: list[FailWindow]

    def to_dict(self) -> dict[str, float]:
        return {"half_width": self.half_width, "centre": self.centre, "outside_fraction": self.outside_fraction}


def corridor_windows(
    t: np.ndarray,
    residual: np.ndarray,
    tolerance: float,
    *,
    signal: str = "",
    merge_gap_s: float = 0.2,
    min_duration_s: float = 0.1,
    whole_log_fraction: float = 0.5,
) -> Corridor:
    """The failing windows of ``residual`` about 0, or about its median when that offset is why it is outside
    ``+-tolerance`` over more than ``whole_log_fraction`` of its valid samples (module doc)."""
    r = np.asarray(residual, dtype=float)
    fin = np.isfinite(r)
    outside = float(np.mean(np.abs(r[fin]) > tolerance)) if fin.any() else 0.0
    centre = 0.0
    if outside > whole_log_fraction:
        median = float(np.median(r[fin]))
        centre = median if np.mean(np.abs(r[fin] - median) > tolerance) <= whole_log_fraction else 0.0
    wins = failing_windows(
        t, r, tolerance, signal=signal, merge_gap_s=merge_gap_s, min_duration_s=min_duration_s, centre=centre
    )
    return Corridor(float(tolerance), centre, outside, wins)


@dataclass(frozen=True)
class RegimeBands:
    """Band edges and coupling-state thresholds (units in the field names / module doc)."""

    speed_m_s: tuple[float, ...] = (0.0, 5.0, 15.0, 25.0, 35.0, np.inf)
    ax_m_s2: tuple[float, ...] = (-np.inf, -3.0, -1.0, 1.0, 3.0, np.inf)
    ay_abs_m_s2: tuple[float, ...] = (0.0, 1.0, 3.0, 6.0, np.inf)
    slip_abs: tuple[float, ...] = (0.0, 0.02, 0.05, 0.1, 0.2, np.inf)
    p_engaged_pa: float = 2.0e4
    torque_engaged_nm: float = 10.0
    dw_lock_abs_rad_s: float = 0.5
    dw_lock_rel: float = 0.02


def _band_labels(x: np.ndarray, edges: Sequence[float], unit: str) -> np.ndarray:
    edges = np.asarray(edges, dtype=float)
    k = np.searchsorted(edges, x, side="right") - 1
    labels = np.array([f"[{edges[i]:g}, {edges[i + 1]:g}) {unit}" for i in range(edges.size - 1)] + [""], dtype=object)
    out = labels[np.clip(k, 0, edges.size - 1)]
    out[(k < 0) | (k >= edges.size - 1) | ~np.isfinite(x)] = None
    return out


def _pick(measured: pd.DataFrame, simulated: pd.DataFrame | None, name: str) -> np.ndarray | None:
    for tab in (measured, simulated):
        if tab is not None and name in tab.columns and np.isfinite(tab[name].to_numpy(dtype=float)).any():
            return tab[name].to_numpy(dtype=float)
    return None


def classify_regimes(
    measured: pd.DataFrame, simulated: pd.DataFrame | None = None, bands: RegimeBands = RegimeBands()
) -> pd.DataFrame:
    """Per-sample regime labels (columns speed, gear, ax, ay, slip, coupling; None = unclassified).

    A column is present only if its signals are available (module doc for the rules).
    """
    out: dict[str, np.ndarray] = {}
    g = lambda n: _pick(measured, simulated, n)  # noqa: E731
    if (vx := g("vx")) is not None:
        out["speed"] = _band_labels(np.abs(vx), bands.speed_m_s, "m/s")
    if (gear := g("gear")) is not None:
        lab = np.array([None if not np.isfinite(v) else f"gear {int(round(v))}" for v in gear], dtype=object)
        out["gear"] = lab
    if (ax := g("ax")) is not None:
        out["ax"] = _band_labels(ax, bands.ax_m_s2, "m/s^2")
    if (ay := g("ay")) is not None:
        out["ay"] = _band_labels(np.abs(ay), bands.ay_abs_m_s2, "m/s^2 |ay|")
    slips = [s for s in (g(f"wheel_slip_{w}") for w in ("fl", "fr", "rl", "rr")) if s is not None]
    if slips:
        with np.errstate(invalid="ignore"):
            smax = np.max(np.abs(np.vstack(slips)), axis=0)
        out["slip"] = _band_labels(smax, bands.slip_abs, "max|slip|")
    p, tq = g("awd_pressure"), g("awd_torque")
    if p is not None or tq is not None:
        n = len(p if p is not None else tq)
        engaged = np.zeros(n, dtype=bool)
        known = np.zeros(n, dtype=bool)
        if p is not None:
            engaged |= np.nan_to_num(p, nan=0.0) > bands.p_engaged_pa
            known |= np.isfinite(p)
        if tq is not None:
            engaged |= np.abs(np.nan_to_num(tq, nan=0.0)) > bands.torque_engaged_nm
            known |= np.isfinite(tq)
        lab = np.where(engaged, "engaged", "open").astype(object)
        w = [g(f"wheel_speed_{k}") for k in ("fl", "fr", "rl", "rr")]
        if all(x is not None for x in w):
            front, rear = carrier_speeds(w)
            dw = front - rear
            wmean = np.mean(np.abs(np.vstack(w)), axis=0)
            locked = np.abs(dw) <= np.maximum(bands.dw_lock_abs_rad_s, bands.dw_lock_rel * wmean)
            lab[engaged & locked] = "locked"
            lab[engaged & ~locked & np.isfinite(dw)] = "slipping"
        lab[~known] = None
        out["coupling"] = lab
    return pd.DataFrame({k: pd.Series(v, dtype=object) for k, v in out.items()})


def regime_breakdown(
    measured: pd.DataFrame,
    simulated: pd.DataFrame,
    signals: Sequence[str] | None = None,
    bands: RegimeBands = RegimeBands(),
) -> pd.DataFrame:
    """Error per regime: rows (regime_kind, regime, signal, n, rmse, bias, nrmse); tables on the same grid."""
    if len(measured) != len(simulated):
        raise ValueError(f"regime_breakdown: tables must share one grid, got {len(measured)} and {len(simulated)} rows")
    if signals is None:
        signals = [c for c in OUTPUT_SIGNALS if c in measured.columns and c in simulated.columns]
    labels = classify_regimes(measured, simulated, bands)
    rows = []
    for sig in signals:
        y = measured[sig].to_numpy(dtype=float)
        e = simulated[sig].to_numpy(dtype=float) - y
        fin = np.isfinite(e)
        rng = float(np.ptp(y[fin])) if fin.any() else float("nan")
        for kind in labels.columns:
            lab = labels[kind].to_numpy(dtype=object)
            names = sorted({v for v in lab if isinstance(v, str)}, key=_regime_sort_key)
            for name in names:
                sel = (lab == name) & fin
                n = int(sel.sum())
                rmse = float(np.sqrt(np.mean(e[sel] ** 2))) if n else float("nan")
                rows.append(
                    {
                        "regime_kind": kind,
                        "regime": name,
                        "signal": sig,
                        "n": n,
                        "rmse": rmse,
                        "bias": float(np.mean(e[sel])) if n else float("nan"),
                        "nrmse": rmse / rng if n and rng > 0 else float("nan"),
                    }
                )
    return pd.DataFrame(rows, columns=["regime_kind", "regime", "signal", "n", "rmse", "bias", "nrmse"])


def _regime_sort_key(label: str) -> tuple:
    """Numeric order for band labels '[lo, hi) unit' and 'gear N'; names otherwise."""
    head = label.lstrip("[").split(",")[0].split(" ")[-1] if label.startswith(("[", "gear")) else None
    try:
        return (0, float(head), label)
    except (TypeError, ValueError):
        order = {"open": 0, "slipping": 1, "locked": 2, "engaged": 3}
        return (1, order.get(label, 9), label)
