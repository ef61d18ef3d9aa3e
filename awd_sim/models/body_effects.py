"""Built-in body-wrench effects: forces and moments on the body the chassis adds up (effect plug-in interface).

Each function maps the body's state and the effect's parameters to a wrench (F_x [N], F_y [N], M_z [N*m]) in
the body frame at the CG (REP-103: x forward, y left, z up). The chassis sums every enabled effect's wrench
and books its power -(F_x v_x + F_y v_y + M_z r) as that effect's work (awd_sim.effects, plug-ins).

Both arguments are named records (awd_sim.models.compiled): ``b`` a :data:`BODY_STATE` (``b.vx``, ...), ``p`` the
effect's parameters (``p["drag_coefficient"]``); a wrench is compiled like the rest of the chassis, so it may
use arithmetic, ``math`` and numpy scalars, not Python objects.

The chassis kernel calls them through :func:`apply_wrenches`, which numba resolves at compile time from the
types of the parameter records: each effect's record carries a marker field (awd_sim.effects.Effect.marker), so
every wrench is a static, inlined call, and the compiled chassis is cached per set of effects (a plug-in's
marker hashes its source file, so an edited plug-in is compiled afresh).
"""

from __future__ import annotations

import math

from numba.extending import overload

from awd_sim.models.compiled import kernel, make_dtype

__all__ = ["BODY_STATE", "BODY_STATE_FIELDS", "aero_drag", "rolling_resistance", "road_grade", "apply_wrenches"]

G = 9.80665  # standard gravity [m/s^2]

#: what a body-wrench effect sees at each internal step (SI units, body frame at the CG, REP-103)
BODY_STATE_FIELDS = (
    ("t", "s"),
    ("x", "m, odom"),
    ("y", "m, odom"),
    ("yaw", "rad"),
    ("vx", "m/s"),
    ("vy", "m/s"),
    ("yaw_rate", "rad/s"),
    ("mass", "kg"),
    ("total_load", "N, sum of the wheel loads"),
    ("carrier_speed_front", "rad/s, front differential carrier"),
    ("carrier_speed_rear", "rad/s, rear differential carrier"),
)
BODY_STATE = make_dtype([(name, "f8") for name, _ in BODY_STATE_FIELDS])


@kernel
def aero_drag(b, p) -> tuple[float, float, float]:
    """D_A = 1/2 rho C_d A v_x |v_x| against the motion (seed 000 eq 11)."""
    return -0.5 * p["air_density"] * p["drag_coefficient"] * p["frontal_area"] * b.vx * abs(b.vx), 0.0, 0.0


@kernel
def rolling_resistance(b, p) -> tuple[float, float, float]:
    """R_x = f sum(F_z) tanh(v_x / 0.1 m/s) against the motion (seed 000 eq 10)."""
    return -p["coefficient"] * b.total_load * math.tanh(b.vx / 0.1), 0.0, 0.0


@kernel
def road_grade(b, p) -> tuple[float, float, float]:
    """F_g = -m g sin(theta) along x, uphill positive theta (seed 000 eq 12; the loads' cos(theta) is the
    chassis' wheel-load model)."""
    return -b.mass * G * math.sin(p["grade_angle"]), 0.0, 0.0


def apply_wrenches(b, qs, enabled, out) -> None:
    """Each enabled effect j's contribution into ``out[j]``: (F_x [N], F_y [N], M_z [N*m]) = wrench_j(b, qs[j][0])
    and (T_front [N*m], T_rear [N*m]) = shaft_torque_j(b, qs[j][0]) (zeros for what it does not have); ``qs`` is
    the tuple of the effects' one-element parameter records, in catalogue order. (Python version; compiled code
    uses the overload below, which binds each function statically.)"""
    for j, q in enumerate(qs):
        if enabled[j]:
            eff = _effect_of(q.dtype)
            if eff.wrench is not None:
                out[j, 0], out[j, 1], out[j, 2] = eff.wrench(b, q[0])
            if eff.shaft_torque is not None:
                out[j, 3], out[j, 4] = eff.shaft_torque(b, q[0])


def _effect_of(dtype):
    """The catalogue effect whose parameter record has ``dtype`` (awd_sim.effects.by_marker)."""
    from awd_sim.effects import by_marker  # the catalogue imports this module

    return by_marker(dtype)


@overload(apply_wrenches, inline="always")
def _apply_wrenches_compiled(b, qs, enabled, out):
    scope = {"__name__": __name__}  # the generated impl belongs to this module (numba's cache re-imports it)
    lines = ["def impl(b, qs, enabled, out):"]
    for j, t in enumerate(qs.types):  # static calls: generated lines per effect
        eff = _effect_of(t.dtype)
        lines.append(f"    if enabled[{j}]:")
        if eff.wrench is not None:
            scope[f"wrench_{j}"] = eff.wrench
            lines.append(f"        out[{j}, 0], out[{j}, 1], out[{j}, 2] = wrench_{j}(b, qs[{j}][0])")
        if eff.shaft_torque is not None:
            scope[f"shaft_{j}"] = eff.shaft_torque
            lines.append(f"        out[{j}, 3], out[{j}, 4] = shaft_{j}(b, qs[{j}][0])")
        if eff.wrench is None and eff.shaft_torque is None:
            lines.append("        pass")
    exec("\n".join([*lines, "    return None"]), scope)
    return scope["impl"]
