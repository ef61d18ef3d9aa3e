"""Physics checks of the truth simulator against analytic results and balances (not its own output)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from truthsim.cases import SpeedHold, all_cases
from truthsim.make_cases import run_case
from truthsim.params import load_params
from truthsim.powertrain import mean_friction_radius
from truthsim.run import simulate
from truthsim.tyre import TyreModel
from truthsim.vehicle import TruthSim

G = 9.81


def _const(thr=0.0, brk=0.0, steer=0.0, p=0.0):
    return lambda t, m: (thr, brk, steer, p)


def test_tyre_peak_and_stiffness():
    p = load_params()
    fz = p.body.mass * G / 4
    ty = TyreModel(p, dict.fromkeys(("fl", "fr", "rl", "rr"), fz))
    kap = np.linspace(0.0, 0.4, 4001)
    fx = np.array([ty.forces("fl", k, 0.0, fz)[0] for k in kap])
    assert kap[np.argmax(fx)] == pytest.approx(p.tire.slip_at_peak, abs=1e-3)
    assert fx.max() == pytest.approx(p.tire.peak_friction * fz, rel=1e-6)
    fy = ty.forces("fl", 0.0, 1e-4, fz)[1] / 1e-4
    assert fy == pytest.approx(p.tire.cornering_stiffness_front / 2, rel=1e-3)


@pytest.mark.parametrize("v", [28.0, 18.0])
def test_coast_down_deceleration(v):
    """Gearbox in neutral, coupling open, flat: m_eff a = 0.5 rho Cd A v^2 + f m g."""
    p = load_params()
    sim = TruthSim(p)
    sim.neutral = True
    out = simulate(sim, _const(), 1.0, t_pre=1.0, v0=v, gear0=6)
    e, w = p.effects, p.wheels
    m_eff = p.body.mass + (4 * w.inertia + p.driveline.diff_inertia_front + p.driveline.diff_inertia_rear) / w.radius**2
    vx = out["vx"][-1]
    f_aero = 0.5 * e.air_density * e.drag_coefficient * e.frontal_area * vx**2
    expect = -(f_aero + e.rolling_coefficient * p.body.mass * G) / m_eff
    decel = np.gradient(out["vx"], out["t"])[-20:-2].mean()
    assert decel == pytest.approx(expect, rel=0.01)


def test_steady_state_yaw_rate_bicycle():
    """Low lateral acceleration: r = v delta / (L + K v^2), K = m_f/C_f - m_r/C_r."""
    p = load_params()
    sim = TruthSim(p)
    v, delta = 20.0, 0.01
    hold = SpeedHold(lambda t: v)

    def prog(t, m):
        thr, brk = hold(t, m)
        return thr, brk, delta, 0.0

    out = simulate(sim, prog, 2.0, t_pre=6.0, v0=v, gear0=5)
    b = p.body
    L = b.wheelbase
    m_f = b.mass * (L - b.cg_to_front_axle) / L
    m_r = b.mass * b.cg_to_front_axle / L
    K = m_f / p.tire.cornering_stiffness_front - m_r / p.tire.cornering_stiffness_rear
    vx = out["vx"][-100:].mean()
    r_expect = vx * delta / (L + K * vx**2)
    r = out["yaw_rate"][-100:].mean()
    assert abs(out["ay"][-100:].mean()) < 1.5
    assert r == pytest.approx(r_expect, rel=0.02)


def test_energy_balance_launch():
    """Engine work = kinetic energy change (body, wheels, engine, gearbox, carriers) + booked losses."""
    p = load_params()
    sim = TruthSim(p)
    s0 = sim.initial_state(v0=0.0, gear=1)
    sim.start_ledger()
    ke0 = sim.kinetic_energy(s0)

    def prog(t, m):
        return (0.0, 0.6, 0.0, 5e5) if t < 0.3 else (1.0, 0.0, 0.0, 1.2e6)

    out = simulate(sim, prog, 6.0, state=s0)
    s1 = out["_final_state"]
    assert out["gear"].max() >= 2  # a shift is inside the window
    led = sim.ledger
    losses = sum(v for k, v in led.items() if k not in ("engine_work", "wind_work"))
    dke = sim.kinetic_energy(s1) - ke0
    work = led["engine_work"] + led["wind_work"]
    assert work > 1e5
    assert abs(work - dke - losses) / work < 0.01


def test_coupling_capacity_eq16():
    p = load_params()
    sim = TruthSim(p)
    p_cmd = 2.0e6
    out = simulate(sim, _const(p=p_cmd), 1.0, t_pre=0.5, v0=10.0, gear0=3, p0=0.0)
    cp = p.coupling
    ro, ri = cp.outer_diameter / 2, cp.inner_diameter / 2
    r_m = 2.0 / 3.0 * (ro**3 - ri**3) / (ro**2 - ri**2)
    assert mean_friction_radius(cp.outer_diameter, cp.inner_diameter) == pytest.approx(r_m)
    t_c = cp.n_surfaces * cp.friction_coefficient * (p_cmd * cp.piston_area - p.effects.spring_preload) * r_m
    assert out["awd_pressure"][-1] == pytest.approx(p_cmd, rel=1e-6)
    assert out["awd_capacity"][-1] == pytest.approx(t_c * cp.rear_drive_ratio, rel=1e-9)
    assert np.all(np.abs(out["awd_torque"]) <= out["awd_capacity"] / cp.rear_drive_ratio + 1e-6)


def test_hydraulic_dead_time_and_lag():
    p = load_params(edits={"effects.hydraulic_lag": {"enabled": True, "time_constant": 0.1, "dead_time": 0.03}})
    sim = TruthSim(p)
    out = simulate(sim, lambda t, m: (0.0, 0.0, 0.0, 0.0 if t < 0.2 else 1e6), 0.6, t_pre=0.1, v0=5.0, gear0=2)
    t, pr = out["t"], out["awd_pressure"]
    for tk in (0.3, 0.4, 0.5):
        k = int(round(tk / 0.01))
        expect = 1e6 * (1 - math.exp(-(tk - 0.23) / 0.1))
        assert pr[k] == pytest.approx(expect, rel=0.02)
    assert np.all(pr[t < 0.23] < 1.0)


def test_gear_changes_at_upshift_line():
    p = load_params()
    sim = TruthSim(p)
    thr = 0.5

    def prog(t, m):
        return (0.0, 0.6, 0.0, 6e5) if t < 0.3 else (thr, 0.0, 0.0, 6e5)

    out = simulate(sim, prog, 12.0, t_pre=0.5)
    tr = p.transmission
    v_out = 0.5 * (out["wheel_speed_fl"] + out["wheel_speed_fr"]) * p.wheels.radius
    g = out["gear"]
    n_checked = 0
    for i in (1, 2):
        k = int(np.argmax(g >= i + 1))
        assert k > 0
        lo, hi = tr.upshift_speed_low_throttle[i - 1], tr.upshift_speed_full_throttle[i - 1]
        line = lo + thr * (hi - lo)
        assert v_out[k - 1] <= line < v_out[k] + 1e-9
        n_checked += 1
    assert n_checked == 2


def test_step_convergence():
    """1 ms vs 0.5 ms on a launch with a shift and a steer: stated tolerances."""
    p = load_params()

    def prog(t, m):
        if t < 0.3:
            return 0.0, 0.6, 0.0, 5e5
        return 0.8, 0.0, 0.05 * math.sin(2 * math.pi * 0.5 * t) if t > 3 else 0.0, 1e6

    a = simulate(TruthSim(p, dt=1e-3), prog, 5.0, t_pre=0.3)
    b = simulate(TruthSim(p, dt=5e-4), prog, 5.0, t_pre=0.3)
    assert np.max(np.abs(a["vx"] - b["vx"])) < 0.005  # m/s
    assert np.max(np.abs(a["yaw_rate"] - b["yaw_rate"])) < 0.001  # rad/s
    assert np.max(np.abs(a["engine_speed"] - b["engine_speed"])) < 0.5  # rad/s
    assert np.array_equal(a["gear"], b["gear"])


def test_case_table_and_determinism():
    cases = all_cases()
    assert len(cases) >= 16
    cats = {c.category for c in cases}
    assert cats == {"missing", "parameter", "alike", "two_effect", "foreign", "control"}
    assert sum(c.start == "rolling" for c in cases) >= 5
    c = next(c for c in cases if c.name == "missing_tire_relaxation")
    _, l1 = run_case(c, short=True)
    _, l2 = run_case(c, short=True)
    assert np.array_equal(l1["yaw_rate"], l2["yaw_rate"])
