"""Compare a measured table with a simulated one: metrics, pass/fail and failing windows per output signal.

Steps: (1) optional time-offset correction of the simulation (convention of
:mod:`awd_sim.workbench.residual.time_offset`: measured(t) ~= simulated(t - offset)); (2) both tables are resampled
onto one uniform grid over their common time span (spacing ``dt``, default the measured median spacing;
gap-limited interpolation, NaN-masked, :func:`awd_sim.workbench.residual.measurement.resample_table`); (3) every output
signal present in both with finite samples gets :func:`awd_sim.workbench.residual.metrics.signal_metrics`, the
checks of :mod:`awd_sim.workbench.residual.thresholds` and its failing windows.

Judgement of a signal (thresholds file header): with a measurable noise floor sigma_n of the measured signal
(:func:`awd_sim.workbench.residual.metrics.noise_floor`) it passes iff RMSE <= noise_k sigma_n (status ``within noise``
or ``above noise``; ``not excited`` when std(measured) < excitation_k sigma_n, correlation-type metrics are then
not judged); otherwise (noise-free or integer signal, ``noise_k: null``) iff every configured check holds
(status ``checks``; ``flat`` for a constant measured signal). A ``required`` signal without data fails the whole
comparison. Failing windows are kept for failing signals only; their corridor's half-width is noise_k sigma_n in
the noise regime, ``corridor_frac`` x max|measured| otherwise, about 0 or, for a residual outside it over most of
the log, about the residual's median (:func:`awd_sim.workbench.reporting.where.corridor_windows`).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from awd_sim.conventions import OUTPUT_SIGNALS
from awd_sim.workbench.reporting.where import FailWindow, corridor_windows
from awd_sim.workbench.residual.measurement import DEFAULT_MAX_GAP_S, Measurement, resample_table, uniform_grid
from awd_sim.workbench.residual.metrics import NoiseFloor, SignalMetrics, noise_floor, signal_metrics
from awd_sim.workbench.residual.thresholds import SignalThresholds, Thresholds, load_thresholds, thresholds_from_mapping
from awd_sim.workbench.residual.time_offset import apply_time_offset, estimate_time_offset

__all__ = ["SignalResult", "CompareResult", "compare", "evaluate_checks", "verdict_word"]


def verdict_word(passed: bool) -> str:
    """The one pass/fail vocabulary of the CLI, the JSON (``verdict``) and the HTML report: PASS or FAIL."""
    return "PASS" if passed else "FAIL"


@dataclass
class SignalResult:
    """Metrics, checks ({check: {threshold, value, pass}}), pass flag, corridor half-width ``tolerance``, its
    ``centre`` (0 or the log-wide offset), the fraction of the log outside +-tolerance, and failing windows."""

    name: str
    metrics: SignalMetrics
    checks: dict[str, dict[str, Any]]
    passed: bool
    tolerance: float
    windows: list[FailWindow] = field(default_factory=list)
    noise: NoiseFloor = NoiseFloor(0.0, False, 0)
    excited: bool | None = None
    status: str = "checks"
    centre: float = 0.0
    outside_fraction: float = 0.0

    @property
    def error_to_noise(self) -> float:
        """RMSE / noise floor (NaN without a measurable noise floor)."""
        return self.metrics.rmse / self.noise.sigma if self.noise.measurable and self.noise.sigma > 0 else math.nan

    def to_dict(self) -> dict[str, Any]:
        m = self.metrics
        return {
            "r": m.r,
            "nrmse": m.nrmse,
            "fit_percent": m.fit_percent,
            "bias": m.bias,
            "max_abs_error": m.max_abs_error,
            "t_max_error": m.t_max_error,
            "iso18571": m.iso18571.to_dict(),
            "rmse": m.rmse,
            "noise_floor": self.noise.sigma if self.noise.measurable else None,
            "error_to_noise": self.error_to_noise,
            "excited": self.excited,
            "status": self.status,
            "pass": bool(self.passed),
            "verdict": verdict_word(self.passed),
            "corridor": {
                "half_width": self.tolerance,
                "centre": self.centre,
                "outside_fraction": self.outside_fraction,
            },
        }


@dataclass
class CompareResult:
    """Result of :func:`compare`; ``measured``/``simulated`` are the aligned tables on the common grid ``t``."""

    signals: dict[str, SignalResult]
    time_offset: float | None
    measured: pd.DataFrame
    simulated: pd.DataFrame
    dt: float
    thresholds: Thresholds
    skipped: dict[str, str] = field(default_factory=dict)
    label: str = ""
    missing_required: list[str] = field(default_factory=list)

    @property
    def passed(self) -> bool:
        """Every compared signal passes and no ``required`` signal lacks data."""
        return bool(self.signals) and not self.missing_required and all(s.passed for s in self.signals.values())

    @property
    def t(self) -> np.ndarray:
        return self.measured["t"].to_numpy()

    def to_dict(self) -> dict[str, Any]:
        """Stable JSON shape: ``signals``, ``time_offset`` (s or None) plus extra top-level keys."""
        d = {
            "signals": {n: s.to_dict() for n, s in self.signals.items()},
            "time_offset": self.time_offset,
            "pass": self.passed,
            "verdict": verdict_word(self.passed),
            "checks": {n: s.checks for n, s in self.signals.items()},
            "fail_windows": {n: [w.to_dict() for w in s.windows] for n, s in self.signals.items()},
            "skipped_signals": dict(self.skipped),
            "required_signals": list(self.thresholds.required),
            "missing_required": list(self.missing_required),
            "t_start": float(self.t[0]) if len(self.t) else None,
            "t_end": float(self.t[-1]) if len(self.t) else None,
            "dt": self.dt,
            "thresholds_source": self.thresholds.source,
            "label": self.label,
        }
        return clean_json(d)

    def to_json(self, indent: int | None = 2) -> str:
        """JSON text (NaN -> null, keys in a fixed order)."""
        return json.dumps(self.to_dict(), indent=indent, allow_nan=False)


def clean_json(x: Any) -> Any:
    """``x`` with numpy scalars as Python numbers and non-finite floats as None (JSON null), recursively."""
    if isinstance(x, dict):
        return {str(k): clean_json(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [clean_json(v) for v in x]
    if isinstance(x, bool | np.bool_):
        return bool(x)
    if isinstance(x, int | np.integer):
        return int(x)
    if isinstance(x, float | np.floating):
        return float(x) if math.isfinite(x) else None
    return x


_CHECKS = (
    ("r_min", "r", ">="),
    ("nrmse_max", "nrmse", "<="),
    ("fit_percent_min", "fit_percent", ">="),
    ("iso_min", "iso_total", ">="),
    ("max_abs_error_max", "max_abs_error", "<="),
    ("bias_abs_max", "abs_bias", "<="),
)


def evaluate_checks(m: SignalMetrics, th: SignalThresholds) -> tuple[dict[str, dict[str, Any]], bool]:
    """Apply the thresholds to one signal's metrics; NaN metrics fail, except for a constant measured signal,
    which is judged only by ``max_abs_error <= flat_abs_tol``."""
    values = {
        "r": m.r,
        "nrmse": m.nrmse,
        "fit_percent": m.fit_percent,
        "iso_total": m.iso18571.total,
        "max_abs_error": m.max_abs_error,
        "abs_bias": abs(m.bias),
    }
    checks: dict[str, dict[str, Any]] = {}
    if m.n_samples >= 2 and m.measured_range == 0.0:
        ok = bool(m.max_abs_error <= th.flat_abs_tol)
        checks["flat_abs_tol"] = {"threshold": th.flat_abs_tol, "value": m.max_abs_error, "pass": ok}
        return checks, ok
    for key, metric, op in _CHECKS:
        limit = getattr(th, key)
        if limit is None:
            continue
        v = values[metric]
        ok = bool(np.isfinite(v) and (v >= limit if op == ">=" else v <= limit))
        checks[key] = {"threshold": limit, "value": v, "pass": ok}
    return checks, bool(m.n_samples >= 2 and all(c["pass"] for c in checks.values()))


#: checks that measure shape (correlation-type); not judged on a signal that is not excited beyond its noise
SHAPE_CHECKS = ("r_min", "fit_percent_min", "iso_min", "nrmse_max")


def judge(
    m: SignalMetrics, th: SignalThresholds, noise: NoiseFloor, measured_std: float
) -> tuple[dict[str, dict[str, Any]], bool, str, bool | None]:
    """Checks, verdict, status and excitation of one signal (module doc). In the noise regime the configured
    checks are kept with ``decisive: False`` (and left out for shape checks of a signal that is not excited)."""
    checks, ok = evaluate_checks(m, th)
    flat = m.n_samples >= 2 and m.measured_range == 0.0
    if flat or th.noise_k is None or not noise.measurable or not noise.sigma > 0:
        return checks, ok, "flat" if flat else "checks", None
    excited = bool(measured_std >= th.excitation_k * noise.sigma)
    limit = th.noise_k * noise.sigma
    ok = bool(np.isfinite(m.rmse) and m.rmse <= limit)
    out = {k: {**c, "decisive": False} for k, c in checks.items() if excited or k not in SHAPE_CHECKS}
    out["noise_k"] = {"threshold": limit, "value": m.rmse, "pass": ok, "noise_floor": noise.sigma}
    status = "within noise" if ok else "above noise"
    return out, ok, status if excited else f"not excited, {status}", excited


def _as_thresholds(th: Thresholds | Mapping | str | Path | None) -> Thresholds:
    if th is None:
        return load_thresholds()
    if isinstance(th, Thresholds):
        return th
    if isinstance(th, Mapping):
        return thresholds_from_mapping(th)
    return load_thresholds(th)


def compare(
    measured: pd.DataFrame | Measurement,
    simulated: pd.DataFrame,
    thresholds: Thresholds | Mapping | str | Path | None = None,
    *,
    time_offset: float | str | None = None,
    offset_signals: list[str] | None = None,
    max_offset_s: float = 1.0,
    dt: float | None = None,
    max_gap_s: float = DEFAULT_MAX_GAP_S,
    label: str = "",
) -> CompareResult:
    """Compare every output signal present in both tables (canonical columns, ``t`` [s]).

    ``thresholds``: a :class:`Thresholds`, a mapping or YAML path (default ``params/compare_thresholds.yaml``).
    ``time_offset``: None (no correction, JSON null), a value [s], or ``"auto"`` (estimated by cross-correlation
    of ``offset_signals`` within ``±max_offset_s``). ``dt`` [s]: grid spacing (default: measured median spacing).
    """
    th = _as_thresholds(thresholds)
    meas = measured.table if isinstance(measured, Measurement) else measured
    for name, tab in (("measured", meas), ("simulated", simulated)):
        if "t" not in tab.columns:
            raise ValueError(f"compare: {name} table has no time column 't' [s]")
        if len(tab) < 2:
            raise ValueError(f"compare: {name} table has fewer than 2 rows")
    offset: float | None
    if time_offset == "auto":
        offset = estimate_time_offset(meas, simulated, offset_signals, max_offset_s=max_offset_s).offset
    elif time_offset is None:
        offset = None
    elif isinstance(time_offset, str):
        raise ValueError(f"compare: time_offset must be None, a number [s] or 'auto', got {time_offset!r}")
    else:
        offset = float(time_offset)
    sim = apply_time_offset(simulated, offset) if offset else simulated
    if dt is None:
        dt = float(np.median(np.diff(meas["t"].to_numpy(dtype=float))))
    t0 = max(float(meas["t"].iloc[0]), float(sim["t"].iloc[0]))
    t1 = min(float(meas["t"].iloc[-1]), float(sim["t"].iloc[-1]))
    if t1 <= t0:
        raise ValueError(
            f"compare: measured [{meas['t'].iloc[0]}, {meas['t'].iloc[-1]}] s and simulated "
            f"[{sim['t'].iloc[0]}, {sim['t'].iloc[-1]}] s do not overlap in time"
        )
    grid = uniform_grid(t0, t1, dt)
    both = [c for c in OUTPUT_SIGNALS if c in meas.columns and c in sim.columns]
    skipped = {c: "not measured" for c in OUTPUT_SIGNALS if c not in meas.columns and c in sim.columns}
    skipped.update({c: "not simulated" for c in OUTPUT_SIGNALS if c in meas.columns and c not in sim.columns})
    skipped.update({c: "not measured" for c in th.required if c not in meas.columns and c not in sim.columns})
    mg = resample_table(meas[["t", *both]], grid, max_gap_s)
    sg = resample_table(sim[["t", *both]], grid, max_gap_s)
    results: dict[str, SignalResult] = {}
    for c in both:
        y, s = mg[c].to_numpy(), sg[c].to_numpy()
        if np.count_nonzero(np.isfinite(y) & np.isfinite(s)) < 2:
            skipped[c] = (
                "no samples in the log"
                if np.count_nonzero(np.isfinite(y)) < 2
                else "no samples in the simulation"
                if np.count_nonzero(np.isfinite(s)) < 2
                else "fewer than 2 jointly valid samples"
            )
            continue
        m = signal_metrics(grid, y, s, th.iso)
        sth = th.for_signal(c)
        nf = noise_floor(meas[c].to_numpy(dtype=float))  # on the log's own samples, not the shifted grid
        checks, ok, status, excited = judge(m, sth, nf, float(np.nanstd(y)))
        peak = float(np.nanmax(np.abs(y)))
        if status in ("flat", "checks"):
            tol = sth.corridor_frac * peak if peak > 0 else sth.flat_abs_tol
        else:
            tol = float(checks["noise_k"]["threshold"])
        w = th.windows
        cor = corridor_windows(grid, s - y, tol, signal=c, merge_gap_s=w.merge_gap_s, min_duration_s=w.min_duration_s,
                               whole_log_fraction=w.whole_log_fraction)  # fmt: skip
        results[c] = SignalResult(
            name=c,
            metrics=m,
            checks=checks,
            passed=ok,
            tolerance=tol,
            windows=[] if ok else cor.windows,
            centre=0.0 if ok else cor.centre,
            outside_fraction=cor.outside_fraction,
            noise=nf,
            excited=excited,
            status=status,
        )
    if not results:
        raise ValueError(
            f"compare: no output signal with data in both tables (measured: {list(meas.columns)}, "
            f"simulated: {list(simulated.columns)})"
        )
    return CompareResult(
        signals=results,
        time_offset=offset,
        measured=mg,
        simulated=sg,
        dt=dt,
        thresholds=th,
        skipped=dict(sorted(skipped.items())),
        label=label,
        missing_required=[c for c in th.required if c not in results],
    )
