"""The compiled physics core: one implementation (plain Python under NUMBA_DISABLE_JIT gives the same run), an
on-disk cache that a second process starts from, and no stale code when a plug-in's source changes."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
SIDE_WIND = ROOT / "examples" / "effects" / "side_wind.py"

_RUN = """
import json, sys, time
t0 = time.perf_counter()
from awd_sim.params import load_scenario, load_vehicle
from awd_sim.simulation import simulate
from awd_sim.models import cosim_loop
import dataclasses
sc = dataclasses.replace(load_scenario("params/scenarios/ice_slalom_4wd.yaml"), duration=float(sys.argv[1]))
res = simulate(load_vehicle(sys.argv[2]), sc)
stats = cosim_loop.run_ice.stats if hasattr(cosim_loop.run_ice, "stats") else None
print(json.dumps({
    "wall": time.perf_counter() - t0,
    "hits": sum(stats.cache_hits.values()) if stats else 0,
    "misses": sum(stats.cache_misses.values()) if stats else 0,
    "ay": res.table["ay"].tolist(), "yaw_rate": res.table["yaw_rate"].tolist(), "vx": res.table["vx"].tolist(),
}))
"""


def _run(tmp_path: Path, duration: float, vehicle: Path, **env) -> dict:
    full = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache"), "PYTHONPATH": str(ROOT), **env}
    out = subprocess.run(
        [sys.executable, "-c", _RUN, str(duration), str(vehicle)],
        cwd=ROOT, env=full, capture_output=True, text=True, timeout=600, check=False,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr[-3000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_second_process_starts_from_the_cache_and_plain_python_gives_the_same_run(tmp_path):
    vehicle = ROOT / "params" / "ice_suv.yaml"
    cold = _run(tmp_path, 2.0, vehicle)
    warm = _run(tmp_path, 2.0, vehicle)
    assert cold["misses"] >= 1 and cold["hits"] == 0  # compiled once...
    assert warm["hits"] >= 1 and warm["misses"] == 0  # ...and loaded, not compiled, by the next process
    assert warm["ay"] == cold["ay"]  # deterministic across processes
    plain = _run(tmp_path, 2.0, vehicle, NUMBA_DISABLE_JIT="1")
    for name in ("ay", "yaw_rate", "vx"):  # the same code as Python; libm may differ in the last bit
        a, b = np.asarray(plain[name]), np.asarray(cold[name])
        assert np.max(np.abs(a - b)) <= 1e-9 * max(np.max(np.abs(b)), 1e-3), name


_SUBSTEP = """
import json, sys
from awd_sim.models.chassis import ChassisInputs, ChassisModel
from awd_sim.params import load_vehicle
v = load_vehicle(sys.argv[1])
ch = ChassisModel(v, 0.01, 0.0025)
ch.substep(ChassisInputs())  # standing still: no tyre force yet, only the wind
print(json.dumps({"ay": float(ch.state.ay), "mass": v.body.mass}))
"""


def _substep(tmp_path: Path, vehicle: Path) -> dict:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache"), "PYTHONPATH": str(ROOT)}
    out = subprocess.run(
        [sys.executable, "-c", _SUBSTEP, str(vehicle)], cwd=ROOT, env=env, capture_output=True, text=True,
        timeout=600, check=False,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr[-3000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_an_edited_plugin_is_compiled_afresh_not_taken_from_the_cache(tmp_path):
    plugin = tmp_path / "my_wind.py"
    source = SIDE_WIND.read_text().replace('name="side_wind"', 'name="my_wind"')
    plugin.write_text(source)
    data = yaml.safe_load((ROOT / "params" / "ice_suv.yaml").read_text())
    entry = {"plugin": str(plugin), "enabled": True, "force": 400.0, "lever_arm": 0.0}
    data["/**"]["ros__parameters"]["effects"]["my_wind"] = entry
    vehicle = tmp_path / "wind.yaml"
    vehicle.write_text(yaml.safe_dump(data, sort_keys=False))
    first = _substep(tmp_path, vehicle)
    assert abs(first["ay"] - 400.0 / first["mass"]) <= 1e-12 * first["ay"]
    edited = source.replace('return 0.0, p["force"],', 'return 0.0, 2.0 * p["force"],')
    assert edited != source
    plugin.write_text(edited)
    second = _substep(tmp_path, vehicle)  # same cache directory, same effect name, new source
    assert abs(second["ay"] - 800.0 / second["mass"]) <= 1e-12 * second["ay"]
