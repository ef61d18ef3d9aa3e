"""Chassis energy ledger through pack lock-ups, break-aways, brake stops and half-shaft compliance.

Work of the powertrain torques on the carriers = kinetic energy gained (body translation and yaw, wheels,
the powertrain inertia reflected to each carrier) + elastic energy of the half-shafts + every booked loss
(tyres, clutch pack, brakes, drag, rolling resistance, shaft damping). Independent of the integrator: the
kinetic energy is computed here from the states, the losses come from the model's own ledger.
"""

from __future__ import annotations

import math

import pytest

from awd_sim.models.chassis import ChassisInputs, ChassisModel, carrier_speeds
from awd_sim.params import with_effect

JP = (4.0, 0.4)  # [kg*m^2] powertrain inertia reflected to the front / rear carrier


def _kinetic(v, ch) -> float:
    st, b = ch.state, v.body
    ke = 0.5 * b.mass * (st.vx**2 + st.vy**2) + 0.5 * b.yaw_inertia * st.yaw_rate**2
    ke += sum(0.5 * v.wheels.inertia * w**2 for w in st.wheel_speed)
    carriers = st.carrier_speed if ch.compliance else carrier_speeds(st.wheel_speed)
    ke += sum(0.5 * j * w**2 for j, w in zip(JP, carriers, strict=True))
    if ch.compliance:
        ke += sum(0.5 * ch.k_shaft * th**2 for th in st.shaft_twist)
    return ke


def _inputs(k: int, dt: float) -> ChassisInputs:
    t = k * dt
    accelerating = t < 6.0
    return ChassisInputs(
        steer=0.05 * math.sin(2 * math.pi * 0.4 * t),
        brake=0.0 if accelerating else 0.6,
        powertrain_torque_front=900.0 if accelerating else 0.0,
        driveline_inertia_front=JP[0],
        driveline_inertia_rear=JP[1],
        awd_capacity=150.0 + 1200.0 * (math.sin(2 * math.pi * 1.3 * t) > 0.0),  # pack locks and breaks away
    )


@pytest.mark.parametrize("compliance", [False, True])
def test_drive_work_equals_kinetic_and_elastic_energy_plus_losses(ice, compliance):
    v = with_effect(ice, "driveline_compliance", compliance, stiffness=2e4, damping=150.0)
    dt = 0.01
    ch = ChassisModel(v, dt, 0.0025, initial_speed=5.0)
    ke0 = _kinetic(v, ch)
    for k in range(900):  # 6 s driving with the pack cycling, 3 s braking to a stop
        ch.step(_inputs(k, dt))
    en = ch.energy
    assert ch.state.vx < 0.05 and en.clutch > 300.0 and en.brake > 1e4
    gained = _kinetic(v, ch) - ke0
    assert gained + en.dissipated() == pytest.approx(en.drive, rel=0.01)
