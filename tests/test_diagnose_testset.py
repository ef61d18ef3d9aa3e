"""The diagnosis on data it was not made from (awd_sim.workbench.testset, short CI logs): the truth runs at 10x finer
steps with a tyre/body variant no hypothesis covers, a mass off by up to 3 %, sensor scale errors, biases, a time
offset and dropouts. A representative subset of the bench (bench/bench_diagnose_testset.py has the whole set and
the figures): a missing effect, a wrong base parameter, a change outside every hypothesis, and a control."""

from __future__ import annotations

import functools
import json

import pytest

from awd_sim.workbench.diagnose import diagnose
from awd_sim.workbench.testset import by_name, make_case, score


@functools.cache
def _made(name: str):
    return make_case(by_name(name, short=True))


@functools.cache
def _score(name: str):
    return score(_made(name))


def test_a_missing_effect_is_named_confidently_and_fitted_within_15_percent():
    s = _score("aero_drag/accel")
    assert s.verdicts == ["confident"] and s.named == ["aero_drag"], (s.verdicts, s.named, s.statements)
    assert all(s.within15.values()), s.values
    # the 95 % interval covers the generator's true C_d; it is statistical resolution plus the model-form bound
    assert all(s.covered.values()), (s.values, s.interval_parts)
    part = s.interval_parts["effects.aero_drag.drag_coefficient"]
    assert part["model_form_bound"] > 0.0 and part["statistical_sd"] > 0.0, part


def test_a_wrong_base_parameter_is_named_as_a_parameter_with_an_interval_that_covers_the_truth():
    s = _score("cornering_stiffness_rear+25%/step-steer")
    assert s.verdicts == ["confident"] and s.named == ["tire.cornering_stiffness_rear"], (s.verdicts, s.named)
    assert "too high" in s.statements[0]
    assert all(s.within15.values()) and all(s.covered.values()), s.values
    assert all(r >= 0.99 for r in s.r_after.values()), s.r_after


def test_a_change_outside_every_hypothesis_is_not_claimed():
    s = _score("steering-nonlinearity/limit-slalom")
    assert "confident" not in s.verdicts, (s.verdicts, s.named)


def test_the_control_claims_nothing_and_the_nuisance_terms_are_reported():
    m = _made("control/accel")
    d = diagnose(m.measurement, m.case.model)
    assert d.verdict == "consistent", d.verdict_lines()
    j = json.loads(d.to_json())
    assert {"bias", "scale", "mass_change"} <= set(j["baseline_nuisance"])
    assert j["floor"]["worst_signal_ratio"] <= 1.0
    assert d.time_offset == pytest.approx(m.generated.sensors.time_offset, abs=0.01)
