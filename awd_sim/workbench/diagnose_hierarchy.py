"""Hierarchical diagnosis: parts first, on their measured boundaries, then the whole vehicle (issue 17).

1. :func:`awd_sim.workbench.replay.hierarchy.compare_subsystems` replays every part on the log's boundary signals;
2. every failing part is diagnosed in its own replay
   (:func:`awd_sim.workbench.estimators.part_diagnosis.diagnose_part`), and every part within its floors by that
   function's stricter rule (a fix to within one floor); its confident finding is applied to the vehicle
   (components before subsystems, as in ASME V&V 10);
3. the whole-vehicle diagnosis (:func:`awd_sim.workbench.diagnosis.diagnose`) then tests every hypothesis that
   lives in no part diagnosed in step 2 (body and longitudinal chassis: mass, drag, rolling resistance, grade, CG,
   load transfer, tyre slip; and those of a part that is consistent on its own boundary or that the log does not
   excite, and the ambiguous set of a part whose boundary cannot separate them), on the log **without the outputs
   of a part that stays unexplained** (a powertrain whose shift law is not the truth's): one part's model-form
   error can then neither veto nor be absorbed into another part's finding. A part within its 3 floors and
   with no finding of its own keeps its hypotheses in the whole-vehicle search (a parameter error the whole
   log shows significantly: a front cornering stiffness 15 % off on a slalom, the lateral part at 1.3 floors).

Overall verdict: ``confident`` when a part or the vehicle has a confident finding (each listed with where it was
found), else ``ambiguous``, else ``unexplained`` (a part or the vehicle left unexplained), else ``consistent``.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from awd_sim.executor import Executor
from awd_sim.params import Vehicle
from awd_sim.workbench.diagnosis import Diagnosis, apply, diagnose
from awd_sim.workbench.estimators.hypotheses import hypotheses
from awd_sim.workbench.estimators.part_diagnosis import PartVerdict, belongs, diagnose_part
from awd_sim.workbench.replay.hierarchy import SubsystemResult, compare_subsystems, format_subsystems
from awd_sim.workbench.replay.subsystems import SUBSYSTEMS
from awd_sim.workbench.residual.measurement import Measurement, measurement_from_table

__all__ = ["HierarchicalDiagnosis", "diagnose_hierarchy", "format_hierarchical", "apply_hierarchical"]


@dataclass
class HierarchicalDiagnosis:
    """Parts' table before and after their fixes, each failing part's verdict, the whole-vehicle diagnosis (None
    when no hypothesis was left for it), the signals it left out, the vehicle with the parts' fixes, the verdict."""

    parts: list[SubsystemResult]
    part_verdicts: list[PartVerdict]
    system: Diagnosis | None
    excluded_signals: list[str]
    fixed_vehicle: Vehicle
    verdict: str
    findings: list[str] = field(default_factory=list)
    parts_after: list[SubsystemResult] = field(default_factory=list)
    wall_time_s: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        return {
            "verdict": self.verdict,
            "findings": self.findings,
            "parts": [r.to_dict() for r in self.parts],
            "part_verdicts": [p.to_dict() for p in self.part_verdicts],
            "parts_after_fixes": [r.to_dict() for r in self.parts_after],
            "excluded_signals": self.excluded_signals,
            "system": self.system.to_dict() if self.system is not None else None,
            "wall_time_s": self.wall_time_s,
        }


def _without(meas: Measurement, signals: list[str]) -> Measurement:
    if not signals:
        return meas
    return dataclasses.replace(meas, table=meas.table.drop(columns=[c for c in signals if c in meas.table.columns]))


def _system_hypotheses(diagnosed: list[PartVerdict], vehicle: Vehicle) -> list[str]:
    """The hypotheses of no part diagnosed on its own boundary (module doc, step 3), and those of a part's
    ambiguous set: the whole log may separate what the part's boundary cannot (a road friction and a lateral
    friction scale explain a lateral replay alike; the longitudinal slip tells them apart)."""
    judged = [p.subsystem for p in diagnosed]
    alike = {n for p in diagnosed if p.verdict == "ambiguous" for n in p.ambiguous}
    return [h.name for h in hypotheses(vehicle) if h.name in alike or not any(belongs(h, sub) for sub in judged)]


#: the part's runners-up the system-level run weighs against its claim
SYSTEM_CHECK_RIVALS = 2


def _confirmed_by_system(
    pv: PartVerdict, meas: Measurement, vehicle: Vehicle, processes: Any, diagnose_kw: dict
) -> PartVerdict:
    """Issue 17, 4: a part's finding is confirmed by the system-level run. The whole-vehicle diagnosis on the whole
    log weighs the part's claim against its SYSTEM_CHECK_RIVALS runners-up; when it confidently prefers a rival,
    the part is ambiguous between the two (its set goes to the whole-vehicle search, step 3). CommonRoad's
    yaw-inertia log: the lateral part took a rear cornering stiffness 19 % high, the whole log the yaw inertia."""
    claim = pv.best.hypothesis.name
    rivals = [f.hypothesis.name for f in pv.fits[1:] if not f.failed and " + " not in f.hypothesis.name]
    if " + " in claim or not rivals:
        return pv
    d = diagnose(meas, vehicle, effects=[claim, *rivals[:SYSTEM_CHECK_RIVALS]], processes=processes,
                 **diagnose_kw)  # fmt: skip
    if d.verdict != "confident" or d.best is None or d.best.name == claim:
        return pv
    return dataclasses.replace(pv, verdict="ambiguous", ambiguous=[claim, d.best.name], system_pick=d.best.name)


def _verdict(part_verdicts: list[PartVerdict], system: Diagnosis | None) -> str:
    verdicts = [p.verdict for p in part_verdicts] + ([system.verdict] if system is not None else [])
    for v in ("confident", "ambiguous", "unexplained"):
        if v in verdicts:
            return v
    return "consistent"


def diagnose_hierarchy(
    measured: Measurement,
    vehicle: Vehicle,
    *,
    processes: int | Executor | None = 2,
    progress: Callable[[str, int], None] | None = None,
    **diagnose_kw: Any,
) -> HierarchicalDiagnosis:
    """Parts, then the whole vehicle (module doc); ``diagnose_kw`` go to the whole-vehicle diagnosis."""
    t0 = time.perf_counter()
    meas = measured if isinstance(measured, Measurement) else measurement_from_table(measured)
    rows = compare_subsystems(meas, vehicle)
    fixed, verdicts, findings = vehicle, [], []
    for r in rows:
        if r.status not in ("failing", "consistent") or r.subsystem.level == "system" or not r.floors:
            continue
        pv = diagnose_part(r, meas, fixed)
        if pv.verdict == "consistent":  # within its floors and nothing claimed: its hypotheses stay for the vehicle
            continue
        if pv.verdict == "confident" and pv.best is not None:
            pv = _confirmed_by_system(pv, meas, fixed, processes, diagnose_kw)
        verdicts.append(pv)
        if pv.verdict == "confident" and pv.best is not None:
            fixed = pv.best.hypothesis.vehicle(fixed, list(pv.best.values.values()))
            findings.append(pv.text())
    after = compare_subsystems(meas, fixed) if findings else rows
    unexplained = {p.subsystem.name for p in verdicts if p.verdict == "unexplained"}
    excluded = [c for r in after if r.subsystem.name in unexplained for c in r.subsystem.outputs]
    names = _system_hypotheses(verdicts, fixed)
    system = None
    if names:
        system = diagnose(_without(meas, excluded), fixed, effects=names, processes=processes, progress=progress,
                          **diagnose_kw)  # fmt: skip
        if system.verdict == "confident" and system.best is not None:
            findings.append(f"vehicle: CONFIDENT - {system.best.statement()}")
    return HierarchicalDiagnosis(rows, verdicts, system, excluded, fixed, _verdict(verdicts, system), findings,
                                 after, time.perf_counter() - t0)  # fmt: skip


def apply_hierarchical(hd: HierarchicalDiagnosis) -> Vehicle:
    """The vehicle with every confident finding applied: the parts' fixes, then the whole vehicle's."""
    if hd.system is not None and hd.system.verdict == "confident":
        return apply(hd.system, hd.fixed_vehicle)
    return hd.fixed_vehicle


def format_hierarchical(hd: HierarchicalDiagnosis) -> str:
    """The parts' table, each failing part's verdict, what the whole-vehicle diagnosis left out, the verdict."""
    lines = ["parts on their measured boundaries:", format_subsystems(hd.parts)]
    for pv in hd.part_verdicts:
        lines.append(pv.text())
    if hd.excluded_signals:
        lines.append(f"whole-vehicle diagnosis without {hd.excluded_signals} (outputs of parts left unexplained)")
    if hd.system is None:
        lines.append("whole-vehicle diagnosis: no hypothesis left outside the parts judged on their own")
    else:
        sd = hd.system
        what = {"confident": sd.best.statement() if sd.best else "", "ambiguous": "{" + ", ".join(sd.ambiguous) + "}"}
        lines.append(f"whole vehicle ({len(sd.effects)} hypotheses outside the judged parts): {sd.verdict.upper()}"
                     + (f" - {what[sd.verdict]}" if what.get(sd.verdict) else ""))  # fmt: skip
    lines.append(f"VERDICT: {hd.verdict.upper()}" + (": " + "; ".join(hd.findings) if hd.findings else ""))
    return "\n".join(lines)


assert {s.name for s in SUBSYSTEMS} >= {"hydraulics", "clutch_pack", "powertrain", "lateral", "vehicle"}
