"""Time-offset estimation between a log and a simulation (convention: measured(t) ~= simulated(t - offset))."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from awd_sim.workbench.residual.time_offset import apply_time_offset, estimate_time_offset

T = np.arange(0.0, 30.0, 0.01)


def f(t: np.ndarray) -> np.ndarray:
    return np.sin(0.7 * t) + 0.5 * np.sin(2.3 * t + 1.0) + 0.2 * np.sin(5.1 * t)


def g(t: np.ndarray) -> np.ndarray:
    return np.cos(0.9 * t) * np.sin(0.31 * t)


def _pair(tau: float) -> tuple[pd.DataFrame, pd.DataFrame]:
    meas = pd.DataFrame({"t": T, "ay": f(T - tau), "yaw_rate": g(T - tau)})
    sim = pd.DataFrame({"t": T, "ay": f(T), "yaw_rate": g(T)})
    return meas, sim


@pytest.mark.parametrize("tau", [0.237, -0.4, 0.005, 0.0])
def test_known_offset_is_recovered_to_sub_sample_precision(tau):
    meas, sim = _pair(tau)
    est = estimate_time_offset(meas, sim)
    assert est.offset == pytest.approx(tau, abs=1e-3)  # grid spacing is 10 ms
    assert set(est.signals) == {"ay", "yaw_rate"}


def test_delayed_measurement_gives_positive_offset():
    meas, sim = _pair(0.3)
    assert estimate_time_offset(meas, sim).offset > 0.25


def test_offset_survives_dropouts_and_noise():
    meas, sim = _pair(0.152)
    rng = np.random.default_rng(2)
    meas["ay"] = meas["ay"] + 0.05 * rng.standard_normal(T.size)
    meas.loc[800:1100, "ay"] = np.nan
    meas.loc[2000:2050, "yaw_rate"] = np.nan
    assert estimate_time_offset(meas, sim).offset == pytest.approx(0.152, abs=3e-3)


def test_applying_the_estimate_aligns_the_simulation():
    meas, sim = _pair(0.237)
    est = estimate_time_offset(meas, sim)
    aligned = apply_time_offset(sim, est.offset)
    common = (T > 1.0) & (T < 29.0)
    resid = np.interp(T[common], aligned["t"], aligned["ay"]) - meas["ay"].to_numpy()[common]
    before = sim["ay"].to_numpy()[common] - meas["ay"].to_numpy()[common]
    assert np.sqrt(np.mean(resid**2)) < 0.02 * np.sqrt(np.mean(before**2))


def test_search_is_limited_to_max_offset():
    meas, sim = _pair(0.8)
    est = estimate_time_offset(meas, sim, max_offset_s=0.3)
    assert abs(est.offset) <= 0.3 + 1e-9
    assert est.at_limit
    assert not estimate_time_offset(meas, sim, max_offset_s=1.0).at_limit


def test_constant_signals_cannot_give_an_offset():
    tab = pd.DataFrame({"t": T, "ay": np.ones_like(T)})
    with pytest.raises(ValueError, match="constant"):
        estimate_time_offset(tab, tab.copy(), ["ay"])


def test_missing_signal_is_an_error_naming_it():
    meas, sim = _pair(0.1)
    with pytest.raises(ValueError, match="vx"):
        estimate_time_offset(meas, sim, ["vx"])
