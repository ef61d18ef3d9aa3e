"""Drivers: acceleration test, slalom test and replay (the ``driver`` node's model).

* acceleration (seed 000 §4; seed 001 0-100 km/h): brake held until ``step_time``, then a throttle step
  (or a linear pedal ramp over ``throttle_ramp_time``).
* slalom: sinusoidal steer delta = A sin(2 pi (t - t0) / T) for t >= t0, while a PI speed controller
  holds ``target_speed`` with throttle (and brake for negative demand).
* replay: throttle, brake, steer and awd_pressure_cmd interpolated linearly from a canonical table.

Replay cost: the inputs are resampled once, at construction, onto the co-simulation step grid t_k = k * dt
(``np.interp`` over the whole grid, the same arithmetic as a per-step call), so a step costs a list look-up. A
per-step ``np.interp(t, t_table, y_table)`` costs O(table length) (numpy converts and checks the whole table on
every call), which made a replay O(steps x rows): 60 s for a 1000 s, 100 Hz log. A time off the grid (a caller
that does not step by ``dt``) falls back to that interpolation.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from awd_sim.params import Scenario

__all__ = ["Driver", "replay_inputs"]

REPLAYED = ("throttle", "brake", "steer", "awd_pressure_cmd")


def replay_inputs(table: pd.DataFrame, source: str = "<table>") -> dict[str, np.ndarray]:
    """Columns ``t`` and the driver inputs of a canonical table, checked (missing -> KeyError naming them)."""
    missing = [c for c in ("t", "throttle", "brake", "steer") if c not in table.columns]
    if missing:
        raise KeyError(f"{source}: replay needs the input columns {missing} (canonical names, SI units)")
    # own, writable, contiguous float64 copies (a read-only view of the caller's table is never kept)
    out = {c: np.array(table[c].to_numpy(dtype=float), dtype=float) for c in ("t", *REPLAYED) if c in table.columns}
    if np.any(np.diff(out["t"]) <= 0):
        raise ValueError(f"{source}: column 't' must be strictly increasing")
    return out


class Driver:
    """Produces ``throttle``, ``brake``, ``steer`` (and ``awd_pressure_cmd`` when replaying) each step."""

    def __init__(self, scenario: Scenario, cosim_step: float, replay: dict[str, np.ndarray] | None = None):
        self.s, self.dt = scenario, cosim_step
        # speed-controller integral state [m], warm-started so a rolling start begins at initial_throttle
        ki = scenario.speed_integral_gain
        self.integral = scenario.initial_throttle / ki if (scenario.kind == "slalom" and ki > 0) else 0.0
        self.replay = replay
        if scenario.kind == "replay" and replay is None:
            raise ValueError(f"{scenario.source}: replay scenario without replay inputs")
        self._grid: dict[str, list[float]] = {}
        if replay is not None:
            n = int(round(scenario.duration / cosim_step)) + 1
            tk = np.arange(n) * cosim_step  # == k * cosim_step for every k, as the callers compute t
            self._grid = {k: np.interp(tk, replay["t"], replay[k]).tolist() for k in REPLAYED if k in replay}
            self._n_grid = n

    def _replayed(self, t: float) -> dict[str, float]:
        """Replayed inputs at ``t`` [s]: the precomputed grid value when t = k * dt, else interpolated."""
        k = int(round(t / self.dt))
        if 0 <= k < self._n_grid and k * self.dt == t:
            return {name: col[k] for name, col in self._grid.items()}
        r = self.replay
        return {name: float(np.interp(t, r["t"], r[name])) for name in self._grid}

    def outputs(self, t: float, vx: float) -> dict[str, float]:
        s = self.s
        if s.kind == "acceleration":
            on = t >= s.step_time
            ramp = 1.0 if s.throttle_ramp_time <= 0.0 else min((t - s.step_time) / s.throttle_ramp_time, 1.0)
            return {"throttle": s.throttle * ramp if on else 0.0, "brake": 0.0 if on else 1.0, "steer": 0.0}
        if s.kind == "slalom":
            u = s.speed_gain * (s.target_speed - vx) + s.speed_integral_gain * self.integral
            steer = s.steer_amplitude * math.sin(2 * math.pi * (t - s.steer_start) / s.steer_period)
            return {
                "throttle": min(max(u, 0.0), 1.0),
                "brake": min(max(-u, 0.0), 1.0) * 0.2,
                "steer": steer if t >= s.steer_start else 0.0,
            }
        return self._replayed(t)

    def step(self, t: float, vx: float) -> None:
        if self.s.kind == "slalom":
            self.integral = min(max(self.integral + self.dt * (self.s.target_speed - vx), -5.0), 5.0)
