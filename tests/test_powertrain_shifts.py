"""ICE powertrain shifts and lock-up as friction elements: continuous engine speed, closed energy ledger."""

from __future__ import annotations

import dataclasses

import numpy as np
import pandas as pd
import pytest

from awd_sim.params import with_effect
from awd_sim.simulation import build_components, simulate
from tests.conftest import scenario


def _drive_cycle() -> pd.DataFrame:
    """Full throttle (upshifts 1-2-3, lock-up), part throttle (upshifts to 6th), kickdown, coast."""
    t = np.arange(0.0, 40.0 + 1e-9, 0.01)
    thr = np.select([t < 0.5, t < 14.0, t < 24.0, t < 30.0], [0.0, 1.0, 0.25, 1.0], 0.0)
    return pd.DataFrame({"t": t, "throttle": thr, "brake": np.where(t < 0.5, 1.0, 0.0), "steer": 0.0 * t})


def _kinetic_energy(v, pt, ch) -> float:
    """Vehicle translation and yaw, wheels, differentials, turbine and engine [J], from the states."""
    st, ps = ch.state, pt.state
    w = st.wheel_speed
    wcf, wcr = 0.5 * (w[0] + w[1]), 0.5 * (w[2] + w[3])
    ke = 0.5 * v.body.mass * (st.vx**2 + st.vy**2) + 0.5 * v.body.yaw_inertia * st.yaw_rate**2
    ke += sum(0.5 * v.wheels.inertia * x * x for x in w)
    ke += 0.5 * v.driveline.diff_inertia_front * wcf**2 + 0.5 * v.driveline.diff_inertia_rear * wcr**2
    tr, e = v.ice.transmission, v.ice.engine
    # the turbine is rigid with the carrier unless a shift's inertia phase is under way
    wt = ps.turbine_speed if ps.shifting else wcf * v.driveline.final_drive_ratio * tr.gear_ratios[ps.gear - 1]
    if not v.on("torque_converter"):
        we = max(wt, e.idle_speed)  # rigid, or held at idle by the launch clutch
    else:
        we = wt if ps.locked else ps.engine_speed
    return ke + 0.5 * tr.gear_inertias[ps.gear - 1] * wt**2 + 0.5 * e.inertia * we**2


@pytest.mark.parametrize("name", ["ice_acceleration_2wd", "ice_acceleration_4wd", "ice_slalom_2wd", "ice_slalom_4wd"])
def test_engine_speed_stays_continuous_through_every_shift(ice, name):
    sc = scenario(name)
    t = simulate(ice, sc).table
    rate = np.abs(np.diff(t.engine_speed.to_numpy())) / sc.cosim_step
    if name.startswith("ice_acceleration"):
        assert np.count_nonzero(np.diff(t.gear.to_numpy())) >= 2
    assert rate.max() <= 5000.0  # rad/s^2; a ratio-scaled engine speed jumped 22 700 rad/s^2


@pytest.mark.parametrize(
    "converter, shift_dynamics, form",
    [(True, True, {}), (False, True, {}), (True, False, {}), (False, False, {}),
     (True, True, {"torque_phase_time": 0.08, "speed_blend": 1.0}),
     (False, True, {"torque_phase_time": 0.08, "speed_blend": 0.5})],
)  # fmt: skip
def test_combustion_work_equals_kinetic_energy_plus_all_losses_over_a_drive_cycle(ice, converter, shift_dynamics, form):
    v = with_effect(with_effect(ice, "torque_converter", converter), "shift_dynamics", shift_dynamics, **form)
    table = _drive_cycle()
    sc = dataclasses.replace(scenario("ice_acceleration_2wd"), kind="replay", duration=40.0, replay_file="")
    c0 = build_components(v, sc, table)
    ke0 = _kinetic_energy(v, c0.powertrain, c0.chassis)
    last = {}
    res = simulate(v, sc, table, observer=lambda k, c: last.update(c=c))
    c = last["c"]
    led, en = c.powertrain.energy, res.energy
    gears = res.table.gear.to_numpy()
    assert np.count_nonzero(np.diff(gears) > 0) >= 5 and np.count_nonzero(np.diff(gears) < 0) >= 1  # up and kickdown
    for loss in (led.converter, led.lockup, led.shift_clutch, led.launch_clutch, led.gearbox):
        assert loss >= 0.0
    assert led.shift_clutch > 0.0
    if converter:
        assert led.lockup > 0.0  # the lock-up engaged by slipping, not by snapping the engine speed
    dke = _kinetic_energy(v, c.powertrain, c.chassis) - ke0
    assert led.combustion > 1e6
    assert dke + led.dissipated() + en.dissipated() == pytest.approx(led.combustion, rel=0.01)


def test_lockup_engagement_never_snaps_the_engine_speed(ice):
    sc = dataclasses.replace(scenario("ice_acceleration_2wd"), kind="replay", duration=40.0, replay_file="")
    rec = []
    obs = lambda k, c: rec.append((c.powertrain.state.locked, c.powertrain.state.engine_speed))  # noqa: E731
    simulate(ice, sc, _drive_cycle(), observer=obs)
    locks = [i for i in range(1, len(rec)) if rec[i][0] and not rec[i - 1][0]]
    assert locks
    speed = np.array([w for _, w in rec])
    for i in locks:  # the old model snapped omega_e by up to 10 % in one step; now the clutch's friction closes
        # the slip: the last step before sticking moves omega_e by no more than the capacity-limited 2 %
        assert abs(speed[i] - speed[i - 1]) < 0.02 * speed[i - 1]
