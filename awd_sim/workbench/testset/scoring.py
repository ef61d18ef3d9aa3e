"""How a diagnosis did on a case: the oracle's :func:`signature`, :func:`score` and its :class:`Score`."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from awd_sim.workbench.generator import DEFAULT_NOISE_BY_UNIT
from awd_sim.workbench.testset.generation import (
    MadeCase,
    true_model,
)

#: a signal counts as excited when the std of its true trace is at least this many sensor-noise sigmas
EXCITED_SIGMAS = 10.0


MOTION = ("vx", "ax", "ay", "yaw_rate")


def excited(truth: pd.DataFrame, signal: str) -> bool:
    from awd_sim.conventions import conventions

    sigma = DEFAULT_NOISE_BY_UNIT.get(conventions().signals[signal].unit, 0.0)
    return signal in truth.columns and float(np.std(truth[signal].to_numpy())) >= EXCITED_SIGMAS * max(sigma, 1e-12)


@dataclass
class Score:
    """How a diagnosis (or a loop of them) did on one case (see :func:`score`)."""

    name: str
    category: str
    verdicts: list[str]
    named: list[str]
    statements: list[str]
    right: bool
    values: dict[str, tuple[float, float, float, float]]  # parameter -> (fitted, low95, high95, true)
    covered: dict[str, bool]
    within15: dict[str, bool]
    nrmse: dict[str, tuple[float, float, float]]  # signal -> (before, after, true model), against the truth
    r_after: dict[str, float]
    wall_s: float
    n_sims: int
    #: parameter -> the interval's parts (diagnosis.HypothesisResult.interval_parts)
    interval_parts: dict[str, dict[str, float]] = field(default_factory=dict)
    #: missing/parameter cases: whether the log carries the hidden change's signature, and the criterion gain of
    #: the true model over the starting one (:func:`signature`)
    detectable: bool | None = None
    signature_gain: float = float("nan")
    #: the first round's ambiguous set (empty unless that verdict was ambiguous)
    ambiguous: list[str] = field(default_factory=list)
    #: missing/parameter cases: the first round confident on an expected hypothesis
    found: bool = False
    #: the case's hypotheses alike by physics (:attr:`Case.alike`)
    alike: tuple[str, ...] = ()
    #: r of the same signals as ``r_after`` for the true model (:func:`true_model`) against the log
    r_true: dict[str, float] = field(default_factory=dict)
    #: the first round's criterion gap between the second-best hypothesis and the best
    gap: float = float("nan")
    #: each round's best hypothesis (the first of its ranking, whatever the verdict; "-" without one)
    bests: list[str] = field(default_factory=list)

    def coverage(self, kind: str = "total") -> dict[str, tuple[bool, float]]:
        """Per parameter with a known truth: (the truth inside the 95 % interval, relative half-width |half / true|).

        ``kind``: "total" (the reported interval), "statistical" (1.96 statistical_sd, offset profiled, no
        model-form part) or "offset-fixed" (1.96 statistical_sd_offset_fixed: the intervals before 2026-12)."""
        out = {}
        for k, (x, lo, hi, true) in self.values.items():
            if not np.isfinite(true):
                continue
            if kind == "total":
                half, ok = 0.5 * (hi - lo), lo <= true <= hi
            else:
                part = self.interval_parts.get(k, {})
                sd = part.get("statistical_sd" if kind == "statistical" else "statistical_sd_offset_fixed", np.nan)
                half = 1.96 * sd
                ok = abs(x - true) <= half
            out[k] = (bool(ok), float(half / abs(true)) if true != 0 else float("inf"))
        return out

    def row(self) -> str:
        vals = "; ".join(
            f"{k.split('.')[-1]} {v[0]:.4g} [{v[1]:.4g}, {v[2]:.4g}] true {v[3]:.4g}" for k, v in self.values.items()
        )
        nr = "; ".join(f"{s} {a:.4f}/{b:.4f}/{c:.4f}" for s, (a, b, c) in list(self.nrmse.items())[:3])
        sig = "-" if self.detectable is None else f"{'yes' if self.detectable else 'no'} ({self.signature_gain:.0f})"
        return (
            f"| {self.name} | {sig} | {'/'.join(self.verdicts)} | {', '.join(self.named) or '-'} | "
            f"{'yes' if self.right else 'NO'} | {vals or '-'} | {nr or '-'} | {self.wall_s:.0f} |"
        )


def _names_any(names: list[str], wanted) -> bool:
    """Whether ``names`` (hypothesis names) contain one of ``wanted`` or a parameter of it ("rolling_resistance"
    is named by "rolling_resistance.coefficient" when the model has the effect on)."""
    return any(n == w or n.startswith(w + ".") for n in names for w in wanted)


def signature(made: MadeCase, processes: int | None = 2) -> tuple[bool, float]:
    """Whether the log carries the hidden change's signature, judged by an oracle that knows the change: the
    starting model is not consistent with the log, and the true model (:func:`true_model`) fits it better by at
    least ``verdict.DELTA_SIGNIFICANT`` in the information criterion, N_eff ln(Q_start / Q_true) (Q the mean squared
    residual in floor units, both with the diagnosis' nuisance terms: ``diagnose`` without hypotheses). Returns
    (detectable, the criterion gain). A change the log does not carry cannot be found; claiming nothing is right."""
    from awd_sim.workbench import verdict as V
    from awd_sim.workbench.diagnosis import diagnose

    start = diagnose(made.measurement, made.case.model, effects=[], processes=processes)
    true = diagnose(made.measurement, true_model(made), effects=[], processes=processes)
    q0, q1 = start.floor["baseline_ratio"], true.floor["baseline_ratio"]
    gain = float(start.floor["n_eff_baseline"] * np.log(q0 / q1)) if q0 > 0 and q1 > 0 else float("nan")
    return start.verdict != "consistent" and gain >= V.DELTA_SIGNIFICANT, gain


def score(made: MadeCase, rounds: int = 1, processes: int | None = 2) -> Score:
    """Diagnose ``made`` (and apply/re-diagnose up to ``rounds`` times while the verdict is confident), judge it.

    Right: missing/parameter -> confident on the expected hypothesis; where the log does not carry the change
    (:func:`signature`) also claiming nothing, and for a case with ``alike`` hypotheses also an ambiguous verdict
    that names the expected one and one of those; two -> every expected hypothesis named
    confidently within ``rounds``; foreign -> unexplained (or ambiguous, never confident); control -> consistent.
    NRMSE of the applied hypotheses' observables (present, excited) against the noise-free truth table: model,
    after the last applied round, and the true model (:func:`true_model`)."""
    import time

    from awd_sim.workbench.diagnosis import apply, diagnose
    from awd_sim.workbench.replay.openloop import simulate_open_loop
    from awd_sim.workbench.residual.compare import compare

    case, meas, truth = made.case, made.measurement, made.generated.truth
    veh = case.model
    verdicts, named, statements, values, obs, parts = [], [], [], {}, [], {}
    n_sims, t0 = 0, time.perf_counter()
    ambiguous: list[str] = []
    bests: list[str] = []
    gap = float("nan")
    for k in range(rounds):
        d = diagnose(meas, veh, processes=processes)
        n_sims += d.n_simulations
        verdicts.append(d.verdict)
        bests.append(d.best.name if d.best is not None else "-")
        if k == 0 and len(d.effects) > 1:
            gap = d.effects[1].bic - d.effects[0].bic
        if d.verdict == "ambiguous":
            named.append("{" + ",".join(d.ambiguous) + "}")
            ambiguous = list(d.ambiguous) if k == 0 else ambiguous
        if d.verdict != "confident":
            break
        b = d.best
        named.append(b.name)
        if d.pair.get("applied"):  # the best and a partner fitted together, both applied
            named += [n for n in d.pair["names"] if n != b.name]
        statements.append(b.statement())
        obs += [s for s in b.hypothesis.observables if s not in obs]
        if d.pair.get("applied"):  # what was applied: the pair's values and intervals, not the best alone's
            for path, x in d.pair["values"].items():
                lo, hi = d.pair.get("intervals", {}).get(path, (float("nan"), float("nan")))
                values[path] = (x, lo, hi, float("nan"))
                parts[path] = dict(d.pair.get("interval_parts", {}).get(path, {}))
        else:
            for p in b.hypothesis.params[:1]:
                lo, hi = b.interval.get(p.short, (float("nan"), float("nan")))
                values[p.path] = (b.values[p.short], lo, hi, float("nan"))
                parts[p.path] = dict(b.interval_parts.get(p.short, {}))
        veh = apply(d, veh)
    wall = time.perf_counter() - t0
    exp = {e.name: e for e in made.expected}
    for path, (x, lo, hi, _) in list(values.items()):
        e = next((e for e in made.expected if e.parameter == path), None)
        values[path] = (x, lo, hi, e.value if e else float("nan"))
    covered = {k: bool(v[1] <= v[3] <= v[2]) for k, v in values.items() if np.isfinite(v[3])}
    within = {k: bool(abs(v[0] - v[3]) <= 0.15 * abs(v[3])) for k, v in values.items() if np.isfinite(v[3])}
    cat = case.category
    detectable, gain = signature(made, processes) if cat in ("missing", "parameter") else (None, float("nan"))
    found = cat in ("missing", "parameter") and bool(named) and verdicts[0] == "confident" and named[0] in exp
    if cat in ("missing", "parameter"):
        if not detectable:  # the log does not carry it: right is not to claim anything else
            right = found or "confident" not in verdicts
        elif case.alike:  # physics the log cannot separate from something else: naming the set is right too
            right = found or (_names_any(ambiguous, exp) and _names_any(ambiguous, case.alike))
        else:
            right = found
    elif cat == "two":
        right = set(exp) <= set(named)
    elif cat == "foreign":
        right = "confident" not in verdicts
    else:
        right = verdicts[0] == "consistent"
    nrmse: dict[str, tuple[float, float, float]] = {}
    r_after: dict[str, float] = {}
    r_true: dict[str, float] = {}
    if named and veh is not case.model:
        sigs = [s for s in obs if s in truth.columns and s in meas.table.columns and excited(truth, s)]
        before = compare(truth, simulate_open_loop(meas, case.model))
        after_sim = simulate_open_loop(meas, veh)
        after = compare(truth, after_sim)
        true_sim = simulate_open_loop(meas, true_model(made))
        true = compare(truth, true_sim)
        for s in sigs:
            if s in before.signals and s in after.signals and s in true.signals:
                nrmse[s] = tuple(x.signals[s].metrics.nrmse for x in (before, after, true))  # type: ignore[assignment]
        am = compare(meas, after_sim, time_offset="auto")
        r_after = {s: am.signals[s].metrics.r for s in MOTION if s in am.signals and excited(truth, s)}
        tm = compare(meas, true_sim, time_offset="auto")
        r_true = {s: tm.signals[s].metrics.r for s in r_after if s in tm.signals}
    return Score(case.name, cat, verdicts, named, statements, right, values, covered, within, nrmse, r_after, wall,
                 n_sims, parts, detectable, gain, ambiguous, found, case.alike, r_true, gap, bests)  # fmt: skip
