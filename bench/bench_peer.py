"""Speed against a peer model in the same run (prints its figures; issue 9 benchmark).

Ours: the ICE AWD slalom (params/ice_suv.yaml, ice_slalom_4wd, 20 s) in-process at its default steps: two-track
chassis, combined-slip tyres, converter + 6AT powertrain, AWD coupling, driver, co-simulated.
Peer: CommonRoad's single-track drift model STD (9 states, no powertrain; ``commonroad-vehicle-models``, a
bench-only dependency in requirements-dev.txt) integrated by scipy's odeint on the same steering input
(steering rate from our driver's steer, linearly interpolated), zero longitudinal acceleration, output at the
same 10 ms instants.

    python bench/bench_peer.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

import numpy as np
from scipy.integrate import odeint

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from awd_sim.params import load_scenario, load_vehicle  # noqa: E402
from awd_sim.simulation import simulate  # noqa: E402


def peer_run(t: np.ndarray, steer: np.ndarray, v0: float) -> float:
    """Wall time [s] of the STD model over ``t`` with our steer trace (steering rate input)."""
    from vehiclemodels.init_std import init_std
    from vehiclemodels.parameters_vehicle2 import parameters_vehicle2
    from vehiclemodels.vehicle_dynamics_std import vehicle_dynamics_std

    p = parameters_vehicle2()
    rate = np.gradient(steer, t)
    x0 = init_std([0.0, 0.0, float(steer[0]), v0, 0.0, 0.0, 0.0], p)

    def rhs(x, tt):
        return vehicle_dynamics_std(x, [float(np.interp(tt, t, rate)), 0.0], p)

    t0 = time.perf_counter()
    odeint(rhs, x0, t)
    return time.perf_counter() - t0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=3, help="runs of each model; the best wall time counts")
    args = ap.parse_args()
    veh = load_vehicle(ROOT / "params/ice_suv.yaml")
    sc = dataclasses.replace(load_scenario(ROOT / "params/scenarios/ice_slalom_4wd.yaml"), duration=20.0)
    ours, table = [], None
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        table = simulate(veh, sc).table
        ours.append(time.perf_counter() - t0)
    t, steer = table["t"].to_numpy(), table["steer"].to_numpy()
    peer = [peer_run(t, steer, float(table["vx"].iloc[0])) for _ in range(args.repeat)]
    rtf_ours, rtf_peer = sc.duration / min(ours), sc.duration / min(peer)
    print(f"ours: {sc.name} {sc.duration:.0f} s at {sc.cosim_step * 1e3:.0f} ms / {sc.internal_step * 1e3:.1f} ms: "
          f"best {min(ours):.3f} s -> {rtf_ours:.0f}x real time")  # fmt: skip
    print(f"peer: CommonRoad STD + odeint, same steer, same 10 ms output: best {min(peer):.3f} s -> {rtf_peer:.0f}x")
    print(f"ratio ours / peer: {rtf_ours / rtf_peer:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
