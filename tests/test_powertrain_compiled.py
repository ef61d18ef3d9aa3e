"""The compiled ICE powertrain (and the compiled coupling, AWD controller and EV powertrain): interpreted and
compiled kernels agree, the cache serves a second process, and the record state API and the pending step behave
as the co-simulation interface needs."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from awd_sim.models.powertrain_ice import ICE_ENERGY, IcePowertrainModel
from awd_sim.simulation import simulate
from tests.conftest import ROOT, scenario

_RUN = """
import json, sys
import numpy as np
from awd_sim.params import load_vehicle
from awd_sim.simulation import simulate
from tests.conftest import PARAMS, scenario
from tests.test_powertrain_compiled import ledgers
vehicle, name, changes = json.loads(sys.argv[3])
last = {}
res = simulate(load_vehicle(PARAMS / vehicle), scenario(name, **changes), observer=lambda k, c: last.update(c=c))
np.save(sys.argv[1], res.table.to_numpy())
json.dump(ledgers(res, last["c"]), open(sys.argv[2], "w"))
"""

_STATS = """
import json
import awd_sim.models.awd_controller as ac
import awd_sim.models.coupling as cp
import awd_sim.models.powertrain_ev as ev
import awd_sim.models.powertrain_ice as m
from awd_sim.params import load_vehicle
from tests.conftest import PARAMS, scenario
ice = load_vehicle(PARAMS / "ice_suv.yaml")
pt = m.IcePowertrainModel(ice, 0.01, 0.0025)
pt.start_rolling(10.0)
pt.outputs(0.5, (30.0,) * 4)
pt.step(0.5, (30.0,) * 4)
awd = cp.AwdModule(ice, 0.01)
awd.step(1e6)
awd.outputs()
ac.AwdController(ice, scenario("ice_slalom_4wd", awd_mode="auto")).outputs((30.0, 30.0, 29.0, 29.0))
ev.EvPowertrainModel(load_vehicle(PARAMS / "vf8.yaml"), 0.01, 0.0025).outputs(0.5, (30.0,) * 4)
kernels = {n: getattr(m, n) for n in ("_outputs", "_commit", "_worst_growth")}  # the stability check's entry
kernels.update(coupling_step=cp._step, coupling_outputs=cp._outputs, ev=ev.axle_torques, awd=ac.pressure_command)
print(json.dumps({n: [sum(k.stats.cache_hits.values()), sum(k.stats.cache_misses.values())]
                  for n, k in kernels.items()}))
"""


def ledgers(res, components) -> dict[str, float]:
    """The chassis' friction work and, for an ICE, the powertrain's whole ledger [J] at the end of a run."""
    out = {"clutch": res.energy.clutch, "brake": res.energy.brake}
    if hasattr(components.powertrain, "energy"):
        out.update({f"pt_{n}": getattr(components.powertrain.energy, n) for n in ICE_ENERGY.names})
    return out


def _python(code: str, *args: str, **env: str) -> str:
    e = {**os.environ, "PYTHONPATH": str(ROOT), **env}
    done = subprocess.run([sys.executable, "-c", code, *args], cwd=ROOT, env=e, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    return done.stdout


@pytest.mark.parametrize(
    "vehicle, name, changes, shifts",
    [
        ("ice_suv.yaml", "ice_acceleration_4wd", {"duration": 8.0}, 1),  # launch, shifts, lock-up, coupling engaged
        ("ice_suv.yaml", "ice_slalom_2wd", {"duration": 4.0, "awd_mode": "auto"}, 0),  # auto AWD law
        ("vf8.yaml", "vf8_0_100_50_50", {"duration": 4.0}, 0),  # EV powertrain
    ],
)
def test_interpreted_kernels_reproduce_the_compiled_run_bit_for_bit(vehicle, name, changes, shifts, tmp_path):
    """NUMBA_DISABLE_JIT runs the same functions as plain Python: no fastmath, no reordering, no second copy."""
    from awd_sim.params import load_vehicle
    from tests.conftest import PARAMS

    last = {}
    v = load_vehicle(PARAMS / vehicle)
    res = simulate(v, scenario(name, **changes), observer=lambda k, c: last.update(c=c))
    assert np.count_nonzero(np.diff(res.table.gear.to_numpy())) >= shifts
    _python(_RUN, str(tmp_path / "t.npy"), str(tmp_path / "e.json"), json.dumps([vehicle, name, changes]),
            NUMBA_DISABLE_JIT="1")  # fmt: skip
    interpreted, compiled = np.load(tmp_path / "t.npy"), res.table.to_numpy()
    if changes.get("awd_mode") != "auto":  # straight runs: every operation the same, so every bit
        assert np.array_equal(interpreted.view(np.uint64), compiled.view(np.uint64))
        assert json.loads((tmp_path / "e.json").read_text()) == ledgers(res, last["c"])
    else:  # a steered run: the chassis' sin/cos/atan compiled by LLVM may differ from CPython's libm by an ulp
        scale = np.maximum(np.nanmax(np.abs(compiled), axis=0), 1e-3)
        assert np.nanmax(np.abs(interpreted - compiled) / scale) <= 1e-9


def test_a_second_process_loads_the_kernels_from_the_cache():
    """Entry kernels called from Python hit the on-disk cache (the kernels they call are compiled into them)."""
    _python(_STATS)  # compiles (or loads) and writes the cache
    stats = json.loads(_python(_STATS).strip().splitlines()[-1])
    for name, (hits, misses) in stats.items():
        assert hits >= 1 and misses == 0, (name, hits, misses)


def test_outputs_leave_the_state_alone_and_step_commits_the_published_step(ice):
    dt, w1, w2 = 0.01, (40.0, 40.2, 40.0, 40.0), (35.0, 35.0, 35.0, 35.0)
    a, b = IcePowertrainModel(ice, dt, 0.0025), IcePowertrainModel(ice, dt, 0.0025)
    for pt in (a, b):
        pt.start_rolling(12.0, throttle=0.6)
    before = a._s.tobytes()
    y = a.outputs(0.6, w1)
    a.outputs(0.6, w2)  # a probe with other inputs: the published step for w1 is recomputed in step()
    assert a._s.tobytes() == before
    a.step(0.6, w1)
    assert b.outputs(0.6, w1) == y
    b.step(0.6, w1)
    assert a._s.tobytes() == b._s.tobytes() and a._e.tobytes() == b._e.tobytes()
    # the torque published at t_k is the mean over the committed step: its work at the carrier speed is the ledger's
    wc = 0.5 * (w1[0] + w1[1])
    assert a.energy.output == pytest.approx(y["powertrain_torque_front"] * wc * dt, rel=1e-12)
    assert a.state.steps == 1


def test_state_attributes_write_through_to_the_kernels_and_assignment_copies(ice):
    pt = IcePowertrainModel(ice, 0.01, 0.0025)
    pt.start_rolling(20.0, throttle=0.3, gear=4)
    pt.state.locked, pt.state.engine_free = True, False
    pt.state.gear = pt.state.target_gear = 5
    tr, e, nf = ice.ice.transmission, ice.ice.engine, ice.driveline.final_drive_ratio
    y = pt.outputs(0.3, (20.0 / ice.wheels.radius,) * 4)
    n = nf * tr.gear_ratios[4]
    assert y["gear"] == 5.0  # module docstring: (I_t + I_e if locked) n^2 + I_d at the carrier
    assert y["driveline_inertia_front"] == pytest.approx(
        (tr.gear_inertias[4] + e.inertia) * n * n + ice.driveline.diff_inertia_front, rel=1e-12
    )
    other = IcePowertrainModel(ice, 0.01, 0.0025)
    other.state = pt.state
    pt.state.gear = 2
    assert other.state.gear == 5 and other.state.locked
