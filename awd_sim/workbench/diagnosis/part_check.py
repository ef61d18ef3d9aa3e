"""A whole-vehicle claim checked in the smallest replay that holds it (issue 17, 4 and 5).

A hypothesis claimed by the whole-vehicle diagnosis that lives in a part testable on this log (its boundary signals
measured: :mod:`awd_sim.workbench.replay.hierarchy`) is fitted again in that part's isolated replay with every other
hypothesis of the part (:func:`awd_sim.workbench.estimators.part_diagnosis.diagnose_part`, pairs included). When the
part, on its own boundary, is confidently explained by something the claim does not contain (another parameter, or
the claimed one together with another), the whole vehicle's fit has absorbed what else differs into the claimed
value: the claim is **contradicted** when, fitted alone in the part, it does not explain it by the part's own rule,
and the diagnosis is then not confident (truthsim's lag + dead time + spring log: the whole vehicle fitted a dead
time of 0.098 s alone; the hydraulics replay, command to pressure, is explained by time constant 0.100 s and dead
time 0.040 s together, the truth's 0.10 and 0.04).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from awd_sim.params import Vehicle
from awd_sim.workbench.estimators.hypotheses import hypotheses
from awd_sim.workbench.estimators.part_diagnosis import FLOOR_TIGHT, PartVerdict, belongs, diagnose_part
from awd_sim.workbench.replay.hierarchy import FLOOR_OK, compare_subsystems
from awd_sim.workbench.replay.subsystems import SUBSYSTEMS
from awd_sim.workbench.residual.measurement import Measurement

__all__ = ["part_contradiction"]


def _explains(pv: PartVerdict, name: str) -> bool:
    """Whether hypothesis ``name``, fitted alone in the part, explains it by the part's own rule (FLOOR_TIGHT for a
    part within its floors, FLOOR_OK for a failing one): then the part's finding only adds to the claim."""
    fit = next((f for f in pv.fits if f.hypothesis.name == name), None)
    limit = FLOOR_TIGHT if pv.start_worst <= FLOOR_OK else FLOOR_OK
    return fit is not None and not fit.failed and fit.worst <= limit


def part_contradiction(meas: Measurement, vehicle: Vehicle, claimed: Sequence[str]) -> dict[str, Any]:
    """{} when every part that holds one of the ``claimed`` hypothesis names agrees with the claim (has no
    confident finding of its own on this log, or one within the claim, or the claim alone explains it too), else
    {part, claimed, found, values, text} of the first part whose confident finding on its own boundary holds a
    hypothesis the claim lacks while the claim alone does not explain the part (module doc)."""
    catalogue = {h.name: h for h in hypotheses(vehicle)}
    parts = tuple(sub.name for sub in SUBSYSTEMS if sub.level != "system")
    for row in compare_subsystems(meas, vehicle, names=parts):
        mine = [n for n in claimed if n in catalogue and belongs(catalogue[n], row.subsystem)]
        if not mine or row.status not in ("failing", "consistent") or not row.floors:
            continue
        pv = diagnose_part(row, meas, vehicle)
        if pv.verdict != "confident" or pv.best is None:
            continue
        found = pv.best.hypothesis.name.split(" + ")
        if set(found) <= set(claimed) or _explains(pv, " + ".join(mine)):
            continue
        vals = ", ".join(f"{p.split('.')[-1]} = {v:.4g}" for p, v in pv.best.values.items())
        return {
            "part": row.subsystem.name,
            "claimed": mine,
            "found": found,
            "values": dict(pv.best.values),
            "text": f"the {row.subsystem.name} part, replayed on its own measured boundary, is explained by "
            f"{' + '.join(found)} ({vals}), not by {' + '.join(mine)} alone",
        }
    return {}
