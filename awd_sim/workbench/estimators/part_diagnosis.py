"""Diagnosis per part: each hypothesis fitted and judged in the smallest isolated replay that contains it (issue 17).

A hypothesis lives in a part (:attr:`awd_sim.workbench.replay.subsystems.Subsystem.effects` / ``params``: a hydraulic
lag in the hydraulics, a converter capacity in the powertrain, a cornering stiffness in the lateral chassis). In that
part's replay every input is measured, so what the fit finds is about that part alone: a powertrain whose shift
law differs from the truth's cannot pull a hydraulic lag, and a tyre error cannot hide in a mass change.

:func:`diagnose_part` fits every hypothesis of one failing part (all its parameters at once, e.g. the lag's time
constant *and* dead time, bounded, in [0, 1]-scaled units, ``scipy.optimize.least_squares`` with finite
differences) to the part's floor-normalised residual (:func:`awd_sim.workbench.replay.hierarchy.floor_ratio`, sensor
scale and bias profiled; no channel latency: a part's inputs and outputs share the logger's clock, and a latency
free in the fit would take the part's own dead time; the input nuisance, e.g. the powertrain's carrier-speed
scale, held at the starting model's), and judges (each fit re-judged with the hierarchy's latency profile):

* a hypothesis **explains** the part when after its fit every output is within ``FLOOR_OK`` floors;
* **confident**: one explains, and it leads every other that explains by at least ``DELTA_SIGNIFICANT`` in
  N_eff ln(SSR_other / SSR_best) (N_eff of the best's residual,
  :func:`awd_sim.workbench.estimators.fit.effective_samples`, summed over the outputs) -- the criterion of the
  whole-vehicle verdict (:mod:`awd_sim.workbench.verdict`);
* **ambiguous**: several explain within that lead (the set is named); **unexplained**: none explains (a model-form
  error of the part that no hypothesis covers: its outputs are then kept out of the whole-vehicle diagnosis);
* a lead must carry over (issue 17, 5): the best is confident only if, fitted on either half of the log, it
  predicts the other half better than the start, and better than the runner-up that explains the part too
  (fitted on the same half); when it does not beat the runner-up there, the part is **ambiguous** between the two
  (CommonRoad's CG-position log with the tyre's camber force, full length: C_r leads the CG position by 13.6 on
  the whole log, but fitted on the second half the CG position predicts the first as well, gains 8.2 and -0.1);
* **consistent** too when the best that explains is a base parameter changed within its tolerance (the rule of
  the whole-vehicle verdict, diagnosis.rules.tolerated: a cornering stiffness within 10 %), and such a change is
  never a finding (CommonRoad's yaw-inertia log: its lateral part took C_r +2.8 % for the yaw inertia).

Two parameters of one effect at once: the best fit is refitted together with each of the next ``PAIR_TRY``
hypotheses of the part that are parameters of the same effect; the pair replaces it when it leads it by
``DELTA_SIGNIFICANT`` plus the BIC price of the extra parameters, ln(N_eff) each, and predicts the half of the log
it was not fitted on better than the best alone (a hydraulic lag 0.10 s with a dead time 0.04 s: the time constant
alone takes 0.121 s, the dead time alone 0.064 s).

A part **within its floors** (``FLOOR_OK``) is diagnosed too, more strictly: a hypothesis must bring every output
within ``FLOOR_TIGHT`` floors (the start was above it), lead the start by ``DELTA_SIGNIFICANT`` and pass the
held-out check; otherwise the verdict is **consistent** (its hypotheses stay in the whole-vehicle search). On the
23 truthsim logs the only parts this claims are the ones whose truth differs there (the lateral part of a tyre
relaxation log and of a cornering-stiffness log, the hydraulics of a lag + dead time log); a powertrain whose
shift law differs from the truth's, within 2 floors, takes an engine inertia to 1.9-2.0 floors, never to 1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd
from scipy.optimize import least_squares

from awd_sim.params import Vehicle
from awd_sim.simulation import SimulationError
from awd_sim.workbench.estimators.fit import effective_samples
from awd_sim.workbench.estimators.hypotheses import Hypothesis, hypotheses
from awd_sim.workbench.replay.hierarchy import FLOOR_OK, NOT_ON_FLOOR, SubsystemResult, floor_ratio, floors_at
from awd_sim.workbench.replay.subsystems import Subsystem, replay_subsystem
from awd_sim.workbench.residual.measurement import Measurement
from awd_sim.workbench.verdict import DELTA_SIGNIFICANT

__all__ = [
    "PartFit",
    "PartVerdict",
    "diagnose_part",
    "part_hypotheses",
    "belongs",
    "joint",
    "fit_in_part",
    "FLOOR_TIGHT",
]

MAX_NFEV = {"hydraulics": 40, "clutch_pack": 30, "powertrain_in_gear": 16, "powertrain": 16, "lateral": 10}
DIFF_STEP = 0.02  # finite-difference step in the [0, 1]-scaled parameters
#: a part within FLOOR_OK floors is claimed only for a fix that brings every output within this many floors
FLOOR_TIGHT = 1.0
PAIR_TRY = 2  # hypotheses after the best that are refitted together with it


def joint(a: Hypothesis, b: Hypothesis) -> Hypothesis | None:
    """``a`` and ``b`` as one hypothesis (every parameter of both fitted together), or None when each switches a
    different effect on."""
    if a.switch_on and b.switch_on and a.switch_on != b.switch_on:
        return None
    obs = tuple(dict.fromkeys((*a.observables, *b.observables)))
    return Hypothesis(f"{a.name} + {b.name}", a.kind, (*a.params, *b.params), a.switch_on or b.switch_on, obs,
                      f"{a.text} and {b.text}")  # fmt: skip


def belongs(h: Hypothesis, sub: Subsystem) -> bool:
    """Whether hypothesis ``h`` lives in part ``sub`` (its effect or parameter path is one of the part's)."""
    return h.name in sub.params or h.name.split(".")[0] in sub.effects


def part_hypotheses(sub: Subsystem, vehicle: Vehicle) -> list[Hypothesis]:
    """The hypotheses of ``vehicle`` that live in ``sub`` (every parameter of each fitted together)."""
    return [h for h in hypotheses(vehicle) if belongs(h, sub)]


@dataclass
class PartFit:
    """One hypothesis fitted in its part: values [SI] by parameter path, SSR, the worst floor ratio after the fit,
    N_eff of the residual, and whether the fit ran."""

    hypothesis: Hypothesis
    values: dict[str, float]
    ssr: float
    worst: float
    n_eff: float
    at_bound: list[str] = field(default_factory=list)
    failed: bool = False

    def to_dict(self) -> dict[str, Any]:
        return {"hypothesis": self.hypothesis.name, "values": self.values, "ssr": self.ssr, "worst_floor": self.worst,
                "n_eff": self.n_eff, "at_bound": self.at_bound, "failed": self.failed}  # fmt: skip


@dataclass
class PartVerdict:
    """The verdict of one failing part: ``verdict`` confident | ambiguous | unexplained, the fits best first, the
    ambiguous set, and the starting model's SSR and worst floor ratio."""

    subsystem: Subsystem
    verdict: str
    fits: list[PartFit]
    ambiguous: list[str]
    start_ssr: float
    start_worst: float
    #: the best fit's held-out gains [criterion units], one per fold (fitted on one half of the log, judged on the
    #: other); empty when no hypothesis explains the part
    held_out: list[float] = field(default_factory=list)
    held_out_hypothesis: str = ""
    #: the hypothesis the whole vehicle confidently prefers among the part's claim and its runners-up (the claim
    #: then not confirmed at system level: diagnose_hierarchy), else ""
    system_pick: str = ""
    #: the best's held-out gains against the runner-up that explains the part too, fitted on the same half (one per
    #: fold; a fold <= 0 made the part ambiguous between the two); empty when it was not judged
    rival_gains: list[float] = field(default_factory=list)

    @property
    def best(self) -> PartFit | None:
        return self.fits[0] if self.fits else None

    def text(self) -> str:
        name = self.subsystem.name
        if self.verdict == "confident" and self.best is not None:
            vals = ", ".join(f"{p.split('.')[-1]} = {v:.4g}" for p, v in self.best.values.items())
            return f"{name}: CONFIDENT - {self.best.hypothesis.name} ({vals}); {self.start_worst:.1f} -> " \
                   f"{self.best.worst:.1f} floors"  # fmt: skip
        if self.verdict == "ambiguous" and self.system_pick:
            return (f"{name}: AMBIGUOUS - the part points to {self.ambiguous[0]}, the whole log to "
                    f"{self.system_pick} (the system-level run does not confirm the part's finding)")  # fmt: skip
        if self.verdict == "ambiguous" and self.rival_gains:
            gains = ", ".join(f"{g:.1f}" for g in self.rival_gains)
            return (f"{name}: AMBIGUOUS - {{{', '.join(self.ambiguous)}}}: {self.ambiguous[0]} fits better but, "
                    f"fitted on either half of the log, does not predict the other half better than "
                    f"{self.ambiguous[1]} (gains {gains})")  # fmt: skip
        if self.verdict == "ambiguous":
            return f"{name}: AMBIGUOUS - {{{', '.join(self.ambiguous)}}} explain it alike"
        if self.verdict == "consistent":
            return f"{name}: consistent ({self.start_worst:.1f} floors); no hypothesis of this part brings it within " \
                   f"{FLOOR_TIGHT:g} floor and predicts both halves of the log better"  # fmt: skip
        if self.held_out:
            gains = ", ".join(f"{g:.1f}" for g in self.held_out)
            return (f"{name}: UNEXPLAINED - {self.held_out_hypothesis} brings it within {FLOOR_OK:g} floors but "
                    f"does not predict a half of the log it was not fitted on better than the start "
                    f"(gains {gains})")  # fmt: skip
        return f"{name}: UNEXPLAINED - no hypothesis of this part brings it within {FLOOR_OK:g} floors " \
               f"(best {self.best.hypothesis.name + f' {self.best.worst:.1f}' if self.best else 'none'})"  # fmt: skip

    def to_dict(self) -> dict[str, Any]:
        return {"subsystem": self.subsystem.name, "verdict": self.verdict, "ambiguous": self.ambiguous,
                "start_ssr": self.start_ssr, "start_worst_floor": self.start_worst,
                "fits": [f.to_dict() for f in self.fits], "held_out_gains": self.held_out,
                "held_out_hypothesis": self.held_out_hypothesis, "system_pick": self.system_pick,
                "rival_held_out_gains": self.rival_gains}  # fmt: skip


def _residuals(tab: pd.DataFrame, sim: pd.DataFrame | None, names: list[str], latency: float) -> list[np.ndarray]:
    """Floor-normalised, nuisance-corrected residual of each judged output (NaN-free)."""
    if sim is None:
        return []
    out = []
    for c in names:
        fr = floor_ratio(tab, sim, c, latency, residual=True)
        if fr is not None:
            out.append(fr[1]["residual"])
    return out


def _residual(tab: pd.DataFrame, sim: pd.DataFrame | None, names: list[str], latency: float) -> np.ndarray:
    rs = _residuals(tab, sim, names, latency)
    return np.concatenate(rs) if rs else np.array([])


def _run(sub: Subsystem, tab: pd.DataFrame, veh: Vehicle, nuisance: dict | None = None) -> pd.DataFrame | None:
    try:
        return replay_subsystem(sub, tab, veh, nuisance)
    except (SimulationError, ArithmeticError, ValueError):
        return None


def _fit(sub: Subsystem, tab: pd.DataFrame, base: Vehicle, h: Hypothesis, names: list[str], nuisance: dict,
         n0: int) -> PartFit:  # fmt: skip
    ps = h.params
    latency = 0.0

    def residual(u: np.ndarray) -> np.ndarray:
        veh = h.vehicle(base, [p.to_x(x) for p, x in zip(ps, u, strict=True)])
        r = _residual(tab, _run(sub, tab, veh, nuisance), names, latency)
        return r if r.size == n0 else np.full(n0, 1e3)  # a failed or shorter run: far off

    if not ps:
        r = residual(np.array([]))
        x = np.array([])
    else:
        u0 = np.array([p.to_u(min(max(p.nominal, p.low), p.high)) for p in ps])
        sol = least_squares(residual, u0, bounds=(0.0, 1.0), diff_step=DIFF_STEP, max_nfev=MAX_NFEV[sub.name],
                            x_scale=1.0)  # fmt: skip
        x, r = sol.x, sol.fun
    values = {p.path: p.to_x(float(u)) for p, u in zip(ps, x, strict=True)}
    sim = _run(sub, tab, h.vehicle(base, list(values.values())), nuisance)
    floors = floors_at(tab, sim, names, None) if sim is not None else {}
    worst = max((fr[0] for fr in floors.values()), default=math.inf)
    at_bound = [p.path for p, u in zip(ps, x, strict=True) if u <= 1e-3 or u >= 1 - 1e-3]
    n_eff = sum(effective_samples(e) for e in _residuals(tab, sim, names, latency))
    return PartFit(h, values, float(r @ r), worst, max(n_eff, 1.0), at_bound, sim is None)


def _part_inputs(row: SubsystemResult, measured: Measurement | pd.DataFrame
                 ) -> tuple[pd.DataFrame, list[str], dict, np.ndarray]:  # fmt: skip
    """(log table, judged outputs, the part's input nuisance held at the start's, the start's residual) of ``row``."""
    tab = measured.table if isinstance(measured, Measurement) else measured
    names = [c for c in row.floors if c not in NOT_ON_FLOOR]
    nuisance = dict(row.simulated.attrs.get("nuisance", {})) if row.simulated is not None else {}
    return tab, names, nuisance, _residual(tab, row.simulated, names, 0.0)


def fit_in_part(row: SubsystemResult, measured: Measurement | pd.DataFrame, vehicle: Vehicle, h: Hypothesis) -> PartFit:
    """Hypothesis ``h`` fitted alone in the replay of part ``row`` (as diagnose_part fits each of its own)."""
    tab, names, nuisance, r0 = _part_inputs(row, measured)
    return _fit(row.subsystem, tab, vehicle, h, names, nuisance, r0.size)


def _lead(a: PartFit, b: PartFit) -> float:
    """N_eff ln(SSR_b / SSR_a) with a's N_eff: how far fit a leads fit b [criterion units]."""
    return a.n_eff * math.log(max(b.ssr, 1e-300) / max(a.ssr, 1e-300))


def diagnose_part(row: SubsystemResult, measured: Measurement | pd.DataFrame, vehicle: Vehicle) -> PartVerdict:
    """Fit and judge every hypothesis of the part ``row``, failing or within its floors (module doc)."""
    sub = row.subsystem
    tab, names, nuisance, r0 = _part_inputs(row, measured)
    q0 = float(r0 @ r0)
    start_worst = max(fr[0] for fr in row.floors.values())
    within = start_worst <= FLOOR_OK
    if start_worst <= FLOOR_TIGHT:
        return PartVerdict(sub, "consistent", [], [], q0, start_worst)
    fits = [_fit(sub, tab, vehicle, h, names, nuisance, r0.size) for h in part_hypotheses(sub, vehicle)]
    fits.sort(key=lambda f: f.ssr)
    limit = FLOOR_TIGHT if within else FLOOR_OK
    explaining = [f for f in fits if f.worst <= limit and not f.failed]
    if within:
        explaining = [f for f in explaining if f.n_eff * math.log(max(q0, 1e-300) / max(f.ssr, 1e-300))
                      >= DELTA_SIGNIFICANT]  # fmt: skip
    from awd_sim.workbench.diagnosis.rules import tolerated

    tolerance = [f for f in explaining if f.hypothesis.params and tolerated(f.hypothesis, f.values[
        f.hypothesis.params[0].path]) is not None]  # fmt: skip
    if explaining and explaining[0] in tolerance:  # the best is a change within the part's tolerance: no finding
        return PartVerdict(sub, "consistent", fits, [], q0, start_worst)
    explaining = [f for f in explaining if f not in tolerance]
    if not explaining:
        return PartVerdict(sub, "consistent" if within else "unexplained", fits, [], q0, start_worst)
    best = explaining[0]
    close = [f for f in explaining[1:] if _lead(best, f) < DELTA_SIGNIFICANT]
    if close:
        return PartVerdict(sub, "ambiguous", fits, [best.hypothesis.name, *[f.hypothesis.name for f in close]],
                           q0, start_worst)  # fmt: skip
    pair = _best_pair(sub, tab, vehicle, best, fits, names, nuisance, r0.size)
    if pair is not None:
        best = pair
        fits = [pair, *fits]
    gains = held_out_gains(sub, tab, vehicle, best.hypothesis, names, nuisance)
    if not all(g > 0.0 for g in gains):
        return PartVerdict(sub, "consistent" if within else "unexplained", fits, [], q0, start_worst, gains,
                           best.hypothesis.name)  # fmt: skip
    rival = _rival(best, explaining)
    if rival is not None:
        vs = held_out_gains(sub, tab, vehicle, best.hypothesis, names, nuisance, against=rival.hypothesis)
        if not all(g > 0.0 for g in vs):
            return PartVerdict(sub, "ambiguous", fits, [best.hypothesis.name, rival.hypothesis.name], q0,
                               start_worst, gains, best.hypothesis.name, rival_gains=vs)  # fmt: skip
    return PartVerdict(sub, "confident", fits, [], q0, start_worst, gains, best.hypothesis.name)


def _rival(best: PartFit, explaining: list[PartFit]) -> PartFit | None:
    """The runner-up that explains the part too: the best of ``explaining`` (SSR order) that is neither the best
    nor a member of the best's pair; None when only the best explains."""
    mine = set(best.hypothesis.name.split(" + "))
    return next((f for f in explaining if f is not best and f.hypothesis.name not in mine), None)


def _effect_of(h: Hypothesis) -> str:
    """The catalogue effect whose parameters ``h`` fits ("" for a base parameter such as a cornering stiffness)."""
    path = h.params[0].path if h.params else ""
    return path.split(".")[1] if path.startswith("effects.") else ""


def _best_pair(sub: Subsystem, tab: pd.DataFrame, vehicle: Vehicle, best: PartFit, fits: list[PartFit],
               names: list[str], nuisance: dict, n0: int) -> PartFit | None:  # fmt: skip
    """The best fit together with one of the next PAIR_TRY of the part that are parameters of the same effect (a
    lag's time constant and dead time; two base parameters, such as both cornering stiffnesses, take up a tyre
    model-form error together: truthsim's C_f log and CommonRoad's), when that pair leads it by
    DELTA_SIGNIFICANT plus ln(N_eff) per extra parameter, explains the part as well, has no parameter at its bound
    (a friction scale pinned at its lower end beside a cornering stiffness), and predicts each half of the
    log it was not fitted on better than the best alone (held_out_gains against it: an engine inertia that takes up
    a shift law's error beside a converter capacity does not); else None."""
    out = None
    effect = _effect_of(best.hypothesis)
    others = [f for f in fits if f is not best and not f.failed and effect and _effect_of(f.hypothesis) == effect]
    for other in others[:PAIR_TRY]:
        h = joint(best.hypothesis, other.hypothesis)
        if h is None:
            continue
        f = _fit(sub, tab, vehicle, h, names, nuisance, n0)
        price = math.log(max(f.n_eff, 2.0)) * (len(h.params) - len(best.hypothesis.params))
        if f.failed or f.at_bound or f.worst > best.worst or _lead(f, best) < DELTA_SIGNIFICANT + price:
            continue
        if (out is None or f.ssr < out.ssr) and all(
            g > 0.0 for g in held_out_gains(sub, tab, vehicle, h, names, nuisance, against=best.hypothesis)
        ):
            out = f
    return out


def held_out_gains(sub: Subsystem, tab: pd.DataFrame, vehicle: Vehicle, h: Hypothesis, names: list[str],
                   nuisance: dict, against: Hypothesis | None = None) -> list[float]:  # fmt: skip
    """Issue 17, 5: a claim must predict data it was not fitted on better than the starting model. The log is cut
    in two halves in time; ``h`` is fitted on each half and judged on the other, each half replayed from its own
    logged start: per fold N_eff ln(SSR_start / SSR_fit) on the held-out half (> 0: it predicts better). A part's
    model-form error that one parameter absorbs on one stretch of the log (a converter capacity standing in for a
    shift law) does not carry over to the other. ``against``: judged against that hypothesis fitted on the same
    half instead of the start (a pair against its best member alone: does the second parameter carry over?)."""
    t = tab["t"].to_numpy()
    mid = 0.5 * (t[0] + t[-1])
    halves = [tab[t < mid].reset_index(drop=True), tab[t >= mid].reset_index(drop=True)]
    gains = []
    for fit_on, judge_on in ((0, 1), (1, 0)):
        a, b = halves[fit_on], halves[judge_on]
        r0a = _residual(a, _run(sub, a, vehicle, nuisance), names, 0.0)
        values = _fit(sub, a, vehicle, h, names, nuisance, r0a.size).values if r0a.size else {}
        ref = vehicle
        if against is not None and r0a.size:
            ref = against.vehicle(
                vehicle, list(_fit(sub, a, vehicle, against, names, nuisance, r0a.size).values.values())
            )
        start = _run(sub, b, ref, nuisance)
        fitted = _run(sub, b, h.vehicle(vehicle, list(values.values())), nuisance)
        r0, r1 = _residual(b, start, names, 0.0), _residual(b, fitted, names, 0.0)
        if not values or not r0.size or r1.size != r0.size:
            gains.append(0.0)  # nothing to fit or to judge on this half: no evidence it carries over
            continue
        n_eff = sum(effective_samples(e) for e in _residuals(b, fitted, names, 0.0))
        gains.append(float(n_eff * math.log(max(float(r0 @ r0), 1e-300) / max(float(r1 @ r1), 1e-300))))
    return gains
