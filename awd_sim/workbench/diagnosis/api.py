"""The diagnosis' public functions: :func:`diagnose` (search, statistics, verdict, confirmation),
:func:`apply` and :func:`write_diagnosis`."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from awd_sim.effects import CATALOGUE
from awd_sim.executor import Executor
from awd_sim.params import Vehicle, save_vehicle
from awd_sim.workbench import verdict as V
from awd_sim.workbench.diagnosis.constants import (
    EXPLAINED_THRESHOLD,
    MASS_ROUNDS,
    SCREEN_ITERS,
)
from awd_sim.workbench.diagnosis.results import Diagnosis, HypothesisResult
from awd_sim.workbench.diagnosis.rules import (
    _in_failing_part,
    _judge,
    _part_contradiction,
)
from awd_sim.workbench.diagnosis.search import _HypothesisSearch, evaluator_for
from awd_sim.workbench.diagnosis.signature import residual_signature
from awd_sim.workbench.diagnosis.steps import (
    _mass_scaled,
    _owns_mass,
)
from awd_sim.workbench.estimators.hypotheses import BASE_PARAMETERS
from awd_sim.workbench.nuisance import FLOOR_FRACTION, Evaluator
from awd_sim.workbench.residual.compare import compare
from awd_sim.workbench.residual.measurement import Measurement, measurement_from_table
from awd_sim.workbench.threads import one_blas_thread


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
    stop_early: bool = True,
    **_ignored: Any,
) -> Diagnosis:
    """Test every hypothesis about ``vehicle`` against ``measured`` and give a verdict (module doc).

    ``effects``: only the hypotheses with these names or effects (``hypotheses(..., only=)``).
    ``floor``: ``"model-form"`` (default, :mod:`awd_sim.workbench.nuisance`) or ``"noise"`` (no model-form floor:
    only for a self-consistency check, where the log was made by this very model at these steps).
    ``progress(stage, n_simulations)`` is called after every batch of simulations.
    ``stop_early``: skip the stages that cannot change the verdict (:mod:`awd_sim.workbench.diagnosis.stopping`;
    off only to measure what the rule saves)."""
    t_start = time.perf_counter()
    meas = measured if isinstance(measured, Measurement) else measurement_from_table(measured)
    if effects is not None:
        unknown = [n for n in effects if n.split(".")[0] not in CATALOGUE and n not in BASE_PARAMETERS]
        if unknown:
            raise KeyError(f"unknown effects {unknown}; the catalogue has {sorted(CATALOGUE)}")
    ff = FLOOR_FRACTION if floor_fraction is None else floor_fraction
    ev = evaluator_for(meas, vehicle, lowpass_hz=lowpass_hz, time_offset=time_offset, processes=processes,
                       floor_fraction=ff, floor=floor)  # fmt: skip
    s = _HypothesisSearch(ev, meas, vehicle, effects, fd_step=fd_step, auto_offset=time_offset == "auto",
                          progress=progress, stop_early=stop_early)  # fmt: skip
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
    contradiction = _part_contradiction(
        meas,
        s.vehicle,
        out,
        results,
        _reduction_shares(s, out, results),
        lambda other, outputs: _outside_gap(s, out, results, n_eff, other, outputs),
    )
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
        stopped=dict(s.stopped),
    )  # fmt: skip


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


def _outside_gap(
    s: _HypothesisSearch, out: Any, results: list[HypothesisResult], n_eff: float, other: str, outputs: Sequence[str]
) -> float | None:
    """How far ahead of hypothesis ``other`` the best is in the criterion on the signals outside ``outputs`` (a
    part's): N_eff (Q_other,out - Q_best,out) / Q_best, the first-order share of the criterion gap those signals
    carry; None without both fits. Tells whether the rest of the log separates two hypotheses a part cannot."""
    names = [r.name for r in results]
    if out.best is None or out.best not in results or other not in names:
        return None
    q_b = _signal_ssr(s, s.final(results.index(out.best)).r)
    q_o = _signal_ssr(s, s.final(names.index(other)).r)
    total = sum(q_b.values())
    diff = sum(q_o[c] - q_b[c] for c in q_b if c not in outputs)
    return n_eff * diff / total if total > 0 else None


def _signal_ssr(s: _HypothesisSearch, r: np.ndarray) -> dict[str, float]:
    """The data part's square sum per signal of the profiled residual ``r``."""
    ev = s.ev
    d = ev.data_part(r).reshape(len(ev.signals), ev.n)
    return {c: float(np.sum(d[i] ** 2)) for i, c in enumerate(ev.signals)}


def _reduction_shares(s: _HypothesisSearch, out: Any, results: list[HypothesisResult]) -> dict[str, float]:
    """Per signal, its share of the SSR the best hypothesis removes from the starting model's (negative where it
    grows); {} without a best. Tells which signals carry a claim's evidence (diagnosis.part_check)."""
    if out.best is None or out.best not in results:
        return {}
    q0, q1 = _signal_ssr(s, s.ev.base.r), _signal_ssr(s, s.final(results.index(out.best)).r)
    drop = {c: q0[c] - q1[c] for c in q0}
    total = sum(v for v in drop.values() if v > 0)
    return {c: v / total for c, v in drop.items()} if total > 0 else {}
