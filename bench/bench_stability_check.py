"""Time of one co-simulation stability check (awd_sim.models.powertrain_ice.check_cosim_stability), issue 18.

    .venv/bin/python bench/bench_stability_check.py [--points N] [--repeat R]

The check walks gears x converter SR points x 3 engine speeds (720 points for 6 gears and a 41-point table).
"compiled": one call of the compiled walk (powertrain_ice._worst_growth) as the check does on a cache miss;
"python": the same walk in Python over the reference exchange_spectral_radius (how the check ran before issue 18).
The ICE SUV with its converter table interpolated to N points (default 41). Prints the median and minimum of R
runs each and the load average (the machine is shared). Asserts nothing.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from awd_sim.conventions import data_dir  # noqa: E402
from awd_sim.models import powertrain_ice as P  # noqa: E402
from awd_sim.params import load_vehicle  # noqa: E402
from bench.bench_diagnose_speed import fine_converter  # noqa: E402


def python_walk(v, dt: float, h: float) -> float:
    pt = P.IcePowertrainModel(v, dt, h, check=False)
    worst, e = -1.0, v.ice.engine
    for g in range(1, len(pt.tr.gear_ratios) + 1):
        for sr in pt.tc.speed_ratio[:-1]:
            for we in (e.idle_speed, 0.5 * e.max_speed, 0.9 * e.max_speed):
                rho, rho_exact = P.exchange_spectral_radius(pt, g, sr, we)
                worst = max(worst, rho - max(rho_exact, 1.0))
    return worst


def compiled(v, dt: float, h: float) -> float:
    P._GROWTH.clear()
    return P._worst_exchange_growth(v, dt, h)[0]


def timed(fn, v, repeat: int) -> tuple[float, float, float]:
    fn(v, 0.01, 0.0025)  # compile / load the cache
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        worst = fn(v, 0.01, 0.0025)
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts), min(ts), worst


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=41)
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args()
    v = fine_converter(load_vehicle(data_dir("params") / "ice_suv.yaml"), args.points)
    n = len(v.ice.transmission.gear_ratios) * (args.points - 1) * 3
    print(f"ICE SUV, {args.points}-point converter table: {n} points per check; load average "
          f"{'/'.join(f'{x:.2f}' for x in os.getloadavg())} on {os.cpu_count()} cores")  # fmt: skip
    for name, fn in (("python", python_walk), ("compiled", compiled)):
        med, best, worst = timed(fn, v, args.repeat)
        print(f"{name:9s} median {med * 1e3:8.2f} ms, min {best * 1e3:8.2f} ms (worst growth {worst:.6e})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
