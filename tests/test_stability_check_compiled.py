"""The co-simulation stability check compiled (powertrain_ice._worst_growth) and its cache key (issue 18)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from awd_sim.models import powertrain_ice as P


def _fine_converter(v, points: int = 41):
    tc = v.ice.torque_converter
    sr = np.linspace(0.0, 1.0, points)
    k, tr = (np.interp(sr, tc.speed_ratio, y).tolist() for y in (tc.capacity_factor, tc.torque_ratio))
    new = dataclasses.replace(tc, speed_ratio=sr.tolist(), capacity_factor=k, torque_ratio=tr)
    return dataclasses.replace(v, ice=dataclasses.replace(v.ice, torque_converter=new))


def _python_worst(v, dt: float, h: float) -> tuple[float, str]:
    """The check's grid walked in Python over the reference exchange_spectral_radius (as before issue 18)."""
    pt = P.IcePowertrainModel(v, dt, h, check=False)
    worst, where, e = -1.0, "", v.ice.engine
    for g in range(1, len(pt.tr.gear_ratios) + 1):
        for sr in pt.tc.speed_ratio[:-1]:
            for we in (e.idle_speed, 0.5 * e.max_speed, 0.9 * e.max_speed):
                rho, rho_exact = P.exchange_spectral_radius(pt, g, sr, we)
                if rho - max(rho_exact, 1.0) > worst:
                    worst, where = rho - max(rho_exact, 1.0), f"gear {g}, SR {sr:.2f}, engine speed {we:.0f} rad/s"
    return worst, where


@pytest.mark.parametrize(("gear", "sr", "omega_e"), [(1, 0.0, 80.0), (2, 0.4, 300.0), (4, 0.8, 550.0), (6, 0.95, 90.0)])
def test_compiled_spectral_radii_equal_the_python_reference_to_round_off(ice, gear, sr, omega_e):
    for dt, h in ((0.01, 0.0025), (0.02, 0.001)):
        pt = P.IcePowertrainModel(ice, dt, h, check=False)
        ref = P.exchange_spectral_radius(pt, gear, sr, omega_e)
        got = P._spectral_radii(pt._p[0], gear, sr, omega_e, ice.wheels.inertia, P._road_damping(ice))
        assert got == pytest.approx(ref, rel=1e-13, abs=1e-15)


def test_compiled_check_finds_the_same_worst_growth_and_place_as_the_python_walk(ice):
    for v in (ice, _fine_converter(ice)):
        P._GROWTH.clear()
        worst, where = P._worst_exchange_growth(v, 0.01, 0.0025)
        ref_worst, ref_where = _python_worst(v, 0.01, 0.0025)
        assert where == ref_where and worst == pytest.approx(ref_worst, rel=1e-12, abs=1e-15)


def _variant(v, part: str, **changes):
    return dataclasses.replace(v, **{part: dataclasses.replace(getattr(v, part), **changes)})


def _misses(variants) -> int:
    P._GROWTH.clear()
    for v in variants:
        P.check_cosim_stability(v, 0.01, 0.0025)
    return len(P._GROWTH)


def test_parameters_outside_the_exchange_hit_the_stability_cache(ice):
    tr = ice.ice.transmission
    shift = dataclasses.replace(tr, upshift_speed_full_throttle=[u + 1.0 for u in tr.upshift_speed_full_throttle])
    lockup = dataclasses.replace(ice.ice.torque_converter, lockup_speed=ice.ice.torque_converter.lockup_speed + 30)
    variants = [
        ice,
        dataclasses.replace(ice, ice=dataclasses.replace(ice.ice, transmission=shift)),
        dataclasses.replace(ice, ice=dataclasses.replace(ice.ice, torque_converter=lockup)),
        _variant(ice, "body", yaw_inertia=ice.body.yaw_inertia * 1.2, cg_height=ice.body.cg_height * 1.2),
        _variant(ice, "tire", cornering_stiffness_front=ice.tire.cornering_stiffness_front * 0.75),
        _variant(ice, "tire", curvature_factor=ice.tire.curvature_factor - 0.1),
    ]
    assert _misses(variants) == 1


def test_parameters_that_enter_the_exchange_miss_the_stability_cache(ice):
    gi = [g * 1.1 for g in ice.ice.transmission.gear_inertias]
    variants = [
        ice,
        _variant(ice, "body", mass=ice.body.mass * 1.08),  # the front axle load in the tyre damping R
        _variant(ice, "tire", peak_friction=ice.tire.peak_friction * 0.9),  # the tyre's slip stiffness in R
        dataclasses.replace(ice, ice=dataclasses.replace(
            ice.ice, transmission=dataclasses.replace(ice.ice.transmission, gear_inertias=gi))),
    ]  # fmt: skip
    assert _misses(variants) == 4
