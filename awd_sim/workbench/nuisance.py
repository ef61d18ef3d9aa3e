"""Residual of a model variant against a log with the nuisance terms profiled out, on a model-form floor.

:class:`Evaluator` (used by :mod:`awd_sim.workbench.diagnosis` for every hypothesis):

* signals: every output with at least 20 finite samples except the discrete gear and the torques [N*m] (the
  AWD pack switches between locked and slipping, :data:`awd_sim.workbench.estimators.fit.EXCLUDED_SIGNALS`); integrated
  signals (x, y, yaw) and signals with a small range are **kept**: a steady offset or a drift counts when it is
  above the noise;
* residual per signal e_s(t) = (LP[sim_s] - LP[meas_s]) / sigma_s on the measured grid (LP: the zero-phase
  low-pass of :class:`awd_sim.workbench.estimators.fit.Objective`, which also supplies the alignment by the log's time
  offset and the masks: NaN samples and vx < 1 m/s contribute 0), with

      sigma_s(t)^2 = (noise_s sqrt(2 f_c / f_s))^2 + (FLOOR_FRACTION range_s)^2 + (LEVEL_FRACTION level_s)^2
                     + FLOOR_ABS[unit]^2 + (DISCRETISATION_K d_s(t))^2

  noise_s the log's own high-frequency noise of the signal, range_s its 1-99 % span and level_s its RMS
  (low-passed), d_s(t) the model's own discretisation error on this log: |LP(model at steps / 4) - LP(model)|,
  moving maximum over +- 0.15 s. The first term is the noise left after the low-pass, the others the
  **model-form floor** -- how closely the model can follow a real vehicle at all (its discretisation, and
  tyre/body details no hypothesis has). A residual of 1 is "at the floor". The fractions were set so that the
  test set's controls (awd_sim.workbench.testset) sit well inside it; ``noise_only`` keeps only the noise, level
  and absolute terms (self-consistency checks);
* nuisance terms, estimated with every hypothesis by linear least squares with a Gaussian prior (ridge), then
  profiled out: per signal a sensor bias b_s (prior sd :data:`BIAS_PRIOR` by unit) and a scale error k_s (prior
  sd :data:`SCALE_PRIOR`), meas_s = (1 + k_s) truth_s + b_s, and one small mass change dm/m (prior sd
  :data:`MASS_PRIOR`, its effect linearised once on the starting vehicle). The prior terms beta_j / sd_j are
  appended to the residual, so a nuisance only absorbs what it plausibly can: a constant ax offset may be an
  accelerometer bias, but the vx drift that a grade also causes is not a bias of the vx sensor.
  The log's time offset is a nuisance too, estimated by cross-correlation (fit.Objective) and reported.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import pickle
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from awd_sim.conventions import OUTPUT_SIGNALS, conventions
from awd_sim.executor import Executor
from awd_sim.params import Vehicle
from awd_sim.workbench.estimators.fit import (
    EXCLUDED_SIGNALS,
    FAILED_RESIDUAL,
    Objective,
    effective_samples,
)
from awd_sim.workbench.replay.openloop import open_loop_batch
from awd_sim.workbench.residual.dsp import moving_max
from awd_sim.workbench.residual.lowpass import _fill, _lowpass
from awd_sim.workbench.residual.measurement import Measurement

__all__ = ["FLOOR_FRACTION", "BIAS_PRIOR", "SCALE_PRIOR", "MASS_PRIOR", "Evaluator", "Evaluation", "n_effective"]

#: model-form floor as a share of each signal's 1-99 % range (module doc)
FLOOR_FRACTION = 0.003
#: absolute model-form floor per unit (a signal that hardly moves still has this much model error)
FLOOR_ABS: dict[str, float] = {
    "m/s": 0.01, "m/s^2": 0.03, "rad/s": 0.003, "m": 0.05, "rad": 0.001, "1": 0.003, "Pa": 2.0e4,
}  # fmt: skip
#: prior sd of a sensor bias per unit (typical automotive sensor specs, not the test set's values)
BIAS_PRIOR: dict[str, float] = {
    "m/s": 0.05, "m/s^2": 0.1, "rad/s": 0.005, "m": 0.3, "rad": 0.005, "1": 0.005, "Pa": 5.0e4,
}  # fmt: skip
#: model-form floor as a share of each signal's RMS level (a wheel speed of 55 rad/s is not known to 0.003 rad/s)
LEVEL_FRACTION = 0.001
SCALE_PRIOR = 0.02
MASS_PRIOR = 0.03
MASS_STEP = 0.02
EDGE_S = (0.25, 0.1)  # [s] not used at the start and the end of the log (low-pass transients, unknown prior state)
MASS_CLIP = 2.0  # the mass nuisance is held within +- MASS_CLIP prior sd (its effect is linearised)
#: discretisation floor: |LP(model at steps / R) - LP(model)| (moving max over +- WINDOW), times K, added to sigma
DISCRETISATION_REFINE, DISCRETISATION_WINDOW_S, DISCRETISATION_K = 4, 0.15, 1.5
#: offset nuisance: profiled SSR (all signals but awd_pressure, which a hydraulic lag would move) minimised over
#: offsets within +- OFFSET_SPAN_S of the cross-correlation estimate, in steps of OFFSET_GRID_S
OFFSET_SPAN_S, OFFSET_GRID_S = 0.03, 0.0025
OFFSET_COARSE_S = 0.01  # [s] the grid of Evaluator.global_offset over the whole search range
#: samples count where the low-passed measured vx >= MOTION_MIN_SPEED (slips: >= SLIP_MIN_SPEED) [m/s]; a
#: roll-away's first metres are what tells a grade from a mass error
MOTION_MIN_SPEED, SLIP_MIN_SPEED = 0.3, 1.0  # relative mass step of the linearised mass column
SIGNALS: tuple[str, ...] = tuple(s for s in OUTPUT_SIGNALS if s not in EXCLUDED_SIGNALS or s in ("x", "y", "yaw"))


def n_effective(r: np.ndarray, n_signals: int, valid: np.ndarray | None = None) -> float:
    """Effective number of independent observations in a residual over ``n_signals`` signals on one time grid:

    N_eff = median_s N_t,s * S_eff,   N_t,s = N_s / (1 + 2 sum_k rho_k)  (fit.effective_samples, valid samples),
    S_eff = (sum lambda)^2 / sum lambda^2  (participation ratio of the eigenvalues of the signals' residual
    correlation matrix: vx, x, the four wheel speeds and engine speed carry one error, not seven).
    """
    n = r.size // max(n_signals, 1)
    per, cols = [], []
    for i in range(n_signals):
        e = r[i * n : (i + 1) * n]
        ok = valid[i * n : (i + 1) * n] if valid is not None else np.ones(n, dtype=bool)
        if ok.sum() < 4 or not np.any(e[ok]):
            continue
        per.append(effective_samples(e[ok]))
        cols.append(np.where(ok, e, 0.0))
    if not per:
        return 1.0
    s_eff = 1.0
    if len(cols) > 1:
        c = np.corrcoef(np.vstack(cols))
        lam = np.clip(np.linalg.eigvalsh(np.nan_to_num(c)), 0.0, None)
        s_eff = float(lam.sum() ** 2 / max(float((lam * lam).sum()), 1e-300))
    return max(float(np.median(per)) * s_eff, 1.0)


@dataclass
class Evaluation:
    """Profiled residual ``r`` (data part then prior part), raw residual, nuisance estimates, SSR."""

    r: np.ndarray
    raw: np.ndarray
    bias: dict[str, float]
    scale: dict[str, float]
    mass: float
    ssr: float
    failed: bool = False


class Evaluator:
    """Simulate variants, align them with the log, and profile out the nuisance terms (module doc)."""

    def __init__(
        self,
        measured: Measurement,
        vehicle: Vehicle,
        *,
        lowpass_hz: float = 5.0,
        time_offset: float | str | None = "auto",
        processes: int | Executor | None = 2,
        floor_fraction: float = FLOOR_FRACTION,
        mass_nuisance: bool = True,
        discretisation_floor: bool = True,
        noise_only: bool = False,
    ):
        """``noise_only``: no range-proportional and no discretisation floor (sigma = the noise after the low-pass,
        the replay's own level and absolute terms): for a self-consistency check, where the truth is the model
        itself at the same steps."""
        sig = [c for c in SIGNALS if c in measured.table.columns]
        self.obj = Objective(
            measured, vehicle, signals=sig, lowpass_hz=lowpass_hz, time_offset=time_offset, processes=processes,
            profile_offset=False, min_speed=MOTION_MIN_SPEED,
        )  # fmt: skip
        obj = self.obj
        # the log's edges: the zero-phase low-pass has start/end transients, and the state before the log began
        # (a pressure command already rising, a clutch already closing) is not in the replay
        edge = (obj.t >= obj.t[0] + EDGE_S[0]) & (obj.t <= obj.t[-1] - EDGE_S[1])
        for c in obj.signals:
            obj.valid[c] = obj.valid[c] & edge
        if "vx" in obj.table.columns:  # slip ratios are ill-conditioned at low speed: only above SLIP_MIN_SPEED
            vlp = _lowpass(_fill(obj.table["vx"].to_numpy(dtype=float)), obj.fs, lowpass_hz)
            for c in obj.signals:
                if c.startswith("wheel_slip"):
                    obj.valid[c] = obj.valid[c] & (vlp >= SLIP_MIN_SPEED)
        # drop signals that are NaN-only in the simulation (e.g. EV motor speeds on an ICE) or never valid
        self.signals = [c for c in obj.signals if obj.valid[c].sum() >= 20 and np.isfinite(obj.base_table[c]).any()]
        units = conventions().signals
        band = math.sqrt(min(1.0, 2.0 * lowpass_hz / obj.fs))
        self.sigma: dict[str, float] = {}
        self.range: dict[str, float] = {}
        for c in self.signals:
            lp = obj.meas_lp[c][obj.valid[c]]
            lo, hi = np.percentile(lp, [1.0, 99.0])
            self.range[c] = float(hi - lo)
            u = units[c].unit
            level = float(np.sqrt(np.mean(lp * lp))) if lp.size else 0.0
            s2 = (obj.noise[c] * band) ** 2 + (LEVEL_FRACTION * level) ** 2 + FLOOR_ABS.get(u, 0.0) ** 2
            if not noise_only:
                s2 += (floor_fraction * self.range[c]) ** 2
            self.sigma[c] = max(math.sqrt(s2), 1e-12)
        self.units = {c: units[c].unit for c in self.signals}
        self.n = obj.t.size
        # discretisation part of the floor, time-local: the starting model at DISCRETISATION_REFINE x finer steps
        self.sig_t = {c: np.full(self.n, self.sigma[c]) for c in self.signals}
        self.discretisation: dict[str, float] = {}
        self._disc = {c: np.zeros(self.n) for c in self.signals}  # d_s(t), the moving maximum
        self._discretisation_floor = discretisation_floor and not noise_only
        if self._discretisation_floor:
            self._widen_by_discretisation(vehicle, obj.base_table)
        self.valid = np.concatenate([obj.valid[c] for c in self.signals])
        self.n_valid = int(self.valid.sum())
        # the same per-signal arrays as signals x samples matrices, for the algebra on all signals at once
        k = len(self.signals)
        self._valid_m = self.valid.reshape(k, self.n)
        self._meas_m = np.vstack([obj.meas_lp[c] for c in self.signals]) if k else np.zeros((0, self.n))
        self._floor_matrices()
        self.mass_column: np.ndarray | None = None
        self._mass_cache: dict[bool, tuple[np.ndarray, np.ndarray, float]] = {}  # mass -> (column, cm, |cm|^2)
        self._heavier: pd.DataFrame | None = None
        self._runs: dict[bytes, pd.DataFrame | None] = {}  # every run so far, by _run_key (simulate)
        self.vehicle = vehicle
        self.n_sims = obj.n_sims
        base_raw = self.raw(obj.base_table)
        # the data term over-counts correlated samples by N / N_eff; the priors are weighed up by the same factor
        self.prior_weight = float(
            np.clip(math.sqrt(self.n_valid / n_effective(base_raw, len(self.signals), self.valid)), 1.0, 30.0)
        )
        if mass_nuisance:
            heavier = _with_mass(vehicle, vehicle.body.mass * (1.0 + MASS_STEP))
            self._heavier = self.simulate([heavier])[0]
            if self._heavier is not None:
                self.mass_column = (self.raw(self._heavier) - base_raw) / MASS_STEP
        self.base = self.evaluate(obj.base_table)

    def _widen_by_discretisation(self, vehicle: Vehicle, coarse: pd.DataFrame) -> bool:
        """d_s(t) = max(d_s(t), the moving maximum of |LP(``vehicle`` at steps / DISCRETISATION_REFINE) -
        LP(``coarse``)|), its run at the default steps; sig_t widened by it. Whether the fine run succeeded."""
        obj = self.obj
        sc = obj.scenario
        fine_sc = dataclasses.replace(
            sc, cosim_step=sc.cosim_step / DISCRETISATION_REFINE, internal_step=sc.internal_step / DISCRETISATION_REFINE
        )
        fine = open_loop_batch(obj.table, [vehicle], processes=1, scenario=fine_sc)[0]
        if fine is None:
            return False
        lf, lb = self.lowpassed(fine), self.lowpassed(coarse)
        win = max(1, int(round(DISCRETISATION_WINDOW_S / obj.dt)))
        for c in self.signals:
            d = moving_max(np.nan_to_num(np.abs(lf[c] - lb[c])), 2 * win + 1)
            self._disc[c] = np.maximum(self._disc[c], d)
            self.discretisation[c] = float(np.sqrt(np.mean(self._disc[c][obj.valid[c]] ** 2)))
            self.sig_t[c] = np.sqrt(self.sigma[c] ** 2 + (DISCRETISATION_K * self._disc[c]) ** 2)
        return True

    def _floor_matrices(self) -> None:
        """sig_t as a signals x samples matrix and each signal's bias column (before the mask) on it."""
        k = len(self.signals)
        self._sig_m = np.vstack([self.sig_t[c] for c in self.signals]) if k else np.zeros((0, self.n))
        prior = np.array([BIAS_PRIOR.get(self.units[c], 0.0) for c in self.signals])
        self._bias_m = prior[:, None] / self._sig_m

    def widen_floor(self, vehicle: Vehicle, coarse: pd.DataFrame) -> bool:
        """The discretisation part of the floor also covers ``vehicle`` (a fitted hypothesis, whose shifts or
        clutch events may fall elsewhere than the starting model's), ``coarse`` its run at the default steps;
        the mass column and the starting model's evaluation are recomputed. Whether the floor changed."""
        if not self._discretisation_floor or not self._widen_by_discretisation(vehicle, coarse):
            return False
        self._floor_matrices()
        self.set_time_offset(self.time_offset)
        return True

    # -- simulation and residual ------------------------------------------------------------------------------
    @property
    def time_offset(self) -> float:
        return self.obj.time_offset

    @property
    def dt(self) -> float:
        return self.obj.dt

    def simulate(self, vehicles: Sequence[Vehicle]) -> list[pd.DataFrame | None]:
        """The open-loop tables of ``vehicles`` on this log (None where a run failed). A vehicle already run on
        the same scenario is not run again (the replay is deterministic and its tables are never modified): its
        table is reused and counts no simulation (a pair started from a fit re-ran that fit's run)."""
        keys = [_run_key(self.obj.scenario, v) for v in vehicles]
        new = {k: v for k, v in zip(keys, vehicles, strict=True) if k not in self._runs}
        if new:
            self._runs.update(zip(new, self.obj.simulate(list(new.values())), strict=True))
        self.n_sims = self.obj.n_sims
        return [self._runs[k] for k in keys]

    def set_initial_speed(self, v0: float, base: pd.DataFrame) -> None:
        """Replay from the initial speed ``v0`` [m/s] from now on; ``base`` is the starting model's run from it. The
        mass column is re-simulated there, the discretisation floor widened by the starting model's finer run
        from ``v0``, and the starting model re-evaluated."""
        obj = self.obj
        obj.scenario = dataclasses.replace(obj.scenario, initial_speed=float(v0))
        obj.base_table = base
        if self._discretisation_floor and self._widen_by_discretisation(self.vehicle, base):
            self._floor_matrices()
        if self._heavier is not None:
            self._heavier = self.simulate([_with_mass(self.vehicle, self.vehicle.body.mass * (1.0 + MASS_STEP))])[0]
        self.set_time_offset(self.time_offset)

    def set_time_offset(self, offset: float) -> None:
        """Fix the time offset [s]; the mass column and the starting model's evaluation are recomputed."""
        self.obj.set_time_offset(offset)
        if self.mass_column is not None:
            self.mass_column = (self.raw(self._heavier) - self.raw(self.obj.base_table)) / MASS_STEP
        self.base = self.evaluate(self.obj.base_table)

    def lowpassed(self, sim: pd.DataFrame, offset: float | None = None) -> dict[str, np.ndarray]:
        """Simulated signals aligned with the log and low-passed (NaN where the simulation has no sample)."""
        return dict(zip(self.signals, self._lowpassed(sim, offset), strict=True))

    def _lowpassed(self, sim: pd.DataFrame, offset: float | None = None) -> np.ndarray:
        """:meth:`lowpassed` as a signals x samples matrix (all signals aligned and filtered in one kernel call)."""
        if not self.signals:
            return np.zeros((0, self.n))
        return self.obj.lowpassed_rows(sim, offset, self.signals)

    def raw(self, sim: pd.DataFrame | None, offset: float | None = None) -> np.ndarray:
        """Normalised residual without nuisance terms, concatenated over :attr:`signals`."""
        if sim is None:
            return np.full(self.n * len(self.signals), FAILED_RESIDUAL)
        return self._raw(self._lowpassed(sim, offset))

    def _raw(self, lp: np.ndarray) -> np.ndarray:
        """Normalised residual of low-passed signals (matrix of :meth:`_lowpassed`), concatenated."""
        e = (lp - self._meas_m) / self._sig_m
        return np.where(self._valid_m & np.isfinite(e), e, 0.0).ravel()

    def evaluate(
        self,
        sim: pd.DataFrame | None,
        nuisance: bool = True,
        offset: float | None = None,
        mass: bool = True,
        mass_offset: float = 0.0,
    ) -> Evaluation:
        """Profiled residual of ``sim`` (module doc); ``offset`` [s] instead of the current time offset.

        ``mass`` False: no mass nuisance (its column and prior row are zero; same length of ``r``) -- for a
        hypothesis that fits the mass itself, where the nuisance would split the same mass change with it.
        ``mass_offset`` dm0/m [-]: the mass change already simulated in ``sim`` (the non-linear part of the mass
        nuisance, awd_sim.workbench.diagnosis's mass search); the prior then weighs the total dm0/m + beta_m."""
        nsig = len(self.signals)
        p = 2 * nsig + (1 if self.mass_column is not None else 0)
        lp = self._lowpassed(sim, offset) if sim is not None else None
        raw = self._raw(lp) if lp is not None else self.raw(None)
        if lp is None or not nuisance:
            r = np.concatenate([raw, np.zeros(p)])
            return Evaluation(r, raw, {}, {}, 0.0, float(r @ r), failed=sim is None)
        n = self.n
        # design: columns of d(raw)/d(beta) in normalised units, beta = (bias_s / prior, k_s / prior, dm / prior)
        # measured = (1 + k) truth + b  ->  the model predicts meas as (1 + k) sim + b: raw + (k sim + b) / sigma
        # A bias or scale column is nonzero only on its own signal's rows: the normal equations are assembled
        # block by block (a dense A^T A of N rows x 2 S + 1 columns cost more than the simulation itself)
        ok = self._valid_m & np.isfinite(lp)
        cb = np.where(ok, self._bias_m, 0.0)  # row i: the bias column of signal i, on its rows
        cs = np.where(ok, SCALE_PRIOR * np.nan_to_num(lp) / self._sig_m, 0.0)  # the scale column
        has_mass = self.mass_column is not None
        cm, cmcm = self._mass_design(mass) if has_mass else (None, 0.0)
        rr = raw.reshape(nsig, n)
        ata = np.zeros((p, p))
        atr = np.zeros(p)
        ib, isc = 2 * np.arange(nsig), 2 * np.arange(nsig) + 1
        ata[ib, ib] = np.einsum("ij,ij->i", cb, cb)
        ata[isc, isc] = np.einsum("ij,ij->i", cs, cs)
        ata[ib, isc] = ata[isc, ib] = np.einsum("ij,ij->i", cb, cs)
        atr[ib] = np.einsum("ij,ij->i", cb, rr)
        atr[isc] = np.einsum("ij,ij->i", cs, rr)
        if cm is not None:
            mm = cm.reshape(nsig, n)
            ata[ib, -1] = ata[-1, ib] = np.einsum("ij,ij->i", cb, mm)
            ata[isc, -1] = ata[-1, isc] = np.einsum("ij,ij->i", cs, mm)
            ata[-1, -1] = cmcm
            atr[-1] = float(cm @ raw)

        def fitted(beta: np.ndarray) -> np.ndarray:
            """A beta (the design times beta), on the data rows."""
            out = beta[ib, None] * cb + beta[isc, None] * cs
            if cm is not None:
                out = out + beta[-1] * cm.reshape(nsig, n)
            return out.ravel()

        # ridge: min |raw + A beta|^2 + w^2 |beta|^2  (beta in prior-sd units, w = prior_weight)
        w = self.prior_weight
        ata += w * w * np.eye(p)
        b0 = mass_offset / MASS_PRIOR if has_mass and mass else 0.0  # prior centred on -b0: |beta_m + b0| penalised
        if b0:
            atr[-1] += w * w * b0
        beta = -np.linalg.solve(ata, atr)
        if has_mass and abs(beta[-1]) > MASS_CLIP:
            beta[-1] = math.copysign(MASS_CLIP, beta[-1])
            # rest = raw + cm beta_m; A_{:-1}^T rest = atr[:-1] + ata[:-1, -1] beta_m (ata's off-diagonal is A^T cm)
            beta[:-1] = -np.linalg.solve(ata[:-1, :-1], atr[:-1] + ata[:-1, -1] * beta[-1])
        prior = w * beta
        if b0:
            prior[-1] += w * b0
        r = np.concatenate([raw + fitted(beta), prior])
        bias = {c: float(beta[2 * i] * BIAS_PRIOR.get(self.units[c], 0.0)) for i, c in enumerate(self.signals)}
        scale = {c: float(beta[2 * i + 1] * SCALE_PRIOR) for i, c in enumerate(self.signals)}
        mass = float((beta[-1] + b0) * MASS_PRIOR) if self.mass_column is not None else 0.0
        # the model predicts meas = (1 + k) sim + b; report the sensor's errors in that sense
        return Evaluation(r, raw, bias, scale, mass, float(r @ r))

    def _mass_design(self, mass: bool) -> tuple[np.ndarray, float]:
        """The mass column of the design (zero with ``mass`` False) and its square norm, kept while
        :attr:`mass_column` is the same array (it is replaced, never changed in place)."""
        hit = self._mass_cache.get(mass)
        if hit is None or hit[0] is not self.mass_column:
            cm = MASS_PRIOR * self.mass_column if mass else np.zeros(self.mass_column.size)
            hit = self._mass_cache[mass] = (self.mass_column, cm, float(cm @ cm))
        return hit[1], hit[2]

    def best_offset(self, sim: pd.DataFrame, center: float | None = None) -> float:
        """Time offset [s] minimising the profiled SSR of ``sim`` (all signals but awd_pressure) on a grid of
        OFFSET_GRID_S within +- OFFSET_SPAN_S of ``center`` (default: the current offset), refined by a parabola
        through the minimum."""
        return self.profile_offset(sim, center)[0]

    def _offset_ssr(self, sim: pd.DataFrame, offsets: np.ndarray, pressure: bool = False) -> list[float]:
        """Profiled SSR of ``sim`` at each time offset [s] (all signals but awd_pressure unless ``pressure``)."""
        keep = np.concatenate([np.full(self.n, pressure or c != "awd_pressure") for c in self.signals])
        return [float(np.sum(self.data_part(self.evaluate(sim, offset=float(o)).r)[keep] ** 2)) for o in offsets]

    def global_offset(self, sim: pd.DataFrame) -> float:
        """Time offset [s] minimising the profiled SSR of ``sim`` over the whole search range (+- the objective's
        max_offset_s in steps of OFFSET_COARSE_S), then refined by :meth:`best_offset` there. The cross-correlation
        estimate can be far off when what the model lacks shapes its transients: a tip-in without the shift's
        torque phase correlates best 0.33 s late, while the profiled SSR is 12 times lower at 0.05 s."""
        span = self.obj.max_offset_s
        grid = np.arange(-span, span + 1e-12, OFFSET_COARSE_S)
        ssr = self._offset_ssr(sim, grid)
        return self.best_offset(sim, center=float(grid[int(np.argmin(ssr))]))

    def profile_offset(
        self, sim: pd.DataFrame, center: float | None = None, pressure: bool = False
    ) -> tuple[float, float]:
        """(:meth:`best_offset`, the smallest profiled SSR on its grid); ``pressure``: awd_pressure counts too."""
        o0 = self.time_offset if center is None else float(center)
        grid = o0 + np.arange(-OFFSET_SPAN_S, OFFSET_SPAN_S + 1e-12, OFFSET_GRID_S)
        ssr = self._offset_ssr(sim, grid, pressure)
        k = int(np.argmin(ssr))
        if 0 < k < len(grid) - 1:
            a, b, c = ssr[k - 1], ssr[k], ssr[k + 1]
            den = a - 2 * b + c
            if den > 0:
                return float(grid[k] + 0.5 * (a - c) / den * OFFSET_GRID_S), float(ssr[k])
        return float(grid[k]), float(ssr[k])

    def evaluate_vehicles(self, vehicles: Sequence[Vehicle]) -> list[Evaluation]:
        return [self.evaluate(s) for s in self.simulate(vehicles)]

    # -- statistics --------------------------------------------------------------------------------------------
    def data_part(self, r: np.ndarray) -> np.ndarray:
        return r[: self.n * len(self.signals)]

    def n_eff(self, r: np.ndarray) -> float:
        """Effective number of independent samples of the data part of ``r`` (:func:`n_effective`)."""
        return n_effective(self.data_part(r), len(self.signals), self.valid)

    def per_signal_floor(self, r: np.ndarray) -> dict[str, tuple[float, float]]:
        """Per signal: (mean e^2 over its valid samples, its N_eff in time) -- 1 = at the floor."""
        d = self.data_part(r)
        out = {}
        for i, c in enumerate(self.signals):
            e = d[i * self.n : (i + 1) * self.n][self.obj.valid[c]]
            if e.size:
                out[c] = (float(np.mean(e * e)), effective_samples(e) if np.any(e) else float(e.size))
        return out

    def per_signal_rms(self, r: np.ndarray) -> dict[str, float]:
        """RMS of each signal's normalised residual over its valid samples (1 = at the floor)."""
        d = self.data_part(r)
        out = {}
        for i, c in enumerate(self.signals):
            ok = self.obj.valid[c]
            e = d[i * self.n : (i + 1) * self.n][ok]
            out[c] = float(np.sqrt(np.mean(e * e))) if e.size else 0.0
        return out


def _run_key(scenario: object, veh: Vehicle) -> bytes:
    """The identity of a run: the digest of the pickled scenario and vehicle (equal values, equal bytes; a vehicle
    built otherwise, its effects in another order, only misses the reuse)."""
    return hashlib.sha256(pickle.dumps((scenario, veh), protocol=pickle.HIGHEST_PROTOCOL)).digest()


def _with_mass(veh: Vehicle, mass: float) -> Vehicle:
    from dataclasses import replace

    return replace(veh, body=replace(veh.body, mass=float(mass)))
