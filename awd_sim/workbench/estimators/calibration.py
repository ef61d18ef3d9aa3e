"""Step 0 of the validation loop: calibrate the baseline on reference runs before any diagnosis.

``awd-sim calibrate MEAS... --vehicle V --params P1 P2 ... --out V2`` fits the named parameters (dotted paths as
in :func:`awd_sim.workbench.estimators.knobs.knob`: ``body.mass``, ``tire.cornering_stiffness_rear``,
``effects.aero_drag.drag_coefficient``, ...) to all the reference logs at once: the residuals of
:class:`awd_sim.workbench.estimators.fit.Objective` (one per log, its own time offset profiled) are stacked and
minimised by :func:`awd_sim.workbench.estimators.fit.least_squares_fd` (bounded trf, finite-difference Jacobian batched
over the logs' variants). Uncertainty: :func:`awd_sim.workbench.estimators.fit.covariance` of the stacked residual
(inflated by N / N_eff). Each log is replayed with its test conditions (its sidecar,
:mod:`awd_sim.workbench.replay.conditions`); a folder expands to its logs (a campaign). The per-log, per-signal NRMSE
before and after is reported: what the calibrated model still misses on its reference runs is the model-form floor a
later diagnosis has to live with.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from awd_sim.executor import Executor, executor_of
from awd_sim.params import Vehicle
from awd_sim.workbench.estimators.fit import Objective, covariance, least_squares_fd
from awd_sim.workbench.estimators.knobs import at_bounds, bound_message, knob
from awd_sim.workbench.replay.conditions import Conditions, apply_conditions
from awd_sim.workbench.residual.measurement import Measurement

__all__ = ["Calibration", "calibrate", "format_calibration"]


@dataclass
class Calibration:
    """Calibrated ``params`` (SI) with 1-sigma ``uncertainty``, start values, the vehicle, costs per log."""

    params: dict[str, float]
    uncertainty: dict[str, float]
    initial: dict[str, float]
    vehicle: Vehicle
    cost_before: list[float]
    cost_after: list[float]
    sources: list[str]
    n_simulations: int
    message: str
    signals: list[list[str]] = field(default_factory=list)
    bounds: dict[str, tuple[float, float]] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {
            "params": self.params,
            "uncertainty": self.uncertainty,
            "initial": self.initial,
            "cost_before": self.cost_before,
            "cost_after": self.cost_after,
            "logs": self.sources,
            "signals": self.signals,
            "n_simulations": self.n_simulations,
            "message": self.message,
        }


def calibrate(
    measurements: Sequence[Measurement],
    vehicle: Vehicle,
    params: Sequence[str],
    *,
    max_nfev: int = 10,
    fd_step: float = 0.02,
    processes: int | Executor | None = 2,
    conditions: Sequence[Conditions | None] | None = None,
) -> Calibration:
    """Fit ``params`` of ``vehicle`` to every log in ``measurements`` together (module doc). ``conditions``: each
    log's test conditions (its sidecar), applied to the vehicle replayed on that log; the calibrated vehicle is
    the car's, without them."""
    if not params:
        raise ValueError("calibrate: no parameter given (--params P1 P2 ...)")
    if not measurements:
        raise ValueError("calibrate: no reference log given")
    knobs = [knob(p, vehicle) for p in params]
    for kn in knobs:
        parts = kn.path.split(".")
        if parts[0] == "effects" and not vehicle.on(parts[1]):
            raise ValueError(f"calibrate: effect {parts[1]!r} is disabled in {vehicle.source or vehicle.name}")
    conds = list(conditions) if conditions is not None else [None] * len(measurements)
    pairs = zip(measurements, conds, strict=True)
    objs = [Objective(m, apply_conditions(vehicle, c), processes=processes) for m, c in pairs]
    x0 = np.array([kn.get(vehicle) for kn in knobs])
    u0 = np.clip([kn.to_u(x) for kn, x in zip(knobs, x0, strict=True)], 0.0, 1.0)

    def build(u: np.ndarray) -> Vehicle:
        v = vehicle
        for kn, ui in zip(knobs, u, strict=True):
            v = kn.set(v, kn.to_x(ui))
        return v

    def evaluate(us: list[np.ndarray]) -> list[np.ndarray]:
        vehs = [build(u) for u in us]
        per_log = [o.residuals([apply_conditions(v, c) for v in vehs]) for o, c in zip(objs, conds, strict=True)]
        return [np.concatenate([r[j] for r in per_log]) for j in range(len(us))]

    out = least_squares_fd(evaluate, np.asarray(u0), fd_step=fd_step, max_nfev=max_nfev)
    final = build(out.u)
    after = [o.residuals([apply_conditions(final, c)])[0] for o, c in zip(objs, conds, strict=True)]
    cov = covariance(out.r, out.jac, len(knobs))
    span = np.array([kn.high - kn.low for kn in knobs])
    std = np.sqrt(np.diag(cov)) * span
    return Calibration(
        params={kn.path: kn.to_x(u) for kn, u in zip(knobs, out.u, strict=True)},
        uncertainty={kn.path: float(s) for kn, s in zip(knobs, std, strict=True)},
        initial={kn.path: float(x) for kn, x in zip(knobs, x0, strict=True)},
        vehicle=final,
        cost_before=[float(o.base_residual @ o.base_residual) for o in objs],
        cost_after=[float(r @ r) for r in after],
        sources=[m.source for m in measurements],
        n_simulations=sum(o.n_sims for o in objs),
        message=out.message,
        signals=[list(o.signals) for o in objs],
        bounds={kn.path: (float(kn.low), float(kn.high)) for kn in knobs},
    )


def format_calibration(res: Calibration) -> str:
    lines = [f"{'parameter':44s} {'initial':>12s} {'calibrated':>12s} {'1-sigma':>12s}"]
    for k, v in res.params.items():
        lines.append(f"{k:44s} {res.initial[k]:12.6g} {v:12.6g} {res.uncertainty[k]:12.3g}")
    for src, c0, c1 in zip(res.sources, res.cost_before, res.cost_after, strict=True):
        lines.append(f"log {src}: cost {c0:.6g} -> {c1:.6g} ({100 * (1 - c1 / c0) if c0 > 0 else 0:.1f} % lower)")
    lines.append(f"{res.n_simulations} simulations; {res.message}")
    return "\n".join(lines)


def cmd_calibrate_params(args: Any) -> int:
    """The ``calibrate --params`` branch of the CLI (awd_sim.workbench.calibrate_cmd._cmd_calibrate)."""
    from awd_sim.params import load_vehicle
    from awd_sim.workbench.cli_io import InputError, expand_logs, load_checked
    from awd_sim.workbench.replay.conditions import conditions_for_log

    paths = expand_logs([args.meas, *(getattr(args, "more_meas", None) or [])])
    if getattr(args, "conditions", None) and len(paths) > 1:
        raise InputError("--conditions: not with several logs (each log's sidecar <log>.conditions.yaml gives its own)")
    veh = load_vehicle(args.vehicle)
    from awd_sim.workbench.residual.sensors import sensors_for_log

    chan, dbc, explicit = getattr(args, "channels", None), getattr(args, "dbc", None), getattr(args, "sensors", None)
    conds = [conditions_for_log(p, getattr(args, "conditions", None)) for p in paths]
    meas = [load_checked(p, apply_conditions(veh, c), chan, dbc, sensors_for_log(p, explicit))
            for p, c in zip(paths, conds, strict=True)]  # fmt: skip
    for p, c in zip(paths, conds, strict=True):
        if c is not None and c.describe():
            print(f"note: {p.name}: {c.describe()}")
    names = [n for p in args.params for n in p.split(",") if n.strip()]
    try:
        res = calibrate(meas, veh, names, max_nfev=args.max_nfev, processes=executor_of(args), conditions=conds)
    except ValueError as e:
        raise InputError(f"{args.vehicle}: {e}") from e
    print(f"calibration of {veh.name} on {len(meas)} reference log(s)")
    print(format_calibration(res))
    out = args.apply
    if args.json:
        import json
        from pathlib import Path

        p = Path(args.json)
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(json.dumps(res.to_dict(), indent=2) + "\n")
        print(f"json: {p}")
    hits = at_bounds(res.params, res.bounds)
    if hits:
        print(f"error: {bound_message(hits, res.params)}; nothing written to {out}" if out else
              f"error: {bound_message(hits, res.params)}", file=sys.stderr)  # fmt: skip
        return 1
    if out:
        from awd_sim.params_roundtrip import save_vehicle_like_source

        print(f"calibrated vehicle: {save_vehicle_like_source(res.vehicle, out)}")
    return 0
