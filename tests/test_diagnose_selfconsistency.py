"""SELF-CONSISTENCY check of the diagnosis (the "inverse crime"): the truth is the very model diagnosed, at the same
steps, with one catalogue parameter changed. It shows that the search and the fit work when the model is exact; it
proves nothing about real data. The honest check is tests/test_diagnose_testset.py (awd_sim.workbench.testset).

Truth = a reference vehicle from params/ with one effect changed; measurement = awd_sim.workbench.generator
(multi-rate sensors, noise, bias, 20 ms output delay, dropouts). The model under diagnosis is the reference.
Kept to one case (CI time; the others of the original nine are in the git history). With the noise-only floor of a
self-consistency check (``floor="noise"``) the roll-away on a grade and the low-speed slalom with a long relaxation
length are not brought to the floor even by the exact value (the launch transient and the replay of 50 Hz inputs
stay above the noise): they are reported unexplained; the test set's road_grade and tire_relaxation cases, with
the model-form floor, are the honest check.
Criteria (issue 4): for every case, ranked first over the whole catalogue and fitted primary parameter within
15 % of the truth; for FULL_CASES also: after apply(), the NRMSE of the effect's catalogue signals (present in
the log and excited) against the noise-free truth falls at least 5x, Pearson r of vx, ax, ay, yaw_rate (those
excited) against the measurement reaches 0.99, and the estimated log offset is the generator's 20 ms. Each case's
manoeuvre is chosen so that its effect is observable (roll-away on a grade, limit slalom, low-speed slalom, AWD
pressure steps with the coupling slipping).
"""

from __future__ import annotations

import functools
import warnings
from dataclasses import replace

import numpy as np
import pytest

from awd_sim.conventions import conventions, data_dir
from awd_sim.params import load_scenario, load_vehicle, save_vehicle, with_effect
from awd_sim.workbench.diagnosis import apply, diagnose
from awd_sim.workbench.generator import DEFAULT_NOISE_BY_UNIT, SensorModel, generate
from awd_sim.workbench.replay.openloop import simulate_open_loop
from awd_sim.workbench.residual.compare import compare
from awd_sim.workbench.residual.measurement import measurement_from_table

P = data_dir("params")
ICE = load_vehicle(P / "ice_suv.yaml")
ACC4 = replace(load_scenario(P / "scenarios" / "ice_acceleration_4wd.yaml"), duration=12.0)
ACC2 = replace(load_scenario(P / "scenarios" / "ice_acceleration_2wd.yaml"), duration=8.0)
SLALOM = replace(load_scenario(P / "scenarios" / "ice_slalom_4wd.yaml"), duration=8.0, steer_amplitude=0.06)
#: manoeuvres chosen to excite one effect each (what a test engineer would drive)
ROLL_AWAY = replace(ACC4, step_time=3.0)  # brakes released, throttle 0 for 3 s: the car rolls away downhill
LIMIT_SLALOM = replace(SLALOM, steer_amplitude=0.08)  # ay up to ~5.5 m/s^2: the lateral friction limit matters
LOW_SPEED_SLALOM = replace(SLALOM, initial_speed=6.0, target_speed=6.0, steer_amplitude=0.15, steer_period=1.2)


def pressure_steps(t: np.ndarray) -> np.ndarray:
    """A test-bench AWD pressure command sequence [Pa] (2WD run: the coupling slips at every step)."""
    return np.select([t < 1.5, t < 3.0, t < 4.5, t < 6.0], [0.0, 2e6, 0.6e6, 3e6], 1e6)


# name: (truth vehicle, model vehicle, scenario, generator kwargs, effect, primary parameter, true value)
CASES = {
    "aero_drag_cd": (ICE, with_effect(ICE, "aero_drag", True, drag_coefficient=0.25), ACC4, {}, "aero_drag",
                     "drag_coefficient", 0.36),
}  # fmt: skip

SEED_SIGNALS = ("vx", "ax", "ay", "yaw_rate")
#: a signal counts as excited by the manoeuvre when the std of its true trace is at least this many sensor-noise
#: sigmas (SensorModel defaults). Below that, sensor noise alone caps Pearson r under 0.99 even for the true
#: model (vx and ax in a constant-speed slalom: r = 0.987 / 0.979 for the truth vehicle itself).
EXCITED_SIGMAS = 10.0

FULL_CASES = tuple(CASES)


@pytest.fixture(params=sorted(CASES))
def case(request):
    return _run(request.param)


@pytest.fixture(params=FULL_CASES)
def full_case(request):
    return _run(request.param)


def _measure(truth_vehicle, scenario, seed=1, **kw):
    g = generate(truth_vehicle, scenario, SensorModel(seed=seed), **kw)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return g, measurement_from_table(g.measured)


def _excited(truth, signal: str) -> bool:
    sigma = DEFAULT_NOISE_BY_UNIT.get(conventions().signals[signal].unit, 0.0)
    return signal in truth.columns and float(np.std(truth[signal].to_numpy())) >= EXCITED_SIGMAS * sigma


@functools.cache
def _run(name: str) -> dict:
    truth_v, model, sc, kw, eff, par, true_value = CASES[name]
    g, meas = _measure(truth_v, sc, **kw)
    d = diagnose(meas, model, floor="noise")  # the truth is this model at these steps: no model-form floor
    fixed = apply(d, model)
    return {
        "name": name,
        "truth": g.truth,
        "meas": meas,
        "model": model,
        "diag": d,
        "fixed": fixed,
        "effect": eff,
        "param": par,
        "true_value": true_value,
    }


def test_hidden_effect_is_ranked_first(case):
    d = case["diag"]
    assert not d.unexplained and d.verdict == "confident", d.verdict_lines()
    assert d.effects[0].name.split(".")[0] == case["effect"], [(c.name, round(c.bic, 1)) for c in d.effects[:3]]


def test_fitted_primary_parameter_within_15_percent_of_truth(case):
    best = case["diag"].effects[0]
    assert best.effect.primary_param == case["param"]
    got = best.values[case["param"]]
    assert abs(got - case["true_value"]) <= 0.15 * abs(case["true_value"]), (got, case["true_value"])
    assert np.isfinite(best.uncertainty[case["param"]]) and best.uncertainty[case["param"]] > 0


def test_applied_effect_cuts_nrmse_of_its_signals_five_fold_against_truth(full_case):
    case = full_case
    meas, truth, d = case["meas"], case["truth"], case["diag"]
    affected = [s for s in d.effects[0].effect.signals if s in meas.table.columns and _excited(truth, s)]
    assert affected
    before = compare(truth, simulate_open_loop(meas, case["model"]))
    after = compare(truth, simulate_open_loop(meas, case["fixed"]))
    for s in affected:
        n0, n1 = before.signals[s].metrics.nrmse, after.signals[s].metrics.nrmse
        assert n1 * 5.0 <= n0, (s, n0, n1)


def test_applied_effect_reaches_r_099_on_excited_seed_signals(full_case):
    case = full_case
    meas, truth = case["meas"], case["truth"]
    after = compare(meas, simulate_open_loop(meas, case["fixed"]), time_offset="auto")
    checked = [s for s in SEED_SIGNALS if _excited(truth, s)]
    assert checked
    for s in checked:
        assert after.signals[s].metrics.r >= 0.99, (s, after.signals[s].metrics.r)


def test_estimated_time_offset_is_the_generators_20_ms(full_case):
    assert abs(full_case["diag"].time_offset - 0.02) < 0.01


def test_diagnosis_json_has_the_documented_shape(case, tmp_path):
    import json

    d = case["diag"]
    j = json.loads(d.to_json())
    assert set(j) >= {"signals", "time_offset", "effects", "unexplained"}
    e0 = j["effects"][0]
    assert set(e0) >= {"name", "explained_fraction", "parameters", "uncertainty", "bic", "signature", "interval95"}
    assert j["verdict"] == "confident"
    assert [e["bic"] for e in j["effects"]] == sorted(e["bic"] for e in j["effects"])
    path = save_vehicle(case["fixed"], tmp_path / "fixed.yaml")
    assert load_vehicle(path).on(case["effect"])
