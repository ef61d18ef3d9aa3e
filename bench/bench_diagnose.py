"""Benchmark: full diagnosis over the catalogue on a 60 s, 100 Hz measurement, and one compare().

Targets (2 cores): diagnosis < 60 s, compare < 5 s. Prints figures; asserts nothing.
Truth: params/ice_suv.yaml on a 60 s slalom (4WD) whose tire_lateral_saturation is changed; the model under
diagnosis is the unchanged reference. Run: ``.venv/bin/python bench/bench_diagnose.py [processes]``.
"""

from __future__ import annotations

import os
import sys
import time
import warnings
from dataclasses import replace

from awd_sim.conventions import data_dir
from awd_sim.params import load_scenario, load_vehicle, with_effect
from awd_sim.workbench.diagnosis import diagnose
from awd_sim.workbench.generator import SensorModel, generate
from awd_sim.workbench.replay.openloop import simulate_open_loop
from awd_sim.workbench.residual.compare import compare
from awd_sim.workbench.residual.measurement import measurement_from_table


def main() -> None:
    processes = int(sys.argv[1]) if len(sys.argv) > 1 else 2
    params = data_dir("params")
    ref = load_vehicle(params / "ice_suv.yaml")
    sc = replace(load_scenario(params / "scenarios" / "ice_slalom_4wd.yaml"), duration=60.0, steer_amplitude=0.06)
    truth = with_effect(ref, "tire_lateral_saturation", True, lateral_friction_scale=0.7)
    t0 = time.perf_counter()
    g = generate(truth, sc, SensorModel(seed=3))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        meas = measurement_from_table(g.measured, rate_hz=100.0)
    t_gen = time.perf_counter() - t0
    sim = simulate_open_loop(meas, ref)
    t0 = time.perf_counter()
    compare(meas, sim, time_offset="auto")
    t_cmp = time.perf_counter() - t0
    t0 = time.perf_counter()
    d = diagnose(meas, ref, processes=processes)
    t_diag = time.perf_counter() - t0
    print(f"cores available: {os.cpu_count()}, processes used: {processes}")
    print(f"measurement: {meas.table['t'].iloc[-1]:.0f} s at {1 / meas.dt:.0f} Hz, generated in {t_gen:.1f} s")
    print(f"compare: {t_cmp:.2f} s (target < 5 s)")
    print(f"diagnose: {t_diag:.1f} s over {len(d.effects)} candidates, {d.n_simulations} simulations (target < 60 s)")
    b = d.best
    print(f"best: {b.name} explained {b.explained_fraction:.3f} params {b.values} (truth lateral_friction_scale 0.7)")


if __name__ == "__main__":
    main()
