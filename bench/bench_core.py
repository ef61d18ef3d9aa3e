"""Speed of the physics core (prints its figures; issue 9's targets are printed beside them, not asserted).

* cold start (a fresh kernel cache: import, compile, first run) and cached start (a second process, same
  cache), each in a child process, for the ICE AWD slalom;
* real-time factor of every shipped scenario at its default steps (best of ``--repeat``), in-process;
* batch mode: N parameter variants of the ICE AWD slalom (``simulate_batch``), vehicle-seconds simulated per
  wall second, for each N of ``--ns``; beside it the CPU time per run (all threads of this process) and the cores
  the batch got (CPU / wall time), which tell a slower batch from a busy machine.

    python bench/bench_core.py [--ns 64,256,1024] [--repeat 3] [--no-start]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from awd_sim.params import load_scenario, load_vehicle, with_effect  # noqa: E402
from awd_sim.simulation import simulate, simulate_batch  # noqa: E402

SCENARIOS = {
    "ice_suv": ("ice_acceleration_2wd", "ice_acceleration_4wd", "ice_slalom_2wd", "ice_slalom_4wd"),
    "vf8": ("vf8_0_100_0_100", "vf8_0_100_100_0", "vf8_0_100_50_50"),
}
_START = """
import time
t0 = time.perf_counter()
from awd_sim.params import load_scenario, load_vehicle
from awd_sim.simulation import simulate
t1 = time.perf_counter()
simulate(load_vehicle("params/ice_suv.yaml"), load_scenario("params/scenarios/ice_slalom_4wd.yaml"))
print(t1 - t0, time.perf_counter() - t1)
"""


def start_times(cache: str) -> tuple[float, float]:
    """(import [s], first run incl. compile or cache load [s]) of a child process using kernel cache ``cache``."""
    env = {**os.environ, "NUMBA_CACHE_DIR": cache, "PYTHONPATH": str(ROOT)}
    out = subprocess.run([sys.executable, "-c", _START], cwd=ROOT, env=env, capture_output=True, text=True, check=True)
    imp, first = (float(x) for x in out.stdout.split()[-2:])
    return imp, first


def rtf(vehicle: str, scenario: str, repeat: int) -> tuple[float, float]:
    """(simulated duration [s], best wall time [s]) of one scenario in-process (after a warm-up run)."""
    v = load_vehicle(ROOT / f"params/{vehicle}.yaml")
    sc = load_scenario(ROOT / f"params/scenarios/{scenario}.yaml")
    simulate(v, sc)
    walls = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        simulate(v, sc)
        walls.append(time.perf_counter() - t0)
    return sc.duration, min(walls)


def batch(n: int) -> tuple[float, float, float]:
    """(vehicle-seconds per wall second, CPU time per run [s], cores used) of N drag variants of the ICE AWD
    slalom through simulate_batch."""
    veh = load_vehicle(ROOT / "params/ice_suv.yaml")
    sc = load_scenario(ROOT / "params/scenarios/ice_slalom_4wd.yaml")
    variants = [
        with_effect(veh, "aero_drag", True, drag_coefficient=0.30 + 0.1 * i / n, frontal_area=2.75, air_density=1.2)
        for i in range(n)
    ]
    t0, c0 = time.perf_counter(), time.process_time()
    simulate_batch(variants, sc)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return n * sc.duration / wall, cpu / n, cpu / wall


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--ns", default="64,256,1024", help="comma-separated batch sizes N")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--no-start", action="store_true", help="skip the cold/cached start measurement")
    args = ap.parse_args()
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}")
    if not args.no_start:
        with tempfile.TemporaryDirectory() as cache:
            cold, warm = start_times(cache), start_times(cache)
        print(f"cold start (empty kernel cache): import {cold[0]:.2f} s + first run {cold[1]:.2f} s  (target <= 30 s)")
        print(f"cached start (second process):   import {warm[0]:.2f} s + first run {warm[1]:.2f} s  (target <= 2 s)")
    figures = {}
    for vehicle, scenarios in SCENARIOS.items():
        for name in scenarios:
            duration, wall = rtf(vehicle, name, args.repeat)
            figures[name] = duration / wall
            print(f"  {name:24s} {duration:5.1f} s simulated, wall {wall * 1e3:7.1f} ms -> "
                  f"{duration / wall:6.0f}x real time")  # fmt: skip
    print(f"ICE AWD slalom (ice_slalom_4wd): {figures['ice_slalom_4wd']:.0f}x real time (target >= 1000x)")
    for n in (int(x) for x in args.ns.split(",")):
        rate, cpu, cores = batch(n)
        print(f"batch: N = {n:5d} on {os.cpu_count()} cores: {rate:8.0f} vehicle-seconds per wall second "
              f"(target >= 1e4 at N = 256); {cpu * 1e3:.2f} ms CPU per run, {cores:.2f} cores used, "
              f"load average {os.getloadavg()[0]:.1f}")  # fmt: skip
    print(json.dumps({"rtf": figures}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
