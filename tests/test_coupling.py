"""Clutch pack: seed 000 eqs 13-16 against an independent integral, the spring, and the hydraulics."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from awd_sim.models.coupling import AwdModule, clutch_capacity, effective_radius
from awd_sim.params import with_effect


def test_effective_radius_equals_the_friction_integral_of_a_uniform_pressure_annulus():
    d_out, d_in = 0.14, 0.10
    ro, ri = d_out / 2, d_in / 2
    # torque of unit axial force spread uniformly: int r * (2 pi r dr) / (pi (ro^2 - ri^2))
    moment, _ = quad(lambda r: r * 2 * math.pi * r / (math.pi * (ro**2 - ri**2)), ri, ro)
    assert effective_radius(d_out, d_in) == pytest.approx(moment, rel=1e-12)


def test_capacity_versus_pressure_is_the_dynamometer_line_of_eqs_13_to_16(ice):
    c = ice.coupling
    f_spring = 1500.0
    r_c = (1 / 3) * (c.outer_diameter**3 - c.inner_diameter**3) / (c.outer_diameter**2 - c.inner_diameter**2)
    for p in np.linspace(0, 4e6, 41):
        expected = c.friction_coefficient * r_c * max(0.0, p * c.piston_area - f_spring) * c.n_surfaces
        assert clutch_capacity(p, c, f_spring) == pytest.approx(expected, rel=1e-12, abs=1e-12)


def test_no_torque_below_the_spring_pressure_and_never_negative(ice):
    c = ice.coupling
    p_spring = 1500.0 / c.piston_area
    assert clutch_capacity(0.99 * p_spring, c, 1500.0) == 0.0
    assert clutch_capacity(1.01 * p_spring, c, 1500.0) > 0.0
    assert clutch_capacity(-1e6, c, 1500.0) == 0.0


def test_hydraulic_lag_reaches_63_percent_after_dead_time_plus_tau(ice):
    v = with_effect(ice, "hydraulic_lag", True, time_constant=0.05, dead_time=0.02)
    m = AwdModule(v, 0.001)
    trace = []
    for _ in range(300):
        m.step(1e6)
        trace.append(m.outputs()["awd_pressure"])
    t = (np.arange(300) + 1) * 0.001
    assert np.all(np.asarray(trace)[t <= 0.02 + 1e-9] == 0.0)
    assert np.interp(0.07, t, trace) == pytest.approx(1e6 * (1 - math.exp(-1)), rel=0.03)


def test_without_hydraulic_lag_pressure_follows_the_command(ice):
    m = AwdModule(with_effect(ice, "hydraulic_lag", False), 0.005)
    m.step(2e6)
    assert m.outputs()["awd_pressure"] == 2e6


@pytest.mark.parametrize("dead_time", [0.0, 0.006, 0.01, 0.014, 0.037])
def test_hydraulic_dead_time_is_fractional_and_the_lag_exact_for_a_pressure_step(ice, dead_time):
    """p(t) = P (1 - exp(-(t - T_d)/tau)) for t > T_d, 0 before: at every sample, for any T_d (not whole steps)."""
    tau, dt, p_step = 0.05, 0.01, 2.0e6
    v = with_effect(ice, "hydraulic_lag", True, time_constant=tau, dead_time=dead_time)
    module = AwdModule(v, dt)
    for k in range(1, 30):
        module.step(p_step)
        t = k * dt
        expected = p_step * -math.expm1(-(t - dead_time) / tau) if t > dead_time else 0.0
        assert module.outputs()["awd_pressure"] == pytest.approx(expected, rel=1e-9, abs=1e-6)
