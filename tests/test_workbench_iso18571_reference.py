"""Our ISO/TS 18571 rating against the independent implementation objective-rating-metrics 1.3 (TU Graz).

The reference (``objective_rating_metrics.rating.ISO18571``) takes (reference, comparison) as (n, 2) arrays
[t, y]; its defaults are the standard's (a_0 0.05, b_0 0.5, k_z 2, eps_p = 1 - init_min = 0.2, k_p 1, eps_m 0.5,
k_m 1, e_s 2, weights 0.4/0.2/0.2/0.2, 10 % Sakoe-Chiba DTW band, 9-point smoothed central-difference slope).
``dt`` only scales both derivatives, so it cancels in the slope ratio. Measured = reference, simulated = comparison.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from objective_rating_metrics.rating import ISO18571

from awd_sim.params import load_scenario, load_vehicle
from awd_sim.simulation import simulate
from awd_sim.workbench.residual.iso18571 import IsoParams, iso18571

ROOT = Path(__file__).resolve().parents[1]
DT = 0.01
T = np.arange(0.0, 10.0, DT)  # 1000 samples at 100 Hz
SCORES = ("corridor", "phase", "magnitude", "slope", "total")


def reference_scores(measured: np.ndarray, simulated: np.ndarray, dt: float) -> dict[str, float]:
    t = np.arange(measured.size) * dt
    r = ISO18571(np.c_[t, measured], np.c_[t, simulated], dt=dt)  # standard's defaults
    vals = (r.corridor_rating(-1), r.phase_rating(-1), r.magnitude_rating(-1), r.slope_rating(-1))
    return dict(zip(SCORES, (*vals, r.overall_rating(-1)), strict=True))


def ours(measured: np.ndarray, simulated: np.ndarray, dt: float, params: IsoParams | None = None) -> dict[str, float]:
    return iso18571(measured, simulated, dt, params or IsoParams()).to_dict()


def _sine(t: np.ndarray) -> np.ndarray:
    return np.sin(2 * np.pi * 0.5 * t)


def _step(t: np.ndarray, tau: float) -> np.ndarray:
    return 1.0 - np.exp(-np.clip(t - 1.0, 0.0, None) / tau)


SYNTHETIC = {
    "sine_vs_shifted_scaled": (_sine(T), 0.9 * _sine(T - 0.15)),
    "sine_vs_noisy_shifted": (
        _sine(T),
        1.05 * _sine(T - 0.05) + 0.02 * np.random.default_rng(1).standard_normal(T.size),
    ),
    "step_vs_slower_step": (_step(T, 0.3), _step(T, 0.5)),
}
OVERSHOOT = (_step(T, 0.3), _step(T, 0.2) + 0.15 * np.exp(-(((T - 1.6) / 0.2) ** 2)))


@pytest.fixture(scope="module")
def slalom_ay(tmp_path_factory: pytest.TempPathFactory) -> tuple[np.ndarray, np.ndarray, float]:
    """ay [m/s^2] of the ICE SUV slalom (the 'measurement') and of a variant with -30 % front cornering stiffness."""
    src = (ROOT / "params" / "ice_suv.yaml").read_text()
    key = "cornering_stiffness_front: 140000.0"
    assert key in src, f"params/ice_suv.yaml: expected '{key}'"
    soft = tmp_path_factory.mktemp("iso_ref") / "ice_suv_soft_front.yaml"
    soft.write_text(src.replace(key, "cornering_stiffness_front: 98000.0"))
    sc = load_scenario(ROOT / "params" / "scenarios" / "ice_slalom_4wd.yaml")
    a = simulate(load_vehicle(ROOT / "params" / "ice_suv.yaml"), sc).table
    b = simulate(load_vehicle(soft), sc).table
    return a["ay"].to_numpy(), b["ay"].to_numpy(), float(a["t"].iloc[1] - a["t"].iloc[0])


@pytest.mark.parametrize("name", sorted(SYNTHETIC))
def test_all_subscores_agree_with_reference_implementation_on_synthetic_pairs(name: str):
    measured, simulated = SYNTHETIC[name]
    mine, ref = ours(measured, simulated, DT), reference_scores(measured, simulated, DT)
    assert 0.2 < ref["total"] < 0.99  # a non-trivial case: neither perfect nor all-zero
    for k in SCORES:
        assert mine[k] == pytest.approx(ref[k], abs=1e-9), k


def test_all_subscores_agree_with_reference_on_slalom_ay_at_full_dtw_resolution(slalom_ay):
    measured, simulated, dt = slalom_ay
    assert measured.size > 1000  # longer than the default DTW decimation limit
    mine = ours(measured, simulated, dt, IsoParams(dtw_max_samples=None))
    ref = reference_scores(measured, simulated, dt)
    assert ref["total"] < 0.95  # the stiffness change is visible to the rating
    for k in SCORES:
        assert mine[k] == pytest.approx(ref[k], abs=1e-9), k


def test_default_dtw_decimation_is_the_only_documented_difference_on_long_signals(slalom_ay):
    # Documented choice: with N > dtw_max_samples (1000) our DTW runs on block means (here 2 samples), the
    # reference warps at full resolution -> only the magnitude (and through it the total) may differ, a little.
    measured, simulated, dt = slalom_ay
    mine, ref = ours(measured, simulated, dt), reference_scores(measured, simulated, dt)
    for k in ("corridor", "phase", "slope"):
        assert mine[k] == pytest.approx(ref[k], abs=1e-9), k
    assert mine["magnitude"] != pytest.approx(ref["magnitude"], abs=1e-6)
    assert abs(mine["magnitude"] - ref["magnitude"]) < 0.03
    assert abs(mine["total"] - ref["total"]) < 0.2 * 0.03


def test_equal_cost_dtw_paths_are_the_only_difference_on_a_step_with_a_flat_start():
    # Both signals are 0 for the first second: many warping paths have the same minimal squared cost and the
    # two implementations break the tie differently (the standard does not specify it). The L1 magnitude error
    # measured on the warped pair then differs slightly; every other score agrees to round-off.
    measured, simulated = OVERSHOOT
    mine, ref = ours(measured, simulated, DT), reference_scores(measured, simulated, DT)
    for k in ("corridor", "phase", "slope"):
        assert mine[k] == pytest.approx(ref[k], abs=1e-9), k
    assert abs(mine["magnitude"] - ref["magnitude"]) < 0.005
    assert abs(mine["total"] - ref["total"]) < 0.2 * 0.005


def test_unrounded_phase_limit_matches_reference_when_eps_p_times_n_is_fractional():
    # N = 1001 -> eps_p * N = 200.2 samples; E_P uses the unrounded limit (the search covers |m| <= 200)
    t = np.arange(1001) * DT
    pulse = lambda x: np.exp(-(((x - 5.0) / 1.2) ** 2)) * np.sin(2 * np.pi * 0.8 * x)  # noqa: E731
    measured, simulated = pulse(t), pulse(t - 0.5)
    r = iso18571(measured, simulated, DT)
    assert r.shift_samples == 50
    assert r.phase == pytest.approx((200.2 - 50) / 200.2, abs=1e-12)
    assert r.phase == pytest.approx(reference_scores(measured, simulated, DT)["phase"], abs=1e-12)
