"""The log's time offset in the search: re-estimated on a fitted model, tried at the other estimate, and
fitted jointly with each contender; the floor widened by the best hypothesis' events."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pandas as pd
from scipy.optimize import lsq_linear

from awd_sim.workbench.diagnosis.constants import (
    DEBUG,
    JOINT_DELTA,
    JOINT_OFFSET_ITERS,
    JOINT_TOP,
    MASS_ROUNDS,
    OFFSET_MOVE_S,
    OFFSET_ROUNDS,
)
from awd_sim.workbench.diagnosis.steps import (
    _fd,
    _key,
    _offset_column,
)
from awd_sim.workbench.nuisance import OFFSET_SPAN_S


def _reestimated_offset(ev: Any, sim: pd.DataFrame) -> float:
    """The log's time offset re-estimated on a fitted model's ``sim``: the profiled SSR minimised near the current
    offset and near the cross-correlation of ``sim`` with the log, whichever is lower. The starting model's offset
    can be far off when what the model lacks dominates its residual (a side wind on a straight run: no motion
    signal varies but through the missing effect), and the profile around it alone moves only OFFSET_SPAN_S."""
    best = ev.profile_offset(sim)
    try:
        xc = ev.obj.offset_for(sim)
    except ValueError:
        return best[0]
    if abs(xc - ev.time_offset) > OFFSET_MOVE_S:
        alt = ev.profile_offset(sim, center=xc)
        if alt[1] < best[1]:
            best = alt
    return best[0]


def _other_offset_fits_better(
    ev: Any, lowest_ssr: Callable[[], float], new_offset: Callable[..., None], kept: Callable[[], list]
) -> bool:
    """After the first screening step at the cross-correlation offset: the offset minimising the starting model's
    profiled SSR over the whole range (``ev.global_offset``), if it is more than OFFSET_SPAN_S away, is tried too;
    every simulation made so far (all hypotheses, start values and steps) is re-evaluated there, and the offset at
    which the best of them fits better is kept (``new_offset`` moves to it). Whether it moved. Back at the first
    offset, its evaluations (``kept`` before the detour) hold again.

    Both estimates can be misled by what the starting model lacks: a launch without its converter correlates well
    and has its SSR minimum 0.5 s early; a kick-down tip-in without the shift's torque phase correlates best 0.33 s
    late while its SSR minimum is near the truth. The hypotheses tell them apart: one of them fits at the right
    offset."""

    here = ev.time_offset
    alt = ev.global_offset(ev.obj.base_table)
    if abs(alt - here) <= OFFSET_SPAN_S:
        return False
    q_here = lowest_ssr()
    evaluations = kept()
    new_offset(alt)
    q_alt = lowest_ssr()
    if DEBUG:
        print("other offset", here, q_here, "->", alt, q_alt)
    if q_alt < q_here:
        return True
    new_offset(here, evaluations)
    return False


class _OffsetStages:
    """Stages of :class:`_HypothesisSearch` on the time offset (and the re-fits and floor that follow it)."""

    def reestimate_offset(self, screen_iters: int, refine_top: int) -> None:
        """The time offset re-estimated on the best model (motion signals), every kept hypothesis re-fitted."""
        self.stage = "time offset"
        ev = self.ev
        offset_start = ev.time_offset
        for _ in range(OFFSET_ROUNDS if self.auto_offset and self.top else 0):
            b = min(self.top, key=self.ic)
            fb = self.fits[b]
            sim_b = fb.sims.get(_key(fb.u))
            if sim_b is None:
                break
            o = _reestimated_offset(ev, sim_b)
            if DEBUG:
                print("offset", ev.time_offset, "->", o, "on", fb.h.name, fb.u)
            if abs(o - ev.time_offset) < OFFSET_MOVE_S:
                break
            self.new_offset(o)
            self.n_eff0 = ev.n_eff(ev.base.r)
            self.gn(self.top, 1)
        if abs(ev.time_offset - offset_start) > OFFSET_SPAN_S:
            self._refit(screen_iters, refine_top)
        if ev.time_offset != offset_start:
            self.mass_stage(MASS_ROUNDS - 1)

    def joint_offsets(self) -> None:
        """The time offset fitted with each contender (the JOINT_TOP best within JOINT_DELTA): its parameters and
        its own offset in one bounded fit of every signal (``joint_offset``). The global offset becomes the best
        one's (unless it moved less than OFFSET_MOVE_S: then the best keeps its own too); the others keep theirs for
        the verdict (``final``): the offset is a nuisance of every hypothesis, and the best one's offset must not
        decide another's criterion."""
        if not (self.auto_offset and self.top):
            return
        self.stage = "time offset"
        ranked = sorted(self.top, key=self.ic)
        for i in ranked[:JOINT_TOP]:  # the best and those that an offset of their own could still make it
            if i == ranked[0] or self.ic(i) - self.ic(ranked[0]) < JOINT_DELTA:
                self.joint_offset(i)
        b = min(self.top, key=self.ic)
        o = self.fits[b].offset
        if o is not None and abs(o - self.ev.time_offset) >= OFFSET_MOVE_S:  # else the best keeps its own
            self.new_offset(o)
            self.n_eff0 = self.ev.n_eff(self.ev.base.r)
            self.fits[b].offset, self.fits[b].own = None, None

    def joint_offset(self, i: int) -> None:
        """Hypothesis i's parameters and its own offset in one bounded Gauss-Newton fit of every signal's residual,
        the AWD pressure included. The re-estimate above leaves the pressure out (a missing lag would move the
        offset), and alternating an offset and a parameter fit stops in a diagonal valley: a return spring 9 % weak
        and an offset 10 ms late fitted each other. The offset's column costs no simulation (the run re-evaluated
        at o +- h); a step is taken when its run, evaluated at the new offset, lowers the SSR."""
        f = self.fits[i]
        o = self.ev.time_offset
        radius, e0, jac = 0.3, None, None
        for _ in range(JOINT_OFFSET_ITERS):  # no live parameter: the offset alone
            if jac is None:  # the point moved (a step that failed only shrinks the radius)
                fd = _fd(f.u, f.live, f.fdh)
                self.run([(i, f.u)] + [(i, v) for _, _, v in fd])
                if any(f.sims.get(_key(v)) is None for v in [f.u] + [v for _, _, v in fd]):
                    break
                sim0 = f.sims[_key(f.u)]
                if e0 is None:  # else the accepted step's own evaluation
                    e0 = self.evl(i, sim0, f.u, offset=o)
                jo = _offset_column(lambda x, sim0=sim0: self.evl(i, sim0, f.u, offset=x).r, o)
                cols = [(self.evl(i, f.sims[_key(v)], v, offset=o).r - e0.r) / h for _, h, v in fd]
                jac = np.column_stack(cols + [jo * OFFSET_SPAN_S])
            ui = f.u[f.live]
            lo = np.append(np.maximum(-ui, -radius), -1.0)  # the offset in units of OFFSET_SPAN_S per step
            hi = np.append(np.minimum(1.0 - ui, radius), 1.0)
            step = lsq_linear(jac, -e0.r, bounds=(lo - 1e-12, hi + 1e-12)).x
            u1 = f.u.copy()
            u1[f.live] = np.clip(ui + step[:-1], 0.0, 1.0)
            o1 = o + float(step[-1]) * OFFSET_SPAN_S
            self.run([(i, u1)])
            sim1 = f.sims.get(_key(u1))
            e1 = self.evl(i, sim1, u1, offset=o1) if sim1 is not None else None
            if DEBUG:
                print("joint offset", o, "->", o1, "on", f.h.name, f.u, "->", u1, e0.ssr, e1 and e1.ssr)
            if e1 is None or e1.ssr >= e0.ssr:
                radius *= 0.25
                if radius < 1e-3:
                    break
                continue
            gain = e0.ssr - e1.ssr
            if gain < 1e-3 * e0.ssr:
                f.u, o = u1, o1
                break
            f.u, o, e0, jac = u1, o1, e1, None
        f.offset, f.own = o, None

    def _refit(self, screen_iters: int, refine_top: int) -> None:
        """The starting model's offset was far off (its residual, not the lag, set it): the refined fits are
        stepped again at the new offset from where they stand (the trust radius widened to at least 0.3, the
        finite-difference step reset: one central Gauss-Newton step), then every kept fit takes the screening's
        steps. The joint refinement's starts run only for a fit that the first refinement did not reach; one
        refined already keeps the basin its starts found. (It re-did every refined fit from its start value: 90
        of a 20 s coast-down's 348 runs, 4 now (348 -> 261 in all); both test sets' verdicts unchanged: the commit.)"""
        self.stage = "re-fitting"
        for i in self.refined:
            f = self.fits[i]
            f.radius, f.fdh = max(f.radius, 0.3), self.fd_step
        self.run([(i, self.fits[i].u) for i in self.refined])
        self.gn(sorted(self.refined), 1, central=True)
        self.gn(self.top, max(screen_iters - 1, 1))
        self.refine([i for i in sorted(self.top, key=self.ic)[:refine_top] if i not in self.refined])

    def widen_floor(self) -> None:
        """The discretisation floor also covers the best hypothesis' own events (shifts where it puts them); every
        hypothesis is then re-evaluated from its runs (not re-simulated)."""
        if not self.hyps:
            return
        b = min(self.top or range(len(self.hyps)), key=self.ic)
        fb = self.fits[b]
        sim_b = fb.sims.get(_key(fb.u))
        if sim_b is not None and self.ev.widen_floor(self.build(b, fb.u), sim_b):
            self.evaluate_base()
            for f in self.fits:
                f.cache, f.own, f.stale = {}, None, set()
            self.run([(i, f.u) for i, f in enumerate(self.fits)])  # re-evaluated from their runs, not re-simulated
            self.n_eff0 = self.ev.n_eff(self.ev.base.r)
