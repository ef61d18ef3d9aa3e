"""Physics of the full vehicle: properties that fail if the model is wrong."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from awd_sim.models.chassis import G
from awd_sim.params import with_effect
from awd_sim.simulation import SimulationError, simulate, simulate_batch, summary
from tests.conftest import scenario


def test_same_inputs_give_bitwise_identical_outputs(ice):
    sc = scenario("ice_slalom_4wd", duration=3.0)
    a, b = simulate(ice, sc).table, simulate(ice, sc).table
    assert a.equals(b)


def test_batch_runs_equal_serial_runs(ice):
    sc = scenario("ice_acceleration_2wd", duration=2.0)
    variants = [with_effect(ice, "aero_drag", True, drag_coefficient=cd, frontal_area=2.75) for cd in (0.3, 0.5)]
    serial = [simulate(v, sc).table for v in variants]
    batch = [r.table for r in simulate_batch(variants, sc, processes=2)]
    assert all(s.equals(b) for s, b in zip(serial, batch, strict=True))


def test_batch_of_mixed_vehicles_equals_serial_runs_tables_and_energy(ice, vf8):
    sc = scenario("ice_slalom_4wd", duration=1.5)
    drag = [with_effect(ice, "aero_drag", True, drag_coefficient=0.3 + 0.05 * i, frontal_area=2.75) for i in range(5)]
    variants = [*drag, ice, vf8, drag[0]]  # more runs than threads, other structures, a repeated vehicle
    serial = [simulate(v, sc) for v in variants]
    batch = simulate_batch(variants, sc, processes=3)
    for s, b in zip(serial, batch, strict=True):
        assert s.table.equals(b.table) and list(s.table.columns) == list(b.table.columns)
        assert s.energy == b.energy


def test_batch_of_variants_differing_in_structure_equals_serial_runs_bitwise(ice, vf8):
    sc = scenario("ice_slalom_4wd", duration=1.5)
    variants = [
        with_effect(ice, "driveline_compliance", True, stiffness=15000.0),  # another chassis kernel branch
        with_effect(ice, "torque_converter", False),
        with_effect(ice, "road_grade", True, grade_angle=0.05),  # another body wrench
        with_effect(ice, "tire_relaxation", False),
        with_effect(ice, "load_transfer", False),
        with_effect(ice, "hydraulic_lag", True, time_constant=0.1),
        with_effect(vf8, "tire_lateral_saturation", False),  # another tyre law, another powertrain
        with_effect(vf8, "aero_drag", True, drag_coefficient=0.4),
        ice,
    ]
    serial = [simulate(v, sc) for v in variants]
    batch = simulate_batch(variants, sc, processes=2)
    assert len({float(s.table["vx"].iloc[-1]) for s in serial}) >= 7  # the variants do differ
    for s, b in zip(serial, batch, strict=True):
        assert list(b.table.columns) == list(s.table.columns)
        assert np.array_equal(s.table.to_numpy(), b.table.to_numpy(), equal_nan=True)  # bit for bit, NaN too
        assert s.energy == b.energy and b.vehicle == s.vehicle


def test_a_batch_raises_the_first_failing_variant_in_input_order_with_its_partial_table(ice):
    sc = scenario("ice_slalom_2wd", duration=1.0)
    body = dataclasses.replace(ice.body, yaw_inertia=float("nan"))
    first = dataclasses.replace(ice, name="first_broken", body=body)
    second = dataclasses.replace(ice, name="second_broken", body=dataclasses.replace(ice.body, mass=float("nan")))
    with pytest.raises(SimulationError) as serial:
        simulate(first, sc)
    with pytest.raises(SimulationError, match="^first_broken /") as batch:
        simulate_batch([ice, first, ice, second, ice], sc, processes=2)
    assert str(batch.value) == str(serial.value)
    assert np.array_equal(batch.value.partial.to_numpy(), serial.value.partial.to_numpy(), equal_nan=True)


def test_standstill_launch_is_finite_smooth_and_step_independent(vf8):
    sc = scenario("vf8_0_100_50_50", duration=3.0)
    coarse = simulate(vf8, sc).table
    fine = simulate(vf8, dataclasses.replace(sc, internal_step=0.00025, cosim_step=0.0025)).table
    assert np.isfinite(coarse.to_numpy()).all()
    # no chatter: wheel speeds never run backwards during a launch
    assert (coarse[["wheel_speed_fl", "wheel_speed_rr"]].to_numpy() > -1e-3).all()
    # the launch does not depend on the step: speed after 1, 2, 3 s within 0.5 %
    for t in (1.0, 2.0, 3.0):
        v_c = np.interp(t, coarse.t, coarse.vx)
        v_f = np.interp(t, fine.t, fine.vx)
        assert v_c == pytest.approx(v_f, rel=5e-3)


def test_halving_the_step_converges(ice):
    """Halving co-simulation and internal steps together: first-order convergence to the finest run."""
    sc = scenario("ice_slalom_4wd", duration=6.0)
    steps = (0.001, 0.0005, 0.00025)
    runs = [simulate(ice, dataclasses.replace(sc, internal_step=h, cosim_step=5 * h)).table for h in steps]
    runs = [r.iloc[:: int(round(0.005 / (5 * h)))].reset_index(drop=True) for r, h in zip(runs, steps, strict=True)]
    for s in ("vx", "ay", "yaw_rate"):
        scale = runs[2][s].abs().max()
        d1 = np.abs(runs[0][s] - runs[2][s]).max() / scale
        d2 = np.abs(runs[1][s] - runs[2][s]).max() / scale
        assert d1 < 0.02, s
        assert d2 < 0.5 * d1, s  # first order: (h1 - h3) / (h2 - h3) = 3 -> ratio ~ 1/3


def test_slalom_is_mirror_symmetric(ice):
    sc = scenario("ice_slalom_2wd", duration=5.0)
    left = simulate(ice, sc).table
    right = simulate(ice, dataclasses.replace(sc, steer_amplitude=-sc.steer_amplitude)).table
    for s in ("y", "vy", "ay", "yaw_rate", "yaw", "steer"):
        np.testing.assert_allclose(right[s], -left[s], atol=1e-9 * max(1.0, left[s].abs().max()))
    for s in ("vx", "ax", "x"):
        np.testing.assert_allclose(right[s], left[s], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(right["wheel_speed_fl"], left["wheel_speed_fr"], rtol=1e-9, atol=1e-9)


def test_longitudinal_tire_force_never_exceeds_mu_fz(vf8):
    low_mu = dataclasses.replace(vf8, tire=dataclasses.replace(vf8.tire, peak_friction=0.3))
    worst = [0.0]

    def check(k, c):
        fx, _, fz, _, _ = c.chassis.forces(c.chassis.state.steer)
        for i in range(4):
            if fz[i] > 0:
                worst[0] = max(worst[0], abs(fx[i]) / (0.3 * fz[i]))

    simulate(low_mu, scenario("vf8_0_100_0_100", duration=4.0), observer=check)
    assert 0.9 < worst[0] <= 1.0 + 1e-9  # the limit is reached, never exceeded


def test_power_balance_drive_energy_equals_kinetic_plus_dissipated(vf8):
    sc = scenario("vf8_0_100_50_50", duration=8.0)
    res = simulate(vf8, sc)
    t = res.table
    j_carrier = 2 * vf8.wheels.inertia + vf8.ev.motor_front.inertia * vf8.ev.motor_front.reduction_ratio**2
    j_carrier += vf8.driveline.diff_inertia_front
    w = t.iloc[-1]
    ke = 0.5 * vf8.body.mass * (w.vx**2 + w.vy**2)
    # wheels about their axes + reflected motor/diff inertia on each carrier (identical front and rear)
    ke += sum(0.5 * vf8.wheels.inertia * w[f"wheel_speed_{n}"] ** 2 for n in ("fl", "fr", "rl", "rr"))
    for a, b in (("fl", "fr"), ("rl", "rr")):
        wc = 0.5 * (w[f"wheel_speed_{a}"] + w[f"wheel_speed_{b}"])
        ke += 0.5 * (j_carrier - 2 * vf8.wheels.inertia) * wc**2
    e = res.energy
    assert e.drive > 1e6
    assert ke + e.dissipated() == pytest.approx(e.drive, rel=0.01)


def test_four_wheel_drive_accelerates_faster_than_two_wheel_drive_on_low_mu(ice):
    low = dataclasses.replace(ice, tire=dataclasses.replace(ice.tire, peak_friction=0.3))
    v2 = simulate(low, scenario("ice_acceleration_2wd", duration=8.0)).table.vx.iloc[-1]
    v4 = simulate(low, scenario("ice_acceleration_4wd", duration=8.0)).table.vx.iloc[-1]
    assert v4 > 1.3 * v2


def test_two_and_four_wheel_drive_differ_in_a_slalom(ice):
    """Near the limit, the rear drive torque of 4WD frees front grip (combined slip): yaw response differs."""
    hard = dict(duration=8.0, initial_speed=22.0, target_speed=22.0, steer_amplitude=0.06)
    low = dataclasses.replace(ice, tire=dataclasses.replace(ice.tire, peak_friction=0.6))
    a2 = simulate(low, scenario("ice_slalom_2wd", **hard)).table
    a4 = simulate(low, scenario("ice_slalom_4wd", **hard)).table
    assert a4.drive_torque_rear.abs().max() > 100.0 and a2.drive_torque_rear.abs().max() == 0.0
    assert np.abs(a2.yaw_rate - a4.yaw_rate).max() > 0.01 * a2.yaw_rate.abs().max()


def test_steady_cornering_satisfies_seed_eq_8(ice):
    """delta = L/R + alpha_f - alpha_r with alpha = F_y / C_alpha (eq 7) and F_y = W V^2 / (g R) (eq 6).

    Sign convention: eq 7 gives alpha_f, alpha_r as positive magnitudes for positive lateral forces; the
    kinematics of the bicycle then give delta = L/R + alpha_f - alpha_r (Gillespie eq 6-?), the seed's
    '+ alpha_r' holds only for a rear slip angle counted with the opposite sign.
    """
    lin = with_effect(ice, "tire_lateral_saturation", False)
    sc = scenario("ice_slalom_2wd", duration=8.0, initial_speed=10.0, target_speed=10.0, steer_amplitude=0.035,
                  steer_period=30.0, steer_start=0.5)  # fmt: skip
    t = simulate(lin, sc).table
    row = t.iloc[int(round(8.0 / sc.cosim_step))]  # quarter period: steer at its (flat) peak
    v, r = row.vx, row.yaw_rate
    radius = v / r
    b = ice.body
    w_f = b.mass * G * (b.wheelbase - b.cg_to_front_axle) / b.wheelbase
    w_r = b.mass * G * b.cg_to_front_axle / b.wheelbase
    f_yf, f_yr = w_f * v**2 / (G * radius), w_r * v**2 / (G * radius)  # eq 6
    a_f, a_r = f_yf / ice.tire.cornering_stiffness_front, f_yr / ice.tire.cornering_stiffness_rear  # eq 7
    delta_eq8 = b.wheelbase / radius + a_f - a_r
    assert 0.5 < abs(row.ay) < 1.5  # low lateral acceleration
    assert row.steer == pytest.approx(delta_eq8, rel=0.02)


def test_traction_force_at_low_slip_agrees_with_seed_eq_5(ice):
    """F_x = [eta N T_e - (2 I_w + N^2 (I_e + I_t) + I_d) alpha_w] / r with the converter locked (eq 5)."""
    sc = scenario("ice_acceleration_2wd", duration=6.0, throttle=0.35, initial_speed=15.0, step_time=0.0)
    pts = []

    def sample(k, c):
        pt, ch = c.powertrain, c.chassis
        if not pt.state.locked or pt.state.shifting:
            return
        fx, *_ = ch.forces(0.0)
        w = ch.state.wheel_speed
        pts.append((k, fx[0] + fx[1], 0.5 * (w[0] + w[1]), pt.state.gear, pt.state.engine_speed))

    simulate(ice, sc, observer=sample)
    assert len(pts) > 200
    e, tr, nf = ice.ice.engine, ice.ice.transmission, ice.driveline.final_drive_ratio
    r, iw = ice.wheels.radius, ice.wheels.inertia
    errs = []
    from awd_sim.models.powertrain_ice import IcePowertrainModel

    model = IcePowertrainModel(ice, sc.cosim_step, sc.internal_step)
    for (k0, fx0, w0, g0, we0), (k1, fx1, w1, g1, _) in zip(pts, pts[1:], strict=False):
        if k1 != k0 + 1 or g1 != g0:
            continue
        n = tr.gear_ratios[g0 - 1] * nf
        alpha = (w1 - w0) / sc.cosim_step
        t_e = model.engine_torque(we0, 0.35)
        j_total = 2 * iw + n**2 * (e.inertia + tr.gear_inertias[g0 - 1]) + ice.driveline.diff_inertia_front
        fx_eq5 = (tr.gear_efficiencies[g0 - 1] * n * t_e - j_total * alpha) / r
        errs.append(abs(0.5 * (fx0 + fx1) - fx_eq5) / abs(fx_eq5))
    assert np.median(errs) < 0.02


def test_non_finite_state_stops_with_time_and_state_and_keeps_the_partial_table(ice):
    sc = scenario("ice_slalom_2wd", duration=2.0)
    broken = dataclasses.replace(ice, body=dataclasses.replace(ice.body, yaw_inertia=float("nan")))
    with pytest.raises(SimulationError, match=r"chassis state '[a-z_]+' is nan at t = ") as err:
        simulate(broken, sc)
    assert len(err.value.partial) >= 1


def test_summary_reports_0_100_time_and_distance(vf8):
    sc = scenario("vf8_0_100_50_50")
    sm = summary(simulate(vf8, sc).table, sc)
    assert 5.0 < sm["time_0_100_s"] < 9.0
    v_avg = sm["distance_0_100_m"] / sm["time_0_100_s"]
    assert 0.3 * 27.78 < v_avg < 0.7 * 27.78
    assert math.isfinite(sm["peak_ax_mps2"])


def test_a_failing_variant_in_a_batch_raises_instead_of_hanging(ice):
    sc = scenario("ice_slalom_2wd", duration=1.0)
    broken = dataclasses.replace(ice, body=dataclasses.replace(ice.body, yaw_inertia=float("nan")))
    with pytest.raises(SimulationError, match="nan"):
        simulate_batch([ice, broken], sc, processes=2)


def test_braked_car_stands_still_against_the_converter_creep_torque(ice):
    t = simulate(ice, scenario("ice_acceleration_2wd", duration=0.45)).table  # brake held until 0.5 s
    assert t.drive_torque_front.max() > 100.0  # the converter pushes at idle
    for s in ("vx", "ax", "wheel_speed_fl", "wheel_speed_rl"):
        assert t[s].abs().max() < 1e-9, s


def test_upshifts_do_not_kick_the_car(ice):
    t = simulate(ice, scenario("ice_acceleration_4wd")).table
    shifts = np.nonzero(np.diff(t.gear.to_numpy()))[0]
    assert len(shifts) >= 2
    launch_peak = t.ax[t.t < 2.0].max()
    for i in shifts:
        assert t.ax.iloc[i - 20 : i + 40].max() < launch_peak  # no acceleration spike at the ratio change
