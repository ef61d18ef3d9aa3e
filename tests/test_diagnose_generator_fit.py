"""Synthetic log generator, open-loop replay and parameter fit (awd_sim.workbench.generator/openloop/fit)."""

from __future__ import annotations

import warnings
from dataclasses import replace

import numpy as np
import pytest

from awd_sim.conventions import INPUT_SIGNALS, OUTPUT_SIGNALS, data_dir
from awd_sim.params import load_scenario, load_vehicle, with_effect
from awd_sim.simulation import simulate
from awd_sim.table import load_csv
from awd_sim.workbench.estimators.fit import fit
from awd_sim.workbench.estimators.knobs import knob
from awd_sim.workbench.generator import SensorModel, generate, write_measurement
from awd_sim.workbench.replay.openloop import simulate_open_loop
from awd_sim.workbench.residual.measurement import measurement_from_table
from awd_sim.workbench.residual.time_offset import estimate_time_offset

P = data_dir("params")
ICE = load_vehicle(P / "ice_suv.yaml")
ACC = replace(load_scenario(P / "scenarios" / "ice_acceleration_4wd.yaml"), duration=6.0)


@pytest.fixture(scope="module")
def gen():
    return generate(ICE, ACC, SensorModel(seed=7))


def test_generator_is_deterministic_for_a_seed(gen):
    again = generate(ICE, ACC, SensorModel(seed=7))
    other = generate(ICE, ACC, SensorModel(seed=8))
    assert gen.measured.equals(again.measured)
    assert not gen.measured.equals(other.measured)


def test_generated_signals_have_their_own_sample_rates_and_dropouts(gen):
    m = gen.measured
    rates = set()
    for c in OUTPUT_SIGNALS:
        ok = np.isfinite(m[c].to_numpy())
        rates.add(round(ok.sum() / (m["t"].iloc[-1] - m["t"].iloc[0]), -1))
    assert len(rates) >= 2  # not one common rate
    assert all(np.isfinite(m[c]).sum() < len(m) for c in INPUT_SIGNALS)  # inputs at 50 Hz on a finer union grid


def test_generated_outputs_lag_inputs_by_the_time_offset(gen):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        meas = measurement_from_table(gen.measured)
    est = estimate_time_offset(meas.table, gen.truth, ["vx", "ax"], max_offset_s=0.2)
    assert est.offset == pytest.approx(0.02, abs=0.004)


def test_generated_noise_matches_the_sensor_model(gen):
    m, truth = gen.measured, gen.truth
    ok = np.isfinite(m["ax"].to_numpy())
    t = m["t"].to_numpy()[ok]
    err = m["ax"].to_numpy()[ok] - np.interp(t - 0.02, truth["t"], truth["ax"]) - gen.biases["ax"]
    assert np.std(err) == pytest.approx(0.05, rel=0.15)


def test_generated_log_is_written_as_csv_and_bag(gen, tmp_path):
    from awd_sim.bag import bag_to_table

    paths = write_measurement(gen.measured, tmp_path)
    back = load_csv(paths["csv"])
    assert np.array_equal(back["t"].to_numpy(), gen.measured["t"].to_numpy())
    tab = bag_to_table(paths["bag"])
    assert len(tab) == len(gen.measured)


def test_open_loop_replay_of_the_exact_inputs_reproduces_the_truth():
    truth = simulate(ICE, ACC).table
    sim = simulate_open_loop(truth, ICE)
    for c in ("vx", "ax", "engine_speed", "awd_pressure"):
        assert np.max(np.abs(sim[c].to_numpy() - truth[c].to_numpy())) <= 1e-9 * max(1.0, truth[c].abs().max())


def test_fit_calibrates_drag_coefficient_with_uncertainty():
    sc = replace(ACC, duration=12.0)
    g = generate(ICE, sc, SensorModel(seed=5))
    model = with_effect(ICE, "aero_drag", True, drag_coefficient=0.25)
    res = fit(g.measured, model, ["effects.aero_drag.drag_coefficient"])
    cd = res.params["effects.aero_drag.drag_coefficient"]
    assert cd == pytest.approx(0.36, rel=0.15)
    assert 0 < res.uncertainty["effects.aero_drag.drag_coefficient"] < 0.1
    assert res.vehicle.value("aero_drag", "drag_coefficient") == cd
    assert res.explained_fraction > 0.5


def test_fit_rejects_unknown_or_disabled_parameters():
    with pytest.raises(ValueError, match="no field"):
        knob("tire.grip", ICE)
    with pytest.raises(ValueError, match="disabled"):
        fit(simulate(ICE, ACC).table, ICE, ["effects.road_grade.grade_angle"])
    k = knob("tire.cornering_stiffness_front", ICE)
    assert (k.low, k.high) == (1e4, 5e5)
    assert k.set(ICE, 150000.0).tire.cornering_stiffness_front == 150000.0
