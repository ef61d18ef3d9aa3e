"""Which catalogue effect explains the difference between a measured log and the model?

:func:`diagnose` (objective and optimiser: :mod:`awd_sim.workbench.fit`):

1. Open-loop replay of ``vehicle`` with the measured inputs; residuals as in ``Objective`` (normalised,
   low-passed, excited output signals). The log's time offset (``time_offset="auto"``) is estimated ONCE by
   cross-correlating the motion signals (vx, ax, ay, yaw_rate; never awd_pressure, so a hydraulic dead time is
   not absorbed) of the starting model and kept FIXED while the candidates are fitted (a per-variant offset
   would absorb lag-type effects).
2. Candidates: every catalogue effect applicable to the powertrain that is OFF (switched on, its parameters
   fitted) and every ON effect with parameters (its parameters refitted). Start: the vehicle's values (for an
   OFF effect the catalogue defaults, unless the file sets others).
3. Screening, all candidates batched together: only the effect's PRIMARY parameter (``Effect.primary_param``;
   parameters that act as one product, C_d A rho, cannot be split by any log) is fitted by up to
   ``screen_iters`` bounded Gauss-Newton steps (forward-difference Jacobian of step ``fd_step`` in normalised
   units u = (x - low) / (high - low), bounds = the catalogue range, ``scipy.optimize.lsq_linear`` with a trust
   radius that shrinks after a step that did not lower the SSR).
4. The ``refine_top`` best (by BIC) are refined by ``scipy.optimize.least_squares`` (trf, bounds); then the
   effect's other parameters that influence the residual and are neither collinear with the fitted ones
   (|cos| > ``COLLINEAR_COS``) nor weak (column norm < ``WEAK_COLUMN`` of the strongest) are added and kept
   only if the BIC pays for them. The offset is then re-estimated (same motion signals) on the best refined
   model; if it moved by more than half a sample, every candidate is re-scored at the new fixed offset and the
   top ones refitted (at most ``OFFSET_ROUNDS`` times): the first estimate is biased by the very model error
   being diagnosed (more drag: later shifts). Every figure reported is from a simulation at the reported values
   (never a linear prediction).
5. Score: ``explained_fraction`` = 1 - SSR_fit / SSR_baseline; ranking by BIC = n ln(SSR/N) + k ln n
   (k = fitted parameters + 1 if the effect had to be switched on; n = N 2 f_c / f_s, the independent samples
   in the low-pass band), best first. Uncertainty: :func:`awd_sim.workbench.fit.covariance`.
6. ``unexplained`` is true when the best candidate explains less than ``threshold`` (default
   :data:`EXPLAINED_THRESHOLD` = 0.5, i.e. half of the residual); the diagnosis then shows the residual's
   signature (correlation of each signal's residual with vx, vx^2, ax, ay, |slip|, awd_pressure; a
   cross-correlation lag test per signal, reported only if the lag is at least two samples and shifting by it
   removes at least :data:`LAG_MIN_GAIN` of that signal's residual) instead of forcing an effect.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from scipy.optimize import lsq_linear

from awd_sim.conventions import OUTPUT_SIGNALS
from awd_sim.effects import CATALOGUE, Effect
from awd_sim.params import Vehicle, save_vehicle, with_effect
from awd_sim.workbench.compare import _clean, compare
from awd_sim.workbench.fit import Objective, covariance, least_squares_fd
from awd_sim.workbench.measurement import Measurement, measurement_from_table
from awd_sim.workbench.time_offset import estimate_time_offset

__all__ = ["EXPLAINED_THRESHOLD", "Candidate", "Diagnosis", "candidates", "diagnose", "apply", "write_diagnosis"]

EXPLAINED_THRESHOLD = 0.5
COLLINEAR_COS = 0.95
WEAK_COLUMN = 0.2
SCREEN_ITERS = 3
OFFSET_ROUNDS = 3
DEBUG = False
#: a per-signal lag is reported only if it is >= 2 samples AND shifting by it removes >= this share of the
#: signal's residual sum of squares (a control run, model vs its own noisy output, gives no significant lag)
LAG_MIN_GAIN = 0.1
#: residual-signature regressors: measured signals (mean |.| over all *slip* signals for "slip")
_REGRESSORS = ("vx", "vx^2", "ax", "ay", "slip", "awd_pressure")


@dataclass
class Candidate:
    """One effect hypothesis and, after :func:`diagnose`, its fitted result (parameters in SI units)."""

    name: str
    params: tuple[str, ...]
    was_enabled: bool
    start: dict[str, float]
    values: dict[str, float] = field(default_factory=dict)
    uncertainty: dict[str, float] = field(default_factory=dict)
    fitted: tuple[str, ...] = ()
    ssr: float = math.inf
    explained_fraction: float = 0.0
    bic: float = math.inf
    refined: bool = False
    windows: list[dict[str, float]] = field(default_factory=list)

    @property
    def effect(self) -> Effect:
        return CATALOGUE[self.name]

    def vehicle(self, base: Vehicle, values: dict[str, float] | None = None) -> Vehicle:
        return with_effect(base, self.name, True, **(self.values if values is None else values))

    def to_dict(self) -> dict[str, Any]:
        e = self.effect
        return {
            "name": self.name,
            "explained_fraction": self.explained_fraction,
            "parameters": dict(self.values),
            "uncertainty": dict(self.uncertainty),
            "fitted_parameters": list(self.fitted),
            "units": {p.name: p.unit for p in e.params},
            "start": dict(self.start),
            "was_enabled": self.was_enabled,
            "bic": self.bic,
            "ssr": self.ssr,
            "refined": self.refined,
            "summary": e.summary,
            "equation": e.equation,
            "signature": e.signature,
            "signals": list(e.signals),
            "windows": self.windows,
        }


@dataclass
class Diagnosis:
    """Result of :func:`diagnose`; ``effects`` best first."""

    signals: dict[str, Any]
    time_offset: float
    effects: list[Candidate]
    unexplained: bool
    threshold: float
    baseline_ssr: float
    used_signals: list[str]
    residual_signature: dict[str, Any]
    confirmed: dict[str, Any]
    n_simulations: int
    wall_time_s: float = 0.0

    @property
    def best(self) -> Candidate | None:
        return self.effects[0] if self.effects else None

    def to_dict(self) -> dict[str, Any]:
        return _clean(
            {
                "signals": self.signals,
                "time_offset": self.time_offset,
                "effects": [c.to_dict() for c in self.effects],
                "unexplained": self.unexplained,
                "explained_threshold": self.threshold,
                "baseline_ssr": self.baseline_ssr,
                "used_signals": self.used_signals,
                "residual_signature": self.residual_signature,
                "confirmed": self.confirmed,
                "n_simulations": self.n_simulations,
                "wall_time_s": self.wall_time_s,
            }
        )

    def to_json(self, indent: int | None = 2) -> str:
        return json.dumps(self.to_dict(), indent=indent, allow_nan=False)


def candidates(vehicle: Vehicle, effects: Sequence[str] | None = None) -> list[Candidate]:
    """The hypotheses for ``vehicle`` (module doc, step 2), optionally restricted to ``effects``."""
    names = list(effects) if effects is not None else list(CATALOGUE)
    unknown = [n for n in names if n not in CATALOGUE]
    if unknown:
        raise KeyError(f"unknown effects {unknown}; the catalogue has {sorted(CATALOGUE)}")
    out = []
    for n in names:
        e = CATALOGUE[n]
        if vehicle.powertrain_type not in e.applies_to:
            continue
        on = vehicle.on(n)
        if on and not e.params:
            continue
        start = {p.name: float(vehicle.value(n, p.name)) for p in e.params}
        out.append(Candidate(n, tuple(p.name for p in e.params), on, start))
    return out


def _u(c: Candidate, values: dict[str, float]) -> np.ndarray:
    e = c.effect
    return np.array([(values[p] - e.param(p).low) / (e.param(p).high - e.param(p).low) for p in c.params])


def _x(c: Candidate, u: np.ndarray) -> dict[str, float]:
    e = c.effect
    return {
        p: e.param(p).low + float(min(max(ui, 0.0), 1.0)) * (e.param(p).high - e.param(p).low)
        for p, ui in zip(c.params, u, strict=True)
    }


def _key(u: np.ndarray) -> tuple:
    return tuple(np.round(np.asarray(u, dtype=float), 10))


def _fd_points(u: np.ndarray, live: Sequence[int], step: float) -> list[tuple[int, float, np.ndarray]]:
    pts = []
    for i in live:
        h = step if u[i] + step <= 1.0 else -step
        v = u.copy()
        v[i] += h
        pts.append((i, h, v))
    return pts


def _windows(obj: Objective, r0: np.ndarray, r1: np.ndarray, width_s: float = 1.0, top: int = 3) -> list[dict]:
    """Time windows where the candidate reduces the residual most (share of the total reduction)."""
    n = obj.t.size
    gain = np.zeros(n)
    for i in range(len(obj.signals)):
        a, b = r0[i * n : (i + 1) * n], r1[i * n : (i + 1) * n]
        gain += a * a - b * b
    total = float(gain.sum())
    if total <= 0:
        return []
    w = max(1, int(round(width_s / obj.dt)))
    bins = [(float(gain[k : k + w].sum()), k) for k in range(0, n, w)]
    bins.sort(reverse=True)
    return [
        {"t_start": float(obj.t[k]), "t_end": float(obj.t[min(k + w, n) - 1]), "share": g / total}
        for g, k in bins[:top]
        if g > 0
    ]


def _lag_gain(t: np.ndarray, measured: np.ndarray, simulated: np.ndarray, lag: float) -> float:
    """Fraction of the residual's sum of squares removed by shifting the simulation by ``lag`` [s]
    (measured(t) ~ simulated(t - lag)); 0 when it does not help."""
    shifted = np.interp(t - lag, t, simulated, left=np.nan, right=np.nan)
    ok = np.isfinite(measured) & np.isfinite(simulated) & np.isfinite(shifted)
    if ok.sum() < 10:
        return 0.0
    s0 = float(np.sum((measured[ok] - simulated[ok]) ** 2))
    s1 = float(np.sum((measured[ok] - shifted[ok]) ** 2))
    return max(0.0, 1.0 - s1 / s0) if s0 > 0 else 0.0


def residual_signature(obj: Objective, sim: pd.DataFrame, measured: pd.DataFrame) -> dict[str, Any]:
    """Correlation of each used signal's residual (measured - simulated) with the regressors, and a lag test."""
    al = obj.aligned(sim)
    reg: dict[str, np.ndarray] = {}
    tab = measured
    if "vx" in tab:
        reg["vx"] = tab["vx"].to_numpy(dtype=float)
        reg["vx^2"] = reg["vx"] ** 2
    for c in ("ax", "ay", "awd_pressure"):
        if c in tab:
            reg[c] = tab[c].to_numpy(dtype=float)
    slips = [c for c in OUTPUT_SIGNALS if "slip" in c and c in tab]
    if slips:
        reg["slip"] = np.nanmean(np.abs(tab[slips].to_numpy(dtype=float)), axis=1)
    corr: dict[str, dict[str, float]] = {}
    lags: dict[str, float] = {}
    gains: dict[str, float] = {}
    strongest: list[tuple[float, str, str]] = []
    for c in obj.signals:
        e = tab[c].to_numpy(dtype=float) - al[c]
        row = {}
        for name, x in reg.items():
            ok = np.isfinite(e) & np.isfinite(x) & obj.moving
            if ok.sum() > 10 and np.std(x[ok]) > 0 and np.std(e[ok]) > 0:
                row[name] = float(np.corrcoef(e[ok], x[ok])[0, 1])
                strongest.append((abs(row[name]), c, name))
        corr[c] = row
        sim_c = pd.DataFrame({"t": obj.t, c: al[c]})
        try:
            est = estimate_time_offset(tab[["t", c]], sim_c, [c], max_offset_s=0.3)
            lags[c] = est.offset
        except ValueError:
            continue
        gains[c] = _lag_gain(obj.t, tab[c].to_numpy(dtype=float), al[c], est.offset)
    strongest.sort(reverse=True)
    delayed = {c: lag for c, lag in lags.items() if abs(lag) >= 2.0 * obj.dt and gains.get(c, 0.0) >= LAG_MIN_GAIN}
    return {
        "correlation": corr,
        "lag_s": lags,
        "delayed_signals": delayed,
        "lag_residual_gain": gains,
        "strongest": [{"signal": c, "regressor": n, "r": corr[c][n]} for _, c, n in strongest[:5]],
    }


def _columns(
    r0: np.ndarray, pts: list[tuple[int, float, np.ndarray]], rs: list[np.ndarray], kept: list[np.ndarray]
) -> list[tuple[int, np.ndarray]]:
    """FD columns (index, column) that influence the residual and are not collinear with ``kept`` or each other."""
    out: list[tuple[int, np.ndarray]] = []
    ref = max(float(np.linalg.norm(r0)), 1e-12)
    for (j, h, _), r in zip(pts, rs, strict=True):
        col = (r - r0) / h
        nrm = float(np.linalg.norm(col))
        if nrm <= 1e-9 * ref:
            continue
        others = kept + [k for _, k in out]
        if any(abs(float(col @ k)) / (nrm * float(np.linalg.norm(k))) > COLLINEAR_COS for k in others):
            continue
        out.append((j, col))
    return out


def diagnose(
    measured: pd.DataFrame | Measurement,
    vehicle: Vehicle,
    *,
    effects: Sequence[str] | None = None,
    refine_top: int = 2,
    max_nfev: int = 5,
    fd_step: float = 0.05,
    threshold: float = EXPLAINED_THRESHOLD,
    processes: int | None = 2,
    lowpass_hz: float = 5.0,
    time_offset: float | str | None = "auto",
    screen_iters: int = SCREEN_ITERS,
    progress: Callable[[str, int], None] | None = None,
) -> Diagnosis:
    """Rank the catalogue effects by how much of the measured-vs-model residual they explain (module doc).

    ``progress(stage, n_simulations)`` is called after every batch of simulations (stage: screening, refining,
    time offset, confirming)."""
    stage = ["screening"]

    def tick() -> None:
        if progress is not None:
            progress(stage[0], obj.n_sims)

    import time

    t_start = time.perf_counter()
    meas = measured if isinstance(measured, Measurement) else measurement_from_table(measured)
    obj = Objective(
        meas, vehicle, lowpass_hz=lowpass_hz, time_offset=time_offset, processes=processes, profile_offset=False
    )
    r_base = obj.base_residual
    ssr0 = float(r_base @ r_base)
    cands = candidates(vehicle, effects)
    caches: list[dict[tuple, np.ndarray]] = [{} for _ in cands]

    def run(jobs: list[tuple[int, np.ndarray]]) -> None:
        uniq: dict[tuple, tuple[int, np.ndarray]] = {}
        for i, u in jobs:
            if _key(u) not in caches[i]:
                uniq.setdefault((i, _key(u)), (i, u))
        items = list(uniq.values())
        res = obj.residuals([cands[i].vehicle(vehicle, _x(cands[i], u)) for i, u in items])
        for (i, u), r in zip(items, res, strict=True):
            caches[i][_key(u)] = r
        tick()

    def res(i: int, u: np.ndarray) -> np.ndarray:
        return caches[i][_key(u)]

    def ssr(i: int, u: np.ndarray) -> float:
        r = res(i, u)
        return float(r @ r)

    # -- screening: primary parameter of every candidate, a few bounded Gauss-Newton steps, batched ---------------
    u_best = [_u(c, c.start) for c in cands]
    for i, c in enumerate(cands):
        if c.was_enabled:
            caches[i][_key(u_best[i])] = r_base
    prim = [[c.params.index(c.effect.primary_param)] if c.params else [] for c in cands]
    lives: list[list[int]] = [[] for _ in cands]
    jacs: list[np.ndarray] = [np.zeros((r_base.size, 0)) for _ in cands]
    radius = [0.5] * len(cands)
    active = [i for i in range(len(cands)) if prim[i]]
    for _ in range(max(screen_iters, 1)):
        if not active:
            break
        fds = {i: _fd_points(u_best[i], prim[i], fd_step) for i in active}
        run([(i, u_best[i]) for i in active] + [(i, v) for i in active for _, _, v in fds[i]])
        steps: dict[int, np.ndarray] = {}
        for i in active:
            r0 = res(i, u_best[i])
            cols = _columns(r0, fds[i], [res(i, v) for _, _, v in fds[i]], [])
            if not cols:
                continue
            lives[i] = [j for j, _ in cols]
            jacs[i] = np.column_stack([k for _, k in cols])
            ui = u_best[i][lives[i]]
            lo = np.maximum(-ui, -radius[i])
            hi = np.minimum(1.0 - ui, radius[i])
            step = lsq_linear(jacs[i], -r0, bounds=(lo - 1e-12, hi + 1e-12)).x
            if np.max(np.abs(step)) < 1e-4:
                continue
            u1 = u_best[i].copy()
            u1[lives[i]] = np.clip(ui + step, 0.0, 1.0)
            steps[i] = u1
        run(list(steps.items()))
        nxt = []
        for i, u1 in steps.items():
            s0, s1 = ssr(i, u_best[i]), ssr(i, u1)
            if s1 < s0:
                u_best[i] = u1
                if s0 - s1 > 1e-3 * s0:
                    nxt.append(i)
            else:
                radius[i] = 0.25 * float(np.max(np.abs(u1 - u_best[i])))
                if radius[i] > 1e-3:
                    nxt.append(i)
        active = nxt

    def k_of(i: int) -> int:
        return len(lives[i]) + (0 if cands[i].was_enabled else 1)

    def bic(i: int, u: np.ndarray) -> float:
        return obj.bic(res(i, u), k_of(i))

    # -- refinement of the most promising: nonlinear bounded fit; secondary parameters only if the BIC pays ------
    def refine(i: int, secondary: bool) -> None:
        cands[i].refined = True
        u_best[i], jacs[i] = _refine(i, lives[i], u_best[i], run, res, fd_step, max_nfev)
        others = [j for j in range(len(cands[i].params)) if j not in lives[i]]
        if not secondary or not others:
            return
        pts = _fd_points(u_best[i], others, fd_step)
        run([(i, v) for _, _, v in pts])
        r0 = res(i, u_best[i])
        extra = _columns(r0, pts, [res(i, v) for _, _, v in pts], [jacs[i][:, a] for a in range(jacs[i].shape[1])])
        strongest = float(np.max(np.linalg.norm(jacs[i], axis=0)))
        extra = [(j, k) for j, k in extra if float(np.linalg.norm(k)) >= WEAK_COLUMN * strongest]
        if not extra:
            return
        live2 = sorted(lives[i] + [j for j, _ in extra])
        u2, jac2 = _refine(i, live2, u_best[i], run, res, fd_step, max_nfev)
        if obj.bic(res(i, u2), len(live2) + (0 if cands[i].was_enabled else 1)) < bic(i, u_best[i]):
            u_best[i], jacs[i], lives[i] = u2, jac2, live2

    order = sorted(range(len(cands)), key=lambda i: bic(i, u_best[i]))
    top = [i for i in order[:refine_top] if lives[i] and ssr(i, u_best[i]) < ssr0]
    stage[0] = "refining"
    for i in top:
        refine(i, secondary=True)
    # -- time offset re-estimated on the best refined model (motion signals only), all candidates re-scored ----
    stage[0] = "time offset"
    for _ in range(OFFSET_ROUNDS if time_offset == "auto" and top else 0):
        b = min(top, key=lambda i: bic(i, u_best[i]))
        sim_b = obj.simulate([cands[b].vehicle(vehicle, _x(cands[b], u_best[b]))])[0]
        if sim_b is None:
            break
        new_offset = obj.offset_for(sim_b)
        if abs(new_offset - obj.time_offset) < 0.5 * obj.dt:
            break
        obj.set_time_offset(new_offset)
        r_base = obj.base_residual
        ssr0 = float(r_base @ r_base)
        for cache in caches:
            cache.clear()
        run([(i, u_best[i]) for i in range(len(cands))])
        for i in top:
            refine(i, secondary=False)

    for i, c in enumerate(cands):
        u = u_best[i]
        r = res(i, u)
        c.values = _x(c, u)
        c.fitted = tuple(c.params[j] for j in lives[i])
        c.ssr, c.bic = float(r @ r), bic(i, u)
        c.explained_fraction = 1.0 - c.ssr / ssr0 if ssr0 > 0 else 0.0
        cov = covariance(r, jacs[i], len(lives[i])) if lives[i] else np.zeros((0, 0))
        e = c.effect
        c.uncertainty = {
            c.params[j]: float(math.sqrt(cov[a, a]) * (e.param(c.params[j]).high - e.param(c.params[j]).low))
            for a, j in enumerate(lives[i])
        }
        c.windows = _windows(obj, r_base, r) if c.explained_fraction > 0 else []
    cands.sort(key=lambda c: (c.bic, -c.explained_fraction))
    best = cands[0] if cands else None
    unexplained = best is None or best.explained_fraction < threshold
    stage[0] = "confirming"
    tick()
    base_cmp = compare(meas, obj.base_table, time_offset=obj.time_offset)
    confirmed: dict[str, Any] = {}
    if best is not None and not unexplained:
        sim_best = obj.simulate([best.vehicle(vehicle)])[0]
        if sim_best is not None:
            r_conf = obj.residual(sim_best)
            cmp = compare(meas, sim_best, time_offset=obj.time_offset)
            confirmed = {
                "effect": best.name,
                "time_offset": obj.time_offset,
                "explained_fraction": 1.0 - float(r_conf @ r_conf) / ssr0 if ssr0 > 0 else 0.0,
                "signals": cmp.to_dict()["signals"],
            }
    signature = residual_signature(obj, obj.base_table, meas.table)
    return Diagnosis(
        signals=base_cmp.to_dict()["signals"],
        time_offset=obj.time_offset,
        effects=cands,
        unexplained=unexplained,
        threshold=threshold,
        baseline_ssr=ssr0,
        used_signals=list(obj.signals),
        residual_signature=signature,
        confirmed=confirmed,
        n_simulations=obj.n_sims,
        wall_time_s=time.perf_counter() - t_start,
    )


def _refine(
    i: int,
    live: list[int],
    u0: np.ndarray,
    run: Callable[[list[tuple[int, np.ndarray]]], None],
    res: Callable[[int, np.ndarray], np.ndarray],
    fd_step: float,
    max_nfev: int,
) -> tuple[np.ndarray, np.ndarray]:
    """Bounded nonlinear least squares of candidate ``i`` over the parameter indices ``live`` from ``u0``;
    returns the better of the start and the result, and the Jacobian there."""

    def full(sub: np.ndarray) -> np.ndarray:
        u = u0.copy()
        u[live] = sub
        return u

    def evaluate(subs: list[np.ndarray]) -> list[np.ndarray]:
        us = [full(s) for s in subs]
        run([(i, u) for u in us])
        return [res(i, u) for u in us]

    out = least_squares_fd(evaluate, u0[live], fd_step=fd_step, max_nfev=max_nfev, cache={})
    r0 = res(i, u0)
    if float(out.r @ out.r) < float(r0 @ r0):
        return full(out.u), out.jac
    pts = _fd_points(u0, live, fd_step)
    run([(i, v) for _, _, v in pts])
    return u0, np.column_stack([(res(i, v) - r0) / h for _, h, v in pts])


def apply(
    diagnosis: Diagnosis, vehicle: Vehicle, rank: int = 0, path: str | Path | None = None, *, force: bool = False
) -> Vehicle:
    """``vehicle`` with candidate ``rank`` (0 = best) switched on at its fitted values; saved to ``path`` if given.

    Raises ValueError when the diagnosis is ``unexplained`` and ``force`` is false (nothing confident to apply),
    or when ``rank`` is not a candidate's rank.
    """
    if not diagnosis.effects:
        raise ValueError("apply: the diagnosis has no candidate effect")
    if not 0 <= rank < len(diagnosis.effects):
        raise ValueError(f"apply: rank {rank} out of range; the diagnosis has ranks 0..{len(diagnosis.effects) - 1}")
    if diagnosis.unexplained and not force:
        raise ValueError(
            f"apply: the diagnosis is unexplained (best candidate {diagnosis.effects[0].name!r} explains "
            f"{diagnosis.effects[0].explained_fraction:.0%} < {diagnosis.threshold:.0%}); pass force=True"
        )
    new = diagnosis.effects[rank].vehicle(vehicle)
    if path is not None:
        save_vehicle(new, path)
    return new


def write_diagnosis(diagnosis: Diagnosis, path: str | Path) -> Path:
    """Write ``diagnosis.to_json()`` to ``path`` (parent directories created)."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(diagnosis.to_json() + "\n")
    return p
