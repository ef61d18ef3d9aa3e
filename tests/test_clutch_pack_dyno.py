"""The AWD clutch pack on a dyno: analytic cases for the friction element (issue 7 items 1-2).

The car rolls at 10 m/s on a dry road; a torque is put into the front carrier; the pack capacity is set
directly. A friction element can never pass more than its capacity, passes exactly the capacity while it
slips, takes its sign from the slip (or, at break-away, from the torque it would have to carry), and never
feeds energy into the relative motion.
"""

from __future__ import annotations

import numpy as np
import pytest

from awd_sim.models.chassis import ChassisInputs, ChassisModel
from awd_sim.models.friction import friction_torque, stuck


def _dyno(vehicle, torque_front, capacity, steps=200, dt=0.01, h=0.0025):
    """Rear carrier torque, pack slip and clutch-work increment per co-simulation step."""
    ch = ChassisModel(vehicle, dt, h, initial_speed=10.0)
    rear, slip, work = [], [], []
    for k in range(steps):
        cap = capacity(k * dt) if callable(capacity) else capacity
        before = ch.energy.clutch
        ch.step(ChassisInputs(powertrain_torque_front=torque_front, driveline_inertia_front=5.0, awd_capacity=cap))
        rear.append(ch.axle_torque[1])
        slip.append(ch.outputs()["awd_slip_speed"])
        work.append(ch.energy.clutch - before)
    return np.array(rear), np.array(slip), np.array(work)


@pytest.mark.parametrize("sign", [+1.0, -1.0])
def test_slipping_pack_passes_its_capacity_with_the_sign_of_the_slip_for_either_torque_sign(ice, sign):
    rear, slip, work = _dyno(ice, sign * 800.0, 100.0)
    assert np.all(np.abs(rear) <= 1.05 * 100.0)
    # after the wheel-tire transient of the torque step (0.1 s: the pack may stick briefly while the front
    # tires build up force) the front runs faster than the rear and the pack passes exactly its capacity
    assert np.all(np.sign(slip[10:]) == sign)
    assert rear[10:] == pytest.approx(np.full(len(rear) - 10, sign * 100.0), rel=1e-9)
    assert np.all(work >= -1e-9) and work.sum() > 0.0


def test_pack_above_the_needed_torque_sticks_and_passes_less_than_its_capacity(ice):
    rear, slip, _ = _dyno(ice, 800.0, 5000.0)
    assert np.all(np.abs(slip) < 1e-9)
    # locked: the rear gets the share of 800 N*m that keeps both carriers at one speed (well below 5000)
    assert np.all(rear > 0.0) and np.all(rear < 800.0)


def test_pack_never_exceeds_a_rising_capacity_and_locks_once_it_can(ice):
    ramp = lambda t: 600.0 * t  # noqa: E731  [N*m], 0 -> 1200 N*m over 2 s
    rear, slip, work = _dyno(ice, 800.0, ramp)
    t = np.arange(1, len(rear) + 1) * 0.01
    cap_during_step = 600.0 * (t - 0.01)
    assert np.all(np.abs(rear) <= cap_during_step * 1.0 + 1e-9)
    # once locked, it stays locked (the capacity keeps rising above the torque it carries)
    locked = np.abs(slip) < 1e-9
    first = np.argmax(locked)
    assert locked[first:].all() and 0 < first < len(rear) - 1
    assert np.all(work >= -1e-9)


def test_friction_element_is_bounded_signed_by_the_demand_at_zero_slip_and_sticks_below_capacity():
    # at zero slip the element carries the demand when it can, else its capacity with the demand's sign
    assert friction_torque(50.0, 0.0, 1.0, 0.001, 100.0) == 50.0 and stuck(50.0, 0.0, 1.0, 0.001, 100.0)
    assert friction_torque(-500.0, 0.0, 1.0, 0.001, 100.0) == -100.0
    assert not stuck(-500.0, 0.0, 1.0, 0.001, 100.0)
    # a round-off slip of the wrong sign does not flip the break-away torque
    assert friction_torque(500.0, -1e-15, 1.0, 0.001, 100.0) == 100.0
    # slipping fast: the torque opposes the slip whatever the demand
    assert friction_torque(-80.0, 5.0, 1.0, 0.001, 100.0) == 100.0
    assert friction_torque(1e6, 0.0, 1.0, 0.001, 0.0) == 0.0
