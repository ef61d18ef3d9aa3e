"""The search's numerics: finite-difference points, trust-region Gauss-Newton steps in normalised
parameters, and the mass nuisance's searched factor."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import replace

import numpy as np
from scipy.optimize import lsq_linear

from awd_sim.params import Vehicle
from awd_sim.workbench.diagnosis.constants import (
    INTERVAL_OFFSET_STEP_S,
    MASS_PATHS,
    MASS_RANGE,
    MASS_SEARCH,
    REFINE_STARTS,
)
from awd_sim.workbench.estimators.hypotheses import Hypothesis


def _key(u: np.ndarray) -> tuple:
    return tuple(np.round(np.asarray(u, dtype=float), 10))


def _fd(u: np.ndarray, live: Sequence[int], step: float) -> list[tuple[int, float, np.ndarray]]:
    """Finite-difference points (index, step, u + step e_i) in the normalised parameters, stepping inwards at 1."""
    pts = []
    for i in live:
        h = step if u[i] + step <= 1.0 else -step
        v = u.copy()
        v[i] += h
        pts.append((i, h, v))
    return pts


def trust_update(
    u0: np.ndarray, u1: np.ndarray, ssr0: float, ssr1: float, radius: float
) -> tuple[np.ndarray, float, bool]:
    """One trust-region decision: a step that lowers the SSR is taken (the radius kept), one that does not shrinks
    the radius to a quarter of its length. (the point kept, the radius, whether to step again: the SSR fell by more
    than 0.1 %, or the radius is still above 1e-3)."""
    if ssr1 < ssr0:
        return u1, radius, ssr0 - ssr1 > 1e-3 * ssr0
    shrunk = 0.25 * float(np.max(np.abs(u1 - u0)))
    return u0, shrunk, shrunk > 1e-3


def bounded_step(jac: np.ndarray, r0: np.ndarray, u: np.ndarray, radius: float, reduce: bool = False) -> np.ndarray:
    """The Gauss-Newton step d minimising |r0 + J d|^2 with u + d in [0, 1] and |d_i| <= ``radius`` (normalised
    parameters u; ``scipy.optimize.lsq_linear``). Used by the single-log search and the campaign's joint fit.

    ``reduce``: the same problem on J's k x k triangle, |Q^T r0 + R d|^2 with J = Q R (reduced QR; the two differ
    by the constant |r0|^2 - |Q^T r0|^2): a campaign's stacked J has 10^5 rows and a handful of columns, and
    lsq_linear on it took 27 ms a step."""
    lo = np.maximum(-u, -radius)
    hi = np.minimum(1.0 - u, radius)
    if reduce and jac.shape[0] > jac.shape[1]:
        q, rr = np.linalg.qr(jac)
        jac, r0 = rr, q.T @ r0
    return lsq_linear(jac, -r0, bounds=(lo - 1e-12, hi + 1e-12)).x


def _offset_column(at: Callable[[float], np.ndarray], o: float) -> np.ndarray:
    """d r / d offset at ``o`` [s]: the central difference of ``at(offset)`` (a run's residual re-evaluated at an
    offset, no simulation) over +- INTERVAL_OFFSET_STEP_S."""
    ho = INTERVAL_OFFSET_STEP_S
    return (at(o + ho) - at(o - ho)) / (2.0 * ho)


def _refine_starts(u0: np.ndarray, prim: list[int], n_par: int) -> list[np.ndarray]:
    """The joint refinement's starts: the primary-only fit ``u0``, then REFINE_STARTS of each other parameter."""
    starts = [u0.copy()]
    for j in range(n_par):
        if j in prim:
            continue
        for uj in REFINE_STARTS:
            if abs(uj - u0[j]) > 0.05:
                v = u0.copy()
                v[j] = uj
                starts.append(v)
    return starts


def mass_search(
    ssr_at: Callable[[list[float]], list[float]], f0: float, q0: float, steps: Sequence[float] = MASS_SEARCH
) -> tuple[float, float]:
    """The mass factor f [-] (the simulated mass times f) that minimises the profiled SSR ``ssr_at([f, ...])`` near
    ``f0`` (whose SSR is ``q0``): the grid f0 (1 + ``steps``), then the vertex of the parabola through the best
    grid point and its two neighbours. Returns (f, SSR), (f0, q0) when nothing is lower.

    Why a search: the mass nuisance's linear column (one heavier run) cannot move a gear shift. A car 2 % lighter
    reaches its shift speeds up to 0.3 s earlier; the engine speed then differs by 100 rad/s for that long, which
    the linearised column (the shift moved by a few ms) does not resemble at all."""
    return mass_searches(lambda pts: ssr_at([f for _, f in pts]), {0: (f0, q0, steps)})[0]


def mass_searches(
    ssr_at: Callable[[list[tuple[int, float]]], list[float]], starts: dict[int, tuple[float, float, Sequence[float]]]
) -> dict[int, tuple[float, float]]:
    """:func:`mass_search` of several fits side by side: ``starts`` {fit: (f0, q0, steps)}, ``ssr_at([(fit, f),
    ...])`` their SSRs, asked for every grid in one call and every vertex in a second (two batches of runs, not two
    per fit). Returns {fit: (f, SSR)}, each as mass_search returns it."""
    grid = [(i, f0 * (1.0 + d)) for i, (f0, _, steps) in starts.items() for d in steps]
    pts: dict[int, list[tuple[float, float]]] = {i: [(f0, q0)] for i, (f0, q0, _) in starts.items()}
    for (i, f), q in zip(grid, ssr_at(grid), strict=True):
        pts[i].append((f, q))
    for p in pts.values():
        p.sort()
    vertices = [(i, fv) for i, p in pts.items() if (fv := _parabola_vertex(p)) is not None]
    for (i, fv), q in zip(vertices, ssr_at(vertices) if vertices else [], strict=True):
        pts[i].append((fv, q))
    return {i: min(p, key=lambda fq: fq[1]) for i, p in pts.items()}


def _parabola_vertex(pts: list[tuple[float, float]]) -> float | None:
    """The vertex of the parabola through the lowest of the sorted (f, SSR) points ``pts`` and its two neighbours,
    if it lies between them and not on the lowest (None otherwise)."""
    k = min(range(len(pts)), key=lambda j: pts[j][1])
    if not 0 < k < len(pts) - 1:
        return None
    (fa, qa), (fb, qb), (fc, qc) = pts[k - 1 : k + 2]
    den = (fb - fa) * (qb - qc) - (fb - fc) * (qb - qa)
    if den == 0.0:
        return None
    fv = fb - 0.5 * ((fb - fa) ** 2 * (qb - qc) - (fb - fc) ** 2 * (qb - qa)) / den
    return fv if fa < fv < fc and abs(fv - fb) > 1e-4 * fb else None


def _owns_mass(*hs: Hypothesis) -> bool:
    """Whether one of the hypotheses fits the mass itself (then it replaces the mass nuisance: the same direction,
    the two would split one mass change)."""
    return any(p.path in MASS_PATHS for h in hs for p in h.params)


def _mass_scaled(veh: Vehicle, factor: float) -> Vehicle:
    return veh if factor == 1.0 else replace(veh, body=replace(veh.body, mass=veh.body.mass * factor))


def _mass_u(factor: float) -> float:
    """The mass factor [-] as the normalised coordinate (MASS_RANGE)."""
    lo, hi = MASS_RANGE
    return (factor - lo) / (hi - lo)


def _mass_factor(u: np.ndarray | tuple) -> float:
    """The mass factor [-] of a hypothesis' normalised vector (its last coordinate; exactly 1 at the start)."""
    lo, hi = MASS_RANGE
    x = float(u[-1])
    return 1.0 if x == _mass_u(1.0) else lo + x * (hi - lo)
