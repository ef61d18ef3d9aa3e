"""Model-form options the independent truth showed (issue 17, 7): the torque cut on upshifts only, a gear signal
that reports the target gear from the start of a shift, a shift's torque phase and a cosine speed blend through its
inertia phase, and a lock-up that engages at any speed ratio."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from awd_sim.models.powertrain_ice import IcePowertrainModel, _begin_shift, _reduction
from awd_sim.params import with_effect
from awd_sim.simulation import simulate
from tests.conftest import scenario


def _factor(ice, downshift_dip: float, gear: int, target: int, frac: float = 0.5) -> float:
    veh = with_effect(ice, "shift_dynamics", True, downshift_dip=downshift_dip)
    pt = IcePowertrainModel(veh, 0.01, 0.0025)
    s = pt._s[0]
    s["gear"] = gear
    _begin_shift(pt._p[0], s, target)  # no torque phase here: the shift is its inertia phase
    return float(_reduction(pt._p[0], s, frac * s["shift_duration"]))


def test_the_torque_cut_acts_on_upshifts_only_when_downshift_dip_is_zero(ice):
    dip = ice.value("shift_dynamics", "torque_dip")
    assert math.isclose(_factor(ice, 0.0, 2, 3), 1.0 - dip, rel_tol=1e-12)  # mid-upshift: sin(pi/2) = 1
    assert _factor(ice, 0.0, 3, 2) == 1.0  # a downshift: no cut
    assert math.isclose(_factor(ice, 1.0, 3, 2), 1.0 - dip, rel_tol=1e-12)  # the file's default: both


def test_a_vehicle_file_without_the_option_keeps_the_cut_on_every_shift(ice):
    assert ice.value("shift_dynamics", "downshift_dip") == 1.0


def test_a_target_gear_signal_changes_one_shift_time_before_the_engaged_one(ice):
    sc = dataclasses.replace(scenario("ice_acceleration_2wd"), duration=6.0)

    def first_second_gear(signal: str) -> float:
        tr = dataclasses.replace(ice.ice.transmission, gear_signal=signal)
        veh = dataclasses.replace(ice, ice=dataclasses.replace(ice.ice, transmission=tr))
        tab = simulate(veh, sc).table
        return float(tab["t"].to_numpy()[np.argmax(tab["gear"].to_numpy() >= 2)])

    shift_time = ice.value("shift_dynamics", "shift_time")
    lead = first_second_gear("engaged") - first_second_gear("target")
    assert abs(lead - shift_time) <= 0.011, lead  # the inertia phase in whole 10 ms steps


def _turbine_through_an_upshift(ice, **form) -> tuple[np.ndarray, float, float, float]:
    """Turbine speeds [rad/s] after each 10 ms step of a 2 -> 3 upshift at a held carrier speed, with the two gears'
    synchronous speeds and the inertia phase's length [s]."""
    veh = with_effect(ice, "shift_dynamics", True, **form)
    pt = IcePowertrainModel(veh, 0.01, 0.0025)
    wc, nf, ratios = 20.0, veh.driveline.final_drive_ratio, veh.ice.transmission.gear_ratios
    pt.start_rolling(wc * veh.wheels.radius, 0.3, gear=2)
    _begin_shift(pt._p[0], pt._s[0], 3)
    out = []
    while pt.state.shifting:
        pt.step(0.3, (wc, wc, wc, wc))
        out.append(pt.state.turbine_speed)
    return np.array(out), nf * ratios[1] * wc, nf * ratios[2] * wc, float(pt._p[0]["shift_duration"])


def test_an_upshift_torque_phase_holds_the_turbine_on_the_old_gear_then_the_cosine_blend_takes_it_down(ice):
    wt, w_a, w_b, t_inertia = _turbine_through_an_upshift(ice, torque_phase_time=0.08, speed_blend=1.0)
    assert len(wt) == 8 + round(t_inertia / 0.01)  # 80 ms of torque phase, then the inertia phase
    assert np.allclose(wt[:8], w_a, rtol=1e-9)  # rigid with the old gear while the torque passes over
    for share in (0.25, 0.5, 0.75):  # after k steps of the inertia phase: on (1 - cos(pi u)) / 2 of the way
        k = round(share * t_inertia / 0.01)
        assert wt[7 + k] == pytest.approx(w_a + (w_b - w_a) * 0.5 * (1.0 - math.cos(math.pi * share)), rel=1e-6)
    assert wt[-1] == pytest.approx(w_b, rel=1e-9)


def test_without_the_options_the_inertia_phase_is_linear_and_starts_at_once(ice):
    wt, w_a, w_b, t_inertia = _turbine_through_an_upshift(ice)
    assert len(wt) == round(t_inertia / 0.01)
    k = round(0.25 * t_inertia / 0.01)
    assert wt[k - 1] == pytest.approx(w_a + 0.25 * (w_b - w_a), rel=1e-6)


def test_the_lock_up_engages_at_any_speed_ratio_unless_the_file_asks_for_one(ice):
    tc = ice.ice.torque_converter
    assert tc.lockup_min_speed_ratio == 0.0
    pt = IcePowertrainModel(ice, 0.01, 0.0025)
    wc = 1.2 * tc.lockup_speed / (ice.driveline.final_drive_ratio * ice.ice.transmission.gear_ratios[2])
    pt.start_rolling(wc * ice.wheels.radius, 1.0, gear=3, engine_speed=2.0 * tc.lockup_speed)  # SR 0.6: slipping
    pt.state.since_shift = 0.0  # no shift in this step (the schedule would kick down at full throttle)
    assert not pt.state.locked
    pt.step(1.0, (wc, wc, wc, wc))
    assert pt.state.lockup_capacity > 0.0  # the ramp began at SR 0.6
    gated = dataclasses.replace(tc, lockup_min_speed_ratio=0.9)
    veh = dataclasses.replace(ice, ice=dataclasses.replace(ice.ice, torque_converter=gated))
    pt = IcePowertrainModel(veh, 0.01, 0.0025)
    pt.start_rolling(wc * ice.wheels.radius, 1.0, gear=3, engine_speed=2.0 * tc.lockup_speed)
    pt.state.since_shift = 0.0
    pt.step(1.0, (wc, wc, wc, wc))
    assert not pt.state.shifting and pt.state.lockup_capacity == 0.0


def test_a_logged_start_on_the_old_gears_speed_with_the_target_gear_logged_replays_the_shift(ice):
    # the uncut run: 3rd, lock-up closed, throttle released above the 3-4 line; the log starts where the shift does
    tr = dataclasses.replace(ice.ice.transmission, gear_signal="target")
    veh = with_effect(dataclasses.replace(ice, ice=dataclasses.replace(ice.ice, transmission=tr)), "shift_dynamics",
                      True, torque_phase_time=0.08, speed_blend=1.0)  # fmt: skip
    v = 1.05 * tr.upshift_speed_low_throttle[2]  # [m/s] above the 3 -> 4 line at throttle 0
    wc = v / veh.wheels.radius
    whole = IcePowertrainModel(veh, 0.01, 0.0025)
    whole.start_rolling(v, 0.6, gear=3)
    whole.state.since_shift = 0.0  # the shift waits for min_time_between_shifts
    assert whole.state.locked
    while not whole.state.shifting:
        we0 = whole.outputs(0.0, (wc,) * 4)["engine_speed"]
        whole.step(0.0, (wc,) * 4)
    cut = IcePowertrainModel(veh, 0.01, 0.0025)
    cut.start_rolling(v, 0.0, gear=4, engine_speed=we0)  # the log: target gear 4, the engine on 3rd's speed
    assert cut.state.shifting and (cut.state.gear, cut.state.target_gear) == (3, 4)
    a, b = [], []
    for _ in range(60):
        a.append(whole.outputs(0.0, (wc,) * 4)["engine_speed"])
        b.append(cut.outputs(0.0, (wc,) * 4)["engine_speed"])
        whole.step(0.0, (wc,) * 4)
        cut.step(0.0, (wc,) * 4)
    n4 = wc * veh.driveline.final_drive_ratio * tr.gear_ratios[3]
    assert np.max(np.abs(np.array(a) - np.array(b))) < 0.02 * n4  # within 2 % of 4th's speed through the shift
    plain = IcePowertrainModel(veh, 0.01, 0.0025)  # a log in 4th whose engine is on 4th's speed: no shift
    plain.start_rolling(v, 0.0, gear=4, engine_speed=n4)
    assert not plain.state.shifting
