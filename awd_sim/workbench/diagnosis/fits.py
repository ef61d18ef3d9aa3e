"""One hypothesis' search state (:class:`_Fit`) and the search's simulations, evaluations and bounded
Gauss-Newton steps (:class:`_SearchCore`)."""

from __future__ import annotations

from collections.abc import Collection
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from awd_sim.params import Vehicle
from awd_sim.workbench import verdict as V
from awd_sim.workbench.diagnosis.constants import (
    FD_MIN,
)
from awd_sim.workbench.diagnosis.steps import (
    _fd,
    _key,
    _mass_factor,
    _mass_scaled,
    bounded_step,
    trust_update,
)
from awd_sim.workbench.estimators.hypotheses import Hypothesis


@dataclass(eq=False)
class _Fit:
    """One hypothesis' search state. u: its parameters normalised to their bounds, then the mass nuisance's
    searched factor (_mass_u)."""

    h: Hypothesis
    u: np.ndarray  # the best point so far
    live: list[int]  # the indices of u being fitted
    fdh: float  # the finite-difference step, adapted to the last step (gn)
    #: a hypothesis that fits the mass itself is evaluated without the mass nuisance (the same direction: the two
    #: would split one mass change, and the hypothesis would look neither significant nor well determined)
    own_mass: bool
    radius: float = 0.5  # the trust radius
    cache: dict[tuple, Any] = field(default_factory=dict)  # evaluations by _key(u)
    sims: dict[tuple, Any] = field(default_factory=dict)  # simulated tables, re-evaluated when the offset moves
    offset: float | None = None  # its own time offset [s] (joint_offsets), None: the global one
    own: tuple | None = None  # (key of u, its evaluation at its own offset), cached by final()
    #: keys of runs whose evaluation the last offset change dropped: re-evaluated at the key when next needed
    stale: set[tuple] = field(default_factory=set)


class _SearchCore:
    """The simulations, their evaluations and the bounded Gauss-Newton steps of :class:`_HypothesisSearch`."""

    # -- simulations and their evaluations ------------------------------------------------------------------------
    def tick(self) -> None:
        if self.progress is not None:
            self.progress(self.stage, self.ev.n_sims)

    def evl(self, i: int, sim: pd.DataFrame | None, u: np.ndarray | tuple, offset: float | None = None):
        return self.ev.evaluate(sim, offset=offset, mass=not self.fits[i].own_mass, mass_offset=_mass_factor(u) - 1.0)

    def build(self, i: int, u: np.ndarray) -> Vehicle:
        h = self.fits[i].h
        v = h.vehicle(self.vehicle, [p.to_x(x) for p, x in zip(h.params, u[:-1], strict=True)])
        return _mass_scaled(v, _mass_factor(u))

    def evaluate_base(self) -> None:
        self.ev.base = self.ev.evaluate(self.base_sim, mass_offset=self.base_factor - 1.0)

    def seed_cache(self) -> None:
        for i, f in enumerate(self.fits):
            if f.h.switch_on is None:  # at the vehicle's values and mass: the starting model's run
                sim = self.base_sim if f.own_mass else self.ev.obj.base_table  # the mass one starts at the search's
                f.cache[_key(f.u)] = self.evl(i, sim, f.u)
                f.sims[_key(f.u)] = sim

    def new_offset(self, offset: float, kept: list[tuple[dict, set]] | None = None) -> None:
        """Move the time offset: the starting model re-evaluated now, every run when it is next needed (most of
        them, difference points and earlier iterates, never are: re-evaluating them all was a fifth of a
        diagnosis). ``kept``: every fit's evaluations as :meth:`kept_evaluations` took them at ``offset`` (a
        detour there and back, no run made meanwhile): they hold again, an evaluation being a function of the run
        and the offset."""
        self.ev.set_time_offset(offset)
        self.evaluate_base()
        for k, f in enumerate(self.fits):
            if kept is not None:
                f.cache, f.stale = kept[k]
            else:
                f.stale = set(f.sims)
                f.cache = {}

    def kept_evaluations(self) -> list[tuple[dict, set]]:
        """Every fit's evaluations at the current offset (its cache and its stale keys), for :meth:`new_offset`."""
        return [(dict(f.cache), set(f.stale)) for f in self.fits]

    def _cached(self, i: int, u: np.ndarray | tuple) -> Any:
        """Hypothesis i's evaluation at u: cached, or its run re-evaluated (at its key after an offset change, as
        every run was before; KeyError for a point never simulated)."""
        f, k = self.fits[i], _key(u)
        e = f.cache.get(k)
        if e is None:
            e = f.cache[k] = self.evl(i, f.sims[k], k if k in f.stale else u)
            f.stale.discard(k)
        return e

    def lowest_ssr(self) -> float:
        """The lowest SSR of every run made so far, at the current offset."""
        return min(self._cached(i, k).ssr for i, f in enumerate(self.fits) for k in list(f.sims))

    def run(self, jobs: list[tuple[int, np.ndarray]]) -> None:
        uniq: dict[tuple, tuple[int, np.ndarray]] = {}
        for i, u in jobs:
            if _key(u) in self.fits[i].sims:  # simulated (every cached evaluation is): re-evaluated if dropped
                self._cached(i, u)
            else:
                uniq.setdefault((i, _key(u)), (i, u))
        items = list(uniq.values())
        if not items:
            return
        vehs = [self.build(i, u) for i, u in items]
        for (i, u), sim in zip(items, self.ev.simulate(vehs), strict=True):
            self.fits[i].cache[_key(u)] = self.evl(i, sim, u)
            self.fits[i].sims[_key(u)] = sim
        self.tick()

    def ev_of(self, i: int, u: np.ndarray | tuple):
        return self._cached(i, u)

    def ic(self, i: int) -> float:
        """Hypothesis i's information criterion at its best point, with the starting model's N_eff."""
        f = self.fits[i]
        return V.information_criterion(self.final(i).ssr, self.nv, self.n_eff0, len(f.live) + f.h.k_structure)

    def final(self, i: int) -> Any:
        """Hypothesis i's evaluation for the verdict: at its own offset when it has one (joint_offsets), else at
        the global one."""
        f = self.fits[i]
        if f.offset is None or f.offset == self.ev.time_offset:
            return self.ev_of(i, f.u)
        if f.own is None or f.own[0] != _key(f.u):
            f.own = (_key(f.u), self.evl(i, f.sims[_key(f.u)], f.u, offset=f.offset))
        return f.own[1]

    # -- Gauss-Newton ---------------------------------------------------------------------------------------------
    def gn(self, idx: list[int], iters: int, central: bool | Collection[int] = False) -> None:
        """Bounded Gauss-Newton steps (forward-difference Jacobian, trust radius) on the live parameters.

        ``central``: the first step of a one-parameter hypothesis uses both neighbours u +- h (central
        difference; the better neighbour is a candidate too): a grade or a clutch threshold makes the residual
        one-sided, where a forward difference points the wrong way. ``central`` a collection: for those fits only."""
        fits = self.fits
        active = [i for i in idx if fits[i].live]
        for it in range(iters):
            if not active:
                return
            fds = {i: _fd(fits[i].u, fits[i].live, fits[i].fdh) for i in active}
            both = active if central is True else [i for i in active if central and i in central]
            back = self._backward_points(both, fds) if it == 0 else {}
            self.run(
                [(i, fits[i].u) for i in active] + [(i, v) for i in active for _, _, v in fds[i]] + list(back.items())
            )
            steps = {}
            for i in active:
                u1 = self._gn_step(i, fds[i], back.get(i))
                if u1 is not None:
                    steps[i] = u1
            self.run(list(steps.items()))
            active = self._accept(steps)

    def _backward_points(self, active: list[int], fds: dict[int, list]) -> dict[int, np.ndarray]:
        """u - h of every active one-parameter hypothesis (inside the bounds): the central difference's other end."""
        back: dict[int, np.ndarray] = {}
        for i in active:
            f = self.fits[i]
            if len(f.live) == 1:
                ((j, h, _),) = fds[i]
                if 0.0 <= f.u[j] - h <= 1.0:
                    b = f.u.copy()
                    b[j] -= h
                    back[i] = b
        return back

    def _gn_step(self, i: int, fd: list, back: np.ndarray | None) -> np.ndarray | None:
        """Hypothesis i's Gauss-Newton step from its simulated difference points; None when it does not move."""
        f = self.fits[i]
        r0 = self.ev_of(i, f.u).r
        if back is not None:
            ((_, h, v),) = fd
            jac = ((self.ev_of(i, v).r - self.ev_of(i, back).r) / (2.0 * h))[:, None]
            for cand in (v, back):  # a neighbour that is better is taken before the step
                if self.ev_of(i, cand).ssr < self.ev_of(i, f.u).ssr:
                    f.u = cand.copy()
            r0 = self.ev_of(i, f.u).r
        else:
            jac = np.column_stack([(self.ev_of(i, v).r - r0) / h for _, h, v in fd])
        if not np.any(jac):
            return None
        ui = f.u[f.live]
        step = bounded_step(jac, r0, ui, f.radius)
        # the next difference step follows the step length: a parameter the log pins down to a small part
        # of its range (a force of +-3000 N known to some 10 N) has a residual that the profiled nuisance
        # terms make sub-quadratic over fd_step, and a secant that long mis-states its slope near the fit
        f.fdh = float(np.clip(2.0 * np.max(np.abs(step)), FD_MIN, self.fd_step))
        if np.max(np.abs(step)) < 2e-4:
            return None
        u1 = f.u.copy()
        u1[f.live] = np.clip(ui + step, 0.0, 1.0)
        return u1

    def _accept(self, steps: dict[int, np.ndarray]) -> list[int]:
        """The steps that lower the SSR are taken, the others shrink the trust radius; those to step again."""
        nxt = []
        for i, u1 in steps.items():
            f = self.fits[i]
            f.u, f.radius, again = trust_update(f.u, u1, self.ev_of(i, f.u).ssr, self.ev_of(i, u1).ssr, f.radius)
            if again:
                nxt.append(i)
        return nxt
