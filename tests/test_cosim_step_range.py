"""Every accepted co-simulation step gives a stable run close to the default one (issue 10 item 1).

cosim_step 0.05 s (the largest the scenario loader accepts) once ended a launch at -41 m/s with the front
wheel at -397 000 rad/s and exit 0; the exchange is now second order (interface slope + predictor).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from awd_sim.params import Scenario
from awd_sim.simulation import simulate
from tests.conftest import scenario

LARGEST = next(f for f in dataclasses.fields(Scenario) if f.name == "cosim_step").metadata["high"]


@pytest.mark.parametrize("name", ["ice_acceleration_2wd", "ice_acceleration_4wd", "ice_slalom_4wd"])
def test_largest_accepted_cosim_step_stays_within_one_percent_of_the_default_run(ice, name):
    sc = scenario(name)
    ref = simulate(ice, sc).table
    big = simulate(ice, dataclasses.replace(sc, cosim_step=LARGEST)).table
    assert big.vx.iloc[-1] == pytest.approx(ref.vx.iloc[-1], rel=0.01)
    speed = big[["wheel_speed_fl", "wheel_speed_fr", "wheel_speed_rl", "wheel_speed_rr"]].to_numpy()
    assert np.all(speed > -1.0) and np.all(speed * ice.wheels.radius < 80.0)
