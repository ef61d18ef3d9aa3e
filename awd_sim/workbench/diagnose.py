"""What is missing or wrong in the model? Hypotheses tested against a measured log, with a verdict.

:func:`diagnose`:

1. Open-loop replay of ``vehicle`` with the measured inputs; residual, nuisance terms and model-form floor as in
   :class:`awd_sim.workbench.nuisance.Evaluator` (every output signal that is not discrete or a torque, including
   x, y, yaw and signals with a small range; per-signal sensor bias and scale and a small mass change profiled out
   with their priors; normalised by noise and the floor). A rolling start's initial speed is fitted to the speed
   sensors (:func:`awd_sim.workbench.openloop.fit_initial_speed`). The log's time offset (``time_offset="auto"``)
   is estimated by cross-correlation of the motion signals on the starting model (and the profiled SSR's minimum
   over the whole range tried after the first screening step, kept if the hypotheses fit better there), kept
   FIXED while the hypotheses are fitted (a per-variant offset would absorb lag-type effects) and re-estimated on
   the best model (at most ``OFFSET_ROUNDS`` times; every kept hypothesis is then re-fitted).
2. Hypotheses: :func:`awd_sim.workbench.hypotheses.hypotheses` -- every missing (OFF) effect switched on, every
   parameter of an ON effect, and the base vehicle parameters nobody knows exactly (mass, yaw inertia, CG position
   and height, cornering stiffnesses, rolling radius, road friction, engine and rear driveline inertia, shift
   schedule). Start at the vehicle's values.
3. Screening, all hypotheses batched: one bounded Gauss-Newton step on the primary parameter (forward-difference
   Jacobian of step ``fd_step`` in normalised units u = (x - low) / (high - low), ``scipy.optimize.lsq_linear``
   with a trust radius); the ``keep_top`` best by the information criterion get ``screen_iters - 1`` more steps;
   the ``refine_top`` best missing effects with more parameters also fit those (jointly, from the primary-only fit
   and from :data:`REFINE_STARTS` of each other parameter), kept only if the criterion improves by
   ``verdict.DELTA_SIGNIFICANT`` (else the others stay at the file's values: a straight run pins a side force's
   moment, not the force and its lever arm apart).
4. Statistics and verdict: :mod:`awd_sim.workbench.verdict` (effective sample size from the residual's
   autocorrelation; consistent / confident / ambiguous / unexplained, the starting model judged against its own
   floor, a mass or radius change within :data:`NUISANCE_CLAIM` kept as the nuisance, a fit pinned at a bound
   never leading a pair nor standing alone; 95 % intervals = a statistical part inflated by N / N_eff, never
   narrower than the floor, with the time offset profiled, plus the largest shift a model-form error at the floor
   can cause). ``explained_fraction`` = 1 - SSR_h / SSR_0 is reported, not decided on.
5. ``unexplained`` (kept for the CLI's exit code) is true unless the verdict is ``confident``; the residual's
   signature (correlation of each signal's residual with vx, vx^2, ax, ay, |slip|, awd_pressure; a per-signal lag
   test, reported only if the lag is at least two samples and removes at least :data:`LAG_MIN_GAIN` of that
   signal's residual) is always computed.

Every SSR reported comes from a simulation at the reported values (never a linear prediction).
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from scipy.ndimage import maximum_filter1d
from scipy.optimize import lsq_linear

from awd_sim.conventions import OUTPUT_SIGNALS
from awd_sim.effects import CATALOGUE, Effect, EffectParam
from awd_sim.executor import Executor
from awd_sim.params import Vehicle, save_vehicle, with_effect
from awd_sim.workbench import verdict as V
from awd_sim.workbench.compare import clean_json, compare
from awd_sim.workbench.fit import Objective
from awd_sim.workbench.hypotheses import BASE_PARAMETERS, Hypothesis, hypotheses
from awd_sim.workbench.measurement import Measurement, measurement_from_table
from awd_sim.workbench.nuisance import FLOOR_FRACTION, MASS_STEP, OFFSET_SPAN_S, SCALE_PRIOR, Evaluator
from awd_sim.workbench.openloop import fit_initial_speed
from awd_sim.workbench.threads import one_blas_thread
from awd_sim.workbench.time_offset import estimate_time_offset

__all__ = [
    "EXPLAINED_THRESHOLD",
    "Candidate",
    "HypothesisResult",
    "Diagnosis",
    "candidates",
    "diagnose",
    "apply",
    "write_diagnosis",
]

EXPLAINED_THRESHOLD = 0.5
COLLINEAR_COS = 0.95
WEAK_COLUMN = 0.2
SCREEN_ITERS = 3
#: refinement starts of every non-primary parameter, in normalised units u = (x - low) / (high - low)
REFINE_STARTS = (0.25, 0.75)
#: Gauss-Newton steps of a joint refinement (they stop early when a step gains < 0.1 %): a valley that is curved
#: in the parameters (a force and its lever arm, whose product is the moment) takes more than a few
REFINE_ITERS = 8
#: smallest finite-difference step in normalised units (the step adapts to the Gauss-Newton step, up to fd_step)
FD_MIN = 0.01
OFFSET_ROUNDS = 2
OFFSET_MOVE_S = 0.0015  # [s] a re-estimated offset that moved less than this is kept
JOINT_OFFSET_ITERS = 6  # Gauss-Newton steps of _HypothesisSearch.joint_offset
JOINT_TOP = 3  # hypotheses fitted with their own time offset (_HypothesisSearch.joint_offsets) ...
JOINT_DELTA = 30.0  # ... if within this of the best criterion
STEER_EXCITED_RAD = 0.005  # a log whose |steer| never exceeds this tests no lateral-only hypothesis, unless the
#: starting model misses its lateral signals (ay, yaw_rate, vy, y, yaw) by more than their floor (a side wind)
LATERAL_SIGNALS = frozenset({"ay", "yaw_rate", "vy", "yaw", "y"})
PAIR_TOP = 4  # pairs of the PAIR_TOP best significant hypotheses are fitted together when no single one suffices
DEBUG = False
MASS_PATHS = frozenset({"body.mass"})  # hypotheses on these paths replace the mass nuisance
INTERVAL_OFFSET_STEP_S = 0.005  # [s] central-difference step of the residual's derivative by the time offset
#: [s] the model-form level of a sample is the largest |residual| within +- this (nuisance.DISCRETISATION_WINDOW_S)
MODEL_FORM_WINDOW_S = 0.15
#: a per-signal lag is reported only if it is >= 2 samples AND shifting by it removes >= this share of the
#: signal's residual sum of squares (a control run, model vs its own noisy output, gives no significant lag)
LAG_MIN_GAIN = 0.1
#: the mass nuisance's non-linear part: relative steps of the mass factor searched around the current one, for the
#: starting model and the MASS_TOP best hypotheses, MASS_ROUNDS times (each hypothesis re-fitted at its new mass)
MASS_SEARCH = (-0.03, -0.015, 0.015, 0.03)
#: the same for a hypothesis on the mass itself (its bounds are wider: a mass 8 % off is a parameter error)
MASS_SEARCH_OWN = (-0.08, -0.04, 0.04, 0.08)
MASS_TOP = 2
MASS_TOP_NEAR = 4  # at most this many hypotheses in a mass stage (MASS_TOP and the near ties)
MASS_ROUNDS = 3
MASS_MOVE = 0.001  # a searched mass factor that moved less than this is kept
#: the mass factor is the last coordinate of every hypothesis' normalised vector u: f = low + u (high - low)
MASS_RANGE = (0.88, 1.12)
#: a hypothesis on one of these base parameters is a finding only beyond +- this share of the file's value [-]:
#: within it a nuisance covers it, and if it alone brings the starting model within its floor the verdict is
#: consistent (the change reported as the nuisance's). The mass: a car loaded 3 % heavier than its file is not a
#: wrong parameter. The rolling radius: one change of every wheel speed within the sensors' scale prior is a
#: calibration matter (and a tyre's radius moves 1-2 % with its pressure, load and speed).
NUISANCE_CLAIM = {"body.mass": 0.05, "wheels.radius": SCALE_PRIOR}
BOUND_MARGIN = 1e-3  # a normalised parameter this close to 0 or 1 is at its bound (_at_bound)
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
    verdict: str = ""  # consistent | confident | ambiguous | unexplained (awd_sim.workbench.verdict)
    ambiguous: list[str] = field(default_factory=list)
    separating: str = ""
    complete: bool = False
    floor: dict[str, Any] = field(default_factory=dict)
    baseline_nuisance: dict[str, Any] = field(default_factory=dict)
    pair: dict[str, Any] = field(default_factory=dict)
    untestable: list[str] = field(default_factory=list)  # hypotheses whose observables this log does not excite
    #: confident although the starting model was within its floor: the best fits significantly better than both it
    #: and the runner-up (issue 17's "consistent; X fits significantly better")
    start_within_floor: bool = False
    #: the part that contradicts the whole vehicle's claim on its own boundary (awd_sim.workbench.part_check), or {}
    part_check: dict[str, Any] = field(default_factory=dict)

    @property
    def best(self) -> Candidate | None:
        return self.effects[0] if self.effects else None

    def to_dict(self) -> dict[str, Any]:
        return clean_json(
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
                "verdict": self.verdict,
                "ambiguous": self.ambiguous,
                "separating_manoeuvre": self.separating,
                "complete": self.complete,
                "floor": self.floor,
                "baseline_nuisance": self.baseline_nuisance,
                "pair": self.pair,
                "untestable": self.untestable,
                "start_within_floor": self.start_within_floor,
                "part_check": self.part_check,
            }
        )

    def to_json(self, indent: int | None = 2) -> str:
        return json.dumps(self.to_dict(), indent=indent, allow_nan=False)

    def _pair_lines(self, best: HypothesisResult, iv: str) -> list[str]:
        """The verdict of an applied pair: the values applied, with their intervals, then the best alone."""
        pair, nan = self.pair, (math.nan, math.nan)
        vals = "; ".join(
            f"{k} = {v:.4g} 95 % [{pair.get('intervals', {}).get(k, nan)[0]:.4g}, "
            f"{pair.get('intervals', {}).get(k, nan)[1]:.4g}]"
            for k, v in pair["values"].items()
        )
        return [
            f"verdict: CONFIDENT - {' and '.join(pair['names'])}, fitted together: {vals}",
            f"  every signal then reaches the floor (criterion {pair['criterion_gain']:.0f} better than "
            f"{best.name} alone: {best.statement()}; {iv}): apply sets both",
        ]

    def verdict_lines(self) -> list[str]:
        """The verdict for a user: what is claimed, how sure, what to do next."""
        best = self.best
        fl = self.floor
        floor = (
            f"worst signal {fl.get('worst_signal', '?')} at {fl.get('worst_signal_ratio', float('nan')):.2f}x its "
            f"floor limit; all signals {fl.get('baseline_ratio', float('nan')):.2f}x the floor, N_eff "
            f"{fl.get('n_eff_baseline', 0):.0f}"
        )
        if best is None:
            return ["verdict: no hypothesis applies to this vehicle"]
        if self.verdict == "consistent":
            within = self.baseline_nuisance.get("within_nuisance") or {}
            mass = "".join(
                f" once its {BASE_PARAMETERS[k][2]} may differ by {100 * dx:+.1f} % (within the nuisance's +-"
                f"{100 * NUISANCE_CLAIM[k]:.0f} %)"
                for k, dx in within.items()
            )
            return [f"verdict: CONSISTENT - the model is within its model-form floor ({floor}){mass}; nothing claimed"]
        if self.verdict == "confident":
            iv = "; ".join(f"{k} 95 % [{lo:.4g}, {hi:.4g}]" for k, (lo, hi) in best.interval.items())
            if self.pair.get("applied"):
                return self._pair_lines(best, iv)
            if self.complete:
                rest = "every signal is then within its floor"
            else:
                rest = (
                    "something remains above the floor"
                    + (f" (with {' + '.join(self.pair['names'])} it reaches the floor)" if self.pair else "")
                    + ": run loop"
                )
            conf = self.confirmed.get("explained_fraction")
            extra = f" (re-simulated: {100 * conf:.1f} %)" if conf is not None else ""
            lead = (
                ["  the starting model is within its floor, but this fits significantly better than it and than the "
                 f"runner-up (>= {V.DELTA_SIGNIFICANT:.0f} in the criterion)"] if self.start_within_floor else []
            )  # fmt: skip
            return [
                f"verdict: CONFIDENT - {best.statement()}; {iv}",
                f"  explains {100 * best.explained_fraction:.1f} % of the residual{extra}; {rest}",
                *lead,
            ]
        if self.verdict == "ambiguous" and self.part_check:
            return [
                f"verdict: AMBIGUOUS - the whole vehicle points to {', '.join(self.part_check['claimed'])}, but "
                f"{self.part_check['text']}: the whole-vehicle fit takes up what else differs",
                "  to separate them: diagnose --by-part (the part's own finding first, then the whole vehicle)",
            ]
        if self.verdict == "ambiguous":
            return [
                f"verdict: AMBIGUOUS - the log cannot separate {', '.join(self.ambiguous)} (each explains it "
                f"to its floor; within {V.DELTA_AMBIGUOUS:.0f} of the best criterion, or alike by physics on a log "
                "without the manoeuvre below)",
                f"  to separate them: {self.separating}",
            ]
        lines = [
            f"verdict: UNEXPLAINED - no hypothesis explains the residual ({floor}; the best, {best.name}, removes "
            f"{100 * best.excess_removed:.0f} % of the excess over the floor); no effect is forced"
        ]
        return lines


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


@dataclass
class HypothesisResult:
    """A fitted hypothesis (:mod:`awd_sim.workbench.hypotheses`): values in SI keyed by the parameter's short
    name (``paths`` maps them to dotted paths), ``uncertainty`` (the 95 % half-width / 1.96), 95 % ``interval``
    and its ``interval_parts`` (verdict module), SSR of the profiled
    residual, information criterion ``bic`` (verdict module), the nuisance estimates and the per-signal RMS."""

    hypothesis: Hypothesis
    values: dict[str, float] = field(default_factory=dict)
    uncertainty: dict[str, float] = field(default_factory=dict)
    interval: dict[str, tuple[float, float]] = field(default_factory=dict)
    #: per parameter: statistical_sd (1 sigma, offset profiled), model_form_bound (the largest shift a model-form
    #: error at the floor can cause), statistical_sd_offset_fixed; interval = value +- (1.96 sd + bound)
    interval_parts: dict[str, dict[str, float]] = field(default_factory=dict)
    fitted: tuple[str, ...] = ()
    ssr: float = math.inf
    bic: float = math.inf
    explained_fraction: float = 0.0
    excess_removed: float = 0.0
    nuisance: dict[str, Any] = field(default_factory=dict)
    rms: dict[str, float] = field(default_factory=dict)
    refined: bool = False
    windows: list[dict[str, float]] = field(default_factory=list)
    n_params: int = 0
    #: the mass nuisance's searched part: this hypothesis was simulated at the vehicle's mass times this [-]
    mass_factor: float = 1.0

    @property
    def name(self) -> str:
        return self.hypothesis.name

    @property
    def kind(self) -> str:
        return self.hypothesis.kind

    @property
    def was_enabled(self) -> bool:
        return self.hypothesis.switch_on is None

    @property
    def params(self) -> tuple[str, ...]:
        return tuple(p.short for p in self.hypothesis.params)

    @property
    def paths(self) -> dict[str, str]:
        return {p.short: p.path for p in self.hypothesis.params}

    @property
    def effect(self) -> Effect:
        """The catalogue effect, or for a vehicle parameter an Effect-shaped record of it (name, unit, bounds)."""
        h = self.hypothesis
        head = h.name.split(".")[0]
        if head in CATALOGUE:
            return CATALOGUE[head]
        p = h.params[0]
        return Effect(
            name=h.name, summary=f"vehicle parameter: {h.text}", equation=f"{p.path} [{p.unit}]",
            signature="", params=(EffectParam(p.short, p.unit, p.low, p.high, p.nominal, h.text),),
            signals=h.observables,
        )  # fmt: skip

    def k(self) -> int:
        return len(self.fitted) + self.hypothesis.k_structure

    def vehicle(self, base: Vehicle, values: dict[str, float] | None = None) -> Vehicle:
        """``base`` with this hypothesis applied at its fitted values (nuisance terms are not applied)."""
        vals = self.values if values is None else values
        return self.hypothesis.vehicle(base, [vals[p.short] for p in self.hypothesis.params])

    def statement(self) -> str:
        h = self.hypothesis
        nominal = {p.path: p.nominal for p in h.params}
        return h.describe({p.path: self.values[p.short] for p in h.params}, nominal)

    def to_dict(self) -> dict[str, Any]:
        e = self.effect
        return {
            "name": self.name,
            "kind": self.kind,
            "statement": self.statement(),
            "explained_fraction": self.explained_fraction,
            "excess_removed": self.excess_removed,
            "parameters": dict(self.values),
            "paths": self.paths,
            "uncertainty": dict(self.uncertainty),
            "interval95": {k: list(v) for k, v in self.interval.items()},
            "interval_parts": self.interval_parts,
            "fitted_parameters": list(self.fitted),
            "units": {p.short: p.unit for p in self.hypothesis.params},
            "start": {p.short: p.nominal for p in self.hypothesis.params},
            "was_enabled": self.was_enabled,
            "bic": self.bic,
            "ssr": self.ssr,
            "refined": self.refined,
            "nuisance": self.nuisance,
            "rms_per_signal": self.rms,
            "summary": e.summary,
            "equation": e.equation,
            "signature": e.signature,
            "signals": list(self.hypothesis.observables),
            "windows": self.windows,
        }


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


def _other_offset_fits_better(ev: Any, caches: list[dict], new_offset: Callable[[float], None]) -> bool:
    """After the first screening step at the cross-correlation offset: the offset minimising the starting model's
    profiled SSR over the whole range (``ev.global_offset``), if it is more than OFFSET_SPAN_S away, is tried too;
    every simulation made so far (all hypotheses, start values and steps) is re-evaluated there, and the offset at
    which the best of them fits better is kept (``new_offset`` moves to it). Whether it moved.

    Both estimates can be misled by what the starting model lacks: a launch without its converter correlates well
    and has its SSR minimum 0.5 s early; a kick-down tip-in without the shift's torque phase correlates best 0.33 s
    late while its SSR minimum is near the truth. The hypotheses tell them apart: one of them fits at the right
    offset."""

    here = ev.time_offset
    alt = ev.global_offset(ev.obj.base_table)
    if abs(alt - here) <= OFFSET_SPAN_S:
        return False
    q_here = min(e.ssr for c in caches for e in c.values())
    new_offset(alt)
    q_alt = min(e.ssr for c in caches for e in c.values())
    if DEBUG:
        print("other offset", here, q_here, "->", alt, q_alt)
    if q_alt < q_here:
        return True
    new_offset(here)
    return False


def mass_search(
    ssr_at: Callable[[list[float]], list[float]], f0: float, q0: float, steps: Sequence[float] = MASS_SEARCH
) -> tuple[float, float]:
    """The mass factor f [-] (the simulated mass times f) that minimises the profiled SSR ``ssr_at([f, ...])`` near
    ``f0`` (whose SSR is ``q0``): the grid f0 (1 + ``steps``), then the vertex of the parabola through the best
    grid point and its two neighbours. Returns (f, SSR), (f0, q0) when nothing is lower.

    Why a search: the mass nuisance's linear column (one heavier run) cannot move a gear shift. A car 2 % lighter
    reaches its shift speeds up to 0.3 s earlier; the engine speed then differs by 100 rad/s for that long, which
    the linearised column (the shift moved by a few ms) does not resemble at all."""
    fs = [f0 * (1.0 + d) for d in steps]
    pts = sorted([(f0, q0), *zip(fs, ssr_at(fs), strict=True)])
    k = min(range(len(pts)), key=lambda j: pts[j][1])
    if 0 < k < len(pts) - 1:
        (fa, qa), (fb, qb), (fc, qc) = pts[k - 1 : k + 2]
        den = (fb - fa) * (qb - qc) - (fb - fc) * (qb - qa)
        if den != 0.0:
            fv = fb - 0.5 * ((fb - fa) ** 2 * (qb - qc) - (fb - fc) ** 2 * (qb - qa)) / den
            if fa < fv < fc and abs(fv - fb) > 1e-4 * fb:
                pts.append((fv, ssr_at([fv])[0]))
    return min(pts, key=lambda fq: fq[1])


def _at_bound(r: HypothesisResult) -> bool:
    """Whether the hypothesis' primary parameter was fitted at (within :data:`BOUND_MARGIN` of the range of) one
    of its bounds."""
    if not r.hypothesis.params:
        return False
    p = r.hypothesis.params[0]
    u = p.to_u(r.values[p.short])
    return not BOUND_MARGIN < u < 1.0 - BOUND_MARGIN


def _offset_column(at: Callable[[float], np.ndarray], o: float) -> np.ndarray:
    """d r / d offset at ``o`` [s]: the central difference of ``at(offset)`` (a run's residual re-evaluated at an
    offset, no simulation) over +- INTERVAL_OFFSET_STEP_S."""
    ho = INTERVAL_OFFSET_STEP_S
    return (at(o + ho) - at(o - ho)) / (2.0 * ho)


def _pair_gain(lead: HypothesisResult, partner: HypothesisResult, ssr: float, nv: int, n_eff: float) -> float:
    """How much lower the information criterion of ``lead`` and ``partner`` fitted together (SSR ``ssr``, their
    primaries and structures counted) is than ``lead``'s alone."""
    k_pair = 2 + lead.hypothesis.k_structure + partner.hypothesis.k_structure
    return lead.bic - V.information_criterion(ssr, nv, n_eff, k_pair)


def _within_nuisance(r: HypothesisResult) -> float | None:
    """The relative change [-] of a base parameter fitted within :data:`NUISANCE_CLAIM` of its file value (a
    nuisance, not a finding), else None."""
    p = r.hypothesis.params[0] if r.hypothesis.params else None
    if p is None or p.path not in NUISANCE_CLAIM or r.hypothesis.switch_on or p.nominal == 0:
        return None
    rel = r.values[p.short] / p.nominal - 1.0
    return rel if abs(rel) <= NUISANCE_CLAIM[p.path] else None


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


def bounded_step(jac: np.ndarray, r0: np.ndarray, u: np.ndarray, radius: float) -> np.ndarray:
    """The Gauss-Newton step d minimising |r0 + J d|^2 with u + d in [0, 1] and |d_i| <= ``radius`` (normalised
    parameters u; ``scipy.optimize.lsq_linear``). Used by the single-log search and the campaign's joint fit."""
    lo = np.maximum(-u, -radius)
    hi = np.minimum(1.0 - u, radius)
    return lsq_linear(jac, -r0, bounds=(lo - 1e-12, hi + 1e-12)).x


def evaluator_for(
    meas: Measurement, vehicle: Vehicle, *, lowpass_hz: float = 5.0, time_offset: float | str | None = "auto",
    processes: int | None = 2, floor_fraction: float | None = None, floor: str = "model-form",
) -> Evaluator:  # fmt: skip
    """The :class:`Evaluator` a diagnosis of ``meas`` uses (module doc, step 1): ``floor`` "model-form" or "noise"."""
    ff = FLOOR_FRACTION if floor_fraction is None else floor_fraction
    return Evaluator(
        meas, vehicle, lowpass_hz=lowpass_hz, time_offset=time_offset, processes=processes, floor_fraction=ff,
        noise_only=floor == "noise",
    )  # fmt: skip


def _testable_on(ev: Evaluator, meas: Measurement) -> Callable[[Hypothesis], bool]:
    """Whether a hypothesis is testable on this log: it has an observable in the log; a lateral-only one needs
    steering."""
    steer = meas.table["steer"].to_numpy(dtype=float) if "steer" in meas.table.columns else np.zeros(1)
    steered = bool(np.nanmax(np.abs(steer)) > STEER_EXCITED_RAD) if np.isfinite(steer).any() else False
    # lateral motion the starting model misses counts as excitation too: a side force on a straight run moves
    # ay, yaw_rate, vy, y and yaw without any steering, and a lateral-only hypothesis is what can explain it
    lateral_floor = {c: v for c, v in ev.per_signal_floor(ev.base.r).items() if c in LATERAL_SIGNALS}
    steered = steered or not V.signals_within(lateral_floor)[0]

    def testable(h: Hypothesis) -> bool:
        obs = set(h.observables) & set(ev.signals)
        if h.observables and not obs:
            return False
        return steered or not obs or not obs <= LATERAL_SIGNALS

    return testable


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


class _HypothesisSearch:
    """The fits of every testable hypothesis on one log, stage by stage (module doc, steps 1-3): each one's
    :class:`_Fit`, the starting model's searched mass (``base_factor``, its run ``base_sim``), the stage reported
    to ``progress`` and the starting model's N_eff (``n_eff0``, the information criterion's while searching)."""

    def __init__(
        self,
        ev: Evaluator,
        meas: Measurement,
        vehicle: Vehicle,
        effects: Sequence[str] | None,
        *,
        fd_step: float,
        auto_offset: bool,
        progress: Callable[[str, int], None] | None,
    ) -> None:
        self.ev, self.vehicle, self.fd_step = ev, vehicle, fd_step
        self.auto_offset, self.progress = auto_offset, progress
        self.stage = "starting model"
        all_hyps = hypotheses(vehicle, effects)
        testable = _testable_on(ev, meas)
        self.hyps = [h for h in all_hyps if testable(h)]
        self.untestable = [h.name for h in all_hyps if h not in self.hyps]
        self.fits = [
            _Fit(h, np.array([p.to_u(p.nominal) for p in h.params] + [_mass_u(1.0)]), [0] if h.params else [],
                 fd_step, _owns_mass(h))
            for h in self.hyps
        ]  # fmt: skip
        # the mass nuisance's searched part (mass_search): the starting model's factor here, each hypothesis' in u
        self.base_factor, self.base_sim = 1.0, ev.obj.base_table
        self.nv = ev.n_valid
        self.n_eff0 = ev.n_eff(ev.base.r)
        self.refined: set[int] = set()
        self.top: list[int] = []

    # -- simulations and their evaluations ------------------------------------------------------------------------
    def tick(self) -> None:
        if self.progress is not None:
            self.progress(self.stage, self.ev.n_sims)

    def evl(self, i: int, sim: pd.DataFrame | None, u: np.ndarray | tuple, offset: float | None = None):
        return self.ev.evaluate(sim, offset=offset, mass=not self.fits[i].own_mass, mass_offset=_mass_factor(u) - 1.0)

    def build(self, i: int, u: np.ndarray) -> Vehicle:
        h = self.hyps[i]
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

    def new_offset(self, offset: float) -> None:
        self.ev.set_time_offset(offset)
        self.evaluate_base()
        for i, f in enumerate(self.fits):
            for k, sim in f.sims.items():
                f.cache[k] = self.evl(i, sim, k)

    def run(self, jobs: list[tuple[int, np.ndarray]]) -> None:
        uniq: dict[tuple, tuple[int, np.ndarray]] = {}
        for i, u in jobs:
            f = self.fits[i]
            if _key(u) not in f.cache and _key(u) in f.sims:  # simulated, its evaluation dropped (widen_floor)
                f.cache[_key(u)] = self.evl(i, f.sims[_key(u)], u)
            if _key(u) not in f.cache:
                uniq.setdefault((i, _key(u)), (i, u))
        items = list(uniq.values())
        if not items:
            return
        vehs = [self.build(i, u) for i, u in items]
        for (i, u), sim in zip(items, self.ev.simulate(vehs), strict=True):
            self.fits[i].cache[_key(u)] = self.evl(i, sim, u)
            self.fits[i].sims[_key(u)] = sim
        self.tick()

    def ev_of(self, i: int, u: np.ndarray):
        return self.fits[i].cache[_key(u)]

    def ic(self, i: int) -> float:
        """Hypothesis i's information criterion at its best point, with the starting model's N_eff."""
        f = self.fits[i]
        return V.information_criterion(self.final(i).ssr, self.nv, self.n_eff0, len(f.live) + f.h.k_structure)

    # -- Gauss-Newton ---------------------------------------------------------------------------------------------
    def gn(self, idx: list[int], iters: int, central: bool = False) -> None:
        """Bounded Gauss-Newton steps (forward-difference Jacobian, trust radius) on the live parameters.

        ``central``: the first step of a one-parameter hypothesis uses both neighbours u +- h (central
        difference; the better neighbour is a candidate too): a grade or a clutch threshold makes the residual
        one-sided, where a forward difference points the wrong way."""
        fits = self.fits
        active = [i for i in idx if fits[i].live]
        for it in range(iters):
            if not active:
                return
            fds = {i: _fd(fits[i].u, fits[i].live, fits[i].fdh) for i in active}
            back = self._backward_points(active, fds) if central and it == 0 else {}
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
        caches = [f.cache for f in self.fits]
        if self.auto_offset and self.hyps and _other_offset_fits_better(self.ev, caches, self.new_offset):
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
        joint Gauss-Newton step from there cannot reach a basin the others have to move far for."""
        for i in idx:
            f = self.fits[i]
            n_par = len(f.h.params)
            if n_par < 2 or len(f.live) == n_par:
                continue
            saved = (f.u.copy(), list(f.live), f.radius)
            before = self.ic(i)
            prim = list(f.live)
            best: tuple[float, np.ndarray] | None = None
            for k, start in enumerate(_refine_starts(saved[0], prim, n_par)):
                f.u = start.copy()
                f.live, f.radius = prim, 0.5 if k > 0 else 0.3  # the primary converged at this start first
                f.fdh = self.fd_step if k > 0 else f.fdh
                self.run([(i, f.u)])
                self.gn([i], REFINE_ITERS // 2, central=k > 0)
                if k == 0 and self.ic(i) < before:  # the primary alone, converged: the reference
                    saved, before = (f.u.copy(), list(prim), f.radius), self.ic(i)
                f.live = list(range(n_par))
                f.radius = 0.3
                self.gn([i], REFINE_ITERS)
                q = self.ic(i)
                if DEBUG:
                    print("refine", f.h.name, k, start, f.u, q, self.ev_of(i, f.u).ssr)
                if best is None or q < best[0]:
                    best = (q, f.u.copy())
            if best is None or before - best[0] < V.DELTA_SIGNIFICANT:  # the others freed only on strong evidence
                f.u, f.live, f.radius = saved
            else:
                f.u, f.live, f.radius = best[1], list(range(n_par)), 0.3
            self.refined.add(i)

    def search_mass(self, i: int) -> bool:
        """mass_search for hypothesis i at its fit (the last coordinate of u; for a hypothesis on the mass, its
        mass parameter scaled); whether it moved."""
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

        def ssr_at(fs: list[float]) -> list[float]:
            self.run([(i, at(factor)) for factor in fs])
            return [self.ev_of(i, at(factor)).ssr for factor in fs]

        factor, _ = mass_search(ssr_at, 1.0, self.ev_of(i, u0).ssr, MASS_SEARCH if j is None else MASS_SEARCH_OWN)
        if abs(factor - 1.0) < MASS_MOVE:
            return False
        f.u = at(factor)
        return True

    def mass_stage(self, rounds: int) -> None:
        """search_mass for the MASS_TOP best hypotheses and those within DELTA_SIGNIFICANT of the best (up to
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
            for i in lead_m:
                if k == 0 or fits[i].own_mass:
                    self.search_mass(i)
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

    def final(self, i: int) -> Any:
        """Hypothesis i's evaluation for the verdict: at its own offset when it has one (joint_offsets), else at
        the global one."""
        f = self.fits[i]
        if f.offset is None or f.offset == self.ev.time_offset:
            return self.ev_of(i, f.u)
        if f.own is None or f.own[0] != _key(f.u):
            f.own = (_key(f.u), self.evl(i, f.sims[_key(f.u)], f.u, offset=f.offset))
        return f.own[1]

    def _refit(self, screen_iters: int, refine_top: int) -> None:
        """The starting model's offset was far off (its residual, not the lag, set it): the fits made there are
        re-done at the new offset, the refined ones from their start again (primary first)."""
        self.stage = "re-fitting"
        for i in self.refined:
            f = self.fits[i]
            f.u = np.array([p.to_u(p.nominal) for p in f.h.params] + [f.u[-1]])
            f.live, f.radius, f.fdh = [0], 0.5, self.fd_step
        self.run([(i, self.fits[i].u) for i in self.refined])
        self.gn(sorted(self.refined), 1, central=True)
        self.gn(self.top, max(screen_iters - 1, 1))
        self.refine(sorted(self.top, key=self.ic)[:refine_top])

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
                f.cache, f.own = {}, None
            self.run([(i, f.u) for i, f in enumerate(self.fits)])  # re-evaluated from their runs, not re-simulated
            self.n_eff0 = self.ev.n_eff(self.ev.base.r)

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
    level = np.maximum(1.0, maximum_filter1d(left, size=2 * win + 1, axis=1)).ravel()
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


@dataclass
class _Verdict:
    """The verdict on the fitted hypotheses (module doc, step 4); ``ordered`` best first."""

    ordered: list[HypothesisResult]
    best: HypothesisResult | None
    verdict: str
    ambiguous: list[HypothesisResult]
    pair: dict[str, Any]
    complete: bool
    #: the base parameter and its relative change [-] within NUISANCE_CLAIM that made the starting model consistent
    within: dict[str, float]
    #: confident although the starting model is within its floor (the best leads start and runner-up significantly)
    start_within_floor: bool = False


def _judge(
    s: _HypothesisSearch, results: list[HypothesisResult], ordered: list[HypothesisResult], ic0: float, n_eff: float,
    base_ok: bool, suspect: Callable[[Hypothesis], bool] = lambda h: False,
    separable: Callable[[set[str]], bool] = lambda fam: True,
) -> _Verdict:  # fmt: skip
    """consistent / confident / ambiguous / unexplained from the single fits (``ordered``, re-ordered when a pair's
    lead is not the best alone) and, when no single one reaches the floor, from pairs. ``suspect(h)``: whether
    ``h`` lives in a part that fails on its own measured boundary (not claimed when the start is within its floor).
    ``separable(families)``: whether the log holds the manoeuvre that separates a pair alike by physics."""
    ev = s.ev

    def reaches(r_vec: np.ndarray) -> bool:
        return V.signals_within(ev.per_signal_floor(r_vec), V.COMPLETE_FACTOR)[0]

    resid = {results[i].name: s.final(i).r for i in range(len(s.hyps))}
    significant = [r for r in ordered if ic0 - r.bic >= V.DELTA_SIGNIFICANT and _within_nuisance(r) is None]
    explaining = [r for r in significant if reaches(resid[r.name])]
    best = ordered[0] if ordered else None
    pair: dict[str, Any] = {}
    within: dict[str, float] = {}
    start_within = False
    if not base_ok and best is not None and _within_nuisance(best) is not None:
        if V.signals_within(ev.per_signal_floor(resid[best.name]))[0]:
            base_ok, within = True, {best.hypothesis.params[0].path: _within_nuisance(best)}
    if base_ok:
        verdict, ambiguous = "consistent", []
        start_within = _leads_within_floor(ordered, significant, best) and not suspect(best.hypothesis)
        verdict = "confident" if start_within else verdict
    elif explaining and explaining[0] is best:
        # a best fit pinned at its bound wants a value outside its range: it may stand in for another effect, so
        # the ambiguous set is counted from the best fit inside its range
        ref = next((r for r in explaining if not _at_bound(r)), best) if _at_bound(best) else best
        ambiguous = [r for r in explaining if r is best or r.bic - ref.bic < V.DELTA_AMBIGUOUS]
        ambiguous += [r for r in explaining if r not in ambiguous and not separable({best.name, r.name})]
        verdict = "ambiguous" if len(ambiguous) > 1 else "confident"
    else:
        # no single hypothesis reaches the floor: do two together? a pair that does is confident and applied whole
        # (its lead alone, fitted without the other, compensates for it)
        s.stage = "pairs"
        pair = _pairs(ev, s.vehicle, significant[:PAIR_TOP], fd_step=s.fd_step, tick=s.tick)
        # a member whose fit alone is pinned at a bound (a car 25 % heavier standing in for tyres that saturate)
        # does not lead the pair: it compensates for what the other one explains
        leads = [r for r in ordered if pair and r.name in pair["names"] and not _at_bound(r)]
        if pair and reaches(pair.pop("r")) and leads:
            lead_r = leads[0]
            if lead_r is not best:
                ordered.remove(lead_r)
                ordered.insert(0, lead_r)
            best = lead_r
            verdict, ambiguous = "confident", []
            partner = next(r for r in results if r.name in pair["names"] and r is not lead_r)
            gain = _pair_gain(lead_r, partner, pair["ssr"], s.nv, n_eff)
            if gain >= V.DELTA_SIGNIFICANT:
                pair.update(applied=True, criterion_gain=gain)
        else:
            verdict, ambiguous = "unexplained", []
    pair.pop("r", None)
    complete = False
    if best is not None:
        complete = V.signals_within(ev.per_signal_floor(resid[best.name]))[0]
    if verdict == "confident" and not complete and not pair:
        pair = _anchored_pair(s, best, [r for r in significant if r is not best], results, n_eff, reaches)
    return _Verdict(ordered, best, verdict, ambiguous, pair, complete, within, start_within)


def _interval_holds_start(r: HypothesisResult) -> bool:
    """Whether the 95 % interval of a fitted parameter of ``r`` holds that parameter's starting value."""
    start = {p.short: p.nominal for p in r.hypothesis.params}
    return any(lo <= start[k] <= hi for k, (lo, hi) in r.interval.items() if k in start)


def _in_failing_part(meas: Measurement, vehicle: Vehicle, h: Hypothesis) -> bool:
    """Whether ``h`` lives in a part that fails on its own measured boundary (awd_sim.workbench.hierarchy): its
    model form is then in doubt, and a residual within the whole vehicle's floor is no evidence for its parameter
    (truthsim's rolling control: a converter capacity 1.22 for a lock-up law that is not the truth's)."""
    from awd_sim.workbench.hierarchy import compare_subsystems
    from awd_sim.workbench.part_diagnosis import belongs
    from awd_sim.workbench.subsystems import SUBSYSTEMS

    parts = tuple(sub.name for sub in SUBSYSTEMS if sub.level != "system")
    rows = compare_subsystems(meas, vehicle, names=parts)
    return any(r.status == "failing" and belongs(h, r.subsystem) for r in rows)


#: a change claimed although the starting model is within its floor must exceed this many model-form bounds
WITHIN_FLOOR_MODEL_FORM = 2.0


def _beyond_model_form(r: HypothesisResult) -> bool:
    """Whether every fitted parameter of ``r`` moved from its start by more than WITHIN_FLOOR_MODEL_FORM times its
    model-form bound (the largest shift a model-form error at the floor can cause): a starting model within its
    floor leaves a residual at the model-form level, which a change of that size explains as well as the truth."""
    start = {p.short: p.nominal for p in r.hypothesis.params}
    for k, parts in r.interval_parts.items():
        if k in start and abs(r.values[k] - start[k]) <= WITHIN_FLOOR_MODEL_FORM * parts.get("model_form_bound", 0.0):
            return False
    return True


def _leads_within_floor(
    ordered: list[HypothesisResult], significant: list[HypothesisResult], best: HypothesisResult | None
) -> bool:
    """Whether, although the starting model is within its floor, the best hypothesis fits significantly better
    than both the starting model and the runner-up (issue 17: "consistent" must not discard a clear hit such as a
    drag coefficient 30 ahead in the criterion): it is then claimed, and the diagnosis says the start was within
    its floor. Not for a fit pinned at its bound or a nuisance-sized base parameter change, nor for a change of a
    parameter the model has whose 95 % interval holds its starting value (the data do not show a change) or that
    is within WITHIN_FLOOR_MODEL_FORM model-form bounds of it."""
    if best is None or not significant or significant[0] is not best or _at_bound(best):
        return False
    if best.was_enabled and (_interval_holds_start(best) or not _beyond_model_form(best)):
        return False
    runner = next((r for r in ordered if r is not best), None)
    return runner is None or runner.bic - best.bic >= V.DELTA_SIGNIFICANT


def _anchored_pair(
    s: _HypothesisSearch, best: HypothesisResult, others: list[HypothesisResult], results: list[HypothesisResult],
    n_eff: float, reaches: Callable[[np.ndarray], bool],
) -> dict[str, Any]:  # fmt: skip
    """A second effect at once? the best with each other significant one: a pair that reaches the floor and beats
    the best alone by DELTA_SIGNIFICANT is applied whole (the best alone, fitted without the other, compensates for
    it: a return spring too strong for a missing lag). The applied pair, or {}."""
    s.stage = "pairs"
    found = _pairs(s.ev, s.vehicle, [best, *others[: PAIR_TOP - 1]], fd_step=s.fd_step, tick=s.tick,
                   anchored=True)  # fmt: skip
    if found:
        partner = next(r for r in results if r.name == found["names"][1])
        gain = _pair_gain(best, partner, found["ssr"], s.nv, n_eff)
        if DEBUG:
            print("anchored pair", found["names"], found["values"], best.bic, best.bic - gain, reaches(found["r"]))
        if gain >= V.DELTA_SIGNIFICANT and reaches(found.pop("r")):
            return {**found, "applied": True, "criterion_gain": gain}
    return {}


def _confirmed(ev: Evaluator, meas: Measurement, vehicle: Vehicle, best: HypothesisResult, q0: float) -> dict:
    """The confident hypothesis re-simulated at its values: its explained fraction and per-signal comparison."""
    sim_best = ev.simulate([_mass_scaled(best.vehicle(vehicle), best.mass_factor)])[0]
    if sim_best is None:
        return {}
    e = ev.evaluate(sim_best, mass=not _owns_mass(best.hypothesis), mass_offset=best.mass_factor - 1.0)
    cmp = compare(meas, sim_best, time_offset=ev.time_offset)
    return {
        "effect": best.name,
        "time_offset": ev.time_offset,
        "explained_fraction": 1.0 - e.ssr / q0 if q0 > 0 else 0.0,
        "signals": cmp.to_dict()["signals"],
    }


@one_blas_thread
def diagnose(
    measured: pd.DataFrame | Measurement,
    vehicle: Vehicle,
    *,
    effects: Sequence[str] | None = None,
    refine_top: int = 3,
    fd_step: float = 0.04,
    threshold: float = EXPLAINED_THRESHOLD,
    processes: int | Executor | None = 2,
    lowpass_hz: float = 5.0,
    time_offset: float | str | None = "auto",
    screen_iters: int = SCREEN_ITERS,
    keep_top: int = 8,
    floor_fraction: float | None = None,
    floor: str = "model-form",
    progress: Callable[[str, int], None] | None = None,
    **_ignored: Any,
) -> Diagnosis:
    """Test every hypothesis about ``vehicle`` against ``measured`` and give a verdict (module doc).

    ``effects``: only the hypotheses with these names or effects (``hypotheses(..., only=)``).
    ``floor``: ``"model-form"`` (default, :mod:`awd_sim.workbench.nuisance`) or ``"noise"`` (no model-form floor:
    only for a self-consistency check, where the log was made by this very model at these steps).
    ``progress(stage, n_simulations)`` is called after every batch of simulations."""
    t_start = time.perf_counter()
    meas = measured if isinstance(measured, Measurement) else measurement_from_table(measured)
    if effects is not None:
        unknown = [n for n in effects if n.split(".")[0] not in CATALOGUE and n not in BASE_PARAMETERS]
        if unknown:
            raise KeyError(f"unknown effects {unknown}; the catalogue has {sorted(CATALOGUE)}")
    ff = FLOOR_FRACTION if floor_fraction is None else floor_fraction
    ev = evaluator_for(meas, vehicle, lowpass_hz=lowpass_hz, time_offset=time_offset, processes=processes,
                       floor_fraction=ff, floor=floor)  # fmt: skip
    s = _HypothesisSearch(
        ev, meas, vehicle, effects, fd_step=fd_step, auto_offset=time_offset == "auto", progress=progress
    )
    v0_logged = ev.obj.scenario.initial_speed
    s.fit_start(meas)  # initial speed, time offset and mass of the starting model
    s.screen(keep_top, screen_iters)
    s.stage = "refining"
    s.refine(sorted(s.top, key=s.ic)[:refine_top])
    # -- the mass nuisance of the leading hypotheses, searched by simulation (each re-fitted at its mass), before
    # the time offset is re-estimated on the best of them: a shift that a wrong mass puts 0.1 s late biases it
    s.mass_stage(MASS_ROUNDS)
    s.reestimate_offset(screen_iters, refine_top)
    s.joint_offsets()
    # the starting model is judged against its own floor: widened by a hypothesis' events (widen_floor), it would
    # cover the very shift where the missing effect acts
    base_within = V.signals_within(ev.per_signal_floor(ev.base.r))
    s.widen_floor()
    return _diagnosis(s, meas, base_within, threshold=threshold, refine_top=refine_top, floor_fraction=ff,
                      v0_logged=v0_logged, t_start=t_start)  # fmt: skip


def _diagnosis(
    s: _HypothesisSearch, meas: Measurement, base_within: tuple, *, threshold: float, refine_top: int,
    floor_fraction: float, v0_logged: float, t_start: float,
) -> Diagnosis:  # fmt: skip
    """Statistics, intervals, verdict and confirmation of the finished search: the Diagnosis."""
    ev, nv = s.ev, s.nv
    s.stage = "verdict"
    q0 = ev.base.ssr
    ib = min(range(len(s.hyps)), key=s.ic) if s.hyps else None
    n_eff = ev.n_eff(s.final(ib).r) if ib is not None else s.n_eff0
    _, base_ratio, base_limit = V.floor_test(q0, nv, s.n_eff0)
    base_ok, base_worst, base_worst_ratio = base_within
    ic0 = V.information_criterion(q0, nv, n_eff, 0)
    results = s.results(q0, n_eff)
    rank = sorted(range(len(s.hyps)), key=lambda i: (results[i].bic, -results[i].explained_fraction))
    s.intervals(results, rank[: max(refine_top, 3)])
    out = _judge(s, results, [results[i] for i in rank], ic0, n_eff, base_ok,
                 suspect=lambda h: _in_failing_part(meas, s.vehicle, h),
                 separable=lambda names: V.separable_on(names, meas.table))  # fmt: skip
    contradiction = _part_contradiction(meas, s.vehicle, out, results)
    best = out.best
    s.stage = "confirming"
    s.tick()
    base_cmp = compare(meas, ev.obj.base_table, time_offset=ev.time_offset)
    confirmed = _confirmed(ev, meas, s.vehicle, best, q0) if best is not None and out.verdict == "confident" else {}
    signature = residual_signature(ev.obj, ev.obj.base_table, meas.table)
    names = [r.name for r in out.ambiguous]
    return Diagnosis(
        signals=base_cmp.to_dict()["signals"],
        time_offset=ev.time_offset,
        effects=out.ordered,
        unexplained=out.verdict != "confident",
        threshold=threshold,
        baseline_ssr=q0,
        used_signals=list(ev.signals),
        residual_signature=signature,
        confirmed=confirmed,
        n_simulations=ev.n_sims,
        wall_time_s=time.perf_counter() - t_start,
        verdict=out.verdict,
        ambiguous=names,
        separating=V.separating(names) if len(names) > 1 else "",
        complete=out.complete,
        floor={
            "baseline_ratio": base_ratio, "limit": base_limit, "worst_signal": base_worst,
            "worst_signal_ratio": base_worst_ratio, "n_valid": nv, "n_eff_baseline": s.n_eff0,
            "n_eff": n_eff, "best_ratio": (best.ssr / nv) if best is not None else None,
            "sigma": dict(ev.sigma), "floor_fraction": floor_fraction,
        },
        baseline_nuisance={
            "mass_change": ev.base.mass, "bias": ev.base.bias, "scale": ev.base.scale,
            "initial_speed": {"logged_mps": v0_logged, "fitted_mps": ev.obj.scenario.initial_speed},
            "mass_change_within_nuisance": out.within.get("body.mass"),
            "within_nuisance": out.within,
        },  # fmt: skip
        pair=out.pair,
        untestable=s.untestable,
        start_within_floor=out.start_within_floor,
        part_check=contradiction,
    )  # fmt: skip


def _part_contradiction(meas: Measurement, vehicle: Vehicle, out: _Verdict, results: list[HypothesisResult]) -> dict:
    """A confident claim whose part, on its own boundary, is explained by something else (part_check): the
    verdict becomes ambiguous between the claim and the part's finding (``out`` changed in place); the part's
    finding, or {}."""
    from awd_sim.workbench.part_check import part_contradiction

    if out.verdict != "confident" or out.best is None:
        return {}
    claimed = list(out.pair["names"]) if out.pair.get("applied") else [out.best.name]
    found = part_contradiction(meas, vehicle, claimed)
    if found:
        named = [out.best, *[r for r in results if r.name in found["found"] and r is not out.best]]
        out.verdict, out.ambiguous, out.start_within_floor = "ambiguous", named, False
        out.pair = {}
    return found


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
        if a.hypothesis.switch_on and a.hypothesis.switch_on == b.hypothesis.switch_on:
            continue
        if a.name.split(".")[0] == b.name.split(".")[0]:
            continue
        owned = [(0, p) for p in a.hypothesis.params[:1]] + [(1, p) for p in b.hypothesis.params[:1]]
        pa = [p for _, p in owned]
        if not pa:
            continue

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


def apply(
    diagnosis: Diagnosis, vehicle: Vehicle, rank: int = 0, path: str | Path | None = None, *, force: bool = False
) -> Vehicle:
    """``vehicle`` with hypothesis ``rank`` (0 = best) applied at its fitted values; saved to ``path`` if given.

    Raises ValueError when the verdict is not ``confident`` and ``force`` is false (nothing confident to apply;
    the message says so without naming ``force``, since the CLI shows it: its way round is ``--rank N``),
    or when ``rank`` is not a hypothesis' rank.
    """
    if not diagnosis.effects:
        raise ValueError("apply: the diagnosis has no candidate hypothesis")
    if not 0 <= rank < len(diagnosis.effects):
        raise ValueError(f"apply: rank {rank} out of range; the diagnosis has ranks 0..{len(diagnosis.effects) - 1}")
    if diagnosis.unexplained and not force:
        what = diagnosis.verdict or "unexplained"
        raise ValueError(
            f"apply: the diagnosis is {what}, not confident (unexplained by a single hypothesis; best "
            f"{diagnosis.effects[0].name!r})"
        )
    new = diagnosis.effects[rank].vehicle(vehicle)
    if rank == 0 and diagnosis.pair.get("applied"):  # the best and its partner, both at the pair's values
        new = vehicle
        for name in diagnosis.pair["names"]:
            r = next(r for r in diagnosis.effects if r.name == name)
            new = r.vehicle(new, diagnosis.pair["parameters"][name])
    if path is not None:
        save_vehicle(new, path)
    return new


def write_diagnosis(diagnosis: Diagnosis, path: str | Path) -> Path:
    """Write ``diagnosis.to_json()`` to ``path`` (parent directories created)."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(diagnosis.to_json() + "\n")
    return p
