"""The test set's manoeuvres as replays of generated input tables: step steer, tip-in, coast-down,
accelerate-brake, and the bench's AWD pressure steps."""

from __future__ import annotations

import numpy as np
import pandas as pd

from awd_sim.params import Scenario


def _replay(name: str, duration: float, v0: float, awd: str = "4wd", throttle0: float = 0.1) -> Scenario:
    return Scenario(
        name=name, kind="replay", duration=duration, awd_mode=awd, initial_speed=v0, initial_throttle=throttle0,
        replay_longitudinal="inputs", replay_file="<generated>",
    )  # fmt: skip


def _table(t: np.ndarray, throttle: np.ndarray, steer: np.ndarray, brake: np.ndarray | None = None) -> pd.DataFrame:
    z = np.zeros_like(t)
    return pd.DataFrame(
        {"t": t, "throttle": throttle, "brake": z if brake is None else brake, "steer": steer, "awd_pressure_cmd": z}
    )


def step_steer(duration: float = 8.0, v0: float = 20.0, delta: float = 0.03, t_step: float = 2.0):
    """Step steer (0.15 s ramp to ``delta`` rad at ``t_step``) at a rolling start, throttle held at 0.25."""
    t = np.arange(0.0, duration + 1e-9, 0.01)
    steer = delta * np.clip((t - t_step) / 0.15, 0.0, 1.0)
    return _replay("step_steer", duration, v0, throttle0=0.25), _table(t, np.full_like(t, 0.25), steer)


def tip_in(duration: float = 8.0, v0: float = 8.0, t_step: float = 1.5):
    """Throttle 0.1 -> 0.8 in 0.1 s at ``t_step`` from a rolling start at ``v0`` (driveline shuffle)."""
    t = np.arange(0.0, duration + 1e-9, 0.01)
    thr = 0.1 + 0.7 * np.clip((t - t_step) / 0.1, 0.0, 1.0)
    return _replay("tip_in", duration, v0, throttle0=0.1), _table(t, thr, np.zeros_like(t))


def coast_down(duration: float = 20.0, v0: float = 30.0):
    """Throttle released at ``v0``: the car coasts (drag, rolling resistance, engine braking)."""
    t = np.arange(0.0, duration + 1e-9, 0.01)
    return _replay("coast_down", duration, v0, throttle0=0.0), _table(t, np.zeros_like(t), np.zeros_like(t))


def _pulses(t: np.ndarray, pulses: tuple[tuple[float, float, float], ...], ramp_s: float = 0.2) -> np.ndarray:
    """A pedal of ``(t_on, t_off, level)`` pulses with ``ramp_s`` ramps [0-1]."""
    out = np.zeros_like(t)
    for t_on, t_off, level in pulses:
        out += level * (np.clip((t - t_on) / ramp_s, 0.0, 1.0) - np.clip((t - t_off) / ramp_s, 0.0, 1.0))
    return out


def accelerate_brake(
    duration: float = 8.5,
    v0: float = 12.0,
    throttle: tuple = ((2.0, 5.5, 1.0),),
    brake: tuple = ((0.5, 1.5, 0.52), (6.0, 8.0, 0.52)),
):
    """Front-drive (2WD) rolling start at ``v0``: brake pulses (about -0.6 g) around a full-throttle pulse (about
    +0.3 g), each ``(t_on, t_off, level)`` with 0.2 s ramps. The front axle carries m (g l_r -+ a h) / L: the
    height's share changes sign between driving and braking while the static split's does not, and the open
    coupling lets each braked axle slip as its own load says."""
    t = np.arange(0.0, duration + 1e-9, 0.01)
    thr, brk = _pulses(t, throttle), _pulses(t, brake)
    return _replay("accelerate_brake", duration, v0, awd="2wd", throttle0=0.0), _table(t, thr, np.zeros_like(t), brk)


def pressure_steps(t: np.ndarray) -> np.ndarray:
    """A test-bench AWD pressure command sequence [Pa] (2WD run: the coupling slips at every step)."""
    return np.select([t < 1.5, t < 3.0, t < 4.5, t < 6.0], [0.0, 2e6, 0.6e6, 3e6], 1e6)
