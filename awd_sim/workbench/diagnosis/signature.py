"""The residual's signature: its correlation with the regressors, a per-signal lag test, and the time
windows where a hypothesis removes most of it."""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from awd_sim.conventions import OUTPUT_SIGNALS
from awd_sim.workbench.diagnosis.constants import (
    LAG_MIN_GAIN,
)
from awd_sim.workbench.estimators.fit import Objective
from awd_sim.workbench.residual.time_offset import estimate_time_offset

#: residual-signature regressors: measured signals (mean |.| over all *slip* signals for "slip")
_REGRESSORS = ("vx", "vx^2", "ax", "ay", "slip", "awd_pressure")


def _windows(obj: Objective, r0: np.ndarray, r1: np.ndarray, width_s: float = 1.0, top: int = 3) -> list[dict]:
    """Time windows where the candidate reduces the residual most (share of the total reduction)."""
    n = obj.t.size
    gain = np.zeros(n)
    for i in range(len(obj.signals)):
        a, b = r0[i * n : (i + 1) * n], r1[i * n : (i + 1) * n]
        gain += a * a - b * b
    total = float(gain.sum())
    if total <= 0:
        return []
    w = max(1, int(round(width_s / obj.dt)))
    bins = [(float(gain[k : k + w].sum()), k) for k in range(0, n, w)]
    bins.sort(reverse=True)
    return [
        {"t_start": float(obj.t[k]), "t_end": float(obj.t[min(k + w, n) - 1]), "share": g / total}
        for g, k in bins[:top]
        if g > 0
    ]


def _lag_gain(t: np.ndarray, measured: np.ndarray, simulated: np.ndarray, lag: float) -> float:
    """Fraction of the residual's sum of squares removed by shifting the simulation by ``lag`` [s]
    (measured(t) ~ simulated(t - lag)); 0 when it does not help."""
    shifted = np.interp(t - lag, t, simulated, left=np.nan, right=np.nan)
    ok = np.isfinite(measured) & np.isfinite(simulated) & np.isfinite(shifted)
    if ok.sum() < 10:
        return 0.0
    s0 = float(np.sum((measured[ok] - simulated[ok]) ** 2))
    s1 = float(np.sum((measured[ok] - shifted[ok]) ** 2))
    return max(0.0, 1.0 - s1 / s0) if s0 > 0 else 0.0


def residual_signature(obj: Objective, sim: pd.DataFrame, measured: pd.DataFrame) -> dict[str, Any]:
    """Correlation of each used signal's residual (measured - simulated) with the regressors, and a lag test."""
    al = obj.aligned(sim)
    reg: dict[str, np.ndarray] = {}
    tab = measured
    if "vx" in tab:
        reg["vx"] = tab["vx"].to_numpy(dtype=float)
        reg["vx^2"] = reg["vx"] ** 2
    for c in ("ax", "ay", "awd_pressure"):
        if c in tab:
            reg[c] = tab[c].to_numpy(dtype=float)
    slips = [c for c in OUTPUT_SIGNALS if "slip" in c and c in tab]
    if slips:
        reg["slip"] = np.nanmean(np.abs(tab[slips].to_numpy(dtype=float)), axis=1)
    corr: dict[str, dict[str, float]] = {}
    lags: dict[str, float] = {}
    gains: dict[str, float] = {}
    strongest: list[tuple[float, str, str]] = []
    for c in obj.signals:
        e = tab[c].to_numpy(dtype=float) - al[c]
        row = {}
        for name, x in reg.items():
            ok = np.isfinite(e) & np.isfinite(x) & obj.moving
            if ok.sum() > 10 and np.std(x[ok]) > 0 and np.std(e[ok]) > 0:
                row[name] = float(np.corrcoef(e[ok], x[ok])[0, 1])
                strongest.append((abs(row[name]), c, name))
        corr[c] = row
        sim_c = pd.DataFrame({"t": obj.t, c: al[c]})
        try:
            est = estimate_time_offset(tab[["t", c]], sim_c, [c], max_offset_s=0.3)
            lags[c] = est.offset
        except ValueError:
            continue
        gains[c] = _lag_gain(obj.t, tab[c].to_numpy(dtype=float), al[c], est.offset)
    strongest.sort(reverse=True)
    delayed = {c: lag for c, lag in lags.items() if abs(lag) >= 2.0 * obj.dt and gains.get(c, 0.0) >= LAG_MIN_GAIN}
    return {
        "correlation": corr,
        "lag_s": lags,
        "delayed_signals": delayed,
        "lag_residual_gain": gains,
        "strongest": [{"signal": c, "regressor": n, "r": corr[c][n]} for _, c, n in strongest[:5]],
    }
