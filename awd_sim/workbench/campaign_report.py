"""The campaign report (HTML, one page): the verdict, per log and per part before and after the finding.

Before: each log's starting model (its conditions applied) against its floor (whole vehicle: the campaign's
per-signal floor test, mean e^2 / limit; per part: :func:`awd_sim.workbench.replay.hierarchy.compare_subsystems`, output
farthest from its floor in floors). After: the same with the campaign's best hypothesis applied as fitted (a
shared value on every log, a condition on its own log), whatever the verdict (the page says it).
"""

from __future__ import annotations

import html
from collections.abc import Sequence
from pathlib import Path

import pandas as pd

from awd_sim.params import Vehicle
from awd_sim.workbench.campaign import Campaign, CampaignResult
from awd_sim.workbench.replay.conditions import Conditions, apply_conditions
from awd_sim.workbench.replay.hierarchy import compare_subsystems
from awd_sim.workbench.reporting.report import ReportSection, write_page
from awd_sim.workbench.residual.measurement import Measurement

__all__ = ["write_campaign_report", "vehicle_after"]


def vehicle_after(best: CampaignResult, vehicle: Vehicle, name: str, cond: Conditions | None) -> Vehicle:
    """Log ``name``'s vehicle with ``best`` applied at its campaign value (held where a condition is stated)."""
    p = best.hypothesis.params[0]
    value = best.values.get(p.short) if best.scope == "shared" else best.per_log.get(name, {}).get(p.short)
    on_car = vehicle if value is None else best.hypothesis.vehicle(vehicle, [value])
    return apply_conditions(on_car, cond)


def _worst(part: dict) -> tuple[str, float]:
    """(output, floors) of a part row's output farthest from its floor."""
    ratios = {n: d["ratio"] for n, d in part.get("floor_ratio", {}).items()}
    if not ratios:
        return "", float("nan")
    n = max(ratios, key=ratios.get)
    return n, ratios[n]


def _part_rows(cp: Campaign, logs: Sequence[tuple[str, Measurement, Conditions | None]], vehicle: Vehicle) -> list:
    """Per log and part: status and worst output (floors) before, and after the best hypothesis."""
    rows = []
    for name, meas, cond in logs:
        after = {}
        if cp.best is not None:
            veh = vehicle_after(cp.best, vehicle, name, cond)
            offset = cp.baseline[name]["time_offset"]
            after = {r.subsystem.name: r.to_dict() for r in compare_subsystems(meas, veh, time_offset=offset)}
        for part in cp.parts.get(name, []):
            w0, a = _worst(part), after.get(part["subsystem"], {})
            w1 = _worst(a) if a else ("", float("nan"))
            rows.append({"log": name, "level": part["level"], "part": part["subsystem"],
                         "before": part["status"], "worst before": w0[0], "floors before": w0[1],
                         "after": a.get("status", ""), "worst after": w1[0], "floors after": w1[1]})  # fmt: skip
    return rows


def _log_rows(cp: Campaign) -> list[dict]:
    """Per log: conditions, held nuisance terms, worst signal before and after the best hypothesis."""
    b, rows = cp.best, []
    for name, row in cp.baseline.items():
        rows.append({
            "log": name, "conditions": (row["conditions"].split(": ", 1) + [""])[1] or "-",
            "time offset [s]": row["time_offset"], "initial speed [m/s]": row["initial_speed"],
            "worst before": row["worst_signal"], "x limit before": row["worst_signal_ratio"],
            "within floor before": row["within_floor"],
            "worst after": b.worst.get(name, ("", 0.0))[0] if b else "",
            "x 2 limits after": b.worst.get(name, ("", float("nan")))[1] if b else float("nan"),
            "reaches floor after": b.reaches.get(name) if b else None,
            "criterion gain": b.gain.get(name) if b else None,
        })  # fmt: skip
    return rows


def _hypothesis_rows(cp: Campaign, top: int) -> list[dict]:
    """The ``top`` hypotheses: scope, criterion against the start, statement, evidence."""
    return [{"hypothesis": r.name, "scope": r.scope, "criterion vs start": r.ic - cp.ic0, "statement": r.statement(),
             "evidence in": ", ".join(r.evidence()), "above the floor on": ", ".join(r.contradicted())}
            for r in cp.results[:top]]  # fmt: skip


def write_campaign_report(
    cp: Campaign, logs: Sequence[tuple[str, Measurement, Conditions | None]], vehicle: Vehicle, out_dir: str | Path,
    top: int = 8,
) -> Path:  # fmt: skip
    """Write the campaign's one-page report into ``out_dir`` (module doc); returns its ``index.html``."""
    b = cp.best
    verdict = "".join(f"<p>{html.escape(line)}</p>" for line in cp.verdict_lines())
    after = f"after: {b.name} as fitted ({cp.verdict})" if b else "no hypothesis"
    intro = (f"<p>{len(cp.logs)} logs, {cp.n_simulations} simulations, {cp.wall_time_s:.1f} s. Before: the "
             f"starting model with each log's conditions; {html.escape(after)}.</p>{verdict}")  # fmt: skip
    sections = [
        ReportSection("Per log, before and after", tables=[("Logs (whole vehicle)", pd.DataFrame(_log_rows(cp)))]),
        ReportSection(
            "Per log and per part, before and after",
            html="<p>Each part replayed on the log's measured boundary signals (awd_sim.workbench.replay.hierarchy); "
            "floors = the output's residual in model-form floors.</p>",
            tables=[("Parts", pd.DataFrame(_part_rows(cp, logs, vehicle)))],
        ),
        ReportSection("Hypotheses", tables=[("Best first", pd.DataFrame(_hypothesis_rows(cp, top)))]),
    ]
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "campaign.json").write_text(cp.to_json() + "\n")
    return write_page(out, "awd_sim campaign report", sections, intro)
