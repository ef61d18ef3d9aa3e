"""The verdict rules on the fitted hypotheses: consistent / confident / ambiguous / unexplained, pairs,
nuisance-sized changes, fits at a bound, a start within its floor."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from awd_sim.params import Vehicle
from awd_sim.workbench import verdict as V
from awd_sim.workbench.diagnosis.constants import (
    BOUND_MARGIN,
    DEBUG,
    NUISANCE_CLAIM,
    PAIR_TOP,
)
from awd_sim.workbench.diagnosis.pairs import _pairs
from awd_sim.workbench.diagnosis.results import HypothesisResult
from awd_sim.workbench.diagnosis.search import _HypothesisSearch
from awd_sim.workbench.diagnosis.stopping import pairs_out_of_reach
from awd_sim.workbench.estimators.hypotheses import Hypothesis
from awd_sim.workbench.residual.measurement import Measurement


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
    ahead = [r for r in ordered if ic0 - r.bic >= V.DELTA_SIGNIFICANT]  # significantly better than the start
    significant = [r for r in ahead if _within_nuisance(r) is None]  # ... and not a tolerance-sized change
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
        ambiguous += [r for r in explaining if r not in ambiguous and (not separable({best.name, r.name}) or
                      alike(ev, resid[best.name], resid[r.name]))]  # fmt: skip
        verdict = "ambiguous" if len(ambiguous) > 1 else "confident"
    else:
        pair, best, verdict = _pair_verdict(s, results, ordered, significant, best, n_eff, reaches)
        ambiguous = []
    pair.pop("r", None)
    complete = False
    if best is not None:
        complete = V.signals_within(ev.per_signal_floor(resid[best.name]))[0]
    if verdict == "confident" and not complete and not pair:
        # a partner may be a change within its tolerance (no finding alone, but what the best may stand in for)
        pair = _anchored_pair(s, best, [r for r in ahead if r is not best], results, n_eff, reaches)
    if verdict == "confident" and not start_within:
        verdict, pair = _change_shown(best, pair, results, reaches(resid[best.name]) if best else False)
    return _Verdict(ordered, best, verdict, ambiguous, pair, complete, within, start_within)


def _change_shown(
    best: HypothesisResult | None, pair: dict[str, Any], results: list[HypothesisResult], best_reaches: bool
) -> tuple[str, dict[str, Any]]:
    """(verdict, pair) of a confident claim once a pair must show every change it claims of a parameter the model
    has: the pair's 95 % interval of each such member must not hold the file's value. A pair with a member that
    does is not applied. If that member is the best, its change alone is not claimed either: the pair fits
    significantly better and does not show it, so alone it compensates for the partner (CommonRoad's
    steering-sweep control: "a mass 20 % low with C_f", the pair's mass 95 % [875, 1151] for the file's 1093 kg,
    the mass alone 883 kg): unexplained. If it is the partner, the best alone stays confident where it reaches
    the floor. A single claim is not held to the rule: its interval's model-form bound is the largest shift a
    model-form error at the floor could cause, and CommonRoad's yaw-inertia log, fitted 1628 for the truth's 1792
    kg m^2, has 95 % [1344, 2476] about the file's 2239."""
    if not pair.get("applied"):
        return "confident", pair
    held = [n for n in pair["names"] if _pair_member_holds_start(pair, next(r for r in results if r.name == n))]
    if not held:
        return "confident", pair
    why = f"for {', '.join(held)}, the pair's 95 % interval holds the file's value"
    pair = {**pair, "applied": False, "refused": why}
    alone = best is not None and best.name not in held and best_reaches
    return ("confident" if alone else "unexplained"), pair


def _pair_member_holds_start(pair: dict[str, Any], r: HypothesisResult) -> bool:
    """Whether the pair's 95 % interval of member ``r``'s primary (a parameter the model has) holds its start."""
    if not r.was_enabled or not r.hypothesis.params:
        return False
    p = r.hypothesis.params[0]
    lo, hi = pair.get("intervals", {}).get(p.path, (math.inf, -math.inf))
    return lo <= p.nominal <= hi


def _pair_verdict(
    s: _HypothesisSearch, results: list[HypothesisResult], ordered: list[HypothesisResult],
    significant: list[HypothesisResult], best: HypothesisResult | None, n_eff: float,
    reaches: Callable[[np.ndarray], bool],
) -> tuple[dict[str, Any], HypothesisResult | None, str]:  # fmt: skip
    """No single hypothesis reaches the floor (``_judge``): (the pair, the best, the verdict). ``ordered`` is
    re-ordered in place when the pair's lead is not the best alone."""
    # no single hypothesis reaches the floor: do two together? a pair that does is confident and applied whole
    # (its lead alone, fitted without the other, compensates for it)
    s.stage = "pairs"
    bound = pairs_out_of_reach(s, [results.index(r) for r in significant[:PAIR_TOP]])
    if bound is not None:  # no pair can reach the floor: none can change the verdict (diagnosis.stopping)
        s.stopped["pairs"] = bound
        return {}, best, "unexplained"
    pair = _pairs(s.ev, s.vehicle, significant[:PAIR_TOP], fd_step=s.fd_step, tick=s.tick)
    # a member whose fit alone is pinned at a bound (a car 25 % heavier standing in for tyres that saturate)
    # does not lead the pair: it compensates for what the other one explains
    leads = [r for r in ordered if pair and r.name in pair["names"] and not _at_bound(r)]
    if pair and reaches(pair.pop("r")) and leads and not _pair_at_bound(pair, ordered):
        lead_r = leads[0]
        if lead_r is not best:
            ordered.remove(lead_r)
            ordered.insert(0, lead_r)
        partner = next(r for r in results if r.name in pair["names"] and r is not lead_r)
        gain = _pair_gain(lead_r, partner, pair["ssr"], s.nv, n_eff)
        if gain >= V.DELTA_SIGNIFICANT:
            pair.update(applied=True, criterion_gain=gain)
        return pair, lead_r, "confident"
    return pair, best, "unexplained"


def _interval_holds_start(r: HypothesisResult) -> bool:
    """Whether the 95 % interval of a fitted parameter of ``r`` holds that parameter's starting value."""
    start = {p.short: p.nominal for p in r.hypothesis.params}
    return any(lo <= start[k] <= hi for k, (lo, hi) in r.interval.items() if k in start)


def _in_failing_part(meas: Measurement, vehicle: Vehicle, h: Hypothesis) -> bool:
    """Whether ``h`` lives in a part that fails on its own measured boundary (awd_sim.workbench.replay.hierarchy): its
    model form is then in doubt, and a residual within the whole vehicle's floor is no evidence for its parameter
    (truthsim's rolling control: a converter capacity 1.22 for a lock-up law that is not the truth's)."""
    from awd_sim.workbench.estimators.part_diagnosis import belongs
    from awd_sim.workbench.replay.hierarchy import compare_subsystems
    from awd_sim.workbench.replay.subsystems import SUBSYSTEMS

    parts = tuple(sub.name for sub in SUBSYSTEMS if sub.level != "system")
    rows = compare_subsystems(meas, vehicle, names=parts)
    return any(r.status == "failing" and belongs(h, r.subsystem) for r in rows)


#: a missing effect claimed although the starting model is within its floor must pin its size: the statistical
#: sd of its primary parameter at most this share of its value (the value 3 sd from the effect-off end, 0 or infinity)
WITHIN_FLOOR_PINNED_SD = 1.0 / 3.0


def _pinned(r: HypothesisResult) -> bool:
    """Whether a missing effect's primary parameter is pinned by the log (WITHIN_FLOOR_PINNED_SD; a relative sd is
    the same for a stiffness and its compliance, so either end may switch the effect off); True for a parameter
    change (its own within-floor rules apply). With the start within its floor the criterion's gain is the only
    evidence, and any lag-like term buys some of it: truthsim's flat-road launch control gave "driveline compliance
    missing, stiffness 4590 N m/rad" with a statistical sd of 4132, the right tyre relaxation 0.609 m one of 0.044."""
    if r.was_enabled or not r.hypothesis.params:
        return True
    p = r.hypothesis.params[0]
    sd = r.interval_parts.get(p.short, {}).get("statistical_sd")
    x = r.values[p.short]
    return sd is None or x == 0 or sd <= WITHIN_FLOOR_PINNED_SD * abs(x)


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
    if best is None or not significant or significant[0] is not best or _at_bound(best) or not _pinned(best):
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
    bound = pairs_out_of_reach(s, [results.index(r) for r in [best, *others[: PAIR_TOP - 1]]], anchored=True)
    if bound is not None:  # no anchored pair can reach the floor: the best alone stays (diagnosis.stopping)
        s.stopped["anchored pairs"] = bound
        return {}
    found = _pairs(s.ev, s.vehicle, [best, *others[: PAIR_TOP - 1]], fd_step=s.fd_step, tick=s.tick,
                   anchored=True)  # fmt: skip
    if found:
        partner = next(r for r in results if r.name == found["names"][1])
        gain = _pair_gain(best, partner, found["ssr"], s.nv, n_eff)
        if DEBUG:
            print("anchored pair", found["names"], found["values"], best.bic, best.bic - gain, reaches(found["r"]))
        if gain >= V.DELTA_SIGNIFICANT and reaches(found.pop("r")) and not _pair_at_bound(found, results):
            return {**found, "applied": True, "criterion_gain": gain}
    return {}


def _pair_at_bound(pair: dict[str, Any], results: list[HypothesisResult]) -> bool:
    """Whether a member of ``pair`` has its primary parameter fitted at its bound: it wants a value outside its
    range and stands in for something else (CommonRoad's rear-stiffness log: C_r right alone, 1.068e5 for the
    truth's 1.068e5, and "C_r with a mass 20 % low", the mass at its lower bound, applied as a pair)."""
    for r in results:
        if r.name in pair.get("names", ()) and r.hypothesis.params:
            p = r.hypothesis.params[0]
            x = pair["values"].get(p.path)
            if x is not None and not BOUND_MARGIN < p.to_u(x) < 1.0 - BOUND_MARGIN:
                return True
    return False


def _pair_gain(lead: HypothesisResult, partner: HypothesisResult, ssr: float, nv: int, n_eff: float) -> float:
    """How much lower the information criterion of ``lead`` and ``partner`` fitted together (SSR ``ssr``, their
    primaries and structures counted) is than ``lead``'s alone."""
    k_pair = 2 + lead.hypothesis.k_structure + partner.hypothesis.k_structure
    return lead.bic - V.information_criterion(ssr, nv, n_eff, k_pair)


def tolerated(h: Hypothesis, x: float) -> float | None:
    """The relative change [-] of ``h``'s base parameter fitted at ``x`` [SI] when it is within its tolerance
    :data:`NUISANCE_CLAIM` of the file's value (a nuisance or the part's tolerance, not a finding), else None.
    One rule for the single-log diagnosis, the part diagnosis and the campaign."""
    p = h.params[0] if h.params else None
    if p is None or p.path not in NUISANCE_CLAIM or h.switch_on or p.nominal == 0:
        return None
    rel = x / p.nominal - 1.0
    return rel if abs(rel) <= NUISANCE_CLAIM[p.path] else None


def alike(ev: Any, a: np.ndarray, b: np.ndarray) -> bool:
    """Whether two fits, by their profiled residuals ``a`` and ``b`` of the evaluator ``ev``, predict the same to
    within verdict.ALIKE_SHARE of the floor on every signal (verdict.indistinguishable). One rule for the single
    log and each log of a campaign (campaign_host.LogHost.alike)."""
    return V.indistinguishable(ev.per_signal_floor(a - b))


def _within_nuisance(r: HypothesisResult) -> float | None:
    """:func:`tolerated` of a fitted hypothesis."""
    return tolerated(r.hypothesis, r.values[r.hypothesis.params[0].short]) if r.hypothesis.params else None


def _at_bound(r: HypothesisResult) -> bool:
    """Whether the hypothesis' primary parameter was fitted at (within :data:`BOUND_MARGIN` of the range of) one
    of its bounds."""
    if not r.hypothesis.params:
        return False
    p = r.hypothesis.params[0]
    u = p.to_u(r.values[p.short])
    return not BOUND_MARGIN < u < 1.0 - BOUND_MARGIN


def _part_contradiction(
    meas: Measurement, vehicle: Vehicle, out: _Verdict, results: list[HypothesisResult],
    shares: dict[str, float] | None = None, outside_gap: Callable[[str, Sequence[str]], float | None] | None = None,
) -> dict:  # fmt: skip
    """A confident claim its part does not support on its own boundary (diagnosis.part_check; ``shares``: each
    signal's share of the claim's SSR reduction): unexplained; one whose part is explained by something else:
    ambiguous between the claim and the part's finding (``out`` changed in place). The part's finding, or {}."""
    from awd_sim.workbench.diagnosis.part_check import part_contradiction

    if out.verdict != "confident" or out.best is None:
        return {}
    claimed = list(out.pair["names"]) if out.pair.get("applied") else [out.best.name]
    found = part_contradiction(meas, vehicle, claimed, shares or {}, outside_gap)
    if found.get("kind") == "unsupported":
        out.verdict, out.ambiguous, out.start_within_floor, out.pair = "unexplained", [], False, {}
    elif found:
        named = [out.best, *[r for r in results if r.name in found["found"] and r is not out.best]]
        out.verdict, out.ambiguous, out.start_within_floor = "ambiguous", named, False
        out.pair = {}
    return found
