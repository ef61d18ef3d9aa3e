"""Hypotheses, nuisance profiling and verdict statistics of the diagnosis (fast: at most a few short simulations)."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from awd_sim.params import with_effect
from awd_sim.workbench.estimators.hypotheses import hypotheses, set_value
from awd_sim.workbench.generator import SensorModel, generate
from awd_sim.workbench.nuisance import Evaluator
from awd_sim.workbench.residual.measurement import measurement_from_table
from awd_sim.workbench.verdict import (
    floor_test,
    information_criterion,
    interval_covariance,
    model_form_bound,
    project_out,
    separating,
)
from tests.conftest import scenario


def test_every_off_effect_is_a_missing_hypothesis_and_every_on_parameter_a_parameter_hypothesis(ice):
    hs = {h.name: h for h in hypotheses(ice)}
    for name, setting in ice.effects.items():
        if not setting.enabled:
            assert hs[name].kind == "missing effect" and hs[name].switch_on == name
            continue
        for p in setting.values:
            if name == "aero_drag" and p != "drag_coefficient":
                assert f"{name}.{p}" not in hs  # C_d A rho act as one product: only C_d
            else:
                assert hs[f"{name}.{p}"].kind == "effect parameter"
    base = {n for n, h in hs.items() if h.kind == "vehicle parameter"}
    assert {"body.mass", "body.yaw_inertia", "body.cg_to_front_axle", "body.cg_height", "wheels.radius",
            "tire.cornering_stiffness_front", "tire.cornering_stiffness_rear", "tire.peak_friction",
            "ice.engine.inertia", "ice.transmission.shift_speed_scale"} <= base  # fmt: skip
    # the test set's truth-model variant is not a hypothesis (model form no hypothesis covers)
    for excluded in ("shape_factor_lateral", "curvature_factor_lateral", "cornering_stiffness_load_sensitivity",
                     "pitch_time_constant", "roll_time_constant"):  # fmt: skip
        assert not any(excluded in n for n in hs)
    assert all(h.observables for h in hs.values() if h.params)


def test_a_missing_effect_switches_on_and_a_parameter_hypothesis_is_stated_as_too_high_or_low(ice):
    model = with_effect(ice, "aero_drag", False)
    hs = {h.name: h for h in hypotheses(model)}
    v = hs["aero_drag"].vehicle(model, [0.4])
    assert v.on("aero_drag") and v.value("aero_drag", "drag_coefficient") == 0.4
    cr = hs["tire.cornering_stiffness_rear"]
    text = cr.describe({cr.params[0].path: 130000.0}, {cr.params[0].path: 162500.0})
    assert "25 % too high" in text
    scaled = set_value(ice, "ice.transmission.shift_speed_scale", 1.1)
    up0, up1 = ice.ice.transmission.upshift_speed_full_throttle, scaled.ice.transmission.upshift_speed_full_throttle
    assert up1 == pytest.approx([1.1 * x for x in up0])


def test_verdict_statistics():
    # IC: a k-parameter hypothesis must lower N_eff ln Q by more than k ln N_eff
    assert information_criterion(100.0, 1000, 50.0, 1) > information_criterion(100.0, 1000, 50.0, 0)
    ok, ratio, limit = floor_test(1000.0, 1000, 200.0)
    assert ok and ratio == 1.0 and limit == pytest.approx(1 + 3 * math.sqrt(2 / 200))
    assert not floor_test(2000.0, 1000, 200.0)[0]
    # correlated residuals widen the interval by sqrt(N / N_eff)
    rng = np.random.default_rng(0)
    r, j = rng.normal(size=1000), rng.normal(size=(1000, 1))
    c1, c10 = interval_covariance(r, j, 1000, 1000.0), interval_covariance(r, j, 1000, 100.0)
    assert c10[0, 0] == pytest.approx(10 * c1[0, 0])
    assert "roll-away" in separating(["rolling_resistance.coefficient", "road_grade"])
    assert "step steer" in separating(["tire.cornering_stiffness_rear", "body.cg_to_front_axle"])
    assert "brakes" in separating(["body.cg_height", "tire.peak_friction"])
    assert "brakes" in separating(["body.cg_to_front_axle", "body.cg_height"])
    three = separating(["aero_drag.drag_coefficient", "rolling_resistance.coefficient", "road_grade"])
    assert "roll-away" in three and "two speeds" in three  # every pair of three road loads told apart


def test_the_model_form_bound_is_the_largest_shift_an_error_at_the_floor_can_cause():
    # a linear two-parameter problem: the least-squares estimate's shift under a model-form error m, |m_t| <= 1
    rng = np.random.default_rng(1)
    t = np.linspace(0.0, 10.0, 1000)
    jac = np.column_stack([np.sin(t), t / 10.0])
    b = model_form_bound(jac, np.ones(t.size), t.size)
    shift = lambda m: np.linalg.lstsq(jac, m, rcond=None)[0]  # noqa: E731
    # the worst error looks like the parameter all along the log (m = sign of the estimator's row): reaches it
    a = np.linalg.pinv(jac)
    for i in range(2):
        assert abs(shift(np.sign(a[i]))[i]) == pytest.approx(b[i], rel=1e-9)
    # no error within the floor moves the estimate further (random, smooth, constant ones)
    for _ in range(200):
        m = np.clip(rng.normal(size=t.size).cumsum() / 10.0, -1.0, 1.0)
        assert np.all(np.abs(shift(m)) <= b + 1e-12)
    assert np.all(np.abs(shift(np.ones(t.size))) <= b)
    # a model-form error is not averaged away by sampling faster (a statistical sd would shrink by sqrt(2))
    b2 = model_form_bound(np.repeat(jac, 2, axis=0), np.ones(2 * t.size), 2 * t.size)
    assert b2 == pytest.approx(b, rel=1e-9)
    s1 = interval_covariance(np.ones(t.size), jac, t.size, float(t.size))
    s2 = interval_covariance(np.ones(2 * t.size), np.repeat(jac, 2, axis=0), 2 * t.size, 2.0 * t.size)
    assert np.diag(s2) == pytest.approx(np.diag(s1) / 2.0, rel=2e-3)  # s^2 = SSR / (N - k)
    # twice the floor level, twice the bound; rows beyond n_data (priors) carry no model-form error
    assert model_form_bound(jac, np.full(t.size, 2.0), t.size) == pytest.approx(2.0 * b)
    assert model_form_bound(np.vstack([jac, np.eye(2)]), np.ones(t.size + 2), t.size) == pytest.approx(
        model_form_bound(np.vstack([jac, np.eye(2)]), np.ones(t.size), t.size)
    )


def test_a_nuisance_direction_profiled_out_of_the_jacobian_widens_what_it_trades_against():
    # a lag-like parameter (the derivative of the signal) against a time offset (the same derivative): the offset
    # profiled out leaves the lag undetermined; an unrelated parameter keeps its resolution
    t = np.linspace(0.0, 10.0, 1000)
    dsig = np.cos(t)
    jac = np.column_stack([0.9 * dsig + 0.1 * np.sin(3 * t), t / 10.0])
    jp = project_out(jac, dsig[:, None])
    c0 = interval_covariance(np.ones(t.size), jac, t.size, float(t.size))
    c1 = interval_covariance(np.ones(t.size), jp, t.size, float(t.size))
    assert c1[0, 0] > 20.0 * c0[0, 0]
    assert c1[1, 1] == pytest.approx(c0[1, 1], rel=0.2)
    assert np.allclose(project_out(jac, np.zeros((t.size, 0))), jac)


@pytest.fixture(scope="module")
def biased_log(ice):
    g = generate(ice, scenario("ice_slalom_4wd", duration=4.0), SensorModel(seed=3, scale_sd=0.0))
    raw = g.measured.copy()
    raw["ax"] = raw["ax"] + 0.15  # an accelerometer offset beyond the generator's own biases
    raw["yaw_rate"] = raw["yaw_rate"] * 1.02  # a 2 % gyro scale error
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return measurement_from_table(raw)


def test_sensor_bias_and_scale_are_profiled_out_and_reported(ice, biased_log):
    ev = Evaluator(biased_log, ice, processes=1, mass_nuisance=False, discretisation_floor=False)
    assert ev.base.bias["ax"] == pytest.approx(0.15, abs=0.04)
    assert ev.base.scale["yaw_rate"] == pytest.approx(0.02, abs=0.006)
    raw = ev.evaluate(ev.obj.base_table, nuisance=False)
    assert ev.base.ssr < 0.2 * raw.ssr  # without the nuisance terms the model would look wrong
    # integrated and low-range signals are in the objective (a drift of y or yaw counts)
    assert {"x", "y", "yaw", "vy"} <= set(ev.signals)


def test_the_mass_nuisance_absorbs_a_mass_error_unless_the_hypothesis_fits_the_mass_itself(ice):
    # a log of the reference car; the model 4 % heavier: the mass nuisance (prior sd 3 %) takes the difference,
    # and a hypothesis on body.mass is evaluated without it (else the two would split one mass change)
    from dataclasses import replace

    g = generate(ice, scenario("ice_acceleration_4wd", duration=5.0), SensorModel(seed=5, scale_sd=0.0))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        log = measurement_from_table(g.measured)
    heavy = replace(ice, body=replace(ice.body, mass=1.04 * ice.body.mass))
    ev = Evaluator(log, heavy, processes=1, discretisation_floor=False)
    assert ev.base.mass == pytest.approx(1.0 / 1.04 - 1.0, abs=0.01)
    free = ev.evaluate(ev.obj.base_table, mass=False)
    assert free.mass == 0.0 and free.r.size == ev.base.r.size
    assert free.ssr > 2.0 * ev.base.ssr


def test_a_missing_effect_is_fitted_with_its_model_form_options_at_their_defaults(ice):
    # shift_dynamics has three options (downshift_dip, torque_phase_time, speed_blend): fitted with the effect they
    # took a missing shift-dynamics diagnosis from 272 to 581 simulations on a 20 s launch
    from awd_sim.params import with_effect
    from awd_sim.workbench.estimators.hypotheses import hypotheses

    (h,) = [h for h in hypotheses(with_effect(ice, "shift_dynamics", False)) if h.name == "shift_dynamics"]
    assert [p.short for p in h.params] == ["shift_time", "torque_dip"]
    on = {x.name for x in hypotheses(ice)}  # switched on, each option is a parameter hypothesis of its own
    assert {"shift_dynamics.torque_phase_time", "shift_dynamics.speed_blend"} <= on
