"""What a diagnosis returns: the fitted hypotheses (:class:`HypothesisResult`, :class:`Candidate`)
and the :class:`Diagnosis` with its verdict lines."""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from awd_sim.effects import CATALOGUE, Effect, EffectParam
from awd_sim.params import Vehicle, with_effect
from awd_sim.workbench import verdict as V
from awd_sim.workbench.diagnosis.constants import (
    NUISANCE_CLAIM,
)
from awd_sim.workbench.estimators.hypotheses import BASE_PARAMETERS, Hypothesis
from awd_sim.workbench.residual.compare import clean_json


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
    #: the part that contradicts the whole vehicle's claim on its own boundary (diagnosis.part_check), or {}
    part_check: dict[str, Any] = field(default_factory=dict)
    #: the stages the stopping rule skipped (diagnosis.stopping), each with its bound: {"pairs": 5.7}
    stopped: dict[str, float] = field(default_factory=dict)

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
                "stopped": self.stopped,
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
                f" once its {BASE_PARAMETERS[k][2]} may differ by {100 * dx:+.1f} % (within its tolerance, +-"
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
        if self.verdict == "unexplained" and self.part_check:
            return [
                f"verdict: UNEXPLAINED - the whole vehicle points to {', '.join(self.part_check['claimed'])}, but "
                f"{self.part_check['text']}: the whole-vehicle fit takes up something else; no effect is forced",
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
                f"to its floor; within {V.DELTA_AMBIGUOUS:.0f} of the best criterion, predicting the same to a tenth "
                "of the floor, or alike by physics on a log without the manoeuvre below)",
                f"  to separate them: {self.separating}",
            ]
        if fl.get("baseline_ratio", math.inf) > 1.0:
            removes = f"{100 * best.excess_removed:.0f} % of the excess over the floor"
        else:  # the total is within the floor, so there is no excess over it to share: one signal is above
            removes = (f"{100 * best.explained_fraction:.0f} % of the residual; the total is within the floor, "
                       f"the excess is on single signals, the worst {fl.get('worst_signal', '?')}")  # fmt: skip
        lines = [
            f"verdict: UNEXPLAINED - no hypothesis explains the residual ({floor}; the best, {best.name}, removes "
            f"{removes}); no effect is forced"
        ]
        if self.pair.get("refused"):
            ivs = "; ".join(f"{k} 95 % [{lo:.4g}, {hi:.4g}]" for k, (lo, hi) in self.pair.get("intervals", {}).items())
            lines.append(f"  {' and '.join(self.pair['names'])} together reach the floor ({ivs}), but "
                         f"{self.pair['refused']}: the log does not show that change")  # fmt: skip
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


@dataclass
class HypothesisResult:
    """A fitted hypothesis (:mod:`awd_sim.workbench.estimators.hypotheses`): values in SI keyed by the parameter's short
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
