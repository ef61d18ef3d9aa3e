"""The diagnosis on data it was not made from (awd_sim.workbench.testset, short CI logs): the truth runs at 10x finer
steps with a tyre/body variant no hypothesis covers, a mass off by up to 3 %, sensor scale errors, biases, a time
offset and dropouts. A representative subset of the bench (bench/bench_diagnose_testset.py has the whole set and
the figures): a missing effect, a wrong base parameter, a change outside every hypothesis, a control, a change the
log does not carry, physics the log cannot separate, a mass change within the nuisance, and a kick-down whose log
correlates best far from its true time offset."""

from __future__ import annotations

import functools
import json

import pytest

from awd_sim.workbench.diagnosis import diagnose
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


def test_a_kickdown_tip_in_without_shift_dynamics_is_named_though_its_log_correlates_best_far_off():
    # the starting model correlates best 0.3 s late (its instant kick-down); the offset that fits the hypotheses wins
    s = _score("shift_dynamics/tip-in")
    assert s.detectable and s.verdicts == ["confident"] and s.named == ["shift_dynamics"], (s.verdicts, s.named)
    assert all(s.within15.values()) and all(s.covered.values()), s.values


def test_an_effect_the_log_does_not_carry_is_not_claimed():
    # the half-shaft compliance behind an open converter: the true model fits the log no better than the starting
    # one (the oracle), and the diagnosis claims nothing (it read a 2.2 % shift-schedule error before the initial
    # speed was fitted)
    s = _score("driveline_compliance/tip-in")
    assert s.detectable is False and "confident" not in s.verdicts, (s.verdicts, s.named, s.signature_gain)


def test_a_mass_change_within_the_nuisance_is_not_reported_as_a_wrong_mass():
    m = _made("load_transfer/accel-4wd")
    assert abs(m.variant["mass_factor"] - 1.0) > 0.02  # the truth is 2.4 % lighter than the file
    s = _score("load_transfer/accel-4wd")
    assert "body.mass" not in s.named and "confident" not in s.verdicts, (s.verdicts, s.named)


def test_physics_the_log_cannot_separate_is_named_as_a_set_with_the_manoeuvre_that_separates_it():
    m = _made("rolling_resistance/coast")
    d = diagnose(m.measurement, m.case.model)
    assert d.verdict == "ambiguous" and {"rolling_resistance", "road_grade"} <= set(d.ambiguous), d.verdict_lines()
    assert "both directions" in d.separating or "roll-away" in d.separating, d.separating


def test_a_fit_pinned_at_its_bound_does_not_lead_a_pair():
    # alone, a car 25 % heavier (the mass at its bound) stands in for tyres that saturate; paired, the saturation
    # is named and the mass is not claimed
    s = _score("tire_lateral_saturation/step-steer")
    assert s.verdicts == ["confident"] and s.named[0] == "tire_lateral_saturation", (s.verdicts, s.named)
    assert "body.mass" not in s.named


def test_a_wrong_cg_height_is_named_on_a_drive_then_brake_run_and_not_taken_for_the_cg_position():
    # braking moves m a h / L to the front, and so does a CG further forward (m g dl / L); driving moves the
    # height's share back while the position's stays: the two are told apart, and the fit lands within 15 %
    from awd_sim.workbench import verdict as V

    s = _score("cg_height+20%/accel-brake")
    assert s.detectable and s.verdicts == ["confident"] and s.named == ["body.cg_height"], (s.verdicts, s.named)
    assert "too high" in s.statements[0]
    assert all(s.within15.values()) and all(s.covered.values()), s.values
    m = _made("cg_height+20%/accel-brake")
    d = diagnose(m.measurement, m.case.model, effects=["body.cg_height", "body.cg_to_front_axle"])
    ic = {r.name: r.bic for r in d.effects}
    assert ic["body.cg_to_front_axle"] - ic["body.cg_height"] >= V.DELTA_AMBIGUOUS, ic


def test_the_best_hypothesis_and_the_time_offset_are_fitted_together_not_in_turns():
    # fitted in turns, a return spring 9 % weak (2735 N for 3000) and an offset 10 ms late fit each other: each is
    # the other's best answer while the joint fit of every signal, the pressure included, lies elsewhere
    s = _score("clutch_return_spring/pressure-steps")
    assert s.verdicts == ["confident"] and s.named == ["clutch_return_spring"], (s.verdicts, s.named)
    ((x, _lo, _hi, true),) = s.values.values()
    assert abs(x / true - 1.0) < 0.06, s.values
    b, a, t = s.nrmse["awd_torque"]
    assert b >= 3.0 * a and a <= 1.5 * t, s.nrmse


def test_an_applied_pair_reports_the_values_it_applies_with_their_intervals():
    # lag and return spring both missing: the spring alone fits 4288 N (it compensates for the lag); the pair
    # fitted together is what apply sets, so its values and intervals are the ones reported
    from awd_sim.workbench.diagnosis import apply

    m = _made("hydraulic_lag+return_spring/pressure-steps")
    d = diagnose(m.measurement, m.case.model)
    assert d.verdict == "confident" and d.pair.get("applied"), (d.verdict, d.pair)
    path = "effects.clutch_return_spring.preload_force"
    x, (lo, hi) = d.pair["values"][path], d.pair["intervals"][path]
    assert lo < x < hi and set(d.pair["intervals"]) == set(d.pair["values"]), d.pair
    assert apply(d, m.case.model).value("clutch_return_spring", "preload_force") == pytest.approx(x)
    assert f"{x:.4g}" in d.verdict_lines()[0] and f"{lo:.4g}" in d.verdict_lines()[0], d.verdict_lines()
    assert json.loads(d.to_json())["pair"]["intervals"][path] == [lo, hi]


# -- replications on fresh truths (seed base 1000: every truth variant, mass and sensor drawn afresh) -----------------


def test_a_rolling_radius_change_within_the_sensors_scale_prior_is_not_a_finding():
    # a 4WD launch whose CG change leaves no trace: a common 0.4 % change of every wheel speed fits best, which the
    # wheel-speed sensors' own scale errors (prior sd 2 %) cover; it was claimed "rolling radius 0 % too high"
    m = make_case(by_name("cg_height+20%/accel-4wd", seed_base=1000))
    d = diagnose(m.measurement, m.case.model)
    assert d.verdict == "consistent", d.verdict_lines()
    within = d.baseline_nuisance["within_nuisance"]
    assert set(within) == {"wheels.radius"} and abs(within["wheels.radius"]) < 0.02, within
    assert "rolling radius may differ by" in d.verdict_lines()[0], d.verdict_lines()


def test_two_missing_effects_are_found_together_when_neither_alone_reaches_the_floor():
    # each fitted alone compensates for the other (a return spring of 4375 N for 3000, a lag's dead time at its
    # bound); started from the other's start values the pair reaches the floor and is applied whole
    m = make_case(by_name("hydraulic_lag+return_spring/pressure-steps", seed_base=1000))
    d = diagnose(m.measurement, m.case.model)
    assert d.verdict == "confident" and d.pair.get("applied"), d.verdict_lines()
    assert set(d.pair["names"]) == {"clutch_return_spring", "hydraulic_lag"}, d.pair["names"]
    x = d.pair["values"]["effects.clutch_return_spring.preload_force"]
    lo, hi = d.pair["intervals"]["effects.clutch_return_spring.preload_force"]
    assert abs(x / 3000.0 - 1.0) < 0.15 and lo < 3000.0 < hi, (x, lo, hi)
