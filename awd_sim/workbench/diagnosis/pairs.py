"""Two hypotheses fitted together (a pair reaching the floor when no single one does) and the pair's
intervals."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pandas as pd
from scipy.optimize import lsq_linear

from awd_sim.params import Vehicle
from awd_sim.workbench.diagnosis.intervals import _intervals
from awd_sim.workbench.diagnosis.results import HypothesisResult
from awd_sim.workbench.diagnosis.steps import (
    _fd,
    _mass_scaled,
    _offset_column,
    _owns_mass,
)
from awd_sim.workbench.nuisance import Evaluator


def _pairs(
    ev: Any,
    vehicle: Vehicle,
    singles: list[HypothesisResult],
    *,
    fd_step: float,
    tick: Callable,
    anchored: bool = False,
) -> dict[str, Any]:
    """Fit every pair of ``singles`` together (primary parameters, five bounded Gauss-Newton steps) from one at its
    single optimum and the other at its start values (its single fit compensated for the first one's absence: a
    return spring too strong for a missing lag), each way round; the best pair by SSR: {names, values, ssr,
    intervals}. ``anchored``: only the pairs of the first (at its optimum) with each other one."""
    import itertools

    best: dict[str, Any] = {}
    if anchored:
        combos = [(singles[0], b) for b in singles[1:]]
    else:
        combos = [c for a, b in itertools.combinations(singles, 2) for c in ((a, b), (b, a))]
    for a, b in combos:
        fitted = _fit_pair(ev, vehicle, a, b, fd_step=fd_step, tick=tick)
        if fitted is None:
            continue
        cur, u, sim, pa, build, evl, values_at = fitted
        if not best or cur.ssr < best["ssr"]:
            full = values_at(u)
            ctx = (build, evl, u, pa, cur, sim)
            best = {
                "names": [a.name, b.name],
                "values": {p.path: p.to_x(x) for p, x in zip(pa, u, strict=True)},
                "parameters": {a.name: full[0], b.name: full[1]},  # every parameter of each, as simulated
                "ssr": cur.ssr,
                "ratio": cur.ssr / max(ev.n_valid, 1),
                "r": cur.r,
            }
    if best:
        best["intervals"], best["interval_parts"] = _pair_intervals(ev, *ctx, fd_step=fd_step)
        tick()
    return best


def _fit_pair(
    ev: Any, vehicle: Vehicle, a: HypothesisResult, b: HypothesisResult, *, fd_step: float, tick: Callable
) -> tuple | None:
    """``a`` (at its single optimum) and ``b`` (from its start values) fitted together (``_pairs``): (evaluation,
    primaries u, run, their parameters, build(u), evl(run, offset), values_at(u)); None for a pair not tested (one
    switch, one effect, no primary)."""
    if a.hypothesis.switch_on and a.hypothesis.switch_on == b.hypothesis.switch_on:
        return None
    if a.name.split(".")[0] == b.name.split(".")[0]:
        return None
    owned = [(0, p) for p in a.hypothesis.params[:1]] + [(1, p) for p in b.hypothesis.params[:1]]
    pa = [p for _, p in owned]
    if not pa:
        return None

    free_mass = _owns_mass(a.hypothesis, b.hypothesis)
    factor = 1.0 if free_mass else a.mass_factor  # the better one's searched mass nuisance

    b_vals = {p.short: p.nominal for p in b.hypothesis.params}  # the partner from its start values

    def values_at(u: np.ndarray, a=a, owned=owned, b_vals=b_vals) -> list[dict[str, float]]:
        """Every parameter of a and of b at the pair's primaries ``u`` (normalised)."""
        vals = [dict(a.values), dict(b_vals)]
        for (who, p), x in zip(owned, u, strict=True):
            vals[who][p.short] = p.to_x(x)
        return vals

    def build(u: np.ndarray, a=a, b=b, factor=factor, values_at=values_at) -> Vehicle:
        vals = values_at(u)
        return _mass_scaled(b.vehicle(a.vehicle(vehicle, vals[0]), vals[1]), factor)

    u = np.array([p.to_u((a.values, b_vals)[who][p.short]) for who, p in owned])

    def evl(sim: pd.DataFrame | None, offset: float | None = None, free_mass=free_mass, factor=factor):
        return ev.evaluate(sim, offset=offset, mass=not free_mass, mass_offset=factor - 1.0)

    cur, u, sim = _pair_steps(ev, build, evl, u, fd_step=fd_step, tick=tick)
    return cur, u, sim, pa, build, evl, values_at


def _pair_steps(
    ev: Any, build: Callable, evl: Callable, u: np.ndarray, *, fd_step: float, tick: Callable
) -> tuple[Any, np.ndarray, pd.DataFrame | None]:
    """Five bounded Gauss-Newton steps of a pair's primaries from ``u`` (``_fit_pair``): (evaluation, u, run)."""
    sim = ev.simulate([build(u)])[0]
    cur, jac = evl(sim), None
    radius = 0.3
    for _ in range(5):
        if jac is None:  # the point moved (a step that failed only shrinks the radius)
            pts = _fd(u, list(range(u.size)), fd_step)
            evs = [evl(x) for x in ev.simulate([build(v) for _, _, v in pts])]
            jac = np.column_stack([(e.r - cur.r) / h for (_, h, _), e in zip(pts, evs, strict=True)])
        lo, hi = np.maximum(-u, -radius), np.minimum(1.0 - u, radius)
        step = lsq_linear(jac, -cur.r, bounds=(lo - 1e-12, hi + 1e-12)).x
        u1 = np.clip(u + step, 0.0, 1.0)
        sim1 = ev.simulate([build(u1)])[0]
        e1 = evl(sim1)
        tick()
        if e1.ssr < cur.ssr:
            u, cur, sim, jac = u1, e1, sim1, None
        else:
            radius *= 0.3
    return cur, u, sim


def _pair_intervals(
    ev: Evaluator,
    build: Callable,
    evl: Callable,
    u: np.ndarray,
    pars: list,
    cur: Any,
    sim: pd.DataFrame,
    *,
    fd_step: float,
) -> tuple[dict[str, tuple[float, float]], dict[str, dict[str, float]]]:
    """95 % intervals of a pair's fitted primaries and their parts by path (``_intervals``; the mass column and
    the priors' weight as the evaluator has them): a forward-difference Jacobian at the fit, the time offset's
    column profiled out. ``cur``, ``sim``: the evaluation and the run at the fit ``u``."""
    pts = _fd(u, list(range(u.size)), fd_step)
    sims = ev.simulate([build(v) for _, _, v in pts])
    if sim is None or any(x is None for x in sims):
        return {}, {}
    jac = np.column_stack([(evl(x).r - cur.r) / h for (_, h, _), x in zip(pts, sims, strict=True)])
    jo = _offset_column(lambda o: evl(sim, o).r, ev.time_offset)[:, None]
    xs = [p.to_x(x) for p, x in zip(pars, u, strict=True)]
    found = _intervals(ev, cur.r, jac, jo, ev.n_eff(cur.r), pars, xs)
    pairs = list(zip(pars, found, strict=True))
    return {p.path: (lo, hi) for p, (_, lo, hi, _) in pairs}, {p.path: parts for p, (*_, parts) in pairs}
