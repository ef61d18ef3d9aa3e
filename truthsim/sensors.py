"""Sensor errors of the logged outputs: seeded Gaussian noise, small biases and scale errors.

Biases and scale errors are drawn once per run from the seed (uniform within +-the listed bound),
noise is white at 100 Hz.  Inputs are logged as commanded (no noise).
"""

from __future__ import annotations

import numpy as np

# signal: (noise sigma, bias bound, scale-error bound)
SENSOR_SPEC = {
    "vx": (0.02, 0.0, 0.002),
    "vy": (0.02, 0.01, 0.0),
    "ax": (0.05, 0.015, 0.005),
    "ay": (0.05, 0.015, 0.005),
    "yaw_rate": (0.002, 0.001, 0.003),
    "x": (0.03, 0.0, 0.0),
    "y": (0.03, 0.0, 0.0),
    "yaw": (0.001, 0.0, 0.0),
    "wheel_speed_fl": (0.05, 0.0, 0.0),
    "wheel_speed_fr": (0.05, 0.0, 0.0),
    "wheel_speed_rl": (0.05, 0.0, 0.0),
    "wheel_speed_rr": (0.05, 0.0, 0.0),
    "wheel_slip_fl": (0.002, 0.0, 0.0),
    "wheel_slip_fr": (0.002, 0.0, 0.0),
    "wheel_slip_rl": (0.002, 0.0, 0.0),
    "wheel_slip_rr": (0.002, 0.0, 0.0),
    "engine_speed": (0.5, 0.0, 0.002),
    "awd_pressure": (5000.0, 2000.0, 0.005),
    "awd_torque": (5.0, 0.0, 0.02),
    "drive_torque_front": (8.0, 0.0, 0.02),
    "drive_torque_rear": (8.0, 0.0, 0.02),
}


def apply_sensors(true: dict, seed: int, enabled: bool = True) -> dict:
    out = {k: np.array(v, copy=True) for k, v in true.items() if isinstance(v, np.ndarray)}
    if not enabled:
        return out
    rng = np.random.default_rng(seed)
    for name, (sig, bias_b, scale_b) in SENSOR_SPEC.items():
        if name not in out:
            continue
        bias = rng.uniform(-bias_b, bias_b)
        scale = 1.0 + rng.uniform(-scale_b, scale_b)
        out[name] = out[name] * scale + bias + rng.normal(0.0, sig, out[name].shape)
    return out
