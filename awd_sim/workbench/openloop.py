"""Drive the model open loop with the inputs of a measured log (replay scenario, awd_mode 'pressure').

The measured driver inputs (``INPUT_SIGNALS``: throttle, brake, steer, awd_pressure_cmd) become a replay table
whose time starts at 0; missing samples are bridged by linear interpolation (ends held), an absent
``awd_pressure_cmd`` is taken as 0 Pa. The initial speed is the median of the finite measured ``vx`` samples
in the first ``v0_window_s`` seconds, taken as 0 (standstill) below ``STANDSTILL_SPEED`` (a noisy zero would
start the wheels slipping). The simulated table is shifted back onto the measured time base, so
``t`` [s] of the result equals ``t`` of the log.

Length limit: :func:`awd_sim.simulation.simulate` keeps every step's row in memory (about 1.7 kB per step,
measured), so a replay longer than :data:`MAX_REPLAY_STEPS` co-simulation steps (6000 s at the default 10 ms,
about 1 GB) is refused before it starts with a :class:`MeasurementError` that says how to split the log.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd

from awd_sim.conventions import INPUT_SIGNALS
from awd_sim.params import Scenario, Vehicle
from awd_sim.simulation import SimulationError, simulate
from awd_sim.workbench.measurement import Measurement, MeasurementError

STANDSTILL_SPEED = 0.2  # [m/s]
MAX_REPLAY_STEPS = 600_000  # co-simulation steps of one replay (~1.7 kB each in simulate's table: ~1 GB)
STEP_BYTES = 1700  # [B] memory per simulated step, measured on the ICE SUV (29 columns as Python floats)

__all__ = [
    "STANDSTILL_SPEED",
    "MAX_REPLAY_STEPS",
    "check_replay_length",
    "replay_table",
    "replay_scenario",
    "initial_speed",
    "simulate_open_loop",
    "open_loop_batch",
]


#: how a run with extreme parameters fails (non-finite state, overflow in a model equation)
_RUN_FAILURES = (SimulationError, ArithmeticError, ValueError)


def _table(measured: pd.DataFrame | Measurement) -> pd.DataFrame:
    return measured.table if isinstance(measured, Measurement) else measured


def _filled(t: np.ndarray, y: np.ndarray, name: str) -> np.ndarray:
    ok = np.isfinite(y)
    if not ok.any():
        raise ValueError(f"open loop: measured input {name!r} has no finite sample")
    return np.interp(t, t[ok], y[ok])


def replay_table(measured: pd.DataFrame | Measurement) -> pd.DataFrame:
    """The measured inputs as a replay table (``t`` from 0 s, no NaN); KeyError names missing inputs."""
    tab = _table(measured)
    t = tab["t"].to_numpy(dtype=float)
    required = [c for c in INPUT_SIGNALS if c != "awd_pressure_cmd"]
    missing = [c for c in required if c not in tab.columns]
    if missing:
        raise KeyError(f"open loop: measured log lacks the input signals {missing} (canonical names, SI units)")
    cols = {"t": t - t[0]}
    for c in INPUT_SIGNALS:
        cols[c] = _filled(t, tab[c].to_numpy(dtype=float), c) if c in tab.columns else np.zeros_like(t)
    return pd.DataFrame(cols)


def initial_speed(measured: pd.DataFrame | Measurement, v0_window_s: float = 0.1) -> float:
    """Median of the finite ``vx`` [m/s] samples in the first ``v0_window_s`` [s] (first finite one if none);
    0 below ``STANDSTILL_SPEED``."""
    tab = _table(measured)
    if "vx" not in tab.columns:
        return 0.0
    t, vx = tab["t"].to_numpy(dtype=float), tab["vx"].to_numpy(dtype=float)
    ok = np.isfinite(vx)
    if not ok.any():
        return 0.0
    win = ok & (t <= t[0] + v0_window_s)
    v0 = float(np.median(vx[win])) if win.any() else float(vx[ok][0])
    return 0.0 if v0 < STANDSTILL_SPEED else min(v0, 60.0)


def replay_scenario(
    measured: pd.DataFrame | Measurement, *, cosim_step: float | None = None, internal_step: float | None = None
) -> Scenario:
    """Replay scenario over the log's duration, awd_mode 'pressure', initial speed from the log.

    ``cosim_step``/``internal_step`` [s]: None = the :class:`awd_sim.params.Scenario` defaults.
    """
    tab = _table(measured)
    t = tab["t"].to_numpy(dtype=float)
    steps = {k: v for k, v in (("cosim_step", cosim_step), ("internal_step", internal_step)) if v is not None}
    return Scenario(
        name="open_loop_replay",
        kind="replay",
        duration=float(t[-1] - t[0]),
        awd_mode="pressure",
        **steps,
        initial_speed=initial_speed(tab),
        source="<measured log>",
    )


def check_replay_length(scenario: Scenario, source: str = "<measured log>") -> None:
    """MeasurementError if the replay has more than :data:`MAX_REPLAY_STEPS` steps (memory, module doc)."""
    n = int(round(scenario.duration / scenario.cosim_step))
    if n > MAX_REPLAY_STEPS:
        gb = n * STEP_BYTES / 1e9
        piece = MAX_REPLAY_STEPS * scenario.cosim_step
        raise MeasurementError(
            f"{source}: the log spans {scenario.duration:.0f} s = {n} simulation steps of {scenario.cosim_step:g} s; "
            f"the simulated table would need about {gb:.1f} GB (limit {MAX_REPLAY_STEPS} steps, {piece:.0f} s). "
            f"Split the log into pieces of at most {piece:.0f} s (rows with t in [t0, t0 + {piece:.0f}) s) and "
            "compare each piece"
        )


def _shift(sim: pd.DataFrame, t0: float) -> pd.DataFrame:
    out = sim.copy()
    out["t"] = out["t"].to_numpy() + t0
    return out


def simulate_open_loop(
    measured: pd.DataFrame | Measurement, vehicle: Vehicle, scenario: Scenario | None = None
) -> pd.DataFrame:
    """Simulated table of ``vehicle`` driven by the measured inputs, on the measured time base [s]."""
    tab = _table(measured)
    sc = scenario or replay_scenario(tab)
    check_replay_length(sc, measured.source if isinstance(measured, Measurement) else "<measured log>")
    return _shift(simulate(vehicle, sc, replay=replay_table(tab)).table, float(tab["t"].iloc[0]))


def open_loop_batch(
    measured: pd.DataFrame | Measurement,
    vehicles: Sequence[Vehicle],
    *,
    processes: int | None = 2,
    scenario: Scenario | None = None,
) -> list[pd.DataFrame | None]:
    """Open-loop tables of many vehicle variants over ``processes`` worker processes (results in input order,
    equal to serial runs); None for a variant whose run failed (non-finite state, overflow)."""
    tab = _table(measured)
    sc = scenario or replay_scenario(tab)
    rep = replay_table(tab)
    t0 = float(tab["t"].iloc[0])
    if not vehicles:
        return []
    if processes is not None and processes <= 1 or len(vehicles) == 1:
        return [_safe_table(v, sc, rep, t0) for v in vehicles]
    # simulate_batch would re-raise a failed variant's SimulationError in the parent, and that exception does
    # not unpickle (its __init__ needs 'partial'), which hangs the pool; so each worker catches its own failure.
    import multiprocessing as mp
    import os
    import sys

    n = processes or os.cpu_count() or 1
    ctx = mp.get_context("fork" if sys.platform != "win32" else "spawn")
    with ctx.Pool(min(n, len(vehicles))) as pool:
        return pool.starmap(_safe_table, [(v, sc, rep, t0) for v in vehicles], chunksize=1)


def _safe_table(v: Vehicle, sc: Scenario, rep: pd.DataFrame, t0: float) -> pd.DataFrame | None:
    try:
        return _shift(simulate(v, sc, replay=rep).table, t0)
    except _RUN_FAILURES:
        return None
