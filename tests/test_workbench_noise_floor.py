"""Compare judges a signal against the noise floor measured in the log: the exact model seen through white noise
and a small bias passes every signal (noise-only lateral signals of a straight run are "not excited", not FAIL);
the same log against a model with 40 % more drag fails vx (ax: the drag changes it by less than its noise)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from awd_sim.conventions import INPUT_SIGNALS, OUTPUT_SIGNALS, conventions
from awd_sim.params import load_vehicle, with_effect
from awd_sim.simulation import simulate
from awd_sim.workbench.generator import DEFAULT_NOISE_BY_UNIT
from awd_sim.workbench.replay.openloop import replay_scenario, simulate_open_loop
from awd_sim.workbench.residual.compare import compare
from awd_sim.workbench.residual.metrics import noise_floor
from tests.conftest import PARAMS, scenario

ICE = load_vehicle(PARAMS / "ice_suv.yaml")


#: sensor noise [signal unit]: the generator's per-unit sigma, except where a real sensor is coarser than the
#: open-loop replay of the exact model reproduces the truth (its wheel speeds lag by ~6 ms, one shift lands a
#: step late: about 0.06 rad/s on the wheel speeds, 25 N*m on the front drive torque, RMS)
SENSOR_SIGMA = {"wheel_speed": 0.05, "wheel_slip": 0.01, "engine_speed": 2.0, "drive_torque": 20.0}


def _sigma(name: str) -> float:
    for prefix, sigma in SENSOR_SIGMA.items():
        if name.startswith(prefix):
            return sigma
    return DEFAULT_NOISE_BY_UNIT.get(conventions().signals[name].unit, 0.0)


def _noisy(truth: pd.DataFrame, seed: int, bias_sigmas: float = 0.5) -> pd.DataFrame:
    """Every output signal (gear excepted) + white noise of ``_sigma`` + a bias of ``bias_sigmas`` sigma of
    alternating sign; inputs exact."""
    rng = np.random.default_rng(seed)
    out = truth.copy()
    for k, c in enumerate(c for c in OUTPUT_SIGNALS if c in truth.columns and c != "gear"):
        sigma = _sigma(c)
        if sigma > 0:
            bias = (-1) ** k * bias_sigmas * sigma
            out[c] = truth[c].to_numpy() + sigma * rng.standard_normal(len(truth)) + bias
    return out


def _replay(log: pd.DataFrame, vehicle) -> pd.DataFrame:
    """Open-loop replay at the truth's own steps (10 ms / 1 ms), so the exact model reproduces the truth."""
    return simulate_open_loop(log, vehicle, replay_scenario(log, internal_step=0.001))


@pytest.fixture(scope="module")
def straight():
    """10 s 4WD full-throttle run (open-loop internal step, 1 ms) and its noisy log."""
    sc = scenario("ice_acceleration_4wd", duration=10.0, internal_step=0.001)
    truth = simulate(ICE, sc).table
    return _noisy(truth, seed=11)


def test_noise_floor_of_white_noise_on_a_smooth_signal_is_its_sigma_and_none_without_noise():
    t = np.arange(0.0, 20.0, 0.01)
    smooth = 10.0 + 5.0 * np.sin(0.3 * t)
    noisy = smooth + 0.02 * np.random.default_rng(1).standard_normal(t.size)
    est = noise_floor(noisy)
    assert est.measurable and est.sigma == pytest.approx(0.02, rel=0.1)
    assert not noise_floor(smooth).measurable  # a smooth noise-free signal has no measurable noise
    # logged at 50 Hz, linearly interpolated onto the 100 Hz grid: judged on its own samples
    half = np.interp(t, t[::2], noisy[::2])
    assert noise_floor(half).sigma == pytest.approx(0.02, rel=0.1)


def test_exact_model_with_white_noise_and_bias_passes_every_signal(straight):
    sim = _replay(straight, ICE)
    res = compare(straight, sim, time_offset="auto")
    failing = {n: s.status for n, s in res.signals.items() if not s.passed}
    assert failing == {}
    assert res.passed and not res.missing_required
    for name in ("ay", "yaw_rate", "vy"):  # a straight run: only noise on the lateral signals
        s = res.signals[name]
        assert s.excited is False and s.status == "not excited, within noise"
        assert "r_min" not in s.checks  # correlation of noise with the model is not judged
    assert res.signals["vx"].status == "within noise" and res.signals["vx"].excited


def test_forty_percent_more_drag_fails_vx_on_the_same_log(straight):
    exact = compare(straight, _replay(straight, ICE), time_offset="auto")
    cd = ICE.value("aero_drag", "drag_coefficient")
    wrong = with_effect(ICE, "aero_drag", True, drag_coefficient=1.4 * cd)
    res = compare(straight, _replay(straight, wrong), time_offset="auto")
    vx = res.signals["vx"]
    assert not vx.passed and vx.status == "above noise" and vx.error_to_noise > 3.0
    assert vx.windows, "a failing signal lists the time windows outside its corridor"
    assert not res.passed
    # at most 0.1 m/s^2 more deceleration against 0.05 m/s^2 sensor noise: visible, but within 3 sigma (1.99 x
    # noise against the exact model's 1.08; 2.18 and 1.05 while the lock-up waited for speed ratio 0.9)
    assert res.signals["ax"].error_to_noise > 1.5 * exact.signals["ax"].error_to_noise
    assert res.signals["ax"].passed


def test_noise_criterion_off_falls_back_to_the_configured_checks(straight):
    th = {"default": {"noise_k": None}, "signals": {"ay": {"r_min": 0.99, "noise_k": None}}}
    res = compare(straight, _replay(straight, ICE), th, time_offset="auto")
    ay = res.signals["ay"]
    assert ay.status == "checks" and not ay.passed  # noise-only ay cannot correlate with the model's zero


def test_required_signal_without_data_fails_the_comparison(straight):
    sim = _replay(straight, ICE)
    log = straight.copy()
    log["vx"] = np.nan
    res = compare(log, sim, time_offset="auto")
    assert res.missing_required == ["vx"]
    assert "vx" not in res.signals and res.skipped["vx"] == "no samples in the log"
    assert not res.passed
    assert all(s.passed for s in res.signals.values())  # fails only for the missing vx
    res2 = compare(log, sim, {"required": ["ax"]}, time_offset="auto")
    assert res2.passed  # vx is not required by this thresholds file


def test_inputs_are_not_compared(straight):
    res = compare(straight, _replay(straight, ICE), time_offset=0.0)
    assert not set(res.signals) & set(INPUT_SIGNALS)
