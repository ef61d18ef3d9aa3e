"""The search's stages on the starting model and the hypotheses: nuisance terms, screening, refinement
and the mass search (module doc of :mod:`awd_sim.workbench.diagnosis`, steps 1-3)."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np
import pandas as pd

from awd_sim.workbench import verdict as V
from awd_sim.workbench.diagnosis.constants import (
    DEBUG,
    MASS_MOVE,
    MASS_PATHS,
    MASS_SEARCH,
    MASS_SEARCH_OWN,
    MASS_TOP,
    MASS_TOP_NEAR,
    OFFSET_MOVE_S,
    REFINE_ITERS,
)
from awd_sim.workbench.diagnosis.offsets import _other_offset_fits_better
from awd_sim.workbench.diagnosis.steps import (
    _mass_factor,
    _mass_scaled,
    _mass_u,
    _refine_starts,
    mass_search,
    mass_searches,
)
from awd_sim.workbench.replay.openloop import fit_initial_speed
from awd_sim.workbench.residual.measurement import Measurement


class _Stages:
    """Stages of :class:`_HypothesisSearch`: the starting model's nuisance terms, screening, joint refinement
    and the mass nuisance's search."""

    # -- the stages -----------------------------------------------------------------------------------------------
    def fit_start(self, meas: Measurement) -> None:
        """The starting model's nuisance terms: a rolling start's initial speed, the time offset and the mass."""
        ev = self.ev
        fitted, base0 = fit_initial_speed(  # a nuisance of a rolling start
            meas, self.vehicle, ev.obj.scenario, ev.obj.replay, first=ev.obj.base_table
        )
        if base0 is not None:
            ev.set_initial_speed(fitted.initial_speed, base0)
            self.base_sim = base0
        if self.auto_offset:  # the offset as a nuisance of the starting model: profiled SSR, not only correlation
            o = ev.best_offset(ev.obj.base_table)
            if abs(o - ev.time_offset) >= OFFSET_MOVE_S:
                self.new_offset(o)
        if ev.mass_column is not None:  # the starting model's mass nuisance, searched (the hypotheses' are later)
            self.stage = "mass"
            self._search_base_mass()
            self.tick()
        self.seed_cache()
        self.n_eff0 = ev.n_eff(ev.base.r)

    def _search_base_mass(self) -> None:
        """mass_search for the starting model; a hypothesis on the mass then starts where the search ended."""
        ev = self.ev
        base_runs: dict[float, pd.DataFrame | None] = {}

        def base_ssr(fs: list[float]) -> list[float]:
            runs = ev.simulate([_mass_scaled(self.vehicle, f) for f in fs])
            base_runs.update(zip(fs, runs, strict=True))
            return [ev.evaluate(r, mass_offset=f - 1.0).ssr for f, r in zip(fs, runs, strict=True)]

        f_base, _ = mass_search(base_ssr, 1.0, ev.base.ssr, MASS_SEARCH_OWN)
        if f_base != 1.0 and base_runs.get(f_base) is not None:
            self.base_factor, self.base_sim = f_base, base_runs[f_base]
            self.evaluate_base()
            for fit in (fit for fit in self.fits if fit.own_mass and fit.h.switch_on is None):
                for j, par in enumerate(fit.h.params):  # a hypothesis on the mass starts where the search ended
                    if par.path in MASS_PATHS:
                        fit.u[j] = np.clip(par.to_u(par.nominal * f_base), 0.0, 1.0)

    def screen(self, keep_top: int, screen_iters: int) -> None:
        """Screening (module doc, step 3), at the other offset again if the hypotheses fit better there; ``top``:
        the ``keep_top`` best, stepped further."""
        self.stage = "screening"
        every = list(range(len(self.hyps)))
        self.run([(i, self.fits[i].u) for i in every])  # switched-on effects at their start values
        self.gn(every, 1, central=True)
        if (
            self.auto_offset
            and self.hyps
            and _other_offset_fits_better(self.ev, self.lowest_ssr, self.new_offset, self.kept_evaluations)
        ):
            self.stage = "screening at the other offset"
            for f in self.fits:  # the screening again, from the start values, at that offset
                f.u = np.array([p.to_u(p.nominal) for p in f.h.params] + [f.u[-1]])
                f.live, f.radius, f.fdh = ([0] if f.h.params else []), 0.5, self.fd_step
            self.n_eff0 = self.ev.n_eff(self.ev.base.r)
            self.run([(i, self.fits[i].u) for i in every])
            self.gn(every, 1, central=True)
        self.top = sorted(every, key=self.ic)[:keep_top]
        self.gn(self.top, max(screen_iters - 1, 0))

    def refine(self, idx: list[int]) -> None:
        """All parameters of a hypothesis together, from its primary-only fit and from REFINE_STARTS of every
        other parameter (the primary re-fitted there first): the primary fitted with the others held at their
        start can be a compensation (a side force at lever arm 0 standing in for the force and its moment), and a
        joint Gauss-Newton step from there cannot reach a basin the others have to move far for.

        Every start of every hypothesis is a chain of its own (a copy of the fit sharing its runs, appended to
        ``fits`` while the refinement runs), and the chains step side by side: the same steps and runs as one
        start after another, in batches of all of them that the executor spreads over its cores."""
        n_fits = len(self.fits)
        chains: list[tuple[int, int, int]] = []  # (hypothesis i, its start k, the chain's fit j)
        entry: dict[int, tuple[tuple, float]] = {}  # i: (its fit as it came (u, live, radius), its criterion)
        for i in idx:
            f = self.fits[i]
            n_par = len(f.h.params)
            if n_par < 2 or len(f.live) == n_par:
                continue
            entry[i] = ((f.u.copy(), list(f.live), f.radius), self.ic(i))
            for k, start in enumerate(_refine_starts(f.u, f.live, n_par)):
                # the primary converged at the first start already: a smaller radius and its own difference step
                chain = dataclasses.replace(f, u=start.copy(), live=list(f.live), radius=0.3 if k == 0 else 0.5,
                                            fdh=f.fdh if k == 0 else self.fd_step)  # fmt: skip
                self.fits.append(chain)
                chains.append((i, k, len(self.fits) - 1))
        if not chains:
            return
        js = [j for _, _, j in chains]
        self.run([(j, self.fits[j].u) for j in js])
        self.gn(js, REFINE_ITERS // 2, central={j for _, k, j in chains if k > 0})
        for i, k, j in chains:
            c = self.fits[j]
            if k == 0 and self.ic(j) < entry[i][1]:  # the primary alone, converged: the reference
                entry[i] = ((c.u.copy(), list(c.live), c.radius), self.ic(j))
            c.live, c.radius = list(range(len(c.h.params))), 0.3
        self.gn(js, REFINE_ITERS)
        best: dict[int, tuple[float, np.ndarray]] = {}
        last_fdh: dict[int, float] = {}
        for i, k, j in chains:  # in start order: of equal criteria the first start's
            c, q = self.fits[j], self.ic(j)
            if DEBUG:
                print("refine", c.h.name, k, c.u, q, self.ev_of(j, c.u).ssr)
            if i not in best or q < best[i][0]:
                best[i] = (q, c.u.copy())
            last_fdh[i] = c.fdh
        del self.fits[n_fits:]
        for i, (saved, before) in entry.items():
            f = self.fits[i]
            f.fdh = last_fdh[i]  # the last start's, as when the starts ran one after another
            if before - best[i][0] < V.DELTA_SIGNIFICANT:  # the others freed only on strong evidence
                f.u, f.live, f.radius = saved
            else:
                f.u, f.live, f.radius = best[i][1], list(range(len(f.h.params))), 0.3
            self.refined.add(i)

    def search_masses(self, idx: list[int]) -> None:
        """mass_search for each hypothesis of ``idx`` at its fit (the last coordinate of u; for a hypothesis on the
        mass, its mass parameter scaled), all side by side (mass_searches: two batches of runs); a fit moves to
        its factor unless that is within MASS_MOVE of 1."""
        moves = {i: self._mass_move(i) for i in idx}

        def ssr_at(pts: list[tuple[int, float]]) -> list[float]:
            self.run([(i, moves[i][0](factor)) for i, factor in pts])
            return [self.ev_of(i, moves[i][0](factor)).ssr for i, factor in pts]

        starts = {i: (1.0, self.ev_of(i, self.fits[i].u).ssr, moves[i][1]) for i in idx}
        for i, (factor, _) in mass_searches(ssr_at, starts).items():
            if abs(factor - 1.0) >= MASS_MOVE:
                self.fits[i].u = moves[i][0](factor)

    def _mass_move(self, i: int) -> tuple[Callable[[float], np.ndarray], tuple[float, ...]]:
        """(u of hypothesis i's fit with its mass times a factor, the search's grid steps for it)."""
        f = self.fits[i]
        j = next((j for j, p in enumerate(f.h.params) if p.path in MASS_PATHS), None)
        u0 = f.u

        def at(factor: float) -> np.ndarray:
            u = u0.copy()
            if j is None:
                u[-1] = np.clip(_mass_u(_mass_factor(u0) * factor), 0.0, 1.0)
            else:
                par = f.h.params[j]
                u[j] = np.clip(par.to_u(par.to_x(u0[j]) * factor), 0.0, 1.0)
            return u

        return at, tuple(MASS_SEARCH if j is None else MASS_SEARCH_OWN)

    def mass_stage(self, rounds: int) -> None:
        """search_masses for the MASS_TOP best hypotheses and those within DELTA_SIGNIFICANT of the best (up to
        MASS_TOP_NEAR: near ties are searched alike, or the ones searched win); each that moved is re-fitted with
        its mass factor free (two joint Gauss-Newton steps: mass, drag and the like trade along a valley that a
        search in one of them at a time does not follow)."""
        self.stage = "mass"
        fits = self.fits
        for k in range(rounds if self.ev.mass_column is not None else 0):
            ranked = sorted(self.top, key=self.ic)
            near = [i for i in ranked if self.ic(i) - self.ic(ranked[0]) < V.DELTA_SIGNIFICANT]  # a near tie alike
            lead_m = (ranked[:MASS_TOP] + [i for i in near if i not in ranked[:MASS_TOP]])[:MASS_TOP_NEAR]
            lead_m += [i for i in self.top if fits[i].own_mass and i not in lead_m]  # the mass hypothesis always
            before = {i: self.ev_of(i, fits[i].u).ssr for i in lead_m}
            self.search_masses([i for i in lead_m if k == 0 or fits[i].own_mass])
            saved = {i: list(fits[i].live) for i in lead_m}
            for i in lead_m:
                if not fits[i].own_mass:
                    fits[i].live = [*fits[i].live, len(fits[i].h.params)]
                fits[i].radius = max(fits[i].radius, 0.2)
            self.gn(lead_m, 3)
            for i in lead_m:
                fits[i].live = saved[i]
            if DEBUG:
                for i in lead_m:
                    f = fits[i]
                    print("mass", f.h.name, before[i], self.ev_of(i, f.u).ssr, _mass_factor(f.u), f.u)
            if all(self.ev_of(i, fits[i].u).ssr > (1.0 - 1e-3) * before[i] for i in lead_m):
                return
