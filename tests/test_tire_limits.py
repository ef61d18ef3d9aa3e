"""Tyre forces stay inside the friction ellipse at every speed, low-speed damping included (issue 7 item 6)."""

from __future__ import annotations

import dataclasses
import math

import pytest

from awd_sim.models.chassis import ChassisInputs, ChassisModel
from awd_sim.models.tire import cornering_stiffness


def _low_mu(vehicle, mu=0.3):
    return dataclasses.replace(vehicle, tire=dataclasses.replace(vehicle.tire, peak_friction=mu))


@pytest.mark.parametrize("lateral_damping", [0.0, 1.0])
def test_launch_on_low_mu_with_steer_never_exceeds_the_friction_ellipse(ice, lateral_damping):
    v = _low_mu(ice)
    v = dataclasses.replace(v, tire=dataclasses.replace(v.tire, lateral_low_speed_damping_ratio=lateral_damping))
    ch = ChassisModel(v, 0.01, 0.0025)
    worst = 0.0
    for _ in range(100):  # 1 s launch from standstill, more torque than the road takes, 0.1 rad steer
        u = ChassisInputs(steer=0.1, powertrain_torque_front=1200.0, powertrain_torque_rear=1200.0)
        ch.step(u)
        fx, fy, fz, _, _ = ch.forces(u.steer)
        for i in range(4):
            if fz[i] > 0:
                worst = max(worst, math.hypot(fx[i] / (0.3 * fz[i]), fy[i] / (0.3 * fz[i])))
    assert ch.state.vx < 2.5  # the run did cover the low-speed range where the damping acts
    assert worst <= 1.0 + 1e-9


def test_cornering_stiffness_is_proportional_without_and_degressive_with_load_sensitivity():
    assert cornering_stiffness(8e4, 6000.0, 4000.0, 0.0) == pytest.approx(8e4 * 1.5)
    assert cornering_stiffness(8e4, 4000.0, 4000.0, 0.3) == pytest.approx(8e4)
    # q > 0: less than proportional above the static load, more below it
    assert cornering_stiffness(8e4, 6000.0, 4000.0, 0.3) < 8e4 * 1.5
    assert cornering_stiffness(8e4, 2000.0, 4000.0, 0.3) > 8e4 * 0.5
