"""Tire forces: normalised combined-slip Magic Formula with transient (relaxation) slip.

Slip definitions (REP-103 wheel frame, v_xw forward, v_yw left):

* longitudinal slip ratio  k = (omega r - v_xw) / |v_xw|        (positive when driving; seed 001
  s = 1 - v/(omega r) is the same quantity normalised by omega r instead of v)
* lateral slip             s_y = v_yw / |v_xw| = -tan(alpha)    (alpha the signed slip angle)

Both are relaxed states (Pacejka, *Tire and Vehicle Dynamics*, ch. 7), which is what makes the
standstill start regular (no division by v = 0):

    sigma_x dk'/dt = (omega r - v_xw) - |v_xw| k'
    sigma_y ds'/dt = v_yw - |v_xw| s'

Forces from the relaxed slips, normalised by their peak slips k_M and s_M:

    k_n = k'/k_M,  a_n = s'/s_M,  rho = hypot(k_n, a_n)
    f(rho) = sin(C atan(B rho - E (B rho - atan(B rho)))),  B = tan(pi / (2 C))  -> peak f(1) = 1
    F_x = mu F_z f(rho) k_n / rho,    F_y = -mu_y F_z f(rho) a_n / rho

With ``tire_lateral_saturation`` off, F_y = -C_alpha(F_z) s' (seed 000 eq 7, linear) and F_x uses
k_n alone. With ``tire_slip`` off, F_x = C_k k' without a friction limit (near pure rolling).
The cornering stiffness scales with the load, degressively with the load sensitivity q:
C_alpha(F_z) = C_alpha,static (F_z / F_z0) (1 - q (F_z / F_z0 - 1)) (q = 0: proportional); the lateral peak
slip follows as s_M = mu_y F_z B_y C_y / C_alpha(F_z). The lateral curve may have its own shape (B_y, C_y, E_y).
"""

from __future__ import annotations

import math

from awd_sim.models.compiled import kernel

__all__ = [
    "shape_b",
    "normalized_curve",
    "tire_forces",
    "friction_ellipse_scale",
    "cornering_stiffness",
]


def shape_b(c: float, e: float = 0.0) -> float:
    """B such that the normalised curve peaks at rho = 1 (exact for E = 0, used for all E); parameter-time
    (plain Python: a process that builds a model need not start numba's code generator)."""
    return math.tan(math.pi / (2.0 * c))


@kernel
def normalized_curve(rho: float, b: float, c: float, e: float) -> float:
    """f(rho) = sin(C atan(B rho - E (B rho - atan(B rho)))) for rho >= 0 (peak 1 at rho = 1)."""
    br = b * rho
    return math.sin(c * math.atan(br - e * (br - math.atan(br))))


@kernel
def cornering_stiffness(c_static: float, fz: float, fz0: float, q: float) -> float:
    """C_alpha(F_z) = C_static (F_z/F_z0) (1 - q (F_z/F_z0 - 1)) [N/rad], floored at 5 % of C_static F_z/F_z0."""
    ratio = fz / fz0
    return c_static * ratio * max(1.0 - q * (ratio - 1.0), 0.05)


@kernel
def _curve_and_slope(rho: float, b: float, c: float, e: float) -> tuple[float, float]:
    """(f(rho), df/drho) of the normalised curve at rho >= 0, sharing the arctangents."""
    br = b * rho
    x = br - e * (br - math.atan(br))
    phi = c * math.atan(x)
    return math.sin(phi), math.cos(phi) * c / (1.0 + x * x) * b * (1.0 - e + e / (1.0 + br * br))


@kernel
def tire_forces(
    kappa: float, slip_y: float, fz: float, mu: float, mu_y: float, kappa_peak: float, c_alpha: float,
    b: float, c: float, e: float, slip_limited: bool, lateral_saturation: bool, by: float, cy: float, ey: float,
) -> tuple[float, float, float]:  # fmt: skip
    """(F_x [N], F_y [N], dF_x/dkappa [N per unit slip]) of one tire from relaxed slips ``kappa``, ``slip_y`` [-]
    and load ``fz`` [N].

    ``c_alpha`` is this tire's cornering stiffness at load ``fz`` [N/rad]; (b, c, e) shape the longitudinal
    curve, (by, cy, ey) = (B_y, C_y, E_y) the lateral one. The slope is what the chassis'
    implicit wheel-tyre coupling needs; combined: dF_x/dk_n = mu F_z [f'(rho) (k_n/rho)^2 + f(rho)/rho
    (1 - (k_n/rho)^2)], dk_n/dkappa = 1/k_M, floored at 0 past the peak.
    """
    if fz <= 0.0:
        return 0.0, 0.0, 0.0
    kn = kappa / kappa_peak
    k_lin = mu * fz * b * c / kappa_peak  # slip stiffness at zero slip
    if not slip_limited:
        fy = -c_alpha * slip_y
        if lateral_saturation:
            an = slip_y / (mu_y * fz * by * cy / c_alpha)
            fy = -mu_y * fz * normalized_curve(abs(an), by, cy, ey) * math.copysign(1.0, an) if an else 0.0
        return k_lin * kappa, fy, k_lin
    if not lateral_saturation:
        f, df = _curve_and_slope(abs(kn), b, c, e)
        return mu * fz * math.copysign(f, kn) if kn else 0.0, -c_alpha * slip_y, max(mu * fz * df / kappa_peak, 0.0)
    an = slip_y / (mu_y * fz * by * cy / c_alpha)
    rho = math.sqrt(kn * kn + an * an)  # = hypot to round-off (slips are far from over- and underflow), 3x faster
    if rho < 1e-12:
        return 0.0, 0.0, k_lin
    f, df = _curve_and_slope(rho, b, c, e)
    f_y = f if (by == b and cy == c and ey == e) else normalized_curve(rho, by, cy, ey)
    w = (kn / rho) ** 2
    slope = max(mu * fz * (df * w + f / rho * (1.0 - w)) / kappa_peak, 0.0)
    return mu * fz * f / rho * kn, -mu_y * fz * f_y / rho * an, slope


@kernel
def friction_ellipse_scale(fx: float, fy: float, fx_max: float, fy_max: float) -> float:
    """Factor <= 1 that brings (F_x, F_y) [N] inside the ellipse (F_x/F_x,max)^2 + (F_y/F_y,max)^2 <= 1."""
    if fx_max <= 0.0 or fy_max <= 0.0:
        return 0.0
    q = math.hypot(fx / fx_max, fy / fy_max)
    return 1.0 / q if q > 1.0 else 1.0
