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
(``np.interp`` over the whole grid, the same arithmetic as a per-step call), so a step costs a row look-up. A
per-step ``np.interp(t, t_table, y_table)`` costs O(table length) (numpy converts and checks the whole table on
every call), which made a replay O(steps x rows): 60 s for a 1000 s, 100 Hz log. A time off the grid (a caller
that does not step by ``dt``) falls back to that interpolation.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from awd_sim.models.compiled import kernel, make_dtype, record, records
from awd_sim.params import Scenario

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["Driver", "replay_inputs", "follows_speed", "FOLLOW_GAINS", "driver_outputs", "driver_step"]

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


KINDS = ("acceleration", "slalom", "replay")  # DRIVER_PARAMS.kind is the index

DRIVER_PARAMS = make_dtype(
    [
        ("kind", "i8"),  # index into KINDS
        ("follow", "b1"),  # replay follows the measured speed
        ("dt", "f8"),  # [s] co-simulation step
        ("step_time", "f8"),  # [s] acceleration: time of the throttle step
        ("throttle", "f8"),  # [0-1] acceleration: throttle after the step
        ("throttle_ramp_time", "f8"),  # [s]
        ("target_speed", "f8"),  # [m/s] slalom
        ("speed_gain", "f8"),  # [1/(m/s)]
        ("speed_integral_gain", "f8"),  # [1/m]
        ("steer_amplitude", "f8"),  # [rad]
        ("steer_period", "f8"),  # [s]
        ("steer_start", "f8"),  # [s]
        ("kp", "f8"),  # FOLLOW_GAINS
        ("ki", "f8"),
        ("a_throttle", "f8"),
        ("a_coast", "f8"),
        ("a_brake", "f8"),
        ("integral_max", "f8"),
    ]
)
#: one replayed row on the co-simulation grid (NaN where the log has no such column)
REPLAY_ROW = make_dtype([(name, "f8") for name in (*REPLAYED, "vx_target", "ax_target")])
DRIVER_OUTPUTS = make_dtype([(name, "f8") for name in REPLAYED])  # awd_pressure_cmd NaN unless replayed


@kernel
def _demand(p, integral: float, row, vx: float) -> tuple[float, float]:
    """Speed error [m/s] and acceleration demand u [m/s^2] of the speed-following driver (module doc)."""
    e = row.vx_target - vx
    return e, row.ax_target + p.kp * e + p.ki * integral


@kernel
def driver_outputs(p_arr, s_arr, row_arr, t: float, vx: float, y_arr) -> None:
    """throttle, brake, steer (and the replayed awd_pressure_cmd) at ``t`` [s] for the speed ``vx`` [m/s] into
    ``y``; ``row`` is the replayed row at t (replay only)."""
    p, integral, row, y = p_arr[0], s_arr[0].integral, row_arr[0], y_arr[0]
    y.awd_pressure_cmd = math.nan
    if p.kind == 0:  # acceleration
        on = t >= p.step_time
        ramp = 1.0 if p.throttle_ramp_time <= 0.0 else min((t - p.step_time) / p.throttle_ramp_time, 1.0)
        y.throttle, y.brake, y.steer = (p.throttle * ramp if on else 0.0), (0.0 if on else 1.0), 0.0
    elif p.kind == 1:  # slalom
        u = p.speed_gain * (p.target_speed - vx) + p.speed_integral_gain * integral
        steer = p.steer_amplitude * math.sin(2 * math.pi * (t - p.steer_start) / p.steer_period)
        y.throttle, y.brake = min(max(u, 0.0), 1.0), min(max(-u, 0.0), 1.0) * 0.2
        y.steer = steer if t >= p.steer_start else 0.0
    elif p.follow:
        u = _demand(p, integral, row, vx)[1]
        y.throttle = min(max(u / p.a_throttle, 0.0), 1.0)
        y.brake = min(max((-u - p.a_coast) / p.a_brake, 0.0), 1.0)
        y.steer, y.awd_pressure_cmd = row.steer, row.awd_pressure_cmd
    else:
        y.throttle, y.brake, y.steer, y.awd_pressure_cmd = row.throttle, row.brake, row.steer, row.awd_pressure_cmd


@kernel
def driver_step(p_arr, s_arr, row_arr, vx: float) -> None:
    """Advance the speed controller's integral [m] over one step (slalom, speed-following replay)."""
    p, st, row = p_arr[0], s_arr[0], row_arr[0]
    if p.kind == 1:
        st.integral = min(max(st.integral + p.dt * (p.target_speed - vx), -5.0), 5.0)
    elif p.kind == 2 and p.follow:
        e, u = _demand(p, st.integral, row, vx)
        saturated = (u > p.a_throttle and e > 0) or (u < -(p.a_coast + p.a_brake) and e < 0)
        if not saturated:
            st.integral = min(max(st.integral + p.dt * e, -p.integral_max), p.integral_max)


class Driver:
    """Produces ``throttle``, ``brake``, ``steer`` (and ``awd_pressure_cmd`` when replaying) each step: the Python
    face of the kernels driver_outputs / driver_step on the records DRIVER_PARAMS, a state with the speed
    controller's ``integral`` [m], and the replayed rows resampled onto the step grid (``grid``)."""

    def __init__(self, scenario: Scenario, cosim_step: float, replay: dict[str, np.ndarray] | None = None):
        self.s, self.dt = scenario, cosim_step
        if scenario.kind == "replay" and replay is None:
            raise ValueError(f"{scenario.source}: replay scenario without replay inputs")
        self.replay = replay
        self.follow = replay is not None and "vx_target" in replay
        g, sc = FOLLOW_GAINS, scenario
        self.params = record(
            DRIVER_PARAMS,
            kind=KINDS.index(sc.kind), follow=self.follow, dt=cosim_step, step_time=sc.step_time,
            throttle=sc.throttle, throttle_ramp_time=sc.throttle_ramp_time, target_speed=sc.target_speed,
            speed_gain=sc.speed_gain, speed_integral_gain=sc.speed_integral_gain, steer_amplitude=sc.steer_amplitude,
            steer_period=sc.steer_period, steer_start=sc.steer_start, **g,
        )  # fmt: skip
        # speed-controller integral state [m], warm-started so a rolling start begins at initial_throttle
        ki = sc.speed_integral_gain
        integral = sc.initial_throttle / ki if (sc.kind == "slalom" and ki > 0) else 0.0
        if self.follow:  # warm start: throttle(0) = initial_throttle (cruise) + a_ff(0) / A_THROTTLE
            integral = g["a_throttle"] * sc.initial_throttle / g["ki"]
        self._state = record(make_dtype([("integral", "f8")]), integral=integral)
        self._names = (FOLLOWED if self.follow else REPLAYED) if replay is not None else ()
        n = int(round(sc.duration / cosim_step)) + 1 if replay is not None else 1
        self.grid = records(n, REPLAY_ROW, np.nan)  # the replayed rows at t_k = k * cosim_step
        tk = np.arange(n) * cosim_step  # == k * cosim_step for every k, as the callers compute t
        for name in self._names:
            if name in replay:
                self.grid[name] = np.interp(tk, replay["t"], replay[name])
        self._row, self._y = records(1, REPLAY_ROW, np.nan), records(1, DRIVER_OUTPUTS)

    @property
    def integral(self) -> float:
        """[m] the speed controller's integral state."""
        return float(self._state[0]["integral"])

    @property
    def replays_pressure(self) -> bool:
        """Whether outputs() carries a replayed ``awd_pressure_cmd``."""
        return self.replay is not None and "awd_pressure_cmd" in self._names and "awd_pressure_cmd" in self.replay

    def _row_at(self, t: float) -> np.ndarray:
        """The replayed row at ``t`` [s]: the grid row when t = k * dt, else interpolated from the table."""
        k = int(round(t / self.dt))
        if 0 <= k < len(self.grid) and k * self.dt == t:
            return self.grid[k : k + 1]
        for name in self._names:
            if name in self.replay:
                self._row[0][name] = float(np.interp(t, self.replay["t"], self.replay[name]))
        return self._row

    def outputs(self, t: float, vx: float) -> dict[str, float]:
        """throttle [0-1], brake [0-1], steer [rad] (and awd_pressure_cmd [Pa] when it is replayed) at ``t``."""
        driver_outputs(self.params, self._state, self._row_at(t), t, vx, self._y)
        y = self._y[0]
        out = {"throttle": float(y["throttle"]), "brake": float(y["brake"]), "steer": float(y["steer"])}
        if self.replays_pressure:
            out["awd_pressure_cmd"] = float(y["awd_pressure_cmd"])
        return out

    def step(self, t: float, vx: float) -> None:
        driver_step(self.params, self._state, self._row_at(t), vx)
