"""Built-in body-wrench effects: forces and moments on the body the chassis adds up (effect plug-in interface).

Each function maps the body's state and the effect's parameters to a wrench (F_x [N], F_y [N], M_z [N*m]) in
the body frame at the CG (REP-103: x forward, y left, z up). The chassis sums every enabled effect's wrench
and books its power -(F_x v_x + F_y v_y + M_z r) as that effect's work (awd_sim.effects, plug-ins).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

__all__ = ["BodyState", "aero_drag", "rolling_resistance", "road_grade"]

G = 9.80665  # standard gravity [m/s^2]


@dataclass(frozen=True)
class BodyState:
    """What a body-wrench effect sees at each internal step (SI units, body frame at the CG, REP-103)."""

    t: float  # [s]
    x: float  # [m] odom
    y: float  # [m] odom
    yaw: float  # [rad]
    vx: float  # [m/s]
    vy: float  # [m/s]
    yaw_rate: float  # [rad/s]
    mass: float  # [kg]
    total_load: float  # [N] sum of the wheel loads


def aero_drag(b: BodyState, p: Mapping[str, float]) -> tuple[float, float, float]:
    """D_A = 1/2 rho C_d A v_x |v_x| against the motion (seed 000 eq 11)."""
    return -0.5 * p["air_density"] * p["drag_coefficient"] * p["frontal_area"] * b.vx * abs(b.vx), 0.0, 0.0


def rolling_resistance(b: BodyState, p: Mapping[str, float]) -> tuple[float, float, float]:
    """R_x = f sum(F_z) tanh(v_x / 0.1 m/s) against the motion (seed 000 eq 10)."""
    return -p["coefficient"] * b.total_load * math.tanh(b.vx / 0.1), 0.0, 0.0


def road_grade(b: BodyState, p: Mapping[str, float]) -> tuple[float, float, float]:
    """F_g = -m g sin(theta) along x, uphill positive theta (seed 000 eq 12; the loads' cos(theta) is the
    chassis' wheel-load model)."""
    return -b.mass * G * math.sin(p["grade_angle"]), 0.0, 0.0
