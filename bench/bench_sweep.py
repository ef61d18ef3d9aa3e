"""Sweep throughput: vehicle-seconds simulated per wall-second per core (awd_sim.sweep, issue 18).

    .venv/bin/python bench/bench_sweep.py [--points N] [--repeat R] [--dask]

The 12 s ICE AWD slalom (params/scenarios/ice_slalom_4wd.yaml) over a grid of body.mass x tire.peak_friction
(N x N points, default N = 8: 64 points, 768 vehicle-seconds) on the serial back end (1 core), the local back end
(2 cores) and with ``--dask`` a LocalCluster of 2 worker processes (its start-up and the workers' kernel warm-up
printed apart, not in the throughput). Each sweep runs R times (default 3); the table shows the fastest (the
least disturbed by the other loads of a shared machine). Prints the wall time, vehicle-s per wall-s, and that per
core, with the load average (a load above the core count lowers every figure). Asserts nothing.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from awd_sim.conventions import data_dir  # noqa: E402
from awd_sim.executor import DaskExecutor, Executor, LocalExecutor, SerialExecutor  # noqa: E402
from awd_sim.params import load_scenario, load_vehicle  # noqa: E402
from awd_sim.simulation import compile_kernels  # noqa: E402
from awd_sim.sweep import parse_grid, sweep  # noqa: E402


def load() -> str:
    return "/".join(f"{x:.2f}" for x in os.getloadavg())


def row(name: str, ex: Executor, cores: int, v, sc, axes, n_points: int, repeat: int) -> None:
    walls = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        table = sweep(v, sc, axes, ex)
        walls.append(time.perf_counter() - t0)
    wall = min(walls)
    rate = n_points * sc.duration / wall
    failed = int((table["error"] != "").sum())
    print(f"| {name} | {cores} | {wall:.2f} | {rate:.1f} | {rate / cores:.1f} | {failed} |", flush=True)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=8, help="values per axis (default 8)")
    ap.add_argument("--repeat", type=int, default=3, help="runs of each sweep, the fastest shown (default 3)")
    ap.add_argument("--dask", action="store_true", help="also a Dask LocalCluster of 2 worker processes")
    args = ap.parse_args()
    params = data_dir("params")
    v = load_vehicle(params / "ice_suv.yaml")
    sc = load_scenario(params / "scenarios" / "ice_slalom_4wd.yaml")
    n = args.points
    axes = parse_grid(f"body.mass=1800:2200:{n},tire.peak_friction=0.8:1.0:{n}", v)
    compile_kernels(v, sc)
    print(f"{sc.name}, {sc.duration:g} s, {n * n} points ({n * n * sc.duration:g} vehicle-s); load average before "
          f"{load()} on {os.cpu_count()} cores")  # fmt: skip
    print("| back end | cores | wall s | vehicle-s / wall-s | per core | failed |")
    print("|---|---|---|---|---|---|")
    row("serial", SerialExecutor(), 1, v, sc, axes, n * n, args.repeat)
    row("local", LocalExecutor(2), 2, v, sc, axes, n * n, args.repeat)
    if args.dask:
        t0 = time.perf_counter()
        with DaskExecutor(local_workers=2) as ex:
            started = time.perf_counter() - t0
            counts = ex.warm(v, sc)
            warmed = time.perf_counter() - t0 - started
            row("dask LocalCluster", ex, 2, v, sc, axes, n * n, args.repeat)
        print(f"dask: cluster start {started:.2f} s, kernel warm-up on the workers {warmed:.2f} s; per worker "
              f"(kernels loaded from the cache, compiled): {sorted(counts.values())}")  # fmt: skip
    print(f"load average after: {load()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
