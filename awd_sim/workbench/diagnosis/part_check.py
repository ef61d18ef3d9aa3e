"""A whole-vehicle claim checked in the smallest replay that holds it (issue 17, 4 and 5).

A hypothesis claimed by the whole-vehicle diagnosis that lives in a part testable on this log (its boundary signals
measured: :mod:`awd_sim.workbench.replay.hierarchy`) is fitted again in that part's isolated replay with every other
hypothesis of the part (:func:`awd_sim.workbench.estimators.part_diagnosis.diagnose_part`, pairs included). When the
part, on its own boundary, is confidently explained by something the claim does not contain (another parameter, or
the claimed one together with another), the whole vehicle's fit has absorbed what else differs into the claimed
value: the claim is **contradicted** when, fitted alone in the part, it does not explain it by the part's own rule,
and the diagnosis is then not confident (truthsim's lag + dead time + spring log: the whole vehicle fitted a dead
time of 0.098 s alone; the hydraulics replay, command to pressure, is explained by time constant 0.100 s and dead
time 0.040 s together, the truth's 0.10 and 0.04). The claim is **alike** another when the part, on its own
boundary, cannot tell them apart (its verdict ambiguous, the claim in its set) while its outputs carry most of the
claim's evidence and the signals outside it do not separate them either: the whole vehicle's lead then comes from
how the model's form leans, not from the log (CommonRoad's CG-position log: 62 % of the evidence on ay, yaw_rate
and vy, where the lateral part cannot tell the CG position from the rear cornering stiffness; the whole vehicle
took C_r by 12.6, the signals outside the part put it 0.3 behind).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

from awd_sim.params import Vehicle
from awd_sim.workbench.estimators.hypotheses import Hypothesis, hypotheses
from awd_sim.workbench.estimators.part_diagnosis import (
    FLOOR_TIGHT,
    PartFit,
    PartVerdict,
    belongs,
    diagnose_part,
    fit_in_part,
    joint,
)
from awd_sim.workbench.replay.hierarchy import FLOOR_OK, SubsystemResult, compare_subsystems
from awd_sim.workbench.replay.subsystems import SUBSYSTEMS
from awd_sim.workbench.residual.measurement import Measurement
from awd_sim.workbench.verdict import DELTA_SIGNIFICANT

__all__ = ["part_contradiction"]


def _fit_named(pv: PartVerdict, name: str) -> PartFit | None:
    """The part's own fit of hypothesis ``name`` (diagnose_part's), or None."""
    return next((f for f in pv.fits if f.hypothesis.name == name), None)


def _explains(pv: PartVerdict, name: str) -> bool:
    """Whether hypothesis ``name``, fitted alone in the part, explains it by the part's own rule (FLOOR_TIGHT for a
    part within its floors, FLOOR_OK for a failing one): then the part's finding only adds to the claim."""
    fit = _fit_named(pv, name)
    limit = FLOOR_TIGHT if pv.start_worst <= FLOOR_OK else FLOOR_OK
    return fit is not None and not fit.failed and fit.worst <= limit


#: a part judges a claim's support only when its outputs carry at least this share of the claim's SSR reduction
OBSERVED_SHARE = 0.5


def _claim_fit(row: SubsystemResult, meas: Measurement, vehicle: Vehicle, pv: PartVerdict, mine: list[str],
               catalogue: dict[str, Hypothesis]) -> PartFit | None:  # fmt: skip
    """The claim's hypotheses of this part fitted alone in its replay (diagnose_part's fit, or one made here for a
    part within one floor, which diagnose_part does not fit); None for two that cannot be joined."""
    fit = _fit_named(pv, " + ".join(mine))
    if fit is not None:
        return fit
    h = catalogue[mine[0]] if len(mine) == 1 else joint(catalogue[mine[0]], catalogue[mine[1]])
    return fit_in_part(row, meas, vehicle, h) if h is not None else None


def _unsupported(row: SubsystemResult, fit: PartFit | None, pv: PartVerdict, mine: list[str],
                 observed: float) -> dict[str, Any]:  # fmt: skip
    """{kind "unsupported", ...} when the claim, fitted in the part (whose outputs carry the share ``observed`` of
    its evidence, at least OBSERVED_SHARE), does not lead the part's start by DELTA_SIGNIFICANT; else {}."""
    if fit is None or fit.failed:
        return {}
    gain = fit.n_eff * math.log(max(pv.start_ssr, 1e-300) / max(fit.ssr, 1e-300))
    if gain >= DELTA_SIGNIFICANT:
        return {}
    vals = ", ".join(f"{p.split('.')[-1]} = {v:.4g}" for p, v in fit.values.items())
    return {
        "kind": "unsupported", "part": row.subsystem.name, "claimed": mine, "found": [], "values": fit.values,
        "gain": gain, "observed_share": observed,
        "text": f"the {row.subsystem.name} part, replayed on its own measured boundary, does not support "
        f"{' + '.join(mine)} ({100 * observed:.0f} % of its evidence is on the part's outputs): fitted there "
        f"({vals}) it gains {gain:.1f} over the file's values, less than {DELTA_SIGNIFICANT:.0f}",
    }  # fmt: skip


def _alike(row: SubsystemResult, pv: PartVerdict, mine: list[str], claimed: Sequence[str],
           observed: float, outside_gap: Callable | None = None) -> dict[str, Any]:  # fmt: skip
    """{kind "alike", ...} when the part (whose outputs carry the share ``observed`` of the claim's evidence, at
    least OBSERVED_SHARE) is ambiguous between the claim and a hypothesis the claim lacks; else {}. Not alike when
    the signals outside the part put the claim DELTA_SIGNIFICANT ahead of each of them (``outside_gap``: name,
    part outputs -> criterion gap on the other signals): a road friction moves the wheel slips too, a lateral
    friction scale does not (truthsim's peak-friction slalom: 51 % of the claim's evidence on ay, yaw_rate and vy,
    the rest of the log 134 ahead; CommonRoad's CG-position log: -0.3, alike)."""
    alike = [n for n in pv.ambiguous if n not in claimed]
    if pv.verdict != "ambiguous" or not set(mine) & set(pv.ambiguous) or not alike:
        return {}
    if outside_gap is not None:
        gaps = [outside_gap(n, row.subsystem.outputs) for n in alike]
        if all(g is not None and g >= DELTA_SIGNIFICANT for g in gaps):
            return {}  # the signals outside the part separate the claim from each of them
    return {
        "kind": "alike", "part": row.subsystem.name, "claimed": mine, "found": alike, "values": {},
        "observed_share": observed,
        "text": f"the {row.subsystem.name} part, replayed on its own measured boundary, cannot tell "
        f"{' + '.join(mine)} from {', '.join(alike)} ({100 * observed:.0f} % of the claim's evidence is on the "
        f"part's outputs)",
    }  # fmt: skip


def part_contradiction(
    meas: Measurement, vehicle: Vehicle, claimed: Sequence[str], shares: dict[str, float] | None = None,
    outside_gap: Callable[[str, Sequence[str]], float | None] | None = None,
) -> dict[str, Any]:  # fmt: skip
    """{} when every part that holds one of the ``claimed`` hypothesis names supports the claim, else {kind, part,
    claimed, found, values, text} of the first that does not (module doc): "unsupported" when the part's outputs
    carry OBSERVED_SHARE of the claim's SSR reduction (``shares``: per signal) and the claim, fitted alone in the
    part, gains less than DELTA_SIGNIFICANT there; "contradicted" when the part's own confident finding holds a
    hypothesis the claim lacks and the claim alone does not explain the part; "alike" when the part sees OBSERVED_SHARE
    of the claim's evidence and is ambiguous between the claim and a hypothesis the claim lacks."""
    catalogue = {h.name: h for h in hypotheses(vehicle)}
    parts = tuple(sub.name for sub in SUBSYSTEMS if sub.level != "system")
    for row in compare_subsystems(meas, vehicle, names=parts):
        mine = [n for n in claimed if n in catalogue and belongs(catalogue[n], row.subsystem)]
        if not mine or row.status not in ("failing", "consistent") or not row.floors:
            continue
        pv = diagnose_part(row, meas, vehicle)
        observed = sum(v for c, v in (shares or {}).items() if c in row.subsystem.outputs and v > 0)
        if observed >= OBSERVED_SHARE:  # the part sees most of the claim's evidence: it must support it
            weak = _unsupported(row, _claim_fit(row, meas, vehicle, pv, mine, catalogue), pv, mine, observed)
            weak = weak or _alike(row, pv, mine, claimed, observed, outside_gap)
            if weak:
                return weak
        if pv.verdict != "confident" or pv.best is None:
            continue
        found = pv.best.hypothesis.name.split(" + ")
        if set(found) <= set(claimed) or _explains(pv, " + ".join(mine)):
            continue
        vals = ", ".join(f"{p.split('.')[-1]} = {v:.4g}" for p, v in pv.best.values.items())
        return {
            "kind": "contradicted",
            "part": row.subsystem.name,
            "claimed": mine,
            "found": found,
            "values": dict(pv.best.values),
            "text": f"the {row.subsystem.name} part, replayed on its own measured boundary, is explained by "
            f"{' + '.join(found)} ({vals}), not by {' + '.join(mine)} alone",
        }
    return {}
