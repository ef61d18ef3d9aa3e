"""Lateral calibration on a real road log: steer gain, axle cornering stiffnesses, yaw inertia, sensor biases.

The model runs through the public :func:`awd_sim.simulation.simulate` (a chassis fix benefits automatically), in
the speed-following replay (:mod:`awd_sim.workbench.replay.openloop`): the log's vx is tracked, its steer replayed. The
parameters:

* ``steer_gain`` g [1]: road-wheel angle = g * logged steer. The log's steer is the steering-wheel angle divided
  by an assumed ratio R_log (comma2k19 RAV4: 16.88, in its ``meta.json``); the calibrated steering ratio is
  R = R_log / g. At the lateral levels of road driving (|a_y| well below the friction limit) the chassis response
  is linear in steer, so g multiplies the simulated a_y and yaw rate instead of costing a simulation per step
  (a confirm run with the scaled steer checks it: ``linearity_error``);
* ``cornering_stiffness_front|rear`` C_f, C_r [N/rad per axle] and ``yaw_inertia`` I_z [kg m^2] of the vehicle;
* nuisance terms ``yaw_rate_bias`` [rad/s] and ``ay_bias`` [m/s^2]: constant offsets of the measured signals
  (gyro bias; road bank and sensor mounting tilt in a_y), measured = true + bias.

Objective: residual e_s(t) = (LP[g sim_s](t) - (LP[meas_s](t) - b_s)) / sigma_s for s in (ay, yaw_rate), LP a
zero-phase 2nd-order Butterworth low-pass at ``lowpass_hz`` (the yaw rate's 0.0043 rad/s CAN resolution is
quantisation noise), sigma_s the standard deviation of LP[meas_s], on samples with measured vx >= ``min_speed``.
Minimised by ``scipy.optimize.least_squares`` (trf) in log-parameters ln(x / x0) (biases linear), the Jacobian by
forward differences for C_f, C_r, I_z (step ``fd_step`` in ln x, simulated as one batch over ``processes``), and
analytic for g and the biases.

Prior: ordinary road driving (slow steering, |a_y| < ~1 m/s^2) is quasi-steady: it fixes the steer gain and the
understeer gradient (the combination of C_f and C_r), not C_f, C_r and I_z one by one. So these three carry a
weak log-normal prior at the starting (datasheet) vehicle, sigma ``prior_sigma`` in ln x (default ln 1.5: a
factor 1.5): prior rows (ln(x / x0)) / prior_sigma join the data residual, which is weighted by 1 / s0 (s0^2 =
the starting residual's variance inflated by N / N_eff), so the fit is a maximum a posteriori estimate and an
interval that stays near the prior's says "not identified by this log". steer gain and biases have no prior.

Uncertainty: cov = (J^T J)^-1 of the weighted residual (data rows and prior rows), the data part rescaled by the
final s^2 = SSR / (N - k) * N / N_eff (effective sample size from the residual's autocorrelation,
:func:`awd_sim.workbench.estimators.fit.effective_samples`); 95 % interval = +- 1.96 sigma.

Metrics: r and NRMSE of a_y and yaw rate on the raw signals and low-passed at ``lowpass_hz``; "after" is the
calibrated measurement model: simulated signal + fitted bias.

Understeer gradient K_us [rad/(m/s^2)], two ways:

* from the fit: K_us = m / L (l_r / C_f - l_f / C_r) (linear bicycle model; its sigma by the delta method);
* from the data alone: the steady-state bicycle relation delta = L r / v + K_us a_y, so K_us is the slope of the
  regression of g delta_log - L (r - b_r) / v on (a_y - b_ay) (low-passed, v >= ``min_speed``; intercept free,
  which absorbs a steer offset; its sigma inflated by N / N_eff). It uses the fitted steer gain g: the log's
  steer is only known up to R_log, and g is what the fit says about R. With g = 1 it is also reported.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from scipy.optimize import least_squares

from awd_sim.executor import Executor, as_executor
from awd_sim.params import Vehicle
from awd_sim.workbench.estimators.fit import effective_samples
from awd_sim.workbench.replay.openloop import _safe_table, replay_scenario, replay_table
from awd_sim.workbench.residual.lowpass import _fill, _lowpass
from awd_sim.workbench.residual.measurement import Measurement
from awd_sim.workbench.residual.metrics import signal_metrics
from awd_sim.workbench.residual.sensors import SensorCorrection, Sensors, compose, write_sensors

__all__ = ["LateralResult", "calibrate_lateral", "understeer_from_data", "understeer_from_stiffness", "log_steer_ratio"]

SIGNALS = ("ay", "yaw_rate")
SIM_PARAMS = ("cornering_stiffness_front", "cornering_stiffness_rear", "yaw_inertia")
#: plausible bounds of the fitted parameters (a passenger car / SUV): C per axle [N/rad], I_z [kg m^2], g [1]
BOUNDS = {
    "steer_gain": (0.5, 2.0),
    "cornering_stiffness_front": (3.0e4, 4.0e5),
    "cornering_stiffness_rear": (3.0e4, 4.0e5),
    "yaw_inertia": (1.0e3, 8.0e3),
}
UNITS = {
    "steer_gain": "1",
    "cornering_stiffness_front": "N/rad",
    "cornering_stiffness_rear": "N/rad",
    "yaw_inertia": "kg*m^2",
    "yaw_rate_bias": "rad/s",
    "ay_bias": "m/s^2",
}


def log_steer_ratio(
    log_path: str | Path, default: float | None = None, channels: str | Path | None = None
) -> float | None:
    """Steering ratio R_log [1] the log's converter divided the steering-wheel angle by: ``1 / scale`` of ``steer``
    in the channel map ``channels`` (a raw log), else ``vehicle_params_assumed.steer_ratio`` of the
    ``<log>.meta.json`` next to the CSV (comma2k19 converter), else ``default``."""
    if channels is not None:
        from awd_sim.workbench.formats.channel_map import load_channel_map

        ratio = load_channel_map(channels).steer_ratio()
        if ratio is not None:
            return ratio
    meta = Path(str(log_path)).with_suffix(".meta.json")
    if meta.is_file():
        v = json.loads(meta.read_text()).get("vehicle_params_assumed", {}).get("steer_ratio")
        if v is not None:
            return float(v)
    return default


def _get(veh: Vehicle, name: str) -> float:
    return float(getattr(veh.tire if name.startswith("cornering") else veh.body, name))


def _with(veh: Vehicle, values: dict[str, float]) -> Vehicle:
    tire = {k: float(v) for k, v in values.items() if k.startswith("cornering")}
    body = {k: float(v) for k, v in values.items() if k == "yaw_inertia"}
    return dataclasses.replace(
        veh, tire=dataclasses.replace(veh.tire, **tire), body=dataclasses.replace(veh.body, **body)
    )


def understeer_from_stiffness(veh: Vehicle, cf: float, cr: float, cov: np.ndarray | None = None) -> tuple[float, float]:
    """K_us = m / L (l_r / C_f - l_f / C_r) [rad/(m/s^2)] and its sigma from cov of (C_f, C_r) (delta method)."""
    m, big_l, lf = veh.body.mass, veh.body.wheelbase, veh.body.cg_to_front_axle
    lr = big_l - lf
    k = m / big_l * (lr / cf - lf / cr)
    if cov is None:
        return float(k), float("nan")
    grad = np.array([-m / big_l * lr / cf**2, m / big_l * lf / cr**2])
    return float(k), float(math.sqrt(max(float(grad @ cov @ grad), 0.0)))


def understeer_from_data(
    table: pd.DataFrame,
    wheelbase: float,
    *,
    steer_gain: float = 1.0,
    yaw_rate_bias: float = 0.0,
    ay_bias: float = 0.0,
    lowpass_hz: float = 0.5,
    min_speed: float = 10.0,
) -> tuple[float, float, int]:
    """(K_us [rad/(m/s^2)], its sigma, samples used) from the regression of g delta - L (r - b_r) / v on a_y - b_ay
    (module doc). ``table``: uniform grid with t, steer [rad], vx [m/s], ay [m/s^2], yaw_rate [rad/s]."""
    t = table["t"].to_numpy(dtype=float)
    fs = 1.0 / float(np.median(np.diff(t)))
    # gaps filled first (a multi-rate log's channels have no sample on some rows): a NaN spreads through the filter
    lp = {c: _lowpass(_fill(table[c].to_numpy(dtype=float)), fs, lowpass_hz) for c in ("steer", "vx", "ay", "yaw_rate")}
    ok = lp["vx"] >= min_speed
    if ok.sum() < 3:
        raise ValueError(f"the understeer regression needs samples above {min_speed:g} m/s; the log has {ok.sum()}")
    y = (steer_gain * lp["steer"] - wheelbase * (lp["yaw_rate"] - yaw_rate_bias) / np.maximum(lp["vx"], 1.0))[ok]
    x = (lp["ay"] - ay_bias)[ok]
    a = np.column_stack([x, np.ones_like(x)])
    coef, *_ = np.linalg.lstsq(a, y, rcond=None)
    e = y - a @ coef
    n = x.size
    s2 = float(e @ e) / max(n - 2, 1) * n / max(effective_samples(e), 1.0)
    cov = s2 * np.linalg.inv(a.T @ a)
    return float(coef[0]), float(math.sqrt(cov[0, 0])), int(n)


@dataclass
class LateralResult:
    """Fitted values, 1-sigma and 95 % intervals (SI), metrics before/after, K_us both ways, the vehicle."""

    values: dict[str, float]
    sigma: dict[str, float]
    initial: dict[str, float]
    vehicle: Vehicle
    metrics_before: dict[str, dict[str, float]]
    metrics_after: dict[str, dict[str, float]]
    k_us_fit: tuple[float, float]
    k_us_data: tuple[float, float]
    k_us_data_unit_gain: tuple[float, float]
    log_steer_ratio: float | None
    cost_before: float
    cost_after: float
    n_simulations: int
    n_eff: float
    linearity_error: float
    wall_time: float
    success: bool
    message: str
    notes: list[str] = field(default_factory=list)

    def interval95(self, name: str) -> tuple[float, float]:
        s = self.sigma[name]
        return self.values[name] - 1.96 * s, self.values[name] + 1.96 * s

    @property
    def steering_ratio(self) -> float | None:
        """Calibrated steering ratio R = R_log / g [1] (None if the log's ratio is unknown)."""
        r = self.log_steer_ratio
        return None if r is None else r / self.values["steer_gain"]

    def to_dict(self) -> dict[str, Any]:
        def clean(x: Any) -> Any:
            if isinstance(x, dict):
                return {k: clean(v) for k, v in x.items()}
            if isinstance(x, list | tuple):
                return [clean(v) for v in x]
            if isinstance(x, float | np.floating):
                return float(x) if math.isfinite(x) else None
            return x

        return clean(
            {
                "values": self.values,
                "sigma": self.sigma,
                "interval95": {k: list(self.interval95(k)) for k in self.values},
                "initial": self.initial,
                "units": {k: UNITS[k] for k in self.values},
                "steering_ratio": self.steering_ratio,
                "log_steer_ratio": self.log_steer_ratio,
                "metrics_before": self.metrics_before,
                "metrics_after": self.metrics_after,
                "k_us_from_stiffness": list(self.k_us_fit),
                "k_us_from_data": list(self.k_us_data),
                "k_us_from_data_unit_gain": list(self.k_us_data_unit_gain),
                "cost_before": self.cost_before,
                "cost_after": self.cost_after,
                "n_simulations": self.n_simulations,
                "n_eff": self.n_eff,
                "linearity_error": self.linearity_error,
                "wall_time_s": self.wall_time,
                "success": self.success,
                "message": self.message,
                "notes": self.notes,
            }
        )


class _Problem:
    """Simulations (cached by the vehicle parameters) and the normalised residual of module doc."""

    def __init__(
        self, meas: pd.DataFrame, vehicle: Vehicle, lowpass_hz: float, min_speed: float, processes: int | Executor
    ):
        self.meas, self.vehicle, self.processes = meas, vehicle, processes
        self.t = meas["t"].to_numpy(dtype=float)
        self.fs = 1.0 / float(np.median(np.diff(self.t)))
        self.lowpass_hz = lowpass_hz
        self.scenario = replay_scenario(meas, longitudinal="follow_speed")
        self.rep = replay_table(meas, follow_speed=True)
        self.t0 = float(self.t[0])
        vx = _lowpass(_fill(meas["vx"].to_numpy(dtype=float)), self.fs, lowpass_hz)
        self.lp_meas, self.valid, self.scale = {}, {}, {}
        for c in SIGNALS:
            y = meas[c].to_numpy(dtype=float)
            lp = _lowpass(_fill(y), self.fs, lowpass_hz)
            self.lp_meas[c] = lp
            self.valid[c] = np.isfinite(y) & (vx >= min_speed)
            self.scale[c] = float(np.std(lp[self.valid[c]])) or 1.0
        self.cache: dict[tuple, dict[str, np.ndarray] | None] = {}
        self.n_sims = 0

    def key(self, x: Sequence[float]) -> tuple:
        return tuple(round(float(v), 6) for v in x)

    def simulate_many(self, xs: list[Sequence[float]], steer_gain: float = 1.0) -> list[pd.DataFrame | None]:
        rep = self.rep
        if steer_gain != 1.0:
            rep = rep.copy()
            rep["steer"] = rep["steer"] * steer_gain
        jobs = [(_with(self.vehicle, dict(zip(SIM_PARAMS, x, strict=True))), self.scenario, rep, self.t0) for x in xs]
        self.n_sims += len(jobs)
        return as_executor(self.processes).map(_safe_table, jobs)  # 0 or 1: serial

    def lowpassed(self, sim: pd.DataFrame | None) -> dict[str, np.ndarray] | None:
        if sim is None:
            return None
        ts = sim["t"].to_numpy(dtype=float)
        return {
            c: _lowpass(np.interp(self.t, ts, sim[c].to_numpy(dtype=float)), self.fs, self.lowpass_hz) for c in SIGNALS
        }

    def ensure(self, xs: list[Sequence[float]]) -> None:
        todo = [x for x in xs if self.key(x) not in self.cache]
        if todo:
            for x, s in zip(todo, self.simulate_many(todo), strict=True):
                self.cache[self.key(x)] = self.lowpassed(s)

    def residual(self, sims: dict[str, np.ndarray] | None, g: float, biases: Sequence[float]) -> np.ndarray:
        parts = []
        for c, b in zip(SIGNALS, biases, strict=True):
            if sims is None:
                parts.append(np.where(self.valid[c], 1.0e3, 0.0))
                continue
            e = (g * sims[c] - (self.lp_meas[c] - b)) / self.scale[c]
            parts.append(np.where(self.valid[c], e, 0.0))
        return np.concatenate(parts)


def _metrics(
    t: np.ndarray, meas: pd.DataFrame, sim: pd.DataFrame | None, biases: dict[str, float], lowpass_hz: float
) -> dict[str, dict[str, float]]:
    """r and NRMSE of (sim + bias) vs measured, raw and both low-passed at ``lowpass_hz``, per signal."""
    out = {}
    fs = 1.0 / float(np.median(np.diff(t)))
    for c in SIGNALS:
        if sim is None:
            out[c] = {k: float("nan") for k in ("r", "nrmse", "r_lp", "nrmse_lp")}
            continue
        s = np.interp(t, sim["t"].to_numpy(dtype=float), sim[c].to_numpy(dtype=float)) + biases.get(c, 0.0)
        y = meas[c].to_numpy(dtype=float)
        m = signal_metrics(t, y, s)
        mlp = signal_metrics(t, _lowpass(_fill(y), fs, lowpass_hz), _lowpass(s, fs, lowpass_hz))
        out[c] = {"r": float(m.r), "nrmse": float(m.nrmse), "r_lp": float(mlp.r), "nrmse_lp": float(mlp.nrmse)}
    return out


def calibrate_lateral(
    measured: pd.DataFrame | Measurement,
    vehicle: Vehicle,
    *,
    log_ratio: float | None = None,
    lowpass_hz: float = 1.0,
    min_speed: float = 5.0,
    fd_step: float = 0.03,
    max_nfev: int = 8,
    processes: int | Executor = 2,
    prior_sigma: float = math.log(1.5),
) -> LateralResult:
    """Fit steer gain, C_f, C_r, I_z and the yaw-rate / a_y biases to ``measured`` (module doc).

    ``log_ratio``: the steering ratio R_log the log's steer was computed with (for the calibrated ratio R_log / g).
    """
    t_start = time.perf_counter()
    meas = measured.table if isinstance(measured, Measurement) else measured
    for c in ("t", "steer", "vx", *SIGNALS):
        if c not in meas.columns or not np.isfinite(meas[c].to_numpy(dtype=float)).any():
            raise ValueError(f"lateral calibration: the log needs the signal {c!r} (canonical name, SI units)")
    pb = _Problem(meas, vehicle, lowpass_hz, min_speed, processes)
    x0 = np.array([_get(vehicle, p) for p in SIM_PARAMS])
    names = ["steer_gain", *SIM_PARAMS, *(f"{c}_bias" for c in SIGNALS)]  # biases in SIGNALS order: ay, yaw_rate
    logb = [(math.log(BOUNDS[p][0] / x), math.log(BOUNDS[p][1] / x)) for p, x in zip(SIM_PARAMS, x0, strict=True)]
    lo = np.array([math.log(BOUNDS["steer_gain"][0]), *(q[0] for q in logb), -1.0, -0.05])
    hi = np.array([math.log(BOUNDS["steer_gain"][1]), *(q[1] for q in logb), 1.0, 0.05])

    def split(z: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        return math.exp(z[0]), x0 * np.exp(z[1:4]), z[4:6]

    def points(x: np.ndarray) -> list[np.ndarray]:
        pts = [x]
        for i in range(3):
            v = x.copy()
            v[i] *= math.exp(fd_step)
            pts.append(v)
        return pts

    w = {"s0": 1.0}  # data weight 1 / s0, set from the starting residual below

    def prior(z: np.ndarray) -> np.ndarray:
        return z[1:4] / prior_sigma

    def data(z: np.ndarray) -> np.ndarray:
        g, x, b = split(z)
        pb.ensure(points(x))
        return pb.residual(pb.cache[pb.key(x)], g, b)

    def fun(z: np.ndarray) -> np.ndarray:
        return np.concatenate([data(z) / w["s0"], prior(z)])

    def data_jac(z: np.ndarray) -> np.ndarray:
        g, x, b = split(z)
        pts = points(x)
        pb.ensure(pts)
        base = pb.cache[pb.key(x)]
        r0 = pb.residual(base, g, b)
        cols = [(pb.residual(base, g * math.exp(1e-4), b) - r0) / 1e-4]  # exact: r is linear in g
        for q in pts[1:]:
            cols.append((pb.residual(pb.cache[pb.key(q)], g, b) - r0) / fd_step)
        for j in range(2):
            db = np.zeros(2)
            db[j] = 1e-3
            cols.append((pb.residual(base, g, b + db) - r0) / 1e-3)
        return np.column_stack(cols)

    def jac(z: np.ndarray) -> np.ndarray:
        jp = np.zeros((3, z.size))
        jp[:, 1:4] = np.eye(3) / prior_sigma
        return np.vstack([data_jac(z) / w["s0"], jp])

    z0 = np.zeros(6)
    r_before = data(z0)
    # start the biases at their least-squares values for the starting vehicle (cheap, no simulation)
    base0 = pb.cache[pb.key(x0)]
    if base0 is not None:
        for j, c in enumerate(SIGNALS):
            v = pb.valid[c]
            z0[4 + j] = float(np.mean((pb.lp_meas[c] - base0[c])[v]))
    z0 = np.clip(z0, lo + 1e-9, hi - 1e-9)
    r0 = data(z0)
    w["s0"] = math.sqrt(float(r0 @ r0) / r0.size * r0.size / max(effective_samples(r0), 1.0))
    if not (math.isfinite(w["s0"]) and w["s0"] > 0.0):
        raise ValueError(
            "lateral calibration: the starting vehicle matches the log's a_y and yaw rate exactly, so the log has no "
            "lateral motion to fit (not steered?); calibrate on a steered manoeuvre (slalom, step steer, sine sweep), "
            "or choose the parameters this log excites with --params"
        )
    res = least_squares(
        fun, z0, jac=jac, bounds=(lo, hi), method="trf", max_nfev=max_nfev, xtol=1e-4, ftol=1e-5, x_scale="jac"
    )
    z = np.clip(res.x, lo, hi)
    g, x, b = split(z)
    r = data(z)
    jd = data_jac(z)
    n = r.size
    n_eff = effective_samples(r)
    s2 = float(r @ r) / max(n - z.size, 1) * n / max(n_eff, 1.0)
    info = jd.T @ jd / s2
    info[1:4, 1:4] += np.eye(3) / prior_sigma**2
    cov_z = np.linalg.pinv(info)
    # sigma in SI: d x / d z = x for the log-parameters, 1 for the biases
    dx = np.array([g, *x, 1.0, 1.0])
    cov_x = cov_z * np.outer(dx, dx)
    sig = np.sqrt(np.maximum(np.diag(cov_x), 0.0))
    values = dict(zip(names, [g, *x, *b], strict=True))
    sigma = dict(zip(names, sig, strict=True))
    veh = _with(vehicle, dict(zip(SIM_PARAMS, x, strict=True)))
    k_fit = understeer_from_stiffness(veh, x[0], x[1], cov_x[1:3, 1:3])
    wb = vehicle.body.wheelbase
    b_ay, b_r = float(b[0]), float(b[1])
    k_data = understeer_from_data(meas, wb, steer_gain=g, yaw_rate_bias=b_r, ay_bias=b_ay)[:2]
    k_data1 = understeer_from_data(meas, wb, steer_gain=1.0, yaw_rate_bias=b_r, ay_bias=b_ay)[:2]
    # confirm runs: the starting vehicle, and the calibrated one with the steer really scaled by g
    before_sim = pb.simulate_many([x0])[0]
    after_sim = pb.simulate_many([x], steer_gain=g)[0]
    lin = float("nan")
    lp_after = pb.lowpassed(after_sim)
    if lp_after is not None and pb.cache[pb.key(x)] is not None:
        lin_parts = []
        for c in SIGNALS:
            v = pb.valid[c]
            dev = np.abs(lp_after[c] - g * pb.cache[pb.key(x)][c])[v]
            lin_parts.append(float(np.max(dev)) / float(np.max(np.abs(lp_after[c][v]))))
        lin = float(max(lin_parts))
    t = pb.t
    notes = [
        "longitudinal: following measured vx (speed-following replay); throttle/brake not compared",
        "biases: measured = true + bias; 'after' = simulated + fitted bias, against the raw measured signals",
        f"C_f, C_r, I_z carry a log-normal prior (sigma {math.exp(prior_sigma):.2g}x) at the starting vehicle",
    ]
    return LateralResult(
        values=values,
        sigma=sigma,
        initial={"steer_gain": 1.0, **dict(zip(SIM_PARAMS, x0, strict=True)), "ay_bias": 0.0, "yaw_rate_bias": 0.0},
        vehicle=veh,
        metrics_before=_metrics(t, meas, before_sim, {}, lowpass_hz),
        metrics_after=_metrics(t, meas, after_sim, {"ay": b_ay, "yaw_rate": b_r}, lowpass_hz),
        k_us_fit=k_fit,
        k_us_data=k_data,
        k_us_data_unit_gain=k_data1,
        log_steer_ratio=log_ratio,
        cost_before=float(r_before @ r_before),
        cost_after=float(r @ r),
        n_simulations=pb.n_sims,
        n_eff=float(n_eff),
        linearity_error=lin,
        wall_time=time.perf_counter() - t_start,
        success=bool(res.success),
        message=str(res.message),
        notes=notes,
    )


def format_lateral(res: LateralResult) -> str:
    """Text report: fitted values with 95 % intervals, metrics before/after, K_us both ways."""
    lines = [f"{'parameter':28s} {'initial':>12s} {'fitted':>12s} {'95 % interval':>27s}  unit"]
    for k, v in res.values.items():
        lo, hi = res.interval95(k)
        lines.append(f"{k:28s} {res.initial[k]:12.5g} {v:12.5g}   [{lo:11.5g}, {hi:11.5g}]  {UNITS[k]}")
    if res.steering_ratio is not None:
        lo, hi = res.interval95("steer_gain")
        r_log = res.log_steer_ratio
        lines.append(
            f"steering ratio (log's {r_log:g} / steer_gain): {res.steering_ratio:.2f} "
            f"(95 %: {r_log / hi:.2f} .. {r_log / max(lo, 1e-9):.2f})"
        )
    for c in SIGNALS:
        b, a = res.metrics_before[c], res.metrics_after[c]
        lines.append(
            f"{c:9s} raw: r {b['r']:.3f} -> {a['r']:.3f}, nrmse {b['nrmse']:.4f} -> {a['nrmse']:.4f};  "
            f"low-passed: r {b['r_lp']:.3f} -> {a['r_lp']:.3f}, nrmse {b['nrmse_lp']:.4f} -> {a['nrmse_lp']:.4f}"
        )
    kf, kd, k1 = res.k_us_fit, res.k_us_data, res.k_us_data_unit_gain
    lines.append(f"K_us from C_f, C_r: {kf[0]:+.5f} +- {1.96 * kf[1]:.5f} rad/(m/s^2) (95 %)")
    lines.append(f"K_us from the data: {kd[0]:+.5f} +- {1.96 * kd[1]:.5f} rad/(m/s^2) (95 %; steer x fitted gain)")
    lines.append(f"K_us from the data, steer as logged: {k1[0]:+.5f} +- {1.96 * k1[1]:.5f} rad/(m/s^2)")
    lines.append(
        f"cost {res.cost_before:.4g} -> {res.cost_after:.4g}; {res.n_simulations} simulations, N_eff {res.n_eff:.0f}, "
        f"steer linearity error {100 * res.linearity_error:.2f} %, {'converged' if res.success else 'stopped'}: "
        f"{res.message}; wall time {res.wall_time:.1f} s"
    )
    lines.extend(f"note: {n}" for n in res.notes)
    return "\n".join(lines)


def write_calibrated_vehicle(res: LateralResult, path: str | Path, source: str = "") -> Path:
    """The calibrated vehicle file, with a header comment: what was fitted, the steering ratio, biases, K_us."""
    from awd_sim.params_roundtrip import save_vehicle_like_source

    p = save_vehicle_like_source(res.vehicle, path)  # the vehicle file's comments and layout, new numbers
    head = [f"# Lateral calibration (awd-sim calibrate) of {res.vehicle.name} on {source or 'a measured log'}:"]
    for k, v in res.values.items():
        lo, hi = res.interval95(k)
        head.append(f"#   {k} = {v:.6g} {UNITS[k]} (95 %: {lo:.5g} .. {hi:.5g})")
    if res.steering_ratio is not None:
        head.append(f"#   steering ratio = {res.steering_ratio:.3f} (the log's {res.log_steer_ratio:g} / steer_gain)")
    head.append(f"#   K_us = {res.k_us_fit[0]:.5f} rad/(m/s^2) from C_f, C_r; {res.k_us_data[0]:.5f} from the data")
    head.append("#   steer gain and biases belong to the logger setup, not the vehicle: in the sensors file beside it.")
    p.write_text("\n".join(head) + "\n" + p.read_text())
    return p


def fitted_sensors(res: LateralResult, start: Sensors | None, source: str = "") -> Sensors:
    """The sensor calibration after ``res``: ``start`` (applied to the log the fit saw) followed by the fitted steer
    gain g (steer scale 1 / g) and the a_y and yaw-rate biases (:func:`awd_sim.workbench.residual.sensors.compose`)."""
    found = {
        "steer": SensorCorrection(scale=1.0 / res.values["steer_gain"]),
        "ay": SensorCorrection(bias=res.values["ay_bias"]),
        "yaw_rate": SensorCorrection(bias=res.values["yaw_rate_bias"]),
    }
    return compose(start, found, source)


def write_calibrated_sensors(res: LateralResult, start: Sensors | None, path: str | Path, source: str = "") -> Path:
    """The sensors file of :func:`fitted_sensors`, with a header: the log, steer gain, steering ratio, intervals."""
    head = [f"Sensor calibration (awd-sim calibrate) on {source or 'a measured log'}"]
    seen = f"the log corrected by {start.source}" if start is not None else "the log as recorded"
    head.append(f"fitted on {seen}:")
    for k in ("steer_gain", "ay_bias", "yaw_rate_bias"):
        lo, hi = res.interval95(k)
        head.append(f"  {k} = {res.values[k]:.6g} {UNITS[k]} (95 %: {lo:.5g} .. {hi:.5g})")
    sens = fitted_sensors(res, start, str(path))
    if res.steering_ratio is not None:
        raw = res.steering_ratio / sens.signals["steer"].scale  # the ratio the log's converter divided by
        head.append(f"  steering ratio = {res.steering_ratio:.3f} = steer scale x the log's {raw:g}")
    return write_sensors(sens, path, head)
