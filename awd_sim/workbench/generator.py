"""Synthetic proving-ground logs: the model as 'truth', seen through imperfect sensors.

1. Truth: ``vehicle`` (typically a reference from params/ with some effects changed or switched) runs
   ``scenario`` (acceleration or slalom). Optional truth modifications *outside the effects catalogue*
   (for testing that a diagnosis does not force an answer):

   * ``steer_nonlinearity`` c [1/rad^2]: the road wheels turn delta_true = delta (1 + c delta^2) while the log
     records delta (a progressive steering ratio); ``steer_ratio_error`` e: delta_true = (1 + e) delta (a wrong
     steering ratio in the logger's conversion of the steering-wheel angle);
   * ``sensor_lag`` {signal: tau [s]}: first-order lag tau dy_m/dt = y - y_m of a sensor.

   ``pressure_profile(t) -> Pa`` replaces the AWD pressure command (a test-bench command sequence).
   With either of the first or the profile, the truth is a replay (awd_mode 'pressure') of the closed-loop
   run's driver inputs.
2. Measurement: every table signal gets its own sample rate (drawn from ``rates_hz``), Gaussian noise of
   standard deviation ``noise_by_unit[unit]`` and, for outputs, a constant bias ~ N(0, (bias_ratio * sigma)^2);
   integer-valued signals (gear) are exact. Outputs lag the inputs by ``time_offset`` [s]:
   measured(t) = truth(t - time_offset). Outputs get dropouts (Poisson, ``dropouts_per_s``, each
   ``dropout_s`` long, uniformly drawn). The raw table has one row per distinct sample time, NaN where a
   signal has no sample. Optional sensor errors beyond noise (off by default; drawn from a second stream,
   ``default_rng([seed, 1])``, so the default measurement is unchanged): a per-output scale error
   y_m = (1 + k_s) y with k_s ~ N(0, ``scale_sd``^2) (calibration of a sensor gain), and a per-output bias
   ~ N(0, ``bias_by_unit[unit]``^2) added to the noise-ratio bias (mounting offsets, e.g. an accelerometer tilt).

Truth resolution: ``truth_table(..., refine=R)`` runs the truth at the scenario's steps divided by R (R = 10:
1 ms / 0.25 ms for the ICE files), so that a diagnosis at the default steps does not meet its own discretisation
(the "inverse crime"). ``inputs=`` replays a driver-input table (a step steer, a tip-in, a coast-down) as the
truth's manoeuvre.

Deterministic: all randomness comes from ``numpy.random.default_rng(seed)``, consumed in table-column order.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import pandas as pd

from awd_sim.conventions import INPUT_SIGNALS, OUTPUT_SIGNALS, TABLE_COLUMNS, conventions
from awd_sim.params import Scenario, Vehicle
from awd_sim.simulation import simulate
from awd_sim.table import save_csv

__all__ = ["SensorModel", "Generated", "truth_table", "make_measurement", "generate", "write_measurement"]

#: default sensor noise standard deviation per SI unit (signals with other units: 0)
DEFAULT_NOISE_BY_UNIT: dict[str, float] = {
    "m/s": 0.02,
    "m/s^2": 0.05,
    "rad/s": 0.003,
    "rad": 0.0005,
    "m": 0.02,
    "Pa": 1.0e4,
    "N*m": 5.0,
    "1": 0.002,
}


@dataclass(frozen=True)
class SensorModel:
    """How the 'measurement' sees the truth (see module doc; times in s, rates in Hz)."""

    seed: int = 0
    rates_hz: tuple[float, ...] = (50.0, 100.0, 200.0)
    input_rate_hz: float = 50.0
    noise_by_unit: Mapping[str, float] = field(default_factory=lambda: dict(DEFAULT_NOISE_BY_UNIT))
    noise_scale: float = 1.0
    bias_ratio: float = 0.3
    time_offset: float = 0.02
    dropouts_per_s: float = 0.1
    dropout_s: tuple[float, float] = (0.05, 0.4)
    scale_sd: float = 0.0
    bias_by_unit: Mapping[str, float] | None = None


@dataclass
class Generated:
    """``truth``: exact table at the co-simulation step; ``measured``: raw multi-rate table with NaN holes."""

    truth: pd.DataFrame
    measured: pd.DataFrame
    sensors: SensorModel
    biases: dict[str, float]
    scales: dict[str, float] = field(default_factory=dict)


def _first_order_lag(t: np.ndarray, y: np.ndarray, tau: float) -> np.ndarray:
    out = np.empty_like(y)
    out[0] = y[0]
    for i in range(1, y.size):
        a = np.exp(-(t[i] - t[i - 1]) / tau)
        out[i] = y[i] + (out[i - 1] - y[i]) * a
    return out


def truth_table(
    vehicle: Vehicle,
    scenario: Scenario,
    *,
    steer_nonlinearity: float = 0.0,
    sensor_lag: Mapping[str, float] | None = None,
    pressure_profile: Callable[[np.ndarray], np.ndarray] | None = None,
    refine: int = 1,
    steer_ratio_error: float = 0.0,
    inputs: pd.DataFrame | None = None,
) -> pd.DataFrame:
    """The exact truth table (canonical columns); the input columns are what the log would record.

    ``refine``: steps divided by this integer (module doc); ``inputs``: replay table of a replay scenario."""
    if refine > 1:
        scenario = replace(
            scenario, cosim_step=scenario.cosim_step / refine, internal_step=scenario.internal_step / refine
        )
    base = simulate(vehicle, scenario, replay=inputs).table
    table = base
    if steer_nonlinearity or steer_ratio_error or pressure_profile is not None:
        t = base["t"].to_numpy()
        rep = base[["t", *[c for c in INPUT_SIGNALS if c in base.columns]]].copy()
        if pressure_profile is not None:
            rep["awd_pressure_cmd"] = np.asarray(pressure_profile(t), dtype=float)
        logged = rep.copy()
        d = rep["steer"].to_numpy()
        rep["steer"] = d * (1.0 + steer_ratio_error) * (1.0 + steer_nonlinearity * d * d)
        sc = replace(scenario, kind="replay", awd_mode="pressure", replay_file="")
        table = simulate(vehicle, sc, replay=rep).table
        for c in logged.columns:
            table[c] = logged[c].to_numpy()
    for name, tau in (sensor_lag or {}).items():
        if name not in table.columns:
            raise KeyError(f"sensor_lag: {name!r} is not a table signal; expected one of {list(table.columns)}")
        table[name] = _first_order_lag(table["t"].to_numpy(), table[name].to_numpy(), float(tau))
    return table


def _dropout_mask(rng: np.random.Generator, ts: np.ndarray, s: SensorModel) -> np.ndarray:
    span = float(ts[-1] - ts[0]) if ts.size > 1 else 0.0
    keep = np.ones(ts.size, dtype=bool)
    for _ in range(int(rng.poisson(s.dropouts_per_s * span))):
        start = ts[0] + rng.uniform(0.0, span)
        keep &= ~((ts >= start) & (ts < start + rng.uniform(*s.dropout_s)))
    return keep


def make_measurement(truth: pd.DataFrame, sensors: SensorModel | None = None) -> tuple[pd.DataFrame, dict[str, float]]:
    """Raw multi-rate measured table and the biases used (see module doc)."""
    s = sensors or SensorModel()
    rng = np.random.default_rng(s.seed)
    sig = conventions().signals
    t = truth["t"].to_numpy(dtype=float)
    t0, t1 = float(t[0]), float(t[-1])
    samples: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    biases: dict[str, float] = {}
    scales: dict[str, float] = {}
    rng2 = np.random.default_rng([s.seed, 1])
    for c in TABLE_COLUMNS:
        if c == "t" or c not in truth.columns or c not in INPUT_SIGNALS + OUTPUT_SIGNALS:
            continue  # a model-internal column (awd_capacity) has no sensor
        is_input = c in INPUT_SIGNALS
        rate = s.input_rate_hz if is_input else float(rng.choice(s.rates_hz))
        ts = np.round(t0 + np.arange(int(np.floor((t1 - t0) * rate + 1e-9)) + 1) / rate, 9)
        y_true = truth[c].to_numpy(dtype=float)
        integer = bool(np.all(y_true == np.round(y_true)))
        lag = 0.0 if is_input else s.time_offset
        y = (
            np.interp(ts - lag, t, y_true)
            if not integer
            else y_true[np.clip(np.searchsorted(t, ts - lag, "right") - 1, 0, t.size - 1)]
        )
        y0 = y
        sigma = 0.0 if integer else s.noise_scale * s.noise_by_unit.get(sig[c].unit, 0.0)
        y = y + rng.normal(0.0, 1.0, ts.size) * sigma if sigma > 0 else y
        if not is_input and sigma > 0:
            biases[c] = float(rng.normal(0.0, s.bias_ratio * sigma))
            if s.scale_sd > 0:
                scales[c] = float(rng2.normal(0.0, s.scale_sd))
                y = y + scales[c] * y0
            if s.bias_by_unit:
                biases[c] += float(rng2.normal(0.0, s.bias_by_unit.get(sig[c].unit, 0.0)))
            y = y + biases[c]
        if c in INPUT_SIGNALS and sig[c].range is not None:
            y = np.clip(y, *sig[c].range)
        if c in OUTPUT_SIGNALS:
            keep = _dropout_mask(rng, ts, s)
            ts_keep, y = ts, np.where(keep, y, np.nan)
        else:
            ts_keep = ts
        samples[c] = (ts_keep, y)
    all_t = np.unique(np.concatenate([v[0] for v in samples.values()]))
    cols = {"t": all_t}
    for c, (ts, y) in samples.items():
        col = np.full(all_t.size, np.nan)
        col[np.searchsorted(all_t, ts)] = y
        cols[c] = col
    out = pd.DataFrame(cols)
    out.attrs["scales"] = scales
    return out, biases


def generate(
    vehicle: Vehicle,
    scenario: Scenario,
    sensors: SensorModel | None = None,
    *,
    steer_nonlinearity: float = 0.0,
    sensor_lag: Mapping[str, float] | None = None,
    pressure_profile: Callable[[np.ndarray], np.ndarray] | None = None,
    refine: int = 1,
    steer_ratio_error: float = 0.0,
    inputs: pd.DataFrame | None = None,
) -> Generated:
    """Truth run + measurement (see module doc)."""
    s = sensors or SensorModel()
    truth = truth_table(
        vehicle,
        scenario,
        steer_nonlinearity=steer_nonlinearity,
        sensor_lag=sensor_lag,
        pressure_profile=pressure_profile,
        refine=refine,
        inputs=inputs,
        steer_ratio_error=steer_ratio_error,
    )
    measured, biases = make_measurement(truth, s)
    return Generated(truth=truth, measured=measured, sensors=s, biases=biases, scales=measured.attrs.get("scales", {}))


def write_measurement(
    measured: pd.DataFrame, out_dir: str | Path, *, name: str = "measured", bag: bool = True
) -> dict[str, Path]:
    """Write ``<name>.csv`` (awd_sim.table.save_csv) and, if ``bag``, the bag directory ``<name>_bag``.

    In the bag, every topic is written at every row time; a signal without a sample on that row is NaN.
    """
    out = Path(out_dir)
    paths = {"csv": save_csv(measured, out / f"{name}.csv")}
    if bag:
        from awd_sim.bag import table_to_bag

        paths["bag"] = table_to_bag(measured, out / f"{name}_bag")
    return paths
