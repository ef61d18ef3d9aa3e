"""Campaign diagnosis: several logs of one vehicle judged together (issue 18, item 1).

A proving-ground campaign is many logs of one car. Physics one log cannot separate (a grade and rolling
resistance on a launch) another log separates, because a grade belongs to the *test* and rolling resistance to
the *car*. :func:`diagnose_campaign`:

1. Per log l (:class:`~awd_sim.workbench.campaign_host.LogHost`, resident on a worker of the back end): the
   vehicle as driven on it, V_l = apply_conditions(V, C_l) (its sidecar, :mod:`awd_sim.workbench.conditions`);
   the single-log diagnosis' :class:`~awd_sim.workbench.nuisance.Evaluator`
   (floor-normalised residual, per-signal sensor bias and scale, mass nuisance) and the starting model's nuisance
   terms as :func:`~awd_sim.workbench.diagnosis.diagnose` fits them (initial speed, time offset, mass), then held;
   the hierarchical part table (:func:`~awd_sim.workbench.replay.hierarchy.compare_subsystems`).
2. Hypotheses of V (:func:`~awd_sim.workbench.estimators.hypotheses.hypotheses`) testable on at least one log.
   One about the car is **shared**: one value x for every log, V_l(x) = apply_conditions(h(V, x), C_l). One about a test
   condition (:data:`CONDITION_HYPOTHESES`: the grade, the road friction) is **per log**: a value x_l of its own on
   each log whose sidecar does not state that condition, held at the stated value elsewhere.
3. Joint fit (:mod:`awd_sim.workbench.campaign_fit`; a log and a result: :mod:`awd_sim.workbench.campaign_log`):
   bounded Gauss-Newton on the stacked residual R = [r_1; ...; r_L], each log's own nuisance profiled out.
4. Criterion IC_h = sum_l N_eff,l ln(Q_h,l / N_l) + k_h ln(sum_l N_eff,l) (k_h: the shared value, or one per free
   log); a log carries evidence for h when N_eff,l ln(Q_0,l / Q_h,l) >= verdict.DELTA_SIGNIFICANT. Verdict:
   **consistent** every log within its floor; h **explains** when IC_0 - IC_h >= DELTA_SIGNIFICANT and every
   signal of every log reaches COMPLETE_FACTOR x its floor (a hypothesis must explain every log); **ambiguous**
   explaining hypotheses within DELTA_AMBIGUOUS, or predicting the same on every log to within verdict.ALIKE_SHARE
   of its floor (the single-log rule: verdict.indistinguishable), with the manoeuvre that separates them
   (:func:`separating`);
   **confident** one; else **unexplained** (pairs of hypotheses are not tried in a campaign).
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from awd_sim.executor import Executor, as_executor
from awd_sim.params import Vehicle
from awd_sim.resident import Hosted
from awd_sim.workbench import verdict as V
from awd_sim.workbench.campaign_fit import JointSearch, judge
from awd_sim.workbench.campaign_host import LogHost
from awd_sim.workbench.campaign_log import CONDITION_HYPOTHESES, CampaignLog, CampaignResult, condition_of
from awd_sim.workbench.diagnosis.search import is_steered
from awd_sim.workbench.estimators.hypotheses import Hypothesis, hypotheses
from awd_sim.workbench.replay.conditions import Conditions
from awd_sim.workbench.residual.compare import clean_json
from awd_sim.workbench.residual.measurement import Measurement

__all__ = [
    "CONDITION_HYPOTHESES", "CampaignLog", "CampaignResult", "Campaign", "diagnose_campaign", "separating",
    "format_campaign",
]  # fmt: skip


@dataclass
class Campaign:
    """The campaign's verdict (module doc); ``results`` best first."""

    logs: list[str]
    verdict: str
    results: list[CampaignResult]
    ambiguous: list[str]
    separating: str
    baseline: dict[str, dict[str, Any]]
    ic0: float
    n_simulations: int
    wall_time_s: float
    parts: dict[str, list[dict]] = field(default_factory=dict)
    untestable: list[str] = field(default_factory=list)

    @property
    def best(self) -> CampaignResult | None:
        """The best hypothesis (explaining ones first), None when none applies."""
        return self.results[0] if self.results else None

    @property
    def unexplained(self) -> bool:
        """Whether nothing is claimed (as Diagnosis.unexplained: every verdict but confident)."""
        return self.verdict != "confident"

    def to_dict(self) -> dict[str, Any]:
        b = self.best
        return clean_json(
            {
                "logs": self.logs, "verdict": self.verdict, "ambiguous": self.ambiguous,
                "separating_manoeuvre": self.separating, "evidence_in": b.evidence() if b else [],
                "results": [r.to_dict() for r in self.results], "baseline_per_log": self.baseline,
                "baseline_criterion": self.ic0, "n_simulations": self.n_simulations,
                "wall_time_s": self.wall_time_s, "parts_per_log": self.parts, "untestable": self.untestable,
            }
        )  # fmt: skip

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2, allow_nan=False)

    def verdict_lines(self) -> list[str]:
        """The campaign's verdict for a user: what is claimed, which logs carry the evidence, what to run next."""
        b = self.best
        if self.verdict == "consistent":
            return ["verdict: CONSISTENT - every log is within its model-form floor; nothing claimed"]
        if b is None:
            return ["verdict: no hypothesis applies to this vehicle"]
        if self.verdict == "confident":
            iv = "; ".join(f"{k} 95 % [{lo:.4g}, {hi:.4g}]" for k, (lo, hi) in b.interval.items())
            out = [
                f"verdict: CONFIDENT - {b.statement()}; {iv}",
                f"  evidence in {', '.join(b.evidence()) or 'no single log'}; every log then within its floor",
            ]
            runner = next((r for r in self.results[1:] if r.contradicted() or r.ic - b.ic >= V.DELTA_AMBIGUOUS),
                          None)  # fmt: skip
            if runner is not None:
                why = f"left above its floor on {', '.join(runner.contradicted())}" if runner.contradicted() else \
                    f"criterion {runner.ic - b.ic:.0f} worse"  # fmt: skip
                out.append(f"  runner-up {runner.name}: {why}")
            return out
        if self.verdict == "ambiguous":
            return [f"verdict: AMBIGUOUS - the campaign cannot separate {', '.join(self.ambiguous)} (within "
                    f"{V.DELTA_AMBIGUOUS:.0f} of the best criterion; evidence in {', '.join(b.evidence())})",
                    f"  to separate them: {self.separating}"]  # fmt: skip
        return [f"verdict: UNEXPLAINED - no hypothesis explains every log (the best, {b.name}, leaves "
                f"{', '.join(b.contradicted()) or 'no log'} above the floor); nothing claimed"]  # fmt: skip


def separating(results: Sequence[CampaignResult], logs: Sequence[CampaignLog]) -> str:
    """A manoeuvre that separates the ambiguous ``results`` (data-driven): a per-log condition and a shared
    hypothesis are told apart by a log whose sidecar states the condition while it excites the shared one (then
    the condition cannot act there and the car's parameter must); otherwise the signatures' rule
    (:func:`awd_sim.workbench.verdict.separating`)."""
    cond = [r for r in results if r.scope == "per log"]
    shared = [r for r in results if r.scope == "shared"]
    if cond and shared:
        key = condition_of(cond[0].hypothesis)
        stating = [lg.name for lg in logs if lg.states(key)]
        what = ", ".join(shared[0].hypothesis.observables)
        have = f" (the campaign's {', '.join(stating)} states it, but does not excite {shared[0].name})" if \
            stating else ""  # fmt: skip
        return (f"a log of the same car on a test that states its {key} in the sidecar (conditions.{key}, e.g. a "
                f"launch or a drive on a surveyed flat road) and moves {what}: {cond[0].name} belongs to each test "
                f"and is held there, {shared[0].name} belongs to the car and must explain it too{have}")  # fmt: skip
    return V.separating([r.name for r in results])


def diagnose_campaign(
    measurements: Sequence[tuple[str, Measurement, Conditions | None]], vehicle: Vehicle, *,
    effects: Sequence[str] | None = None, processes: int | Executor | None = 1, floor: str = "model-form",
    time_offset: float | str | None = "auto", parts: bool = True, progress: Callable[[str, int], None] | None = None,
) -> Campaign:  # fmt: skip
    """Test every hypothesis about ``vehicle`` against every log at once (module doc). ``measurements``: (name,
    measurement, conditions) per log; ``effects`` restricts the hypotheses as in diagnose."""
    t0 = time.perf_counter()
    made = [(n, m, vehicle, c, floor, time_offset) for n, m, c in measurements]
    costs = [log_cost(m) for _, m, _ in measurements]
    with as_executor(processes).host(LogHost, made, costs) as hosts:  # step 1 on the logs' workers
        logs = hosts.call_all("record")
        hyps, untestable = _campaign_hypotheses(vehicle, logs, hosts, effects)
        js = JointSearch(logs, hosts, hyps, progress=progress)
        hosts.call_all("use_hypotheses", [f.h for f in js.fits])
        js.screen()
        js.mass_stage()
        js.refine_nuisance()
        # the part tables at the offsets the campaign ends with (nothing after changes them), computed while the
        # results are: a worker whose part tables are done goes on with the results' runs meanwhile
        part_tables = hosts.submit("compare_parts", {i: () for i in range(len(logs))}) if parts else (lambda: {})
        results = js.results()
        verdict, ordered, amb = judge(js, results, logs)
        js.intervals([r for r in ordered[:3]])
        baseline, n_sims = js.baseline_table(), sum(hosts.call_all("simulations"))
        for i, rows in part_tables().items():
            logs[i].parts = rows
    return Campaign(
        logs=[lg.name for lg in logs], verdict=verdict, results=ordered, ambiguous=[r.name for r in amb],
        separating=separating(amb, logs) if len(amb) > 1 else "", baseline=baseline, ic0=js.ic0,
        n_simulations=n_sims, wall_time_s=time.perf_counter() - t0,
        parts={lg.name: [r.to_dict() for r in lg.parts] for lg in logs}, untestable=untestable,
    )  # fmt: skip


#: a steered log's work per sample over an unsteered one's [-]: the lateral hypotheses run on it alone (measured
#: on bench/bench_campaign.py's 20 logs of 6 s, each log's calls and start fit timed on its worker: steered
#: 0.67-0.89 s, mean 0.73 s; unsteered 0.58-0.75 s, mean 0.62 s)
STEERED_COST = 1.2


def log_cost(meas: Measurement) -> float:
    """A log's expected share of a campaign's work, to spread the logs over the workers (resident.spread, longest
    first): its samples, times STEERED_COST for a steered log."""
    return float(len(meas.table)) * (STEERED_COST if is_steered(meas) else 1.0)


def _campaign_hypotheses(
    vehicle: Vehicle, logs: Sequence[CampaignLog], hosts: Hosted, effects: Sequence[str] | None
) -> tuple[list[tuple[Hypothesis, list[int]]], list[str]]:
    """Every hypothesis of ``vehicle`` testable on some log (LogHost.testable), with the logs it is free on (a
    shared one: all its testable logs; a condition: those whose sidecar does not state it); and the names
    testable on none."""
    out, none = [], []
    hyps = list(hypotheses(vehicle, effects))
    tests = hosts.call_all("testable", hyps)
    for j, h in enumerate(hyps):
        ok = [i for i, t in enumerate(tests) if t[j]]
        key = condition_of(h)
        free = [i for i in ok if key is None or not logs[i].states(key)]
        if not ok or not free or not h.params:
            none.append(h.name)
            continue
        out.append((h, free))
    return out, none


def format_campaign(cp: Campaign, top: int = 5) -> str:
    """The campaign for a terminal: per log before/after (the best hypothesis), the hypotheses, the verdict."""
    b = cp.best
    lines = [f"{'log':28s} {'conditions':34s} {'before: worst (x limit)':26s} {'after ' + (b.name if b else ''):30s}"]
    for name, row in cp.baseline.items():
        before = f"{row['worst_signal']} {row['worst_signal_ratio']:.2f}" + (" ok" if row["within_floor"] else "")
        after = ""
        if b is not None and name in b.worst:
            w, r = b.worst[name]
            after = f"{w} {r:.2f}" + (" ok" if b.reaches[name] else "") + f", gain {b.gain[name]:.0f}"
        cond = (row["conditions"].split(": ", 1) + [""])[1] or "-"
        lines.append(f"{name:28s} {cond:34s} {before:26s} {after:30s}")
    for name, rows in cp.parts.items():
        first = next((r for r in rows if r["status"] == "failing"), None)
        what = f"first failing part {first['subsystem']} ({', '.join(first['failing_signals'])})" if first else \
            "no part fails on its own"  # fmt: skip
        lines.append(f"  {name}: {what}")
    lines.append(f"{'hypothesis':40s} {'scope':8s} {'criterion':>10s}  evidence in / above the floor on")
    for r in cp.results[:top]:
        above = f" / {', '.join(r.contradicted())}" if r.contradicted() else ""
        lines.append(f"{r.name:40s} {r.scope:8s} {r.ic - cp.ic0:10.1f}  {', '.join(r.evidence()) or '-'}{above}")
    lines.append(f"(criterion relative to the starting model; {cp.n_simulations} simulations, {cp.wall_time_s:.1f} s)")
    return "\n".join([*lines, *cp.verdict_lines()])
