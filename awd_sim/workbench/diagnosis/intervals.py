"""95 % intervals of the fitted parameters (statistical part and model-form bound) and the search's
results per hypothesis."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from awd_sim.workbench import verdict as V
from awd_sim.workbench.diagnosis.constants import (
    MODEL_FORM_WINDOW_S,
)
from awd_sim.workbench.diagnosis.fits import _Fit
from awd_sim.workbench.diagnosis.results import HypothesisResult
from awd_sim.workbench.diagnosis.signature import _windows
from awd_sim.workbench.diagnosis.steps import (
    _fd,
    _key,
    _mass_factor,
    _mass_scaled,
    _offset_column,
)
from awd_sim.workbench.nuisance import MASS_STEP, Evaluator
from awd_sim.workbench.residual.dsp import moving_max


def _intervals(
    ev: Evaluator, r0: np.ndarray, jac: np.ndarray, jo: np.ndarray, n_eff: float, pars: Sequence, xs: Sequence[float]
) -> list[tuple[float, float, float, dict[str, float]]]:
    """Per parameter ``pars`` (Jacobian columns in normalised units, fitted values ``xs`` in SI): the
    95 % half-width, the interval clipped to the bounds and its parts. Statistical part from the residual ``r0``
    inflated by N / N_eff (never narrower than the block jackknife), with the time offset's column ``jo`` profiled
    out; plus the model-form bound: the largest shift an error at the floor (or at what this fit leaves, if more,
    within MODEL_FORM_WINDOW_S) can cause."""
    nv, nd = ev.n_valid, ev.n * len(ev.signals)
    jp = V.project_out(jac, jo)
    cov_fixed = V.interval_covariance(r0, jac, nv, n_eff)  # the offset held fixed (before 2026-12)
    cov = V.interval_covariance(r0, jp, nv, n_eff)
    jk = V.block_jackknife_sd(r0, jp, ev.n, nd)
    jk_fixed = V.block_jackknife_sd(r0, jac, ev.n, nd)
    win = max(1, int(round(MODEL_FORM_WINDOW_S / ev.dt)))
    left = np.abs(ev.data_part(r0)).reshape(len(ev.signals), ev.n)
    level = np.maximum(1.0, moving_max(left, 2 * win + 1, axis=1)).ravel()
    mf = V.model_form_bound(jp, level, nd)
    out = []
    for a, (par, x) in enumerate(zip(pars, xs, strict=True)):
        span = par.high - par.low
        sd = (max(float(math.sqrt(cov[a, a])), float(jk[a])) if np.isfinite(cov[a, a]) else math.inf) * span
        half = 1.96 * sd + float(mf[a]) * span
        fixed = max(math.sqrt(cov_fixed[a, a]), float(jk_fixed[a])) if np.isfinite(cov_fixed[a, a]) else math.inf
        parts = {
            "statistical_sd": sd,
            "model_form_bound": float(mf[a]) * span,
            "statistical_sd_offset_fixed": fixed * span,
        }
        out.append((half, max(par.low, x - half), min(par.high, x + half), parts))
    return out


class _IntervalStages:
    """The results of :class:`_HypothesisSearch`: every hypothesis at its fit, the leaders' intervals."""

    # -- results --------------------------------------------------------------------------------------------------
    def results(self, q0: float, n_eff: float) -> list[HypothesisResult]:
        """Every hypothesis at its fit: values, SSR, criterion (with ``n_eff``), the share of the starting model's
        SSR ``q0`` it explains and its nuisance terms."""
        nv, out = self.nv, []
        for i, f in enumerate(self.fits):
            h = f.h
            e = self.final(i)
            res = HypothesisResult(h, n_params=len(h.params))
            res.values = {p.short: p.to_x(x) for p, x in zip(h.params, f.u[:-1], strict=True)}
            res.fitted = tuple(h.params[j].short for j in f.live)
            res.ssr = e.ssr
            res.bic = V.information_criterion(e.ssr, nv, n_eff, len(f.live) + h.k_structure)
            res.explained_fraction = 1.0 - e.ssr / q0 if q0 > 0 else 0.0
            res.excess_removed = (q0 - e.ssr) / (q0 - nv) if q0 > nv else 0.0
            o = self.ev.time_offset if f.offset is None else f.offset
            res.nuisance = {"time_offset": o, "mass_change": e.mass, "bias": e.bias, "scale": e.scale}
            res.mass_factor = _mass_factor(f.u)
            res.refined = i in self.refined
            out.append(res)
        return out

    def intervals(self, results: list[HypothesisResult], lead: list[int]) -> None:
        """95 % intervals of the ``lead`` hypotheses: Jacobian of the profiled residual at the fit."""
        self.stage = "intervals"
        pts = {i: _fd(self.fits[i].u, self.fits[i].live, self.fits[i].fdh) for i in lead if self.fits[i].live}
        self.run([(i, v) for i, p in pts.items() for _, _, v in p])
        heavy = self._mass_columns(list(pts))
        for i, p in pts.items():
            r0, jac, jo, n_eff_i = self._interval_jacobians(i, p, heavy.get(i))
            self._set_interval(results[i], self.fits[i], r0, jac, jo, n_eff_i)

    def _mass_columns(self, idx: list[int]) -> dict[int, np.ndarray]:
        """The mass nuisance is linearised at the fitted hypothesis, not at the starting model (a coast-down's mass
        sensitivity depends on the drag that is being fitted): one heavier run per leading hypothesis."""
        heavy = {}
        if self.ev.mass_column is not None and idx:
            vehs = [_mass_scaled(self.build(i, self.fits[i].u), 1.0 + MASS_STEP) for i in idx]
            for i, sim in zip(idx, self.ev.simulate(vehs), strict=True):
                sims = self.fits[i].sims
                if sim is not None and sims.get(_key(self.fits[i].u)) is not None:
                    heavy[i] = (self.ev.raw(sim) - self.ev.raw(sims[_key(self.fits[i].u)])) / MASS_STEP
            self.tick()
        return heavy

    def _interval_jacobians(self, i: int, p: list, mass_column: np.ndarray | None) -> tuple:
        """(r0, Jacobian, the time offset's column, N_eff) of hypothesis i at its fit, from its difference points
        ``p``, with its own mass column and the priors weighed as the interval counts the data."""
        ev, f = self.ev, self.fits[i]
        # priors weighed against the data as the interval counts the data: by N / N_eff of this fit's residual
        saved = (ev.mass_column, ev.prior_weight)
        n_eff_i = ev.n_eff(self.final(i).r)
        ev.prior_weight = float(np.clip(math.sqrt(self.nv / n_eff_i), 1.0, 30.0))
        if mass_column is not None:
            ev.mass_column = mass_column
        sim0 = f.sims.get(_key(f.u))
        o = ev.time_offset if f.offset is None else f.offset  # its own (joint_offsets)
        if sim0 is not None and all(f.sims.get(_key(v)) is not None for _, _, v in p):
            r0 = self.evl(i, sim0, f.u, offset=o).r
            jac = np.column_stack([(self.evl(i, f.sims[_key(v)], v, offset=o).r - r0) / h for _, h, v in p])
        else:
            r0 = self.ev_of(i, f.u).r
            jac = np.column_stack([(self.ev_of(i, v).r - r0) / h for _, h, v in p])
        # the log's time offset was estimated from this log: its direction is profiled out of the Jacobian
        jo = np.zeros((r0.size, 0))
        if self.auto_offset and sim0 is not None:
            jo = _offset_column(lambda x: self.evl(i, sim0, f.u, offset=x).r, o)[:, None]
        ev.mass_column, ev.prior_weight = saved
        return r0, jac, jo, n_eff_i

    def _set_interval(
        self, res: HypothesisResult, f: _Fit, r0: np.ndarray, jac: np.ndarray, jo: np.ndarray, n_eff_i: float
    ) -> None:
        """``res``' uncertainty, interval and its parts, per-signal RMS and windows from the Jacobians at its fit."""
        ev = self.ev
        pars = [f.h.params[j] for j in f.live]
        for par, (half, lo, hi, parts) in zip(
            pars, _intervals(ev, r0, jac, jo, n_eff_i, pars, [res.values[p.short] for p in pars]), strict=True
        ):
            res.uncertainty[par.short] = half / 1.96
            res.interval[par.short] = (lo, hi)
            res.interval_parts[par.short] = parts
        res.rms = ev.per_signal_rms(r0)
        res.windows = _windows(ev.obj, ev.data_part(ev.base.r), ev.data_part(r0))
