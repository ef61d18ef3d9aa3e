"""The diagnosis also works on the EV: a hidden drag increase on the VF8 0-100 run is found and fitted
(self-consistency: the log is the model at its own steps, so the floor is the noise)."""

from __future__ import annotations

import warnings

from awd_sim.params import with_effect
from awd_sim.workbench.diagnosis import diagnose
from awd_sim.workbench.generator import SensorModel, generate
from tests.conftest import scenario


def test_hidden_drag_of_the_vf8_is_ranked_first_and_fitted_within_15_percent(vf8):
    truth = with_effect(vf8, "aero_drag", True, drag_coefficient=0.35, frontal_area=2.74, air_density=1.2)
    meas = generate(truth, scenario("vf8_0_100_50_50"), SensorModel(seed=1)).measured
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a clean EV log raises no plausibility warning
        d = diagnose(meas, vf8, floor="noise")  # self-consistency: the log is this model at its own steps
    assert not d.unexplained
    assert d.effects[0].name == "aero_drag.drag_coefficient", [(c.name, round(c.bic, 1)) for c in d.effects[:3]]
    assert abs(d.effects[0].values["drag_coefficient"] - 0.35) <= 0.15 * 0.35
