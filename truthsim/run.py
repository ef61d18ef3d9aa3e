"""Run the truth over a time window and sample it at 100 Hz (true values, no sensor errors)."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from .vehicle import WHEELS, State, TruthSim

LOG_PERIOD = 0.01

# program(t, meas) -> (throttle, brake, steer, awd_pressure_cmd), called every 10 ms
Program = Callable[[float, dict], tuple]


def measurements(sim: TruthSim, s: State) -> dict:
    w = sim.wheel_speeds(s)
    return {
        "vx": s.vx,
        "vy": s.vy,
        "yaw_rate": s.yaw_rate,
        "w": w,
        "front_minus_rear": s.w_carrier_front - s.w_carrier_rear,
        "engine_speed": s.w_engine,
        "gear": s.gear_target,
    }


def simulate(
    sim: TruthSim,
    program: Program,
    t_end: float,
    t_pre: float = 0.0,
    v0: float = 0.0,
    gear0: int = 1,
    p0: float = 0.0,
    state: State | None = None,
) -> dict:
    """Simulate from -t_pre to t_end; return 100 Hz arrays for t >= 0 (t = 0 is the first sample)."""
    dt = sim.dt
    n_sub = int(round(LOG_PERIOD / dt))
    s = state if state is not None else sim.initial_state(v0=v0, gear=gear0, p_awd=p0, t0=-t_pre)
    n_pre = int(round(t_pre / LOG_PERIOD))
    n_log = int(round(t_end / LOG_PERIOD)) + 1
    rec: dict[str, list] = {}
    origin = None
    p = sim.p
    for k in range(-n_pre, n_log):
        t_k = k * LOG_PERIOD
        s.t = t_k  # re-anchor (avoids drift of the summed steps)
        meas = measurements(sim, s)
        thr, brk, steer, pcmd = program(t_k, meas)
        thr = min(max(thr, 0.0), 1.0)
        brk = min(max(brk, 0.0), 1.0)
        pcmd = min(max(pcmd, 0.0), p.coupling.max_pressure)
        sim.tcu(s, thr)
        if k >= 0:
            if origin is None:
                origin = (s.x, s.y, s.yaw)
            _record(rec, sim, s, t_k, thr, brk, steer, pcmd, origin)
        if k == n_log - 1:
            break
        for _ in range(n_sub):
            sim.step(s, thr, brk, steer, pcmd)
    out = {k: np.asarray(v, dtype=float) for k, v in rec.items()}
    out["_final_state"] = s
    return out


def _record(rec, sim: TruthSim, s: State, t, thr, brk, steer, pcmd, origin) -> None:
    last = sim.last
    w = sim.wheel_speeds(s)
    delta = sim.steer_angles(steer)
    vel = sim.wheel_velocities(s, delta)
    x0, y0, yaw0 = origin
    c, sn = math.cos(yaw0), math.sin(yaw0)
    dx, dy = s.x - x0, s.y - y0
    row = {
        "t": t,
        "throttle": thr,
        "brake": brk,
        "steer": steer,
        "awd_pressure_cmd": pcmd,
        "vx": s.vx,
        "vy": s.vy,
        "ax": last.get("ax", 0.0),
        "ay": last.get("ay", 0.0),
        "yaw_rate": s.yaw_rate,
        "x": c * dx + sn * dy,
        "y": -sn * dx + c * dy,
        "yaw": s.yaw - yaw0,
    }
    for n in WHEELS:
        row[f"wheel_speed_{n}"] = w[n]
    for n in WHEELS:
        vr = w[n] * sim.radius[n]
        vl = vel[n][0]
        row[f"wheel_slip_{n}"] = (vr - vl) / max(abs(vr), abs(vl), 0.05)
    row.update(
        {
            "engine_speed": s.w_engine,
            "gear": float(s.gear_target),
            "motor_speed_front": 0.0,
            "motor_speed_rear": 0.0,
            "awd_pressure": s.awd_pressure,
            "awd_torque": last.get("t_pack", 0.0),
            "drive_torque_front": last.get("t_front", 0.0),
            "drive_torque_rear": last.get("t_rear", 0.0),
            # exchange / truth-only (not written to the CSV table)
            "awd_capacity": last.get("capacity", 0.0) * sim.p.coupling.rear_drive_ratio,
            "awd_slip_speed": s.w_carrier_front - s.w_carrier_rear,
            "engine_torque": last.get("t_eng", 0.0),
            "gear_engaged": float(s.gear),
            "shift_active": 0.0 if s.shift_phase == "none" else 1.0,
            "lockup_capacity": s.lockup_capacity,
        }
    )
    for k, v in row.items():
        rec.setdefault(k, []).append(v)
