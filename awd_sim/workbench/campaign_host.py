"""One log of a campaign where it lives: its evaluator, start fit and every run of the search (issue 18).

A :class:`LogHost` is resident on a worker of the campaign's back end (awd_sim.resident: in this process, on a
forked process, on a Dask worker). It does step 1 of :mod:`awd_sim.workbench.campaign` for its log (the vehicle as
driven on it, the single-log diagnosis' evaluator, the starting model's nuisance terms fitted and held) and then
everything the joint search (:mod:`awd_sim.workbench.campaign_fit`) needs of the log: runs and their profiled
residuals, the time offset re-estimated, the floor widened, the floor tests, the part table, and its share of
each Gauss-Newton step (:class:`Reduction`: its block of the stacked Jacobian reduced to a k x k triangle). What
travels back is small: a run's SSR, k x k triangles and k-vectors, never the evaluator, a run's table or (but for
the intervals) a residual vector.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np
import pandas as pd

from awd_sim.params import Vehicle
from awd_sim.workbench import verdict as V
from awd_sim.workbench.campaign_log import CampaignLog
from awd_sim.workbench.diagnosis.constants import OFFSET_MOVE_S
from awd_sim.workbench.diagnosis.offsets import _reestimated_offset
from awd_sim.workbench.diagnosis.rules import alike
from awd_sim.workbench.diagnosis.search import _HypothesisSearch, _testable_on, evaluator_for
from awd_sim.workbench.diagnosis.steps import _mass_scaled
from awd_sim.workbench.estimators.hypotheses import Hypothesis
from awd_sim.workbench.replay.conditions import Conditions, apply_conditions
from awd_sim.workbench.residual.measurement import Measurement

__all__ = ["Column", "LogHost", "Reduction", "Residual", "Run"]

#: the base key of a log's runs: the starting model (as driven on the log) at mass factor 1
BASE_KEY = ("base", 1.0)


class Residual(NamedTuple):
    """A run's profiled residual ``r`` (floor-normalised, priors last) and its SSR."""

    r: np.ndarray
    ssr: float


class Run(NamedTuple):
    """A run asked of a log: its cache ``key``, what to build (:meth:`LogHost.build`'s arguments; None for a key
    the host has a run of), whether the hypothesis fits the mass itself (no mass nuisance then) and the mass
    change already in the vehicle [1]."""

    key: tuple
    spec: tuple[int, float | None, float] | None
    own_mass: bool
    mass_offset: float


class Column(NamedTuple):
    """A column of a log's Jacobian: (r[plus] - r[minus]) / step, of two runs' residuals (their keys)."""

    plus: tuple
    minus: tuple
    step: float


class Reduction(NamedTuple):
    """A fit's Gauss-Newton step, the share of one log (:meth:`LogHost.reduce`): its Jacobian ``columns`` and the
    runs (keys) ``at`` whose residual is projected on them."""

    tag: int
    columns: Sequence[Column]
    at: Sequence[tuple]


class LogHost:
    """One log's evaluator, start fit and runs (module doc)."""

    def __init__(
        self, name: str, meas: Measurement, vehicle: Vehicle, conditions: Conditions | None,
        floor: str = "model-form", time_offset: float | str | None = "auto",
    ) -> None:  # fmt: skip
        """Step 1 for one log: ``vehicle`` is the file's; the log's conditions are applied here."""
        self.name, self.meas, self.conditions, self.car = name, meas, conditions, vehicle
        self.vehicle = apply_conditions(vehicle, conditions)
        self.hyps: list[Hypothesis] = []  # the campaign's fitted hypotheses, by fit index (use_hypotheses)
        ev = evaluator_for(meas, self.vehicle, processes=1, floor=floor, time_offset=time_offset)
        self.search = _HypothesisSearch(ev, meas, self.vehicle, None, fd_step=0.04,
                                        auto_offset=time_offset == "auto", progress=None)  # fmt: skip
        self.search.fit_start(meas)
        self.sims: dict[tuple, pd.DataFrame | None] = {BASE_KEY: ev.obj.base_table}
        #: the profiled residual of every run evaluated since the time offset or the floor last moved, by key
        self.res: dict[tuple, Residual] = {}
        self.base_within = V.signals_within(ev.per_signal_floor(ev.base.r))

    @property
    def ev(self) -> Any:
        """The log's evaluator (nuisance.Evaluator)."""
        return self.search.ev

    def record(self) -> CampaignLog:
        """The log as the joint search sees it (campaign_log.CampaignLog)."""
        ev = self.ev
        return CampaignLog(
            self.name, self.meas.source, self.conditions, n=ev.n, n_signals=len(ev.signals), dt=ev.dt,
            n_valid=ev.n_valid, n_eff0=self.search.n_eff0, q0=ev.base.ssr, base_within=self.base_within,
            n_sims=ev.n_sims,
            separates_alike=V.holds_separating_manoeuvre(self.meas.table),
        )  # fmt: skip

    def testable(self, hyps: Sequence[Hypothesis]) -> list[bool]:
        """Whether each hypothesis is testable on this log (the single-log diagnosis' rule)."""
        ok = _testable_on(self.ev, self.meas)
        return [ok(h) for h in hyps]

    def use_hypotheses(self, hyps: Sequence[Hypothesis]) -> None:
        """The campaign's fitted hypotheses, fit i = ``hyps[i]`` (what :meth:`build` puts on the car)."""
        self.hyps = list(hyps)

    def build(self, i: int, pu: float | None, mass_factor: float) -> Vehicle:
        """The log's vehicle for fit i with its primary at ``pu`` (normalised; None: the car as driven): the
        hypothesis on the file's car, then the log's conditions, then the mass factor [1]."""
        if pu is None:
            veh = self.vehicle
        else:
            h = self.hyps[i]
            veh = apply_conditions(h.vehicle(self.car, [h.params[0].to_x(pu)]), self.conditions)
        return _mass_scaled(veh, mass_factor)

    def run(
        self, runs: Sequence[Run], reductions: Sequence[Reduction] = ()
    ) -> tuple[dict[tuple, float], int, dict[int, tuple[np.ndarray, list[np.ndarray]]]]:
        """Each run's SSR (its profiled residual kept; the runs without a kept table built and simulated first, in
        one batch), the log's simulation count after them, and each of ``reductions`` (:meth:`reduce`) by tag."""
        new = {r.key: r.spec for r in runs if r.key not in self.sims}
        if any(v is None for v in new.values()):
            raise ValueError(f"{self.name}: a run asked without what to build has no kept table")
        vehicles = [self.build(*spec) for spec in new.values()]
        for k, sim in zip(new, self.ev.simulate(vehicles) if new else [], strict=True):
            self.sims[k] = sim
        for r in runs:
            e = self.ev.evaluate(self.sims[r.key], mass=not r.own_mass, mass_offset=r.mass_offset)
            self.res[r.key] = Residual(e.r, e.ssr)
        return {r.key: self.res[r.key].ssr for r in runs}, self.ev.n_sims, {d.tag: self.reduce(d) for d in reductions}

    def reduce(self, d: Reduction) -> tuple[np.ndarray, list[np.ndarray]]:
        """This log's block J of a stacked Gauss-Newton problem |r + J s|^2, reduced: (R, [Q^T r for each run of
        ``d.at``]) with J = Q R (reduced QR, k x k). The stacked problem's sum over the logs of |Q^T r + R s|^2
        differs from it by a constant, so the command's step needs only these (diagnosis.bounded_step)."""
        jac = np.column_stack([(self.res[c.plus].r - self.res[c.minus].r) / c.step for c in d.columns])
        at = [self.res[k].r for k in d.at]
        if jac.shape[0] <= jac.shape[1]:
            return jac, at
        q, rr = np.linalg.qr(jac)
        return rr, [q.T @ r for r in at]

    def residuals(self, keys: Sequence[tuple]) -> list[np.ndarray]:
        """The profiled residual vectors of the runs ``keys`` (the intervals' Jacobian and model-form levels)."""
        return [self.res[k].r for k in keys]

    def new_offset(self, key: tuple) -> tuple[bool, float]:
        """The time offset re-estimated on the run ``key`` (diagnosis.offsets._reestimated_offset); (whether it
        moved by OFFSET_MOVE_S or more and was taken, the starting model's SSR then)."""
        ev, sim = self.ev, self.sims.get(key)
        if sim is None:
            return False, ev.base.ssr
        o = _reestimated_offset(ev, sim)
        if abs(o - ev.time_offset) < OFFSET_MOVE_S:
            return False, ev.base.ssr
        ev.set_time_offset(o)
        self.search.evaluate_base()
        self.res.clear()
        return True, ev.base.ssr

    def settle_floor(self, key: tuple, spec: tuple[int, float | None, float]) -> tuple[tuple, bool, float]:
        """The starting model judged against the floor, then the floor widened by the events of the run ``key``
        of the vehicle built from ``spec`` (Evaluator.widen_floor); (that judgement, whether the floor changed,
        the starting model's SSR then)."""
        ev, sim = self.ev, self.sims.get(key)
        self.base_within = V.signals_within(ev.per_signal_floor(ev.base.r))
        changed = sim is not None and ev.widen_floor(self.build(*spec), sim)
        if changed:
            self.search.evaluate_base()
            self.res.clear()
        return self.base_within, changed, ev.base.ssr

    def floor_tests(self, keys: Sequence[tuple]) -> list[tuple[bool, str, float]]:
        """Per run (key): whether every signal reaches verdict.COMPLETE_FACTOR x its floor, the worst, its ratio."""
        return [V.signals_within(self.ev.per_signal_floor(self.res[k].r), V.COMPLETE_FACTOR) for k in keys]

    def alike(self, a: tuple, b: tuple) -> bool:
        """Whether the runs ``a`` and ``b`` predict the same on this log (diagnosis.rules.alike)."""
        return alike(self.ev, self.res[a].r, self.res[b].r)

    def n_eff(self, key: tuple) -> float:
        """N_eff of the data part of the run ``key``'s residual (Evaluator.n_eff)."""
        return self.ev.n_eff(self.res[key].r)

    def compare_parts(self) -> list:
        """The log's part table (hierarchy.compare_subsystems) at its current time offset."""
        from awd_sim.workbench.replay.hierarchy import compare_subsystems

        return compare_subsystems(self.meas, self.vehicle, time_offset=self.ev.time_offset)

    def baseline(self) -> dict[str, Any]:
        """The held nuisance terms and the starting model's SSR (the campaign's baseline table)."""
        ev = self.ev
        return {"time_offset": ev.time_offset, "initial_speed": ev.obj.scenario.initial_speed,
                "mass_factor": self.search.base_factor, "ssr": ev.base.ssr, "n_valid": ev.n_valid}  # fmt: skip

    def simulations(self) -> int:
        """The simulations run on this log so far."""
        return self.ev.n_sims
