"""Truth tyre: Magic Formula with the truth's own shape constants, normalised-slip combination.

Own choices (deliberately not the datasheet's shape/curvature factors):
  * longitudinal C = 1.65, E = -0.2; B solved so that the peak sits at the datasheet's slip_at_peak;
  * lateral C = 1.45, E = -0.3; B from the datasheet's axle cornering stiffness (BCD = C_alpha);
  * peak friction falls with load (mu = mu0 (1 - k (Fz/Fz0 - 1))), cornering stiffness grows with
    load as (Fz/Fz_static)^0.75 (so an axle loses stiffness under lateral load transfer);
  * combined slip by normalised slip: s = |(kappa/kappa_p, alpha/alpha_p)|, the pure curves are
    evaluated at s times the peak slip and the resultant is split along the normalised slip vector.
"""

from __future__ import annotations

import math

from scipy.optimize import brentq


def peak_x(shape: float, curv: float) -> float:
    """x = B*slip at which C*atan(x - E(x - atan x)) = pi/2."""
    target = math.tan(math.pi / (2.0 * shape))
    return brentq(lambda x: x - curv * (x - math.atan(x)) - target, 1e-6, 100.0)


def mf(x: float, shape: float, curv: float) -> float:
    """sin(C atan(x - E(x - atan x))) for x = B*slip (normalised force, peak 1)."""
    return math.sin(shape * math.atan(x - curv * (x - math.atan(x))))


class TyreModel:
    """Per-wheel force law.  Forces in the wheel frame (x along the wheel, y left)."""

    def __init__(self, p, fz_static: dict):
        t, x = p.tire, p.extras
        self.Cx, self.Ex = x.mf_shape_long, x.mf_curv_long
        self.Cy, self.Ey = x.mf_shape_lat, x.mf_curv_lat
        self.xpx = peak_x(self.Cx, self.Ex)
        self.xpy = peak_x(self.Cy, self.Ey)
        self.kappa_p = t.slip_at_peak
        self.Bx = self.xpx / t.slip_at_peak
        self.mu0 = t.peak_friction * x.road_friction
        self.mu_scale_lat = p.effects.lateral_friction_scale
        self.k_mu = x.load_sens_mu
        self.e_ca = x.load_sens_calpha
        self.fz_nom = p.body.mass * 9.81 / 4.0
        self.fz_static = dict(fz_static)
        self.ca_static = {
            "fl": t.cornering_stiffness_front / 2.0,
            "fr": t.cornering_stiffness_front / 2.0,
            "rl": t.cornering_stiffness_rear / 2.0,
            "rr": t.cornering_stiffness_rear / 2.0,
        }
        self.stiff_factor = {"fl": 1.0, "fr": 1.0, "rl": 1.0, "rr": 1.0}

    def mu(self, fz: float) -> float:
        return self.mu0 * max(0.3, 1.0 - self.k_mu * (fz / self.fz_nom - 1.0))

    def slip_stiffness(self, name: str, fz: float) -> float:
        """dFx/dkappa at zero slip [N]."""
        return self.Bx * self.Cx * self.mu(fz) * fz * self.stiff_factor[name]

    def cornering_stiffness(self, name: str, fz: float) -> float:
        """dFy/dalpha at zero slip [N/rad]."""
        q = max(fz, 1.0) / self.fz_static[name]
        return self.ca_static[name] * q**self.e_ca * self.stiff_factor[name]

    def forces(self, name: str, kappa: float, alpha: float, fz: float) -> tuple[float, float]:
        if fz <= 0.0:
            return 0.0, 0.0
        mu = self.mu(fz)
        dx = mu * fz
        dy = mu * self.mu_scale_lat * fz
        bx = self.Bx * self.stiff_factor[name]
        kp = self.xpx / bx
        by = self.cornering_stiffness(name, fz) / (self.Cy * dy)
        ap = self.xpy / by
        sx = kappa / kp
        sy = alpha / ap
        s = math.hypot(sx, sy)
        if s < 1e-9:
            return bx * self.Cx * dx * kappa, by * self.Cy * dy * alpha
        fx0 = dx * mf(self.xpx * s, self.Cx, self.Ex)
        fy0 = dy * mf(self.xpy * s, self.Cy, self.Ey)
        return fx0 * sx / s, fy0 * sy / s
