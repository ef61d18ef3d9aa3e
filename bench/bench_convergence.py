"""Step convergence of every shipped scenario (prints a table; issue 7 item 11).

Each scenario runs at its own default steps (cosim_step / internal_step from its file) and at steps 10x
finer; the table gives, per compared signal, NRMSE = RMS(default - fine) / range(fine) at the default run's
sample instants (the fine run sampled at the same t_k). Signals whose fine range is below NOISE_FLOOR (not
excited by the manoeuvre, e.g. ay on a straight run) are listed apart. The gear, a discrete signal, is judged
by its shift instants instead (largest |t_default - t_fine| over the shifts; NRMSE of a step signal only
measures that timing).

    python bench/bench_convergence.py [--scenario NAME ...] [--refine 10] [--limit 0.01]

Exit 1 when a signal exceeds --limit (default 1 %).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from awd_sim.conventions import OUTPUT_SIGNALS  # noqa: E402
from awd_sim.params import load_scenario, load_vehicle  # noqa: E402
from awd_sim.simulation import simulate  # noqa: E402

VEHICLE_OF = {"ice": "ice_suv.yaml", "vf8": "vf8.yaml"}
#: range below which a signal is not excited [signal units]: slip ratios below 1 % (an undriven wheel's slip,
#: under what wheel-speed sensors resolve) are listed apart with their NRMSE, not hidden
NOISE_FLOOR = {"default": 1e-3, **{f"wheel_slip_{w}": 0.01 for w in ("fl", "fr", "rl", "rr")}}


def shift_instants(t: np.ndarray, gear: np.ndarray) -> list[tuple[float, int]]:
    """(time [s], new gear) of every gear change."""
    idx = np.nonzero(np.diff(gear))[0] + 1
    return [(float(t[i]), int(gear[i])) for i in idx]


def shift_timing_error(coarse, fine) -> float | None:
    """Largest |t_coarse - t_fine| [s] over the shifts; None if there are none; inf if the sequences differ."""
    a, b = (
        shift_instants(coarse.t.to_numpy(), coarse.gear.to_numpy()),
        shift_instants(fine.t.to_numpy(), fine.gear.to_numpy()),
    )
    if not a and not b:
        return None
    if [g for _, g in a] != [g for _, g in b]:
        return float("inf")
    return max(abs(x - y) for (x, _), (y, _) in zip(a, b, strict=True))


def convergence(vehicle_file: Path, scenario_file: Path, refine: int):
    """({signal: NRMSE of the default steps vs steps / refine}, {same for signals below their floor},
    shift timing error [s] or None, default step [s], wall time [s])."""
    veh, sc = load_vehicle(vehicle_file), load_scenario(scenario_file)
    t0 = time.perf_counter()
    coarse = simulate(veh, sc).table
    fine_sc = dataclasses.replace(sc, cosim_step=sc.cosim_step / refine, internal_step=sc.internal_step / refine)
    fine = simulate(veh, fine_sc).table.iloc[::refine].reset_index(drop=True)
    wall = time.perf_counter() - t0
    n = min(len(coarse), len(fine))
    out, quiet = {}, {}
    for s in OUTPUT_SIGNALS:
        if s == "gear":
            continue
        y, yhat = fine[s].to_numpy()[:n], coarse[s].to_numpy()[:n]
        rng = float(np.nanmax(y) - np.nanmin(y))
        if not np.isfinite(rng) or rng <= 0.0:
            continue
        err = float(np.sqrt(np.nanmean((yhat - y) ** 2)) / rng)
        (out if rng >= NOISE_FLOOR.get(s, NOISE_FLOOR["default"]) else quiet)[s] = err
    return out, quiet, shift_timing_error(coarse[:n], fine[:n]), sc.cosim_step, wall


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", nargs="*", help="scenario names (default: every file in params/scenarios)")
    ap.add_argument("--refine", type=int, default=10, help="step refinement factor of the reference run")
    ap.add_argument("--limit", type=float, default=0.01, help="NRMSE limit per signal (fraction)")
    args = ap.parse_args()
    files = sorted((ROOT / "params/scenarios").glob("*.yaml"))
    if args.scenario:
        files = [f for f in files if f.stem in args.scenario]
    worst_all = 0.0
    print(f"{'scenario':24s} {'step':>7s} {'worst signal':>20s} {'NRMSE':>8s}  signals > {args.limit:.1%}  (wall)")
    for f in files:
        veh = ROOT / "params" / VEHICLE_OF[f.stem.split("_")[0]]
        res, quiet, shift_err, dt, wall = convergence(veh, f, args.refine)
        worst = max(res, key=res.get)
        over = [f"{s} {v:.2%}" for s, v in sorted(res.items(), key=lambda kv: -kv[1]) if v > args.limit]
        print(
            f"{f.stem:24s} {dt * 1e3:5.1f}ms {worst:>20s} {res[worst]:8.3%}  {', '.join(over) or '-'}  ({wall:.0f} s)"
        )
        if shift_err is not None:
            print(f"{'':24s} shift instants: largest difference {shift_err * 1e3:.0f} ms")
        if quiet:
            q = max(quiet, key=quiet.get)
            print(f"{'':24s} not excited (range below floor): worst {q} {quiet[q]:.2%}")
        worst_all = max(worst_all, res[worst])
    print(f"worst NRMSE over all scenarios and signals: {worst_all:.3%} (limit {args.limit:.1%})")
    return 0 if worst_all <= args.limit else 1


if __name__ == "__main__":
    raise SystemExit(main())
