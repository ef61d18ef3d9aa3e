"""Where it fails, part by part: each subsystem's isolated replay compared with the log (issue 17).

:func:`compare_subsystems` replays every :data:`awd_sim.workbench.replay.subsystems.SUBSYSTEMS` entry that the log can
test on its measured boundary and compares that part's outputs with the log by the same rules and thresholds as
the full comparison (:func:`awd_sim.workbench.residual.compare.compare`), at the time offset of the full comparison (one
logger clock per log, estimated on the vehicle's motion signals, or none): an offset fitted per part would absorb
that part's own dynamics (a hydraulic dead time) as a clock error.

A part is judged **consistent** when each of its continuous outputs stays within the model-form floor once the
sensor's own errors are allowed for (:func:`floor_ratio`): meas = (1 + k) sim + b with a scale k and a bias b
estimated with the priors of :mod:`awd_sim.workbench.nuisance` (sd 2 %, bias by unit), the residual's RMS in
units of sigma^2 = noise^2 + (FLOOR_FRACTION range)^2 + (LEVEL_FRACTION level)^2 + FLOOR_ABS[unit]^2 (the
diagnosis' floor without its low-pass and discretisation terms). A channel latency between a part's logged input
and output channels of up to :data:`TIMING_S` is a nuisance too: each part is judged at the latency within
+- TIMING_S (grid of :data:`TIMING_GRID`) where its outputs' floor ratios are smallest; that much cannot stand in
for a hydraulic dead time plus lag of 0.1 s or more. At most :data:`FLOOR_OK` floors is consistent. The compare
verdict (``params/compare_thresholds.yaml``, which a sensor's bias alone can fail) is reported beside it. The
discrete ``gear`` is compared but not judged on the floor.

Time offset: the parts are compared at the offset the caller gives (``time_offset`` [s]) or, by default, at
none: a part's inputs and outputs come from one logger. An offset estimated on the full-vehicle replay would be
pulled by the very model-form error the table is to locate (a missing hydraulic lag moves ax, and with it the
estimate, and with that every part), and one fitted per part would absorb the part's own dead time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from awd_sim.conventions import conventions
from awd_sim.params import Vehicle
from awd_sim.simulation import SimulationError
from awd_sim.workbench.nuisance import BIAS_PRIOR, FLOOR_ABS, FLOOR_FRACTION, LEVEL_FRACTION, SCALE_PRIOR
from awd_sim.workbench.replay.subsystems import SUBSYSTEMS, Subsystem, replay_subsystem, replayable
from awd_sim.workbench.residual.compare import CompareResult, compare
from awd_sim.workbench.residual.measurement import Measurement
from awd_sim.workbench.residual.metrics import noise_floor

__all__ = [
    "SubsystemResult", "compare_subsystems", "format_subsystems", "subsystem_section", "floor_ratio", "floors_at",
    "FLOOR_OK",
]  # fmt: skip


@dataclass
class SubsystemResult:
    """One row of the hierarchy table: ``status`` consistent | failing | not excited | not testable | diverged."""

    subsystem: Subsystem
    status: str
    reason: str = ""
    result: CompareResult | None = None
    simulated: pd.DataFrame | None = field(default=None, repr=False)
    floors: dict[str, tuple[float, dict]] = field(default_factory=dict)

    def failing_signals(self) -> list[str]:
        """The outputs beyond :data:`FLOOR_OK` floors."""
        return [n for n, (r, _) in self.floors.items() if r > FLOOR_OK]

    def worst(self) -> tuple[str, float] | None:
        """(signal, floor ratio) of the output farthest from its floor."""
        return max(((n, r) for n, (r, _) in self.floors.items()), key=lambda x: x[1], default=None)

    def to_dict(self) -> dict[str, Any]:
        sub = self.subsystem
        out: dict[str, Any] = {"subsystem": sub.name, "level": sub.level, "inputs": list(sub.inputs),
                               "outputs": list(sub.outputs), "status": self.status, "reason": self.reason}  # fmt: skip
        out["failing_signals"] = self.failing_signals()
        out["floor_ratio"] = {n: {"ratio": r, **d} for n, (r, d) in self.floors.items()}
        if self.result is not None:
            out["compare_pass"] = self.result.passed
            out["signals"] = {n: s.to_dict() for n, s in self.result.signals.items()}
        return out


def worst_signal(res: CompareResult) -> tuple[str, float] | None:
    """(name, NRMSE) of the compared signal with the largest NRMSE (None if no signal has one)."""
    vals = [(n, s.metrics.nrmse) for n, s in res.signals.items() if s.metrics.nrmse is not None]
    vals = [(n, v) for n, v in vals if np.isfinite(v)]
    return max(vals, key=lambda x: x[1]) if vals else None


#: a part is consistent when every judged output's floor ratio (RMS of the nuisance-corrected residual in floors)
#: is at most this
FLOOR_OK = 3.0
EDGE_S = 0.25  # [s] left out at each end of the log (the state before the log began is not in the replay)
NOT_ON_FLOOR = ("gear",)
TORQUE_FLOOR_ABS = 5.0  # [N*m] absolute model-form floor of a torque signal
TIMING_S = 0.02  # [s] latency between a part's logged input and output channels (two 100 Hz samples), a nuisance
TIMING_GRID = 9  # latencies tried in [-TIMING_S, TIMING_S]


def floor_ratio(
    meas: pd.DataFrame, sim: pd.DataFrame, name: str, offset: float | None, residual: bool = False
) -> tuple[float, dict] | None:
    """(RMS of the residual in model-form floors, {scale, bias, sigma, offset}) of signal ``name`` (module doc), or
    None with fewer than 20 common finite samples. ``offset`` [s]: measured(t) = simulated(t - offset).
    ``residual``: the normalised residual samples too (key ``residual``)."""
    tm = meas["t"].to_numpy(dtype=float)
    ts, ys_raw = sim["t"].to_numpy(dtype=float), sim[name].to_numpy(dtype=float)
    ym = meas[name].to_numpy(dtype=float)
    ys = np.interp(tm - (offset or 0.0), ts, ys_raw, left=np.nan, right=np.nan)
    ys_nan = np.interp(tm - (offset or 0.0), ts, np.isnan(ys_raw).astype(float), left=1.0, right=1.0)
    ok = np.isfinite(ym) & np.isfinite(ys) & (ys_nan == 0.0) & (tm >= tm[0] + EDGE_S) & (tm <= tm[-1] - EDGE_S)
    if ok.sum() < 20:
        return None
    ym, ys = ym[ok], ys[ok]
    unit = conventions().signals[name].unit
    lo, hi = np.percentile(ym, [1.0, 99.0])
    noise = noise_floor(meas[name].to_numpy(dtype=float))
    floor_abs = TORQUE_FLOOR_ABS if unit == "N*m" else FLOOR_ABS.get(unit, 0.0)
    sigma = math.sqrt(noise.sigma**2 + (FLOOR_FRACTION * (hi - lo)) ** 2
                      + (LEVEL_FRACTION * float(np.sqrt(np.mean(ym * ym)))) ** 2 + floor_abs**2)  # fmt: skip
    sigma = max(sigma, 1e-12)
    # ridge least squares of (meas - sim) / sigma on [sim, 1] / sigma with the priors' rows
    bias_sd = BIAS_PRIOR.get(unit, 0.0) or 3.0 * floor_abs
    a = np.vstack([np.column_stack([ys, np.ones_like(ys)]) / sigma, np.diag([1.0 / SCALE_PRIOR, 1.0 / bias_sd])])
    rhs = np.concatenate([(ym - ys) / sigma, [0.0, 0.0]])
    (k, b), *_ = np.linalg.lstsq(a, rhs, rcond=None)
    r = (ym - (1.0 + k) * ys - b) / sigma
    out = {"scale": float(k), "bias": float(b), "sigma": sigma, "offset": offset}
    if residual:
        out["residual"] = r
    return float(np.sqrt(np.mean(r * r))), out


def floors_at(tab: pd.DataFrame, sim: pd.DataFrame, names: list[str], offset: float | None) -> dict:
    """{signal: floor_ratio} at the latency nuisance (module doc) that minimises the sum of squared ratios."""
    best: dict = {}
    for d in np.linspace(-TIMING_S, TIMING_S, TIMING_GRID):
        got = {c: fr for c in names if (fr := floor_ratio(tab, sim, c, (offset or 0.0) + d)) is not None}
        if not best or sum(r * r for r, _ in got.values()) < sum(r * r for r, _ in best.values()):
            best = got
    return best


def _judge(
    sub: Subsystem, meas: Measurement | pd.DataFrame, vehicle: Vehicle, thresholds, offset, sim: pd.DataFrame | None
) -> SubsystemResult:
    why = replayable(sub, meas, vehicle)
    if why is not None:
        return SubsystemResult(sub, "not testable", why)
    tab = meas.table if isinstance(meas, Measurement) else meas
    try:
        sim = replay_subsystem(sub, meas, vehicle) if sim is None else sim
    except (SimulationError, ArithmeticError) as e:
        return SubsystemResult(sub, "diverged", str(e))
    try:
        res = compare(meas, sim, thresholds, time_offset=offset, label=sub.name)
    except ValueError:  # no common signal with data (e.g. the pack never slips)
        why = f"no sample of {list(sub.outputs)} where both log and replay have one"
        if sub.name == "clutch_pack":
            why += " (the pack never slips beyond the sensors' scale errors)"
        return SubsystemResult(sub, "not testable", why, None, sim)
    if not res.signals:
        return SubsystemResult(sub, "not testable", "no output signal with data", res, sim)
    if sub.name != "vehicle" and all(x.status == "flat" or x.excited is False for x in res.signals.values()):
        return SubsystemResult(sub, "not excited", "its outputs do not move beyond their noise", res, sim)
    floors = floors_at(tab, sim, [c for c in res.signals if c not in NOT_ON_FLOOR], res.time_offset)
    if not floors:
        return SubsystemResult(sub, "not testable", "no continuous output with 20 samples", res, sim)
    status = "consistent" if all(f[0] <= FLOOR_OK for f in floors.values()) else "failing"
    return SubsystemResult(sub, status, "", res, sim, floors)


def compare_subsystems(
    measured: Measurement | pd.DataFrame,
    vehicle: Vehicle,
    thresholds=None,
    *,
    time_offset: float | None = None,
    vehicle_run: pd.DataFrame | None = None,
    names: tuple[str, ...] | None = None,
) -> list[SubsystemResult]:
    """Every subsystem (or those in ``names``) replayed on ``measured`` and judged (module doc), in hierarchy order.

    ``time_offset`` [s]: the log's offset between input and output channels (module doc; None: none).
    ``vehicle_run``: the full open-loop replay if the caller has run it already."""
    return [
        _judge(sub, measured, vehicle, thresholds, time_offset, vehicle_run if sub.name == "vehicle" else None)
        for sub in SUBSYSTEMS
        if names is None or sub.name in names
    ]


def format_subsystems(rows: list[SubsystemResult]) -> str:
    """The hierarchy table: level, subsystem, status, the output farthest from its floor (in floors), the
    compare verdict of its outputs, and the failing outputs (or why it is not testable)."""
    nw = max([len("subsystem"), *(len(r.subsystem.name) for r in rows)])
    ww = max([len("worst (floors)"), *(len(f"{w[0]} ({w[1]:.1f})") for r in rows if (w := r.worst()))])
    lines = [f"{'level':10s} {'subsystem':{nw}s} {'status':13s} {'worst (floors)':{ww}s} {'compare':8s} failing / why"]
    for r in rows:
        w = r.worst()
        worst = f"{w[0]} ({w[1]:.1f})" if w else "-"
        cmp = "-" if r.result is None else ("PASS" if r.result.passed else "FAIL")
        detail = ", ".join(r.failing_signals()) if r.status == "failing" else r.reason
        lines.append(f"{r.subsystem.level:10s} {r.subsystem.name:{nw}s} {r.status:13s} {worst:{ww}s} {cmp:8s} {detail}")
    first = next((r for r in rows if r.status == "failing"), None)
    lines.append(
        f"first failing part: {first.subsystem.name} ({first.subsystem.text})" if first else "no part fails on its own"
    )
    lines.append(f"(consistent: every output within {FLOOR_OK:g} model-form floors after the sensor's scale and bias)")
    return "\n".join(line.rstrip() for line in lines)


def _table(rows: list[SubsystemResult]) -> pd.DataFrame:
    recs = []
    for r in rows:
        w = r.worst()
        recs.append({
            "level": r.subsystem.level, "subsystem": r.subsystem.name, "status": r.status,
            "inputs (measured)": ", ".join(r.subsystem.inputs), "outputs": ", ".join(r.subsystem.outputs),
            "worst output": w[0] if w else "", "floors": w[1] if w else np.nan,
            "compare": "" if r.result is None else ("PASS" if r.result.passed else "FAIL"),
            "failing / why": ", ".join(r.failing_signals()) if r.status == "failing" else r.reason,
        })  # fmt: skip
    return pd.DataFrame(recs)


def _plot_part(r: SubsystemResult, meas: pd.DataFrame, path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(r.floors)
    fig, axes = plt.subplots(len(names), 1, figsize=(9, 2.4 * len(names)), squeeze=False)
    for ax, n in zip(axes[:, 0], names, strict=True):
        ax.plot(meas["t"], meas[n], lw=0.8, label="measured")
        ax.plot(r.simulated["t"], r.simulated[n], lw=0.8, label=f"{r.subsystem.name} replay")
        ax.set_ylabel(f"{n} [{conventions().signals[n].unit}]")
        ax.set_title(f"{n}: {r.floors[n][0]:.1f} floors", fontsize=9)
        ax.legend(fontsize=8)
    axes[-1, 0].set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def subsystem_section(rows: list[SubsystemResult], measured: Measurement | pd.DataFrame):
    """The report section of the hierarchy table, with a plot of each failing part's outputs (report.py)."""
    from awd_sim.workbench.reporting.report import ReportSection

    tab = measured.table if isinstance(measured, Measurement) else measured
    first = next((r for r in rows if r.status == "failing"), None)
    lead = f"First failing part: <b>{first.subsystem.name}</b>." if first else "No part fails on its own."
    text = (
        f"<p>{lead} Each part is replayed open loop on the measured signals at its boundary; consistent = every "
        f"output within {FLOOR_OK:g} model-form floors after its sensor's scale and bias (awd_sim.workbench."
        "hierarchy). Read top-down: components, subsystems, then the system.</p>"
    )
    plotted = [r for r in rows if r.status == "failing" and r.simulated is not None and r.subsystem.name != "vehicle"]
    figs = [(f"part_{r.subsystem.name}.png", lambda p, r=r: _plot_part(r, tab, p)) for r in plotted]
    return ReportSection("Where it fails, part by part", html=text, tables=[("Subsystems", _table(rows))], figures=figs)
