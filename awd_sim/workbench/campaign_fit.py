"""The joint fit and the verdict of a campaign (:mod:`awd_sim.workbench.campaign`, steps 3-4).

Every hypothesis h has normalised coordinates z (u = (x - low) / (high - low)): its primary parameter (one shared
value, or one per free log for a test condition) and in the mass stage the mass factor m (the mass nuisance's
searched part as in the single-log diagnosis; one for every log: the mass is the car's). Log l's run is
V_l(z) = m(apply_conditions(h(V, x), C_l)), evaluated by the log's own
:class:`~awd_sim.workbench.nuisance.Evaluator` (its bias, scale and linear mass nuisance profiled out, its time
offset and initial speed held, re-estimated on the best fit). The stacked residual R(z) = [r_1(z); ...; r_L(z)] is
minimised by bounded Gauss-Newton steps (:func:`~awd_sim.workbench.diagnosis.bounded_step`; central differences,
a shared column moves every log, a per-log column only its own, so a log's cached run is reused). Each log's
evaluator, runs and residuals stay in its :class:`~awd_sim.workbench.campaign_host.LogHost`, resident on a worker
of the campaign's back end (awd_sim.resident): a step asks every log for its runs in one call of the hosts, the
logs' workers simulate and evaluate in parallel, and what comes back is each run's SSR and each log's block of the
step's Jacobian reduced to a triangle (LogHost.reduce: J_l = Q_l R_l, so |R + J s|^2 = sum_l |Q_l^T r_l + R_l s|^2
+ const): the 10^5-row stacked residual and its Jacobian are formed here only for the intervals.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from awd_sim.resident import Hosted
from awd_sim.workbench import verdict as V
from awd_sim.workbench.campaign_host import Column, Reduction, Run
from awd_sim.workbench.campaign_log import CampaignLog, CampaignResult, condition_of
from awd_sim.workbench.diagnosis.constants import (
    BOUND_MARGIN,
    FD_MIN,
    MASS_TOP_NEAR,
    MODEL_FORM_WINDOW_S,
    OFFSET_ROUNDS,
)
from awd_sim.workbench.diagnosis.rules import tolerated
from awd_sim.workbench.diagnosis.steps import (
    _mass_factor,
    _mass_u,
    _owns_mass,
    bounded_step,
    trust_update,
)
from awd_sim.workbench.estimators.hypotheses import Hypothesis
from awd_sim.workbench.residual.dsp import moving_max

__all__ = ["JointSearch", "judge"]

FD_STEP = 0.04  # [u] finite-difference step (normalised), as diagnose's default
SCREEN_ITERS, KEEP_TOP, TOP_ITERS, MASS_ITERS = 2, 8, 3, 3


@dataclass(eq=False)
class _JFit:
    """One hypothesis' joint search state: coords ("p", None) shared, ("p", l) per log, ("m", None) the mass
    factor of every log."""

    h: Hypothesis
    coords: list[tuple[str, int | None]]
    z: np.ndarray
    live: list[int]
    own_mass: bool
    radius: float = 0.5
    fdh: float = FD_STEP

    @property
    def scope(self) -> str:
        """``shared`` (one value for every log) or "per log" (a test condition)."""
        return "shared" if self.coords[0][1] is None else "per log"

    def n_params(self) -> int:
        """The number of fitted parameters (the mass factor is a nuisance, not counted)."""
        return sum(1 for c in self.coords if c[0] == "p")


class JointSearch:
    """The joint fits of every hypothesis over the campaign's logs (module doc)."""

    def __init__(
        self, logs: Sequence[CampaignLog], hosts: Hosted, hyps: list[tuple[Hypothesis, list[int]]],
        progress: Callable[[str, int], None] | None = None,
    ) -> None:  # fmt: skip
        """``logs[l]``: log l as the search sees it, its evaluator and runs in ``hosts`` object l (a LogHost, which
        builds each run's vehicle from the fit's hypothesis, LogHost.use_hypotheses)."""
        self.logs, self.hosts, self.progress = list(logs), hosts, progress
        self.fits: list[_JFit] = []
        for h, free in hyps:
            coords: list[tuple[str, int | None]] = (
                [("p", None)] if condition_of(h) is None else [("p", l) for l in free]
            )
            u0 = h.params[0].to_u(h.params[0].nominal)
            self.fits.append(_JFit(h, coords, np.full(len(coords), u0), list(range(len(coords))), _owns_mass(h)))
        #: per log, the SSR of every run by key (its residual kept on the log's host; emptied when the log's time
        #: offset or floor moves: its host re-evaluates its runs, which it keeps)
        self.cache: list[dict[tuple, float]] = [{} for _ in self.logs]
        self.n_eff = [lg.n_eff0 for lg in self.logs]
        self.nv = [lg.n_valid for lg in self.logs]
        self.q0 = [lg.q0 for lg in self.logs]
        self.stage, self.top = "screening", list(range(len(self.fits)))

    # -- runs and evaluations -------------------------------------------------------------------------------------
    def point(self, i: int, l: int, z: np.ndarray) -> tuple[float | None, float]:
        """(log l's primary in u, or None where the hypothesis is held; its mass factor) of fit i at z."""
        f, pu, mf = self.fits[i], None, 1.0
        for (kind, lc), zc in zip(f.coords, z, strict=True):
            if kind == "p" and (lc is None or lc == l):
                pu = float(zc)
            elif kind == "m" and (lc is None or lc == l):
                mf = _mass_factor((zc,))
        return pu, mf

    def key(self, i: int, l: int, z: np.ndarray) -> tuple:
        """Log l's cache key of fit i at z: ("base", m) where it is held, else (i, u, m), rounded."""
        pu, mf = self.point(i, l, z)
        return ("base", round(mf, 10)) if pu is None else (i, round(pu, 10), round(mf, 10))

    def spec(self, i: int, l: int, z: np.ndarray) -> tuple[int, float | None, float]:
        """What log l's host builds for fit i at z (LogHost.build): (i, its primary in u or None, mass factor)."""
        return (i, *self.point(i, l, z))

    def run(
        self, jobs: list[tuple[int, np.ndarray]], reductions: dict[int, list[Reduction]] | None = None
    ) -> dict[int, dict[int, tuple[np.ndarray, list[np.ndarray]]]]:
        """Every (fit, z) not yet evaluated, on every log, and the ``reductions`` asked of each log: one call of
        the hosts, each log's runs in one batch; {log: {tag: LogHost.reduce's answer}}."""
        need: dict[int, dict[tuple, Run]] = {l: {} for l in range(len(self.logs))}
        for i, z in jobs:
            for l in range(len(self.logs)):
                k = self.key(i, l, z)
                if k not in self.cache[l] and k not in need[l]:
                    own = isinstance(k[0], int) and self.fits[k[0]].own_mass
                    need[l][k] = Run(k, self.spec(i, l, z), own, k[-1] - 1.0)
        red = reductions or {}
        asked = {l: (list(need[l].values()), red.get(l, [])) for l in range(len(self.logs)) if need[l] or red.get(l)}
        if not asked:
            return {}
        out = {}
        for l, (ssr, n_sims, reduced) in self.hosts.call("run", asked).items():
            self.cache[l].update(ssr)
            self.logs[l].n_sims, out[l] = n_sims, reduced
        if self.progress is not None and any(need.values()):
            self.progress(self.stage, sum(lg.n_sims for lg in self.logs))
        return out

    def refine_nuisance(self) -> None:
        """Per log, on the best hypothesis' run: the time offset re-estimated (diagnose's _reestimated_offset; the
        top hypotheses stepped again at the new offsets, up to OFFSET_ROUNDS times: on a launch the offset trades
        with a grade), then the discretisation floor widened by its own events (Evaluator.widen_floor), the
        starting model judged before the widening; every run of a log re-evaluated when its offset or floor moved."""
        self.stage = "time offset and floor"
        for _ in range(OFFSET_ROUNDS):
            b = min(self.top, key=self.ic)
            moved = self.hosts.call("new_offset", {l: (self.key(b, l, self.fits[b].z),) for l in range(len(self.logs))})
            if not self._moved({l: m for l, (m, q0) in moved.items()}, {l: q0 for l, (m, q0) in moved.items()}):
                break
            self.run([(i, f.z) for i, f in enumerate(self.fits)])
            self.gn(self.top, 2)
        b = min(self.top, key=self.ic)
        z = self.fits[b].z
        settled = self.hosts.call("settle_floor", {l: (self.key(b, l, z), self.spec(b, l, z))
                                                   for l in range(len(self.logs))})  # fmt: skip
        for l, (within, _, _) in settled.items():
            self.logs[l].base_within = within
        self._moved({l: c for l, (_, c, _) in settled.items()}, {l: q0 for l, (_, _, q0) in settled.items()})
        self.run([(i, f.z) for i, f in enumerate(self.fits)])
        self.gn(self.top, 1)

    def _moved(self, moved: dict[int, bool], q0: dict[int, float]) -> bool:
        """The logs whose offset or floor moved: their starting model's SSR taken, their evaluations dropped (their
        hosts re-evaluate the kept runs when asked again); whether any moved."""
        for l, m in moved.items():
            if m:
                self.q0[l], self.cache[l] = q0[l], {}
        return any(moved.values())

    def ssrs(self, i: int, z: np.ndarray) -> list[float]:
        """Every log's SSR Q_l of fit i at z (after run)."""
        return [self.cache[l][self.key(i, l, z)] for l in range(len(self.logs))]

    def keys(self, i: int, z: np.ndarray) -> dict[int, tuple]:
        """Every log's key of fit i at z: {log: key}."""
        return {l: self.key(i, l, z) for l in range(len(self.logs))}

    def ssr(self, i: int, z: np.ndarray) -> float:
        """The stacked SSR sum_l Q_l of fit i at z."""
        return float(sum(self.ssrs(i, z)))

    def ic(self, i: int, z: np.ndarray | None = None, n_eff: Sequence[float] | None = None) -> float:
        """IC = sum_l N_eff,l ln(Q_l / N_l) + k ln(sum_l N_eff,l) of fit i at z (default: its best point)."""
        f = self.fits[i]
        ne = self.n_eff if n_eff is None else n_eff
        q = self.ssrs(i, f.z if z is None else z)
        k = f.n_params() + f.h.k_structure
        return _criterion(q, self.nv, ne) + k * math.log(max(sum(ne), 2.0))

    @property
    def ic0(self) -> float:
        """The starting model's criterion (no parameter)."""
        return _criterion(self.q0, self.nv, self.n_eff)

    # -- Gauss-Newton ---------------------------------------------------------------------------------------------
    def gn(self, idx: Sequence[int], iters: int) -> None:
        """Bounded Gauss-Newton steps on the live coordinates of the fits ``idx`` (all batched together)."""
        active = [i for i in idx if self.fits[i].live]
        for _ in range(iters):
            if not active:
                return
            pts = {i: _fd(self.fits[i]) for i in active}
            asked: dict[int, list[Reduction]] = {l: [] for l in range(len(self.logs))}
            for i in active:
                for l, d in self._reductions(i, pts[i]).items():
                    asked[l].append(d)
            reduced = self.run([(i, self.fits[i].z) for i in active] + [(i, z) for i in active for _, _, z in pts[i]],
                               asked)  # fmt: skip
            steps = {}
            for i in active:
                z1 = self._step(i, pts[i], [reduced[l][i] for l in range(len(self.logs))])
                if z1 is not None:
                    steps[i] = z1
            self.run(list(steps.items()))
            active = self._accept(steps)

    def _candidates(self, i: int, pts: list[tuple[int, float, np.ndarray]]) -> list[np.ndarray]:
        """The points fit i's step may start from: its point, and for a one-coordinate fit the ends of its
        difference too (it first moves to the better end if that beats its point: :meth:`_step`)."""
        return [self.fits[i].z] + ([z for _, _, z in pts] if len(self.fits[i].live) == 1 else [])

    def _reductions(self, i: int, pts: list[tuple[int, float, np.ndarray]]) -> dict[int, Reduction]:
        """Per log, fit i's step as its host reduces it: one column per live coordinate, the central difference
        where both ends are inside the bounds (a grade's residual is far from linear over a forward step), the
        forward one from the fit's point otherwise; projected at every :meth:`_candidates` point."""
        f = self.fits[i]
        ends = [[(h, z) for jj, h, z in pts if jj == j] for j in f.live]
        at = self._candidates(i, pts)
        out = {}
        for l in range(len(self.logs)):
            cols = []
            for (h1, z1), *rest in ends:
                minus, h2 = (rest[0][1], rest[0][0]) if rest else (f.z, 0.0)
                cols.append(Column(self.key(i, l, z1), self.key(i, l, minus), h1 - h2))
            out[l] = Reduction(i, cols, [self.key(i, l, z) for z in at])
        return out

    def _step(
        self, i: int, pts: list[tuple[int, float, np.ndarray]], reduced: Sequence[tuple[np.ndarray, list[np.ndarray]]]
    ) -> np.ndarray | None:
        """Fit i's Gauss-Newton step from its logs' reduced blocks ``reduced`` (:meth:`_reductions`, log after
        log); a one-coordinate fit first moves to the better end if that beats its point. None when it does not
        move."""
        f = self.fits[i]
        at = self._candidates(i, pts)
        m = 0
        if len(f.live) == 1:
            best = min(range(1, len(at)), key=lambda a: self.ssr(i, at[a]))
            if self.ssr(i, at[best]) < self.ssr(i, f.z):
                m, f.z = best, at[best].copy()
        jac = np.vstack([rr for rr, _ in reduced])
        if not np.any(jac):
            return None
        r0 = np.concatenate([qr[m] for _, qr in reduced])
        step = bounded_step(jac, r0, f.z[f.live], f.radius, reduce=True)
        f.fdh = float(np.clip(2.0 * np.max(np.abs(step)), FD_MIN, FD_STEP))
        if np.max(np.abs(step)) < 2e-4:
            return None  # (a better end, if any, is taken already)
        z1 = f.z.copy()
        z1[f.live] = np.clip(f.z[f.live] + step, 0.0, 1.0)
        return z1

    def _accept(self, steps: dict[int, np.ndarray]) -> list[int]:
        """Steps that lower the stacked SSR are taken, the others shrink the trust radius; those to step again."""
        nxt = []
        for i, z1 in steps.items():
            f = self.fits[i]
            f.z, f.radius, again = trust_update(f.z, z1, self.ssr(i, f.z), self.ssr(i, z1), f.radius)
            if again:
                nxt.append(i)
        return nxt

    # -- the stages -----------------------------------------------------------------------------------------------
    def screen(self) -> None:
        """Every hypothesis from the file's values: SCREEN_ITERS steps; the KEEP_TOP best TOP_ITERS more."""
        every = list(range(len(self.fits)))
        self.run([(i, self.fits[i].z) for i in every])
        self.gn(every, SCREEN_ITERS)
        self.top = sorted(every, key=self.ic)[:KEEP_TOP]
        self.stage = "fitting the best"
        self.gn(self.top, TOP_ITERS)

    def mass_stage(self) -> None:
        """The best hypotheses (up to MASS_TOP_NEAR within DELTA_SIGNIFICANT of the best, at least two) re-fitted
        with the mass factor free (the nuisance's searched part: a shift a wrong mass moves). One factor for every
        log: the mass is the car's (a log's payload is its stated condition), and a factor per log would trade
        with a grade on a launch (short alike_grade: 5 % lighter and the grade 35 % high)."""
        self.stage = "mass"
        ranked = sorted(self.top, key=self.ic)
        near = [i for i in ranked if self.ic(i) - self.ic(ranked[0]) < V.DELTA_SIGNIFICANT]
        lead = (ranked[:2] + [i for i in near if i not in ranked[:2]])[:MASS_TOP_NEAR]
        for i in lead:
            f = self.fits[i]
            if f.own_mass:
                continue
            f.coords.append(("m", None))
            f.z = np.append(f.z, _mass_u(1.0))
            f.live, f.radius = list(range(len(f.coords))), max(f.radius, 0.2)
        self.gn(lead, MASS_ITERS)
        for i in lead:
            self.fits[i].live = [j for j, c in enumerate(self.fits[i].coords) if c[0] == "p"]

    # -- results --------------------------------------------------------------------------------------------------
    def results(self) -> list[CampaignResult]:
        """Every hypothesis at its fit, its criterion with each log's N_eff from the best one's residual."""
        b = min(range(len(self.fits)), key=self.ic) if self.fits else None
        if b is not None:
            ne = self.hosts.call("n_eff", {l: (k,) for l, k in self.keys(b, self.fits[b].z).items()})
            self.n_eff = [ne[l] for l in range(len(self.logs))]
        at = [self.keys(i, f.z) for i, f in enumerate(self.fits)]
        tests = self.hosts.call("floor_tests", {l: ([k[l] for k in at],) for l in range(len(self.logs))})
        return [self._result(i, [tests[l][i] for l in range(len(self.logs))]) for i in range(len(self.fits))]

    def _result(self, i: int, tests: Sequence[tuple[bool, str, float]]) -> CampaignResult:
        """Fit i at its best point as a CampaignResult: values, per-log SSR, gain, floor test (``tests``: per log,
        LogHost.floor_tests of its residual), mass factor."""
        f, logs = self.fits[i], self.logs
        p = f.h.params[0]
        res = CampaignResult(f.h, f.scope, ic=self.ic(i), k=f.n_params() + f.h.k_structure)
        for (kind, l), zc in zip(f.coords, f.z, strict=True):
            if kind == "p" and l is None:
                res.values = {p.short: p.to_x(zc)}
            elif kind == "p":
                res.per_log[logs[l].name] = {p.short: p.to_x(zc)}
            res.at_bound |= kind == "p" and not BOUND_MARGIN < zc < 1.0 - BOUND_MARGIN
        for l, q in enumerate(self.ssrs(i, f.z)):
            lg = logs[l]
            res.ssr[lg.name] = q
            res.gain[lg.name] = self.n_eff[l] * math.log(max(self.q0[l], 1e-300) / max(q, 1e-300))
            ok, worst, ratio = tests[l]
            res.reaches[lg.name], res.worst[lg.name] = ok, (worst, ratio)
            res.mass_factor[lg.name] = self.point(i, l, f.z)[1]
        return res

    def intervals(self, results: Sequence[CampaignResult]) -> None:
        """95 % intervals of ``results``' values: cov = s^2 (J^T J)^-1 N / N_eff of the stacked residual
        (verdict.interval_covariance) plus the model-form bound (verdict.model_form_bound, levels as diagnose's)."""
        self.stage = "intervals"
        idx = [self._index(r) for r in results]
        pts = {i: _fd(self.fits[i], central=False) for i in idx}
        self.run([(i, z) for i in idx for _, _, z in pts[i]])
        zs = [(i, z) for i in idx for z in [self.fits[i].z, *(z for _, _, z in pts[i])]]
        keys = {l: sorted({self.key(i, l, z) for i, z in zs}, key=repr) for l in range(len(self.logs))}
        got = self.hosts.call("residuals", {l: (k,) for l, k in keys.items()})
        vec = [dict(zip(keys[l], got[l], strict=True)) for l in range(len(self.logs))]
        for i, r in zip(idx, results, strict=True):
            f = self.fits[i]
            cols = [(self._rows(vec, i, z) - self._rows(vec, i, f.z)) / h for _, h, z in pts[i]]
            if not cols:
                continue
            jac, r0 = np.column_stack(cols), self._rows(vec, i, f.z)
            nd = sum(lg.n * lg.n_signals for lg in self.logs)
            cov = V.interval_covariance(r0, jac, sum(self.nv), sum(self.n_eff))
            mf = V.model_form_bound(jac, self._levels(vec, i), nd)
            p = f.h.params[0]
            span = p.high - p.low
            for a, (j, _, _) in enumerate(pts[i]):
                l = f.coords[j][1]
                x = p.to_x(f.z[j])
                half = 1.96 * math.sqrt(cov[a, a]) * span + float(mf[a]) * span if np.isfinite(cov[a, a]) else math.inf
                name = p.short if l is None else f"{p.short}@{self.logs[l].name}"
                r.interval[name] = (max(p.low, x - half), min(p.high, x + half))

    def _index(self, r: CampaignResult) -> int:
        """The fit of the result ``r``."""
        return next(i for i, f in enumerate(self.fits) if f.h is r.hypothesis)

    def alike(self, a: CampaignResult, b: CampaignResult) -> bool:
        """Whether the fits of ``a`` and ``b`` predict the same on every log to within verdict.ALIKE_SHARE of its
        floor (LogHost.alike): then no criterion gap separates them (the single-log rule)."""
        ia, ib = self._index(a), self._index(b)
        ka, kb = self.keys(ia, self.fits[ia].z), self.keys(ib, self.fits[ib].z)
        return all(self.hosts.call("alike", {l: (ka[l], kb[l]) for l in range(len(self.logs))}).values())

    def _rows(self, vec: Sequence[dict[tuple, np.ndarray]], i: int, z: np.ndarray) -> np.ndarray:
        """The stacked residual of fit i at z (``vec``: per log, residual vectors by key) with every log's data
        rows first, then every log's prior rows."""
        ev = [(lg, vec[l][self.key(i, l, z)]) for l, lg in enumerate(self.logs)]
        return np.concatenate([lg.data_part(r) for lg, r in ev] + [r[lg.n * lg.n_signals :] for lg, r in ev])

    def _levels(self, vec: Sequence[dict[tuple, np.ndarray]], i: int) -> np.ndarray:
        """Model-form level per data row: max(1, max |e| within +- MODEL_FORM_WINDOW_S) of the fit's residual."""
        out = []
        for l, lg in enumerate(self.logs):
            win = max(1, int(round(MODEL_FORM_WINDOW_S / lg.dt)))
            left = np.abs(lg.data_part(vec[l][self.key(i, l, self.fits[i].z)])).reshape(lg.n_signals, lg.n)
            out.append(np.maximum(1.0, moving_max(left, 2 * win + 1, axis=1)).ravel())
        return np.concatenate(out)

    def baseline_table(self) -> dict[str, dict[str, Any]]:
        """Per log: its conditions, held nuisance terms and the starting model against its floor."""
        out = {}
        held = self.hosts.call_all("baseline")
        for lg, h in zip(self.logs, held, strict=True):
            ok, worst, ratio = lg.base_within
            out[lg.name] = {
                "source": lg.source, "conditions": lg.conditions.describe() if lg.conditions else "", **h,
                "within_floor": ok, "worst_signal": worst, "worst_signal_ratio": ratio,
            }  # fmt: skip
        return out


def _criterion(q: Sequence[float], n: Sequence[int], n_eff: Sequence[float]) -> float:
    """sum_l N_eff,l ln(Q_l / N_l): the data part of the stacked criterion."""
    return float(sum(ne * math.log(max(qq / max(nn, 1), 1e-300)) for qq, nn, ne in zip(q, n, n_eff, strict=True)))


def _fd(f: _JFit, central: bool = True) -> list[tuple[int, float, np.ndarray]]:
    """Difference points (coordinate, step, z + step e_j) of the live coordinates: z + h (inwards at 1) and, with
    ``central``, z - h too where it is inside the bounds."""
    out = []
    for j in f.live:
        h = f.fdh if f.z[j] + f.fdh <= 1.0 else -f.fdh
        for hh in (h, -h) if central else (h,):
            if 0.0 <= f.z[j] + hh <= 1.0:
                z = f.z.copy()
                z[j] += hh
                out.append((j, hh, z))
    return out


def _within_nuisance(r: CampaignResult) -> bool:
    """A shared base parameter (mass, rolling radius, a cornering stiffness) fitted within its tolerance
    (diagnosis.rules.tolerated)."""
    p = r.hypothesis.params[0]
    return r.scope == "shared" and tolerated(r.hypothesis, r.values[p.short]) is not None


@dataclass
class _Judged:
    verdict: str
    ordered: list[CampaignResult]
    ambiguous: list[CampaignResult] = field(default_factory=list)


def _alike_by_physics(a: CampaignResult, b: CampaignResult, logs: Sequence[CampaignLog]) -> bool:
    """Whether ``a`` and ``b`` are alike by physics on every log (the single-log rule, verdict.separable_on): no
    log holds the manoeuvre that separates them. A criterion gap between a shared and a per-log parameter then
    comes from their counts and the model's form, not from the logs (truthsim's two rolling-resistance launches,
    the flat one's grade not stated: rolling resistance 33 ahead of a grade per log)."""
    names = (a.hypothesis.name, b.hypothesis.name)
    return V.alike_by_physics(names) and not any(lg.separates_alike for lg in logs)


def judge(
    js: JointSearch, results: list[CampaignResult], logs: Sequence[CampaignLog]
) -> tuple[str, list[CampaignResult], list[CampaignResult]]:
    """(verdict, results best first, the ambiguous set) of the campaign (campaign module doc, step 4): the
    hypotheses that explain every log first, by criterion."""
    ic0 = js.ic0
    ordered = sorted(results, key=lambda r: r.ic)
    if all(lg.base_within[0] for lg in logs):
        return "consistent", ordered, []
    significant = [r for r in ordered if ic0 - r.ic >= V.DELTA_SIGNIFICANT and not _within_nuisance(r)]
    explaining = [r for r in significant if all(r.reaches.values())]
    if not explaining:
        return "unexplained", ordered, []
    ordered = explaining + [r for r in ordered if r not in explaining]
    ref = next((r for r in explaining if not r.at_bound), explaining[0])
    amb = [r for r in explaining if r is ref or (not r.at_bound and (r.ic - ref.ic < V.DELTA_AMBIGUOUS or
                                                                     js.alike(ref, r) or
                                                                     _alike_by_physics(ref, r, logs)))]  # fmt: skip
    if ref is not ordered[0]:
        ordered.remove(ref)
        ordered.insert(0, ref)
    return ("ambiguous" if len(amb) > 1 else "confident"), ordered, amb
