"""Small batches: serial vs the local pool (awd_sim.executor.LocalExecutor), to set LOCAL_MIN_STEPS (issue 18).

    .venv/bin/python bench/bench_pool.py [--duration S] [--repeat R]

A log of ``--duration`` s (default 23, the issue's log) made by the ICE SUV on the acceleration scenario is
replayed open loop (awd_sim.workbench.replay.openloop._safe_table) by N mass variants, N = 1, 2, 3, 4, 8, 17: serially
and on the local back end with 2 cores (LocalExecutor(2).map, bypassing the min_steps rule). Prints the pool's
start-up cost (two trivial jobs), the per-run cost, the median wall of R repeats per N and the crossover: the
smallest N x rows at which the pool wins. The load average is printed with the figures (the machine is shared; a
load above the core count slows the pool more than the serial run). Asserts nothing.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from awd_sim.conventions import data_dir  # noqa: E402
from awd_sim.executor import LocalExecutor  # noqa: E402
from awd_sim.params import load_scenario, load_vehicle  # noqa: E402
from awd_sim.simulation import simulate  # noqa: E402
from awd_sim.workbench.replay.openloop import _safe_table, replay_scenario, replay_table  # noqa: E402


def _noop(x: int) -> int:
    return x


def median_wall(fn, repeat: int) -> float:
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=23.0)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    params = data_dir("params")
    v = load_vehicle(params / "ice_suv.yaml")
    sc = dataclasses.replace(load_scenario(params / "scenarios" / "ice_acceleration_4wd.yaml"), duration=args.duration)
    log = simulate(v, sc).table
    rsc = replay_scenario(log)
    rep = replay_table(log, rsc.replay_longitudinal == "follow_speed")
    t0 = float(log["t"].iloc[0])
    pool = LocalExecutor(2)
    print(f"log {args.duration:g} s, {len(log)} rows; load average {'/'.join(f'{x:.2f}' for x in os.getloadavg())}"
          f" on {os.cpu_count()} cores")  # fmt: skip
    start = median_wall(lambda: pool.map(_noop, [0, 1]), 20)
    one = median_wall(lambda: _safe_table((v, rsc, rep, t0)), args.repeat)
    print(f"pool start-up (2 trivial jobs): {start * 1e3:.2f} ms; one open-loop run: {one * 1e3:.1f} ms "
          f"({one / len(log) * 1e6:.2f} us per row)")  # fmt: skip
    print("| variants | steps | serial s | pool(2) s | speed-up |")
    print("|---|---|---|---|---|")
    crossover = None
    for n in (1, 2, 3, 4, 8, 17):
        jobs = [(dataclasses.replace(v, body=dataclasses.replace(v.body, mass=v.body.mass + i)), rsc, rep, t0)
                for i in range(n)]  # fmt: skip
        serial = median_wall(lambda jobs=jobs: [_safe_table(j) for j in jobs], args.repeat)
        pooled = median_wall(lambda jobs=jobs: pool.map(_safe_table, jobs), args.repeat)
        if crossover is None and pooled < serial:
            crossover = n * len(log)
        print(f"| {n} | {n * len(log)} | {serial:.3f} | {pooled:.3f} | {serial / pooled:.2f} |")
    print(f"pool faster from {crossover} steps on" if crossover else "pool never faster")
    print(f"load average after: {'/'.join(f'{x:.2f}' for x in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
