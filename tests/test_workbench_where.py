"""Where the model fails: failing windows and the error per operating regime."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from awd_sim.workbench.reporting.where import classify_regimes, failing_windows, regime_breakdown

T = np.arange(0.0, 10.0, 0.01)


def test_windows_are_merged_across_short_gaps_and_short_blips_dropped():
    e = np.zeros_like(T)
    e[(T >= 2.0) & (T <= 2.5)] = 1.0
    e[(T >= 2.6) & (T <= 2.7)] = -1.0  # 0.1 s after the first: merged
    e[(T >= 5.0) & (T <= 5.02)] = 1.0  # 0.03 s long: dropped
    e[(T >= 7.0) & (T <= 7.5)] = 2.0  # separate
    wins = failing_windows(T, e, 0.5, merge_gap_s=0.2, min_duration_s=0.1)
    assert [(round(w.t_start, 6), round(w.t_end, 6)) for w in wins] == [(2.0, 2.7), (7.0, 7.5)]
    assert wins[1].peak_abs_error == 2.0


def test_nan_residual_never_fails():
    e = np.full_like(T, np.nan)
    assert failing_windows(T, e, 0.1) == []


def _run() -> tuple[pd.DataFrame, pd.DataFrame]:
    vx = 3.0 * T  # 0..30 m/s
    m = pd.DataFrame({"t": T, "vx": vx, "ay": np.zeros_like(T), "gear": np.where(T < 5, 2.0, 3.0)})
    s = m.copy()
    s["vx"] = vx + np.where(vx >= 25.0, 0.5, 0.0)  # model only wrong above 25 m/s
    return m, s


def test_error_shows_only_in_the_speed_band_where_it_was_injected():
    m, s = _run()
    br = regime_breakdown(m, s, ["vx"])
    speed = br[br.regime_kind == "speed"].set_index("regime")
    assert speed.loc["[25, 35) m/s", "rmse"] == pytest.approx(0.5)
    assert speed.loc["[25, 35) m/s", "bias"] == pytest.approx(0.5)
    assert speed.loc["[15, 25) m/s", "rmse"] == 0.0
    assert speed["n"].sum() == T.size
    assert speed.loc["[25, 35) m/s", "nrmse"] == pytest.approx(0.5 / np.ptp(m["vx"]))


def test_gear_regimes_split_the_samples():
    m, s = _run()
    br = regime_breakdown(m, s, ["vx"])
    gear = br[br.regime_kind == "gear"].set_index("regime")
    assert gear.loc["gear 2", "n"] == 500 and gear.loc["gear 3", "n"] == 500
    assert gear.loc["gear 2", "rmse"] == 0.0 and gear.loc["gear 3", "rmse"] > 0.0


def test_coupling_state_open_locked_slipping():
    n = 300
    w = np.full(n, 50.0)
    tab = pd.DataFrame(
        {
            "awd_pressure": np.r_[np.zeros(100), np.full(200, 5e5)],
            "awd_torque": np.zeros(n),
            "wheel_speed_fl": np.r_[w[:200], np.full(100, 55.0)],  # front 5 rad/s faster in the last third
            "wheel_speed_fr": np.r_[w[:200], np.full(100, 55.0)],
            "wheel_speed_rl": w,
            "wheel_speed_rr": w,
        }
    )
    lab = classify_regimes(tab)["coupling"]
    assert set(lab[:100]) == {"open"}
    assert set(lab[100:200]) == {"locked"}
    assert set(lab[200:]) == {"slipping"}


def test_coupling_torque_alone_marks_engagement():
    tab = pd.DataFrame({"awd_torque": [0.0, 200.0, -200.0]})
    assert list(classify_regimes(tab)["coupling"]) == ["open", "engaged", "engaged"]


def test_slip_band_uses_the_largest_wheel_slip():
    tab = pd.DataFrame(
        {
            "wheel_slip_fl": [0.0, 0.01],
            "wheel_slip_fr": [0.0, -0.15],
            "wheel_slip_rl": [0.0, 0.0],
            "wheel_slip_rr": [0.0, 0.0],
        }
    )
    assert list(classify_regimes(tab)["slip"]) == ["[0, 0.02) max|slip|", "[0.1, 0.2) max|slip|"]


def test_samples_with_missing_regime_signal_are_unclassified_not_an_error():
    m, s = _run()
    m.loc[100:199, "vx"] = np.nan
    m.loc[100:199, "gear"] = np.nan
    s.loc[100:199, "vx"] = np.nan
    br = regime_breakdown(m, s, ["vx", "ay"])
    speed = br[(br.regime_kind == "speed") & (br.signal == "ay")]
    assert speed["n"].sum() == T.size - 100
    assert classify_regimes(m)["speed"].iloc[150] is None
