"""Drivers: acceleration test, slalom test and replay (the ``driver`` node's model).

* acceleration (seed 000 §4; seed 001 0-100 km/h): brake held until ``step_time``, then a throttle step
  (or a linear pedal ramp over ``throttle_ramp_time``).
* slalom: sinusoidal steer delta = A sin(2 pi (t - t0) / T) for t >= t0, while a PI speed controller
  holds ``target_speed`` with throttle (and brake for negative demand).
* replay: throttle, brake, steer and awd_pressure_cmd interpolated linearly from a canonical table.
* replay, following speed (``Scenario.replay_longitudinal``: ``follow_speed``, or ``auto`` when the table has no
  throttle or no brake column): steer and awd_pressure_cmd are replayed, throttle and brake come from a
  speed-following driver that tracks the table's measured ``vx`` (what a log needs whose longitudinal inputs are
  missing or do not explain the motion, e.g. adaptive cruise driving the engine while the pedal reads 0)::

      e   = vx_meas(t) - vx                                   [m/s]
      u   = a_ff(t) + K_P e + K_I integral(e dt)              [m/s^2, acceleration demand]
      throttle = clip(u / A_THROTTLE, 0, 1)
      brake    = clip((-u - A_COAST) / A_BRAKE, 0, 1)

  a_ff is the feedforward acceleration d(vx_meas)/dt (central differences, 0.5 s moving mean). It stands in
  for the measured ``ax``, which also carries the road-grade gravity component g sin(theta) that a flat-road
  model must not follow; the PI term absorbs the rest (engine braking, drag, the throttle->acceleration gain,
  which depends on gear and speed: A_THROTTLE is only its order of magnitude). Gains: a ~0.3 s speed loop
  the integral is clamped and frozen while the demand saturates (anti-windup) and warm-started so that the
  run begins at ``initial_throttle`` plus the feedforward.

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

__all__ = ["Driver", "replay_inputs", "follows_speed", "FOLLOW_GAINS"]

REPLAYED = ("throttle", "brake", "steer", "awd_pressure_cmd")
FOLLOWED = ("steer", "awd_pressure_cmd", "vx_target", "ax_target")  # replayed when following the measured speed

#: speed-following driver: K_P [1/s], K_I [1/s^2], A_THROTTLE [m/s^2 per unit throttle] (assumption: a 1.5-2 t
#: car's acceleration at full throttle in a middle gear), A_COAST [m/s^2] (deceleration left to engine braking and
#: drag before the brake is used), A_BRAKE [m/s^2 per unit brake], integral limit [m]
FOLLOW_GAINS = {"kp": 3.0, "ki": 1.5, "a_throttle": 4.0, "a_coast": 0.4, "a_brake": 8.0, "integral_max": 10.0}
FF_SMOOTHING_S = 0.5  # [s] moving-mean window of the feedforward acceleration


def follows_speed(scenario: Scenario, table: pd.DataFrame) -> bool:
    """Whether a replay of ``table`` follows the measured speed (``replay_longitudinal``, module doc)."""
    mode = getattr(scenario, "replay_longitudinal", "inputs")
    if mode == "auto":
        return any(
            c not in table.columns or not np.isfinite(table[c].to_numpy(float)).any() for c in ("throttle", "brake")
        )
    return mode == "follow_speed"


def _feedforward(t: np.ndarray, vx: np.ndarray) -> np.ndarray:
    """d(vx)/dt [m/s^2] by central differences, smoothed by a centred moving mean over FF_SMOOTHING_S."""
    if t.size < 3:
        return np.zeros_like(vx)
    a = np.gradient(vx, t)
    n = max(1, int(round(FF_SMOOTHING_S / float(np.median(np.diff(t))))))
    if n <= 1 or a.size < n:
        return a
    k = np.ones(n) / n
    pad = np.concatenate([np.full(n // 2, a[0]), a, np.full(n - 1 - n // 2, a[-1])])
    return np.convolve(pad, k, mode="valid")


def replay_inputs(table: pd.DataFrame, source: str = "<table>", follow_speed: bool = False) -> dict[str, np.ndarray]:
    """Columns ``t`` and the driver inputs of a canonical table, checked (missing -> KeyError naming them).

    ``follow_speed``: the table must have ``t``, ``steer`` and ``vx`` (throttle, brake not needed); the result
    holds ``vx_target`` (the measured vx, gaps bridged linearly) and ``ax_target`` (feedforward, module doc)."""
    need = ("t", "steer", "vx") if follow_speed else ("t", "throttle", "brake", "steer")
    missing = [c for c in need if c not in table.columns]
    if missing:
        what = "a speed-following replay needs" if follow_speed else "replay needs"
        raise KeyError(f"{source}: {what} the input columns {missing} (canonical names, SI units)")
    # own, writable, contiguous float64 copies (a read-only view of the caller's table is never kept)
    out = {c: np.array(table[c].to_numpy(dtype=float), dtype=float) for c in ("t", *REPLAYED) if c in table.columns}
    if np.any(np.diff(out["t"]) <= 0):
        raise ValueError(f"{source}: column 't' must be strictly increasing")
    if follow_speed:
        t, vx = out["t"], table["vx"].to_numpy(dtype=float)
        ok = np.isfinite(vx)
        if not ok.any():
            raise KeyError(f"{source}: a speed-following replay needs finite 'vx' samples; the column has none")
        out["vx_target"] = np.interp(t, t[ok], vx[ok])
        out["ax_target"] = _feedforward(t, out["vx_target"])
        for c in ("throttle", "brake"):
            out.pop(c, None)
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
        self.follow = replay is not None and "vx_target" in replay
        g = FOLLOW_GAINS
        self._gains = (g["kp"], g["ki"], g["a_throttle"], g["a_coast"], g["a_brake"], g["integral_max"])
        self._grid: dict[str, list[float]] = {}
        if replay is not None:
            n = int(round(scenario.duration / cosim_step)) + 1
            tk = np.arange(n) * cosim_step  # == k * cosim_step for every k, as the callers compute t
            names = FOLLOWED if self.follow else REPLAYED
            self._grid = {k: np.interp(tk, replay["t"], replay[k]).tolist() for k in names if k in replay}
            self._n_grid = n
        if self.follow:  # warm start: throttle(0) = initial_throttle (cruise) + a_ff(0) / A_THROTTLE
            self.integral = g["a_throttle"] * scenario.initial_throttle / g["ki"]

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
        if self.follow:
            return self._follow(self._replayed(t), vx)
        return self._replayed(t)

    def _demand(self, y: dict[str, float], vx: float) -> tuple[float, float]:
        """Speed error [m/s] and acceleration demand u [m/s^2] of the speed-following driver."""
        kp, ki = self._gains[0], self._gains[1]
        e = y["vx_target"] - vx
        return e, y["ax_target"] + kp * e + ki * self.integral

    def _follow(self, y: dict[str, float], vx: float) -> dict[str, float]:
        _, u = self._demand(y, vx)
        a_thr, a_coast, a_brk = self._gains[2], self._gains[3], self._gains[4]
        out = {
            "throttle": min(max(u / a_thr, 0.0), 1.0),
            "brake": min(max((-u - a_coast) / a_brk, 0.0), 1.0),
            "steer": y["steer"],
        }
        if "awd_pressure_cmd" in y:
            out["awd_pressure_cmd"] = y["awd_pressure_cmd"]
        return out

    def step(self, t: float, vx: float) -> None:
        if self.s.kind == "slalom":
            self.integral = min(max(self.integral + self.dt * (self.s.target_speed - vx), -5.0), 5.0)
        elif self.follow:
            e, u = self._demand(self._replayed(t), vx)
            a_thr, a_coast, a_brk, i_max = self._gains[2:]
            saturated = (u > a_thr and e > 0) or (u < -(a_coast + a_brk) and e < 0)
            if not saturated:
                self.integral = min(max(self.integral + self.dt * e, -i_max), i_max)
