"""Torque-converter characteristic and the co-simulation interface Jacobian."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from awd_sim.models.lookup import Table1D
from awd_sim.models.powertrain_ice import IcePowertrainModel, check_cosim_stability, converter_torques
from awd_sim.simulation import simulate
from tests.conftest import scenario


def _light_turbine(ice):
    """A datasheet-like vehicle: turbine inertia 0.06 kg m^2, stiff converter K = 17.8 .. 28."""
    tc = dataclasses.replace(ice.ice.torque_converter, capacity_factor=[17.8, 17.9, 18.2, 19.0, 21.0, 23.5, 25.5, 28.0])
    tr = dataclasses.replace(ice.ice.transmission, gear_inertias=[0.06] * 6)
    return dataclasses.replace(ice, ice=dataclasses.replace(ice.ice, torque_converter=tc, transmission=tr))


def test_converter_torque_goes_through_zero_continuously_at_speed_ratio_one(ice):
    tc = ice.ice.torque_converter
    k, tr = Table1D(tc.speed_ratio, tc.capacity_factor), Table1D(tc.speed_ratio, tc.torque_ratio)
    omega_e = 300.0
    srs = np.linspace(0.95, 1.05, 2001)
    pump = np.array([converter_torques(omega_e, omega_e * s, k, tr, 1.0, tc.coupling_zone)[0] for s in srs])
    assert converter_torques(omega_e, omega_e, k, tr, 1.0, tc.coupling_zone) == (0.0, 0.0)
    assert (pump[srs < 1.0] > 0.0).all() and (pump[srs > 1.0] < 0.0).all()  # drive below, overrun above
    # continuity: no step between neighbours (5e-5 apart in SR) is larger near SR 1 than anywhere else,
    # and all are far below the 28 N*m jump (+14.06 -> -14.39) the characteristic had at SR 1
    steps = np.abs(np.diff(pump))
    near_one = np.abs(srs[1:] - 1.0) < 1e-3
    assert steps[near_one].max() <= steps.max() and steps.max() < 0.5


def test_damping_published_to_the_chassis_is_the_slope_of_the_published_torque(ice):
    pt = IcePowertrainModel(_light_turbine(ice), 0.01, 0.0025)
    pt.start_rolling(5.0, 1.0)
    pt.state.locked, pt.state.engine_free = False, True
    pt.state.engine_speed = 400.0
    w = 5.0 / ice.wheels.radius
    y0 = pt.outputs(1.0, (w,) * 4)
    assert y0["driveline_damping_front"] < 0.0
    # finite difference of T0 with carrier speed at fixed engine state, over one internal step (n_sub = 1)
    one = IcePowertrainModel(_light_turbine(ice), 0.0025, 0.0025)
    one.state = pt.state  # the setter copies the record's values
    dw = 0.01
    t_plus = one.outputs(1.0, (w + dw,) * 4)["powertrain_torque_front"]
    t_minus = one.outputs(1.0, (w - dw,) * 4)["powertrain_torque_front"]
    assert y0["driveline_damping_front"] == pytest.approx((t_plus - t_minus) / (2 * dw), rel=0.05)


def test_light_turbine_vehicle_exchanges_without_step_to_step_alternation(ice):
    v = _light_turbine(ice)
    t = simulate(v, scenario("ice_acceleration_2wd")).table
    d = np.sign(np.diff(t.drive_torque_front.to_numpy()))
    flips = d[1:] * d[:-1] < 0
    run = best = 0
    for f in flips:
        run = run + 1 if f else 0
        best = max(best, run)
    assert best < 20  # 634 consecutive alternating steps before the Jacobian and the SR = 1 fix
    assert np.abs(np.diff(t.drive_torque_front.to_numpy())).max() < 2000.0  # 18 kN*m jumps before


def test_stability_check_accepts_the_reference_vehicles_and_names_file_step_and_limit(ice):
    for v in (ice, _light_turbine(ice)):
        assert check_cosim_stability(v, 0.01, 0.0025) <= 0.02
    with pytest.raises(ValueError, match=r"ice_suv\.yaml: cosim_step 0\.01 s .* limit -1"):
        check_cosim_stability(ice, 0.01, 0.0025, margin=-1.0)


def test_the_coast_capacity_scale_weakens_only_the_overrun_branch_as_one_over_its_square(ice):
    """Overrun (turbine faster than the pump): T = -(omega_t / (k_coast K(1/SR)))^2 c; drive is untouched."""
    tc = ice.ice.torque_converter
    k, tr = Table1D(tc.speed_ratio, tc.capacity_factor), Table1D(tc.speed_ratio, tc.torque_ratio)
    coast_1 = converter_torques(150.0, 200.0, k, tr, 1.0, tc.coupling_zone, 1.0)
    coast_13 = converter_torques(150.0, 200.0, k, tr, 1.0, tc.coupling_zone, 1.3)
    assert coast_1[0] < 0.0 and coast_13[0] == pytest.approx(coast_1[0] / 1.3**2, rel=1e-12)
    assert coast_13[1] == coast_13[0]  # torque ratio 1 in overrun
    drive = [converter_torques(200.0, 150.0, k, tr, 1.0, tc.coupling_zone, kc) for kc in (1.0, 1.3)]
    assert drive[0] == drive[1] and drive[0][0] > 0.0
