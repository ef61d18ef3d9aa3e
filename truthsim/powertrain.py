"""Engine, torque converter, clutch-pack helpers of the truth (pure functions, SI units)."""

from __future__ import annotations

import math
from bisect import bisect_right


def interp1(x: float, xs: list, ys: list) -> float:
    """Linear interpolation, clamped at the ends."""
    if x <= xs[0]:
        return ys[0]
    if x >= xs[-1]:
        return ys[-1]
    i = bisect_right(xs, x) - 1
    f = (x - xs[i]) / (xs[i + 1] - xs[i])
    return ys[i] + f * (ys[i + 1] - ys[i])


class EngineMap:
    """Bilinear torque map T(w, throttle); rows of map_torque are throttle levels."""

    def __init__(self, eng):
        self.ws = list(eng.map_speed)
        self.ths = list(eng.map_throttle)
        n = len(self.ws)
        flat = list(eng.map_torque)
        self.rows = [flat[i * n : (i + 1) * n] for i in range(len(self.ths))]

    def torque(self, w: float, throttle: float) -> float:
        th = min(max(throttle, 0.0), 1.0)
        ths = self.ths
        j = min(max(bisect_right(ths, th) - 1, 0), len(ths) - 2)
        f = (th - ths[j]) / (ths[j + 1] - ths[j])
        t0 = interp1(w, self.ws, self.rows[j])
        t1 = interp1(w, self.ws, self.rows[j + 1])
        return t0 + f * (t1 - t0)


class Converter:
    """Truth's own converter law.

    Pump drives (SR = w_t / w_p < 1): T_p = s (w_p / K(SR))^2 * taper, T_t = TR(SR) T_p.
    Turbine drives (coasting, SR > 1): the table is mirrored in the inverse speed ratio with the
    turbine as the pumping member and a weaker (multiplied) K factor, torque ratio 1.
    taper = min(1, |1 - SR| / width) brings the torque continuously to zero at the coupling point.
    """

    def __init__(self, conv, capacity_scale: float, taper_width: float, reverse_k: float):
        self.sr = list(conv.speed_ratio)
        self.k = list(conv.capacity_factor)
        self.tr = list(conv.torque_ratio)
        self.scale = capacity_scale
        self.width = taper_width
        self.rev = reverse_k

    def torques(self, wp: float, wt: float) -> tuple[float, float]:
        """(pump torque taken from the engine, turbine torque delivered to the gearbox)."""
        wp = max(wp, 0.0)
        if wt <= wp:
            if wp < 1e-6:
                return 0.0, 0.0
            sr = max(wt / wp, 0.0)
            kf = interp1(sr, self.sr, self.k)
            tp = self.scale * (wp / kf) ** 2 * min(1.0, (1.0 - sr) / self.width)
            return tp, interp1(sr, self.sr, self.tr) * tp
        sr = wp / wt
        kf = interp1(sr, self.sr, self.k) * self.rev
        tq = self.scale * (wt / kf) ** 2 * min(1.0, (1.0 - sr) / self.width)
        return -tq, -tq


def mean_friction_radius(outer_diameter: float, inner_diameter: float) -> float:
    """Uniform-pressure mean friction radius from the diameters (radii ro, ri)."""
    ro, ri = outer_diameter / 2.0, inner_diameter / 2.0
    return 2.0 / 3.0 * (ro**3 - ri**3) / (ro**2 - ri**2)


def pack_capacity(pressure: float, cp, spring_preload: float) -> float:
    """Seed 000 eqs 13-16: T_c = n mu r_m max(0, p A - F_spring), at the pack [N m]."""
    f_axial = max(0.0, pressure * cp.piston_area - spring_preload)
    return (
        cp.n_surfaces * cp.friction_coefficient * f_axial * mean_friction_radius(cp.outer_diameter, cp.inner_diameter)
    )


def smoothstep(x: float) -> float:
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    return x * x * (3.0 - 2.0 * x)


def tanh_sech2(x: float) -> tuple[float, float]:
    t = math.tanh(x)
    return t, 1.0 - t * t
