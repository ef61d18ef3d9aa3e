"""Calibrate the VF8 values seed 001 omits against its Table 2, and cross-validate that calibration.

The seed gives mass, weight split, Cd, f, dimensions, motor torque and power. It omits the road friction, the
tire curve shape, the CG height and the reduction ratio; the model also needs a rear motor torque, a system
torque demand and a start delay. ``calibrate(splits, names)`` fits the parameters ``names`` to the three Table 2
numbers (time to 100 km/h, peak a_x, distance) of the torque splits ``splits`` together (one parameter set; no
per-split tuning), deterministically (scipy least_squares, finite differences, fixed start point).

params/vf8.yaml is the fit of all 8 parameters to all 9 numbers: a CALIBRATION FIT, so its agreement with
Table 2 (tests/test_seed_001_table2.py) says the model can be fitted, not that it predicts. The honest check is
leave-one-split-out cross-validation (``--crossval``): fit on two splits, predict the third, for each split in
turn. The folds fit the reduced set ``FOLD_NAMES`` (see there for why) from the Table-2-independent ``PRIOR``.

    python examples/calibrate_vf8.py                 # vf8.yaml against Table 2 (the calibration fit)
    python examples/calibrate_vf8.py --fit           # refit all 8 parameters to all 9 numbers (from vf8.yaml)
    python examples/calibrate_vf8.py --sensitivity   # elasticities of the 9 numbers to the 8 parameters
    python examples/calibrate_vf8.py --crossval      # 3 folds + the reduced-set fit of all 3 splits, writes
                                                     # params/vf8_crossval/table2_folds.json (about 3-4 min)
"""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from awd_sim.params import Vehicle, load_scenario, load_vehicle
from awd_sim.reference import SEED_001_TABLE2
from awd_sim.simulation import simulate, summary

ROOT = Path(__file__).resolve().parent.parent
SPLITS = ("0_100", "50_50", "100_0")
QUANTITIES = ("time_0_100_s", "peak_ax_mps2", "distance_0_100_m")
TABLE2 = SEED_001_TABLE2  # seed 001 Table 2: time to 100 km/h [s], peak acceleration [m/s^2], distance [m]
FOLDS_JSON = ROOT / "params" / "vf8_crossval" / "table2_folds.json"
COMMAND = "python examples/calibrate_vf8.py --crossval"
# The seed's mean speeds up to 100 km/h are only 0.43-0.45 of 27.78 m/s: impossible for a car that
# accelerates from t = 0 with a falling acceleration. They fit a car whose clock starts about a second
# before the drive torque does (the driver's reaction / the model's start-up); that delay is calibrated
# as the scenario's step_time and Table 2 times are taken from t = 0 (summary key time_0_100_from_start_s).
#
# The three peak accelerations are also inconsistent with one road friction if the single-axle runs were
# traction limited: with the seed's load-transfer equations, 100:0 at 2.88 m/s^2 and 50:50 at 5.97 m/s^2
# would need the front axle to deliver more force at the higher acceleration (lower front load). They are
# consistent with per-motor torque limits: the front motor at the seed's 250 N*m, a stronger rear motor,
# and a system torque demand shared by the split. Those are the calibrated values.
NAMES = ("peak_friction", "slip_at_peak", "shape_factor", "cg_height", "reduction_ratio",
         "rear_motor_torque_max", "system_torque_max", "start_delay")  # fmt: skip
BOUNDS = {"peak_friction": (0.6, 1.1), "slip_at_peak": (0.05, 0.2), "shape_factor": (1.05, 1.9),
          "cg_height": (0.45, 0.75), "reduction_ratio": (8.0, 14.0), "rear_motor_torque_max": (200.0, 500.0),
          "system_torque_max": (4000.0, 9000.0), "start_delay": (0.0, 2.5)}  # fmt: skip
# Start point of the cross-validation folds, chosen WITHOUT Table 2 (so no fold sees its held-out split through
# it): generic dry asphalt (mu 1.0, peak at 10 % slip), the tire shape, CG height and reduction ratio first
# assumed in this repository before any calibration (commit 3900cf4: 1.3, 0.58 m, 11.9), the rear motor at the
# seed's 250 N*m, no start delay.
PRIOR = {"peak_friction": 1.0, "slip_at_peak": 0.10, "shape_factor": 1.3, "cg_height": 0.58, "reduction_ratio": 11.9,
         "rear_motor_torque_max": 250.0, "system_torque_max": None, "start_delay": 0.0}  # fmt: skip
# What each fold fits (the same four in every fold, all of them shared by the splits; 6 numbers per fold):
# - reduction_ratio: sets the front motor's axle torque 250 N*m x G (100:0, front share of 50:50) and, with
#   rear_motor_torque_max, the rear one (0:100, rear share of 50:50);
# - rear_motor_torque_max: the rear motor limit (0:100, 50:50);
# - start_delay: every time from t = 0;
# - shape_factor: the only tire/CG value Table 2 sees at all (elasticity of a peak a_x up to 0.14, --sensitivity).
# Held at the PRIOR: peak_friction, slip_at_peak and cg_height. No run is traction limited, so Table 2 does not
# see them (every elasticity below 0.01 %/%, --sensitivity): fitting them would only let them wander.
# system_torque_max is tied to the motors, T_sys = (250 N*m + T_rear) x G (the driver's full demand is what the
# two motors can deliver together: the rule of commit 3900cf4, 2 x 250 N*m x G, with the rear motor's own
# limit). It only binds in 50:50 (0:100 and 100:0 are motor limited), so held out 50:50 it could not be fitted,
# and fitted freely beside G and T_rear with 50:50 in training, G and T_sys trade (only 250 G + T_sys/2 is seen).
FOLD_NAMES = ("shape_factor", "reduction_ratio", "rear_motor_torque_max", "start_delay")


def variant(base: Vehicle, p: dict[str, float]) -> Vehicle:
    """``base`` with the calibrated values ``p`` (keys of NAMES; system_torque_max None = tied to the motors)."""
    g, t_rear = p["reduction_ratio"], p["rear_motor_torque_max"]
    t_sys = p["system_torque_max"]
    if t_sys is None:
        t_sys = (base.ev.motor_front.torque_max + t_rear) * g
    tire = dataclasses.replace(
        base.tire, peak_friction=p["peak_friction"], slip_at_peak=p["slip_at_peak"], shape_factor=p["shape_factor"]
    )
    body = dataclasses.replace(base.body, cg_height=p["cg_height"])
    mf = dataclasses.replace(base.ev.motor_front, reduction_ratio=g)
    mr = dataclasses.replace(base.ev.motor_rear, reduction_ratio=g, torque_max=t_rear)
    ev = dataclasses.replace(base.ev, motor_front=mf, motor_rear=mr, system_torque_max=float(t_sys))
    return dataclasses.replace(base, tire=tire, body=body, ev=ev)


def vehicle_params(veh: Vehicle, delay: float) -> dict[str, float]:
    """The NAMES values of a vehicle file (and the scenarios' start delay)."""
    return {"peak_friction": veh.tire.peak_friction, "slip_at_peak": veh.tire.slip_at_peak,
            "shape_factor": veh.tire.shape_factor, "cg_height": veh.body.cg_height,
            "reduction_ratio": veh.ev.motor_front.reduction_ratio,
            "rear_motor_torque_max": veh.ev.motor_rear.torque_max, "system_torque_max": veh.ev.system_torque_max,
            "start_delay": delay}  # fmt: skip


def figures(base: Vehicle, p: dict[str, float], splits=SPLITS) -> dict[str, tuple[float, float, float]]:
    """Model Table 2 figures with values ``p``: split -> (time from t = 0 [s], peak a_x [m/s^2], distance [m])."""
    veh, out = variant(base, p), {}
    for s in splits:
        sc = load_scenario(ROOT / f"params/scenarios/vf8_0_100_{s}.yaml")
        sc = dataclasses.replace(sc, step_time=float(max(p["start_delay"], 0.0)))
        sm = summary(simulate(veh, sc).table, sc)
        out[s] = (sm["time_0_100_from_start_s"] or 99.0, sm["peak_ax_mps2"], sm["distance_0_100_m"] or 999.0)
    return out


def errors_percent(fig: dict[str, tuple[float, float, float]]) -> dict[str, list[float]]:
    """split -> relative errors [%] against Table 2."""
    return {s: [100.0 * (f[i] / TABLE2[s][i] - 1.0) for i in range(3)] for s, f in fig.items()}


@dataclasses.dataclass
class Fit:
    splits: tuple[str, ...]
    fitted: tuple[str, ...]
    params: dict[str, float]
    cost: float  # sum of squared relative errors over the fitted splits' 3 numbers
    nfev: int  # residual evaluations, without the finite-difference Jacobian's
    wall_s: float
    cpu_s: float


def calibrate(splits, names=FOLD_NAMES, start: dict | None = None, base: Vehicle | None = None) -> Fit:
    """Least-squares fit of ``names`` to the Table 2 numbers of ``splits``; the other values stay at ``start``.

    Residuals: relative errors (model / seed - 1) of time, peak a_x and distance of every split in ``splits``,
    equally weighted. Parameters are scaled to their BOUNDS; trust-region reflective with 2-point finite
    differences (step 1 % of the bound range, larger than the 5 ms grid's noise). Deterministic.
    """
    base = base or load_vehicle(ROOT / "params/vf8.yaml")
    start = dict(PRIOR if start is None else start)
    splits, names = tuple(splits), tuple(names)
    lo = np.array([BOUNDS[n][0] for n in names])
    span = np.array([BOUNDS[n][1] - BOUNDS[n][0] for n in names])

    def params_of(u):
        return {**start, **dict(zip(names, (lo + span * u).tolist(), strict=True))}

    def residuals(u):
        f = figures(base, params_of(u), splits)
        return np.array([f[s][i] / TABLE2[s][i] - 1.0 for s in splits for i in range(3)])

    u0 = np.clip((np.array([start[n] for n in names]) - lo) / span, 0.0, 1.0)
    t0, c0 = time.perf_counter(), time.process_time()
    res = least_squares(residuals, u0, bounds=(0.0, 1.0), diff_step=0.01, x_scale=1.0, xtol=1e-4, ftol=1e-6,
                        max_nfev=60)  # fmt: skip
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return Fit(splits, names, params_of(res.x), float(2 * res.cost), int(res.nfev), wall, cpu)


def sensitivity(base: Vehicle, p: dict[str, float]) -> None:
    """Print d ln(figure) / d ln(parameter) [%/%] of the 9 numbers (start_delay: per +2 % of its value)."""
    f0 = figures(base, p)
    for n in NAMES:
        q = dict(p)
        q[n] = p[n] * 1.02
        f = figures(base, q)
        row = {s: np.round([50 * (f[s][i] / f0[s][i] - 1) for i in range(3)], 3).tolist() for s in SPLITS}
        print(f"{n:22s}", row)


def _git(*args: str) -> str:
    try:
        return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True).stdout.strip()
    except OSError:
        return "unknown"


def _record(fit: Fit, fig: dict) -> dict:
    return {
        "fitted_on": list(fit.splits),
        "fitted": list(fit.fitted),
        "params": fit.params,
        "cost": fit.cost,
        "nfev": fit.nfev,
        "wall_s": round(fit.wall_s, 1),
        "cpu_s": round(fit.cpu_s, 1),
        "figures": {s: list(v) for s, v in fig.items()},
        "error_percent": errors_percent(fig),
    }


def crossval(base: Vehicle) -> dict:
    """The three leave-one-split-out folds and the same reduced-set fit on all three splits (in-sample only)."""
    folds = []
    for held in SPLITS:
        fit = calibrate([s for s in SPLITS if s != held], base=base)
        folds.append({"held_out": held, **_record(fit, figures(base, fit.params))})
        print(f"fold held out {held}: {fit.wall_s:.0f} s wall, {fit.cpu_s:.0f} s CPU", file=sys.stderr)
    fit = calibrate(SPLITS, base=base)
    all3 = _record(fit, figures(base, fit.params))
    vf8 = vehicle_params(base, load_scenario(ROOT / "params/scenarios/vf8_0_100_50_50.yaml").step_time)
    fig = figures(base, vf8)
    return {
        "command": COMMAND,
        "commit": _git("rev-parse", "HEAD"),
        "uncommitted_code": _git("status", "--porcelain", "--untracked-files=no", "awd_sim").splitlines(),
        "seed_table2": {s: list(v) for s, v in TABLE2.items()},
        "quantities": list(QUANTITIES),
        "prior": PRIOR,
        "folds": folds,
        "reduced_fit_all_splits": all3,
        "vf8_yaml_fit": {
            "params": vf8,
            "figures": {s: list(v) for s, v in fig.items()},
            "error_percent": errors_percent(fig),
        },
    }


def crossval_table(res: dict) -> list[str]:
    """Markdown: per held-out split, predicted vs seed, the error and the same fold's in-sample errors."""
    lines = ["| held out | fitted on | time [s] pred / seed | peak a_x [m/s^2] pred / seed | distance [m] pred / seed "
             "| in-sample errors of the fold [%] (time, peak, distance) |", "|---|---|---|---|---|---|"]  # fmt: skip
    for f in res["folds"]:
        s = f["held_out"]
        pred, seed, err = f["figures"][s], res["seed_table2"][s], f["error_percent"][s]
        cells = [f"{pred[i]:.{(2, 2, 1)[i]}f} / {seed[i]:g} ({err[i]:+.1f} %)" for i in range(3)]
        ins = "; ".join(
            f"{t.replace('_', ':')}: " + ", ".join(f"{e:+.1f}" for e in f["error_percent"][t]) for t in f["fitted_on"]
        )
        lines.append(f"| {s.replace('_', ':')} | {' + '.join(t.replace('_', ':') for t in f['fitted_on'])} | "
                     f"{' | '.join(cells)} | {ins} |")  # fmt: skip
    return lines


def main() -> int:
    base = load_vehicle(ROOT / "params/vf8.yaml")
    p = vehicle_params(base, load_scenario(ROOT / "params/scenarios/vf8_0_100_50_50.yaml").step_time)
    if "--sensitivity" in sys.argv:
        sensitivity(base, p)
        return 0
    if "--crossval" in sys.argv:
        res = crossval(base)
        FOLDS_JSON.parent.mkdir(parents=True, exist_ok=True)
        FOLDS_JSON.write_text(json.dumps(res, indent=1) + "\n")
        print("\n".join(crossval_table(res)))
        for f in res["folds"]:
            print(f"held out {f['held_out']}: fitted", {n: round(f["params"][n], 4) for n in f["fitted"]})
        a = res["reduced_fit_all_splits"]
        print("reduced set on all 3 splits: fitted", {n: round(a["params"][n], 4) for n in a["fitted"]},
              "errors %", {s: np.round(e, 1).tolist() for s, e in a["error_percent"].items()})  # fmt: skip
        print(f"-> {FOLDS_JSON}")
        return 0
    if "--fit" in sys.argv:
        fit = calibrate(SPLITS, names=NAMES, start=p, base=base)
        p = fit.params
        print("fitted:", {n: round(v, 4) for n, v in p.items()}, "cost", fit.cost, f"({fit.wall_s:.0f} s)")
    f = figures(base, p)
    for s, e in errors_percent(f).items():
        print(s, "model", np.round(f[s], 3), "seed", TABLE2[s], "error %", np.round(e, 1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
