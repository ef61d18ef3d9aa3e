"""The powertrain part's wheel-speed scale is read off the log's kinematics where the lock-up holds the engine to
the wheels, so a shift law's error in the model does not move it (issue 17: one model-form error must not decide
another's verdict; truthsim's shift-time log: the least-squares scale 0.995 for none put the model's 2-3 upshift
0.12 s late)."""

from __future__ import annotations

import dataclasses

import pytest

from awd_sim.params import with_effect
from awd_sim.simulation import simulate
from awd_sim.workbench.replay.subsystems import replay_subsystem
from tests.conftest import scenario

SENSOR_SCALE = 1.012  # the logged wheel speeds read 1.2 % high


def _log(ice):
    tab = simulate(ice, dataclasses.replace(scenario("ice_acceleration_4wd"), duration=20.0)).table
    for c in ("wheel_speed_fl", "wheel_speed_fr", "wheel_speed_rl", "wheel_speed_rr"):
        tab[c] = SENSOR_SCALE * tab[c]
    return tab


def test_the_scale_is_the_logs_kinematic_one_whatever_the_models_shift_time(ice):
    tab = _log(ice)
    assert tab["gear"].max() >= ice.ice.torque_converter.lockup_gear  # the lock-up closes in this log
    right = replay_subsystem("powertrain", tab, ice).attrs["nuisance"]["carrier_scale"]
    t_shift = ice.value("shift_dynamics", "shift_time")
    wrong = with_effect(ice, "shift_dynamics", True, shift_time=2.0 * t_shift)
    slow = replay_subsystem("powertrain", tab, wrong).attrs["nuisance"]["carrier_scale"]
    assert right == pytest.approx(1.0 / SENSOR_SCALE, rel=5e-4)
    assert slow == right
