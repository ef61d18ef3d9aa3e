"""Calibrate chosen vehicle parameters against a measured log (open-loop replay + bounded least squares).

Objective (shared with :mod:`awd_sim.workbench.diagnosis`), :class:`Objective`:

* the model is driven open loop by the measured inputs (:mod:`awd_sim.workbench.replay.openloop`); its table is
  shifted by the time offset (convention of :mod:`awd_sim.workbench.residual.time_offset`). With ``time_offset="auto"``
  the offset is *profiled*: re-estimated by cross-correlation (vx, ax, ay, yaw_rate) for every simulated
  variant, so a model error that moves events in time (e.g. later gear shifts with more drag) does not bias a
  fixed offset estimated on the wrong model. A lag-like effect on those four signals (tire relaxation in a
  slalom) is therefore partly absorbed by the offset. ``profile_offset=False`` estimates it once, on the
  starting vehicle, and keeps it fixed (what the diagnosis does, so that a lag-type effect is not absorbed);
* residual per output signal e_s(t) = (LP[sim_s](t) - LP[meas_s](t)) / scale_s on the measured grid, LP a
  zero-phase 2nd-order Butterworth low-pass at ``lowpass_hz`` (model errors are slow; most sensor noise is
  removed, which keeps noise-only channels from diluting the fit);
* scale_s = max(noise_s, 0.01 * max(range_s, rms_s)): per-signal normalisation so that signals of different
  units combine; noise_s is the robust (MAD) standard deviation of the measured signal above ``lowpass_hz``,
  range_s the 1-99 % percentile span and rms_s the RMS of the low-passed measured signal. A residual of 1 is 1 %
  of the signal's size; the RMS term keeps a nearly constant signal (vx in a slalom) from turning a small drift
  into a dominant residual;
* used signals: outputs with at least 20 finite samples whose low-passed measured range exceeds 5 noise_s
  (excited), except :data:`EXCLUDED_SIGNALS`;
* masked (NaN) measured samples contribute 0, and so do the samples where the measured (low-passed) vx is below
  ``min_speed`` (default 1 m/s): at standstill and in the first metres of a launch the slip ratios are
  ill-conditioned and the brake / clutch stick-slip makes the response chaotic (a change of any parameter far
  below its uncertainty changes the launch transient), which would make the objective non-smooth.

Parameters are optimised in normalised units u = (x - low) / (high - low) in [0, 1], bounds from the effects
catalogue (``effects.<effect>.<param>``) or the params ``spec`` range (dataclass paths such as
``tire.cornering_stiffness_front``, ``body.mass``, ``ice.engine.inertia``), by
``scipy.optimize.least_squares`` (trf) with a forward finite-difference Jacobian of step ``fd_step`` (in u) whose
columns are simulated together in one :func:`awd_sim.simulation.simulate_batch` call.

Uncertainty: cov(x) = s^2 (J^T J)^-1 with s^2 = SSR / (N - k) inflated by N / N_eff, N_eff = N / (1 + 2 sum rho_k)
from the autocorrelation rho_k of the fitted residual (summed until it first drops below 0.05): residuals are
not white, so the plain formula would be far too optimistic.
"""

from __future__ import annotations

import math
import typing
import weakref
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from scipy.optimize import least_squares

from awd_sim.conventions import OUTPUT_SIGNALS, conventions
from awd_sim.executor import Executor
from awd_sim.params import Vehicle
from awd_sim.workbench.estimators.knobs import knob
from awd_sim.workbench.replay.openloop import (
    OpenLoopJob,
    open_loop_jobs,
    replay_scenario,
    replay_table,
    run_open_loop_jobs,
)
from awd_sim.workbench.residual.lowpass import _fill, _lowpass, aligned_lowpassed
from awd_sim.workbench.residual.measurement import Measurement, measurement_from_table
from awd_sim.workbench.residual.time_offset import estimate_time_offset

__all__ = ["Objective", "FitResult", "fit", "least_squares_fd", "EXCLUDED_SIGNALS"]

#: output signals not used in the default objective: integrals of other outputs (x, y, yaw), the discrete gear,
#: and the torques [N*m] (awd_torque, drive_torque_*): the AWD pack switches between locked and slipping over
#: long stretches, so these jump between regimes under tiny parameter changes and make the objective
#: non-smooth. They can still be asked for explicitly with ``signals=``.
EXCLUDED_SIGNALS: tuple[str, ...] = tuple(
    s for s in OUTPUT_SIGNALS if s in ("x", "y", "yaw", "gear") or conventions().signals[s].unit == "N*m"
)
FAILED_RESIDUAL = 1.0e3  # normalised residual assigned to every sample of a run that diverged


# ---------------------------------------------------------------------------------------------
# objective
# ---------------------------------------------------------------------------------------------


def effective_samples(e: np.ndarray, max_lag: int = 2000) -> float:
    """N_eff = N / (1 + 2 sum_k rho_k) of a residual (sum until rho first drops below 0.05)."""
    n = e.size
    if n < 4 or not np.any(e):
        return float(n)
    x = e - e.mean()
    f = np.fft.rfft(x, 2 * n)
    ac = np.fft.irfft(f * np.conj(f))[: min(n, max_lag)]
    ac = ac / ac[0]
    below = np.flatnonzero(ac < 0.05)
    k = int(below[0]) if below.size else ac.size
    return float(n / max(1.0 + 2.0 * ac[1:k].sum(), 1.0))


class Objective:
    """Normalised, low-passed open-loop residual of vehicle variants against one measurement (module doc)."""

    def __init__(
        self,
        measured: pd.DataFrame | Measurement,
        vehicle: Vehicle,
        *,
        signals: Sequence[str] | None = None,
        lowpass_hz: float = 5.0,
        time_offset: float | str | None = "auto",
        processes: int | Executor | None = 2,
        min_speed: float = 1.0,
        max_offset_s: float = 0.5,
        profile_offset: bool = True,
    ):
        meas = measured if isinstance(measured, Measurement) else measurement_from_table(measured)
        self._column_cache: dict[int, tuple[weakref.ref, dict[str, np.ndarray]]] = {}
        self.table = meas.table
        self.t = self.table["t"].to_numpy(dtype=float)
        self.dt = float(meas.dt)
        self.fs = 1.0 / self.dt
        self.lowpass_hz = lowpass_hz
        self.processes = processes
        self.scenario = replay_scenario(self.table)
        self.replay = replay_table(self.table, self.scenario.replay_longitudinal == "follow_speed")
        self.n_sims = 0
        base = self.simulate([vehicle])[0]
        if base is None:
            raise RuntimeError(f"the starting vehicle {vehicle.name!r} diverges on the measured inputs")
        self.max_offset_s = max_offset_s
        self.time_offset = self.offset_for(base) if time_offset == "auto" else float(time_offset or 0.0)
        self.auto_offset = time_offset == "auto" and profile_offset
        moving = np.ones(self.t.size, dtype=bool)
        if "vx" in self.table.columns and min_speed > 0:
            vxm = self.table["vx"].to_numpy(dtype=float)
            moving = _lowpass(_fill(vxm), self.fs, lowpass_hz) >= min_speed
        self.moving = moving
        cand = signals or [c for c in OUTPUT_SIGNALS if c not in EXCLUDED_SIGNALS]
        self.signals: list[str] = []
        self.noise: dict[str, float] = {}
        self.scale: dict[str, float] = {}
        self.meas_lp: dict[str, np.ndarray] = {}
        self.valid: dict[str, np.ndarray] = {}
        for c in cand:
            if c not in self.table.columns or c not in base.columns:
                continue
            y = self.table[c].to_numpy(dtype=float)
            ok = np.isfinite(y)
            if ok.sum() < 20:
                continue
            yf = _fill(y)
            lp = _lowpass(yf, self.fs, lowpass_hz)
            hp = (yf - lp)[ok]
            frac = max(1.0 - 2.0 * lowpass_hz / self.fs, 0.05)
            noise = 1.4826 * float(np.median(np.abs(hp - np.median(hp)))) / math.sqrt(frac)
            lo, hi = np.percentile(lp[ok], [1.0, 99.0])
            rng = float(hi - lo)
            if signals is None and rng <= 5.0 * noise:
                continue
            if rng <= 0 and noise <= 0:
                continue
            self.signals.append(c)
            self.noise[c] = noise
            level = float(np.sqrt(np.mean(lp[ok] ** 2)))
            self.scale[c] = max(noise, 0.01 * max(rng, level), 1e-12)
            self.meas_lp[c] = lp
            self.valid[c] = ok & moving
        if not self.signals:
            raise ValueError("objective: no excited output signal is present in both the log and the simulation")
        self.base_table = base
        self.base_residual = self.residual(base)

    def set_time_offset(self, offset: float) -> None:
        """Fix the time offset [s] to ``offset`` (no profiling) and recompute :attr:`base_residual`."""
        self.time_offset = float(offset)
        self.auto_offset = False
        self.base_residual = self.residual(self.base_table)

    # -- simulation --------------------------------------------------------------------------
    def jobs(self, vehicles: Sequence[Vehicle]) -> list[OpenLoopJob]:
        """The open-loop jobs of ``vehicles`` on this log (counted in :attr:`n_sims`), for
        :func:`~awd_sim.workbench.replay.openloop.run_open_loop_jobs`."""
        self.n_sims += len(vehicles)
        return open_loop_jobs(self.table, vehicles, scenario=self.scenario, replay=self.replay)

    def simulate(self, vehicles: Sequence[Vehicle]) -> list[pd.DataFrame | None]:
        """The open-loop tables of ``vehicles`` on this log (None where a run failed), on :attr:`processes`."""
        return run_open_loop_jobs(self.jobs(vehicles), self.processes)

    def offset_for(self, sim: pd.DataFrame) -> float:
        """Time offset [s] that best aligns ``sim`` with the measurement (cross-correlation, time_offset module)."""
        return float(estimate_time_offset(self.table, sim, max_offset_s=self.max_offset_s).offset)

    def aligned(self, sim: pd.DataFrame, offset: float | None = None) -> dict[str, np.ndarray]:
        """Simulated signals shifted by the time offset and interpolated onto the measured grid (NaN outside).

        ``offset`` None: profiled (re-estimated for this ``sim``) if the objective was built with 'auto',
        else the fixed offset."""
        cols = self._columns(sim)
        ts = cols["t"] + self.offset_of(sim, offset)
        return {c: np.interp(self.t, ts, cols[c], left=np.nan, right=np.nan) for c in self.signals}

    def offset_of(self, sim: pd.DataFrame, offset: float | None = None) -> float:
        """The time offset [s] :meth:`aligned` applies to ``sim``: ``offset``, or if None the profiled or the fixed
        one (module doc)."""
        if offset is None:
            return self.offset_for(sim) if self.auto_offset else self.time_offset
        return offset

    def lowpassed_rows(
        self, sim: pd.DataFrame, offset: float | None = None, signals: Sequence[str] | None = None
    ) -> np.ndarray:
        """``signals`` (default :attr:`signals`) of ``sim`` as a signals x samples matrix: aligned with the log at
        ``offset`` (as in :meth:`aligned`), gap-filled and low-passed, NaN where ``sim`` has no sample
        (residual.lowpass.aligned_lowpassed)."""
        cols = self._columns(sim)
        y = np.vstack([cols[c] for c in (self.signals if signals is None else signals)])
        return aligned_lowpassed(self.t, cols["t"] + self.offset_of(sim, offset), y, self.fs, self.lowpass_hz)

    def _columns(self, sim: pd.DataFrame) -> dict[str, np.ndarray]:
        """``t`` and the used signals of ``sim`` as float arrays, read from the table once per table (a diagnosis
        aligns every simulated table many times: at each trial time offset and whenever the offset moves). The
        tables are not modified after they are simulated; an entry is dropped when its table is."""
        hit = self._column_cache.get(id(sim))
        if hit is not None and hit[0]() is sim and all(c in hit[1] for c in self.signals):
            return hit[1]
        cols = {c: sim[c].to_numpy(dtype=float) for c in ("t", *self.signals)}
        self._column_cache[id(sim)] = (weakref.ref(sim), cols)
        weakref.finalize(sim, self._column_cache.pop, id(sim), None)
        return cols

    def residual(self, sim: pd.DataFrame | None, offset: float | None = None) -> np.ndarray:
        """Concatenated normalised residual over ``self.signals`` (fixed length); offset as in :meth:`aligned`."""
        n = self.t.size
        if sim is None:
            return np.full(n * len(self.signals), FAILED_RESIDUAL)
        parts = []
        for c, lp in zip(self.signals, self.lowpassed_rows(sim, offset), strict=True):
            e = (lp - self.meas_lp[c]) / self.scale[c]
            parts.append(np.where(self.valid[c] & np.isfinite(lp), e, 0.0))
        return np.concatenate(parts)

    def residuals(self, vehicles: Sequence[Vehicle]) -> list[np.ndarray]:
        return [self.residual(s) for s in self.simulate(vehicles)]

    def per_signal(self, r: np.ndarray) -> dict[str, np.ndarray]:
        n = self.t.size
        return {c: r[i * n : (i + 1) * n] for i, c in enumerate(self.signals)}

    @property
    def n_eff_band(self) -> float:
        """Independent samples in the low-pass band: N * 2 f_c / f_s (the common n of the BIC)."""
        return float(self.base_residual.size * min(1.0, 2.0 * self.lowpass_hz / self.fs))

    def bic(self, r: np.ndarray, k: int) -> float:
        """BIC = n ln(SSR / N) + k ln n with n = :attr:`n_eff_band` (lower is better)."""
        n = self.n_eff_band
        return float(n * math.log(max(float(r @ r) / r.size, 1e-300)) + k * math.log(n))


# ---------------------------------------------------------------------------------------------
# bounded least squares with a batched finite-difference Jacobian
# ---------------------------------------------------------------------------------------------


@dataclass
class LsqOutcome:
    u: np.ndarray
    r: np.ndarray
    jac: np.ndarray
    nfev: int
    success: bool
    message: str


def least_squares_fd(
    evaluate: Callable[[list[np.ndarray]], list[np.ndarray]],
    u0: np.ndarray,
    *,
    fd_step: float = 0.02,
    max_nfev: int = 10,
    cache: dict | None = None,
) -> LsqOutcome:
    """Minimise ||r(u)||^2 over u in [0, 1]^p; ``evaluate`` maps a list of points to their residuals at once.

    Each residual evaluation also simulates the p finite-difference neighbours (in the same batch), so the
    Jacobian that ``least_squares`` asks for next is already there.
    """
    cache = {} if cache is None else cache
    jacs: dict[tuple, np.ndarray] = {}
    p = u0.size

    def key(u: np.ndarray) -> tuple:
        return tuple(np.round(np.asarray(u, dtype=float), 10))

    def neighbours(u: np.ndarray) -> tuple[list[np.ndarray], np.ndarray]:
        pts, steps = [], np.empty(p)
        for i in range(p):
            h = fd_step if u[i] + fd_step <= 1.0 else -fd_step
            v = u.copy()
            v[i] += h
            pts.append(v)
            steps[i] = h
        return pts, steps

    def ensure(points: list[np.ndarray]) -> None:
        todo, seen = [], set()
        for q in points:
            k = key(q)
            if k not in cache and k not in seen:
                todo.append(q)
                seen.add(k)
        if todo:
            for q, r in zip(todo, evaluate(todo), strict=True):
                cache[key(q)] = r

    def fun(u: np.ndarray) -> np.ndarray:
        u = np.clip(np.asarray(u, dtype=float), 0.0, 1.0)
        pts, steps = neighbours(u)
        ensure([u, *pts])
        r = cache[key(u)]
        jacs[key(u)] = np.column_stack([(cache[key(q)] - r) / h for q, h in zip(pts, steps, strict=True)])
        return r

    def jac(u: np.ndarray) -> np.ndarray:
        k = key(np.clip(u, 0.0, 1.0))
        if k not in jacs:
            fun(u)
        return jacs[k]

    if p == 0:
        ensure([u0])
        r = cache[key(u0)]
        return LsqOutcome(u0, r, np.zeros((r.size, 0)), 1, True, "no free parameter")
    res = least_squares(
        fun, np.clip(u0, 0.0, 1.0), jac=jac, bounds=(0.0, 1.0), method="trf", max_nfev=max_nfev,
        xtol=1e-3, ftol=1e-4, gtol=1e-8, x_scale=1.0,
    )  # fmt: skip
    u = np.clip(res.x, 0.0, 1.0)
    r = fun(u)
    return LsqOutcome(u, r, jac(u), int(res.nfev), bool(res.success), str(res.message))


def covariance(r: np.ndarray, jac: np.ndarray, k: int) -> np.ndarray:
    """Parameter covariance in u units (module doc); inf for a parameter the residual does not depend on."""
    n = r.size
    if k == 0:
        return np.zeros((0, 0))
    s2 = float(r @ r) / max(n - k, 1) * n / max(effective_samples(r), 1.0)
    norms = np.linalg.norm(jac, axis=0)
    live = norms > 1e-9 * max(float(norms.max()), 1e-300)
    cov = np.full((k, k), np.inf)
    if live.any():
        jl = jac[:, live]
        sub = s2 * np.linalg.pinv(jl.T @ jl)
        cov[np.ix_(live, live)] = sub
    return np.where(np.isfinite(cov), cov, np.inf)


# ---------------------------------------------------------------------------------------------
# fit()
# ---------------------------------------------------------------------------------------------


@dataclass
class FitResult:
    """Calibrated parameters (``params``, their 1-sigma ``uncertainty``, both in SI), costs and the vehicle."""

    params: dict[str, float]
    uncertainty: dict[str, float]
    initial: dict[str, float]
    vehicle: Vehicle
    cost_before: float  # SSR of the normalised residual
    cost_after: float
    explained_fraction: float  # 1 - cost_after / cost_before
    time_offset: float
    signals: list[str]
    n_simulations: int
    success: bool
    message: str
    bounds: dict[str, tuple[float, float]] = field(default_factory=dict)

    def to_dict(self) -> dict[str, typing.Any]:
        return {
            "params": self.params,
            "uncertainty": self.uncertainty,
            "initial": self.initial,
            "bounds": {k: list(v) for k, v in self.bounds.items()},
            "cost_before": self.cost_before,
            "cost_after": self.cost_after,
            "explained_fraction": self.explained_fraction,
            "time_offset": self.time_offset,
            "signals": self.signals,
            "n_simulations": self.n_simulations,
            "success": self.success,
            "message": self.message,
        }


def fit(
    measured: pd.DataFrame | Measurement,
    vehicle: Vehicle,
    params: Sequence[str],
    *,
    bounds: Mapping[str, tuple[float, float]] | None = None,
    objective: Objective | None = None,
    max_nfev: int = 15,
    fd_step: float = 0.02,
    processes: int | Executor | None = 2,
) -> FitResult:
    """Calibrate ``params`` (dotted paths, see module doc) of ``vehicle`` against ``measured``.

    Effect parameters are only meaningful for enabled effects: a disabled one raises ValueError (switch it on
    with :func:`awd_sim.params.with_effect` or use :func:`awd_sim.workbench.diagnosis.diagnose`).
    """
    if not params:
        raise ValueError("fit: no parameter given")
    knobs = [knob(p, vehicle, (bounds or {}).get(p)) for p in params]
    for kn in knobs:
        parts = kn.path.split(".")
        if parts[0] == "effects" and not vehicle.on(parts[1]):
            raise ValueError(f"fit: effect {parts[1]!r} is disabled in {vehicle.source or vehicle.name}; enable it")
    obj = objective or Objective(measured, vehicle, processes=processes)
    x0 = np.array([kn.get(vehicle) for kn in knobs])
    u0 = np.clip([kn.to_u(x) for kn, x in zip(knobs, x0, strict=True)], 0.0, 1.0)

    def build(u: np.ndarray) -> Vehicle:
        v = vehicle
        for kn, ui in zip(knobs, u, strict=True):
            v = kn.set(v, kn.to_x(ui))
        return v

    out = least_squares_fd(
        lambda us: obj.residuals([build(u) for u in us]), np.asarray(u0), fd_step=fd_step, max_nfev=max_nfev
    )
    final = obj.simulate([build(out.u)])[0]  # confirm run: the reported figures are from this simulation
    r_final = obj.residual(final)
    offset = obj.offset_for(final) if (final is not None and obj.auto_offset) else obj.time_offset
    cov = covariance(out.r, out.jac, len(knobs))
    span = np.array([kn.high - kn.low for kn in knobs])
    std = np.sqrt(np.diag(cov)) * span
    c0, c1 = float(obj.base_residual @ obj.base_residual), float(r_final @ r_final)
    return FitResult(
        params={kn.path: kn.to_x(u) for kn, u in zip(knobs, out.u, strict=True)},
        uncertainty={kn.path: float(s) for kn, s in zip(knobs, std, strict=True)},
        initial={kn.path: float(x) for kn, x in zip(knobs, x0, strict=True)},
        vehicle=build(out.u),
        cost_before=c0,
        cost_after=c1,
        explained_fraction=1.0 - c1 / c0 if c0 > 0 else 0.0,
        time_offset=offset,
        signals=list(obj.signals),
        n_simulations=obj.n_sims,
        success=out.success,
        message=out.message,
        bounds={kn.path: (kn.low, kn.high) for kn in knobs},
    )
