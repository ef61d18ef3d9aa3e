"""Chassis: two-track body, four wheels, open differentials and the AWD clutch pack.

Body (REP-103, body frame at the CG, planar):

    m (dv_x/dt - v_y r) = sum F_x,body - D_A - R_x - m g sin(theta)      (seed 000 eqs 9-12)
    m (dv_y/dt + v_x r) = sum F_y,body
    I_z dr/dt           = sum (x_i F_y,body,i - y_i F_x,body,i)

with F_x = F_xf + F_xr (eq 9), R_x = R_xf + R_xr (eq 10), D_A = 1/2 rho C_d A V^2 (eq 11). In a steady turn at
low lateral acceleration it reduces to the bicycle model of seed 000: F_yf = W_f V^2 / (g R) (eq 6),
alpha = F_y / C_alpha (eq 7), delta = L/R + alpha_f - alpha_r (eq 8 in rad; the seed prints '+ alpha_r',
which holds for a rear slip angle counted with the opposite sign; tests/test_vehicle_physics.py checks eq 8).

Wheel loads (effect ``load_transfer``; seed 001): F_zf = m/L (g l_r - h a_x), F_zr = m/L (g l_f + h a_x),
each wheel changed by m a_y h / track times the axle's roll-stiffness share (the roll moment balances
m a_y h). The accelerations are those of the previous internal step (a one-step lag of the algebraic
loop), optionally lagged further by the body's pitch / roll time constants (first order).

Wheels (seed 001 / seed 000 eq 4): J dw/dt = T_t - F_x r - T_b. The open differential gives both
wheels of an axle the same torque; the powertrain's inertia J_pt (reflected to the carrier, see
awd_sim.models.powertrain_ice) is added to the carrier: the carrier (mean wheel) speed obeys
(2 J + J_pt) dw_c/dt = T_in - sum(F_x r + T_b), and each wheel gets (T_in - J_pt dw_c/dt)/2.
With ``driveline_compliance`` the carrier is its own body linked to the wheels by a torsional spring.

Clutch pack (seed 000 §3): the front carrier drives the rear carrier through a multi-plate clutch of
capacity T_cap (from the awd_module). It is the friction element of awd_sim.models.friction: with
T_free = (J_r (T_f - R_f) - J_f (T_r - R_r)) / (J_f + J_r), the torque that keeps both carriers at one speed,
T_c = clip(T_free + J_eff s / h, -T_cap, T_cap), J_eff = J_f J_r / (J_f + J_r), s = w_cf - w_cr: never more than
the capacity, sticking whenever it can, break-away signed by T_free; its work is booked exactly.

Brakes: the same friction element between each wheel and the ground (slip = wheel speed), so a braked wheel at
standstill is held without chatter.

Body wrenches: aero drag, rolling resistance, grade and any plug-in effect add (F_x, F_y, M_z) at the CG
(awd_sim.effects, awd_sim.models.body_effects); their work is booked per effect.

Integration: fixed internal step h, semi-implicit Euler (speeds first, then positions); relaxed tire slips are
integrated exactly over h for frozen contact velocities (awd_sim.models.tire). The stiff couplings are
linearly implicit: the wheel-tyre slip (F_x at the end-of-step slip through dF_x/dkappa, the same force on
wheel and body), the friction elements, the half-shaft spring-damper (backward Euler on the twist) and the
powertrain's published slope D = dT/dw (carrier inertia J - h D). The powertrain torque is applied about the
carrier speed both sides extrapolate (carrier_predictor), which makes the exchange second order.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import NamedTuple

from awd_sim.effects import CATALOGUE
from awd_sim.models.body_effects import BodyState
from awd_sim.models.exchange import predicted_acceleration
from awd_sim.models.friction import friction_torque, stuck
from awd_sim.models.tire import (
    cornering_stiffness,
    friction_ellipse_scale,
    shape_b,
    tire_forces,
)
from awd_sim.params import Vehicle

__all__ = [
    "WHEELS",
    "carrier_speeds",
    "carrier_predictor",
    "ChassisState",
    "ChassisInputs",
    "Energy",
    "ChassisModel",
    "NonFiniteStateError",
    "StateBoundsError",
    "RUNAWAY_LIMITS",
    "G",
]

G = 9.80665  # standard gravity [m/s^2]
WHEELS = ("fl", "fr", "rl", "rr")
RELAXATION_FLOOR = 0.02  # [m] relaxation length used when the effect tire_relaxation is off
LOW_SPEED = 2.0  # [m/s] below this the wheel-tire mode gets extra damping


def carrier_speeds(wheel_speeds) -> tuple:
    """(front, rear) differential-carrier speeds [rad/s] of open differentials: the mean of each axle's wheels
    (``wheel_speeds`` ordered as WHEELS; floats or numpy arrays)."""
    w = wheel_speeds
    return 0.5 * (w[0] + w[1]), 0.5 * (w[2] + w[3])


def carrier_predictor(history: tuple[float, ...], current: float, dt: float) -> float:
    """Carrier acceleration [rad/s^2] predicted from the last (up to two) exchanges' carrier speeds ``history``
    and the ``current`` one (awd_sim.models.exchange.predicted_acceleration)."""
    n = len(history)
    older = history[-2] if n >= 2 else 0.0
    old = history[-1] if n >= 1 else 0.0
    return predicted_acceleration(min(n, 2), older, old, current, dt)


class NonFiniteStateError(FloatingPointError):
    """The chassis state turned NaN or infinite; the message names the time and the state."""


class StateBoundsError(NonFiniteStateError):
    """The chassis state left the physically possible range (a diverged run); names time, state and bound."""


#: |value| beyond which a state is a numerical runaway, not a vehicle: SI units (m/s, rad/s, m/s^2)
RUNAWAY_LIMITS = {"vx": 150.0, "vy": 60.0, "yaw_rate": 15.0, "ax": 150.0, "ay": 150.0, "wheel_surface_speed": 250.0}


@dataclass
class ChassisState:
    """Named chassis states; per-wheel lists are ordered as WHEELS = (fl, fr, rl, rr)."""

    x: float = 0.0  # [m] odom
    y: float = 0.0  # [m] odom
    yaw: float = 0.0  # [rad]
    vx: float = 0.0  # [m/s] body
    vy: float = 0.0  # [m/s] body
    yaw_rate: float = 0.0  # [rad/s]
    wheel_speed: list[float] = field(default_factory=lambda: [0.0] * 4)  # [rad/s]
    kappa: list[float] = field(default_factory=lambda: [0.0] * 4)  # relaxed longitudinal slip [-]
    slip_y: list[float] = field(default_factory=lambda: [0.0] * 4)  # relaxed lateral slip v_yw/|v_xw| [-]
    carrier_speed: list[float] = field(default_factory=lambda: [0.0] * 2)  # [rad/s] front, rear (compliance)
    shaft_twist: list[float] = field(default_factory=lambda: [0.0] * 2)  # [rad] front, rear (compliance)
    coupling_locked: bool = False
    ax: float = 0.0  # [m/s^2] body acceleration of the last internal step
    ay: float = 0.0  # [m/s^2]
    ax_load: float = 0.0  # [m/s^2] a_x the wheel loads follow (lagged by the pitch time constant)
    ay_load: float = 0.0  # [m/s^2] a_y the wheel loads follow (lagged by the roll time constant)
    t: float = 0.0  # [s]


@dataclass
class ChassisInputs:
    """Inputs held over one co-simulation step."""

    steer: float = 0.0  # [rad] front road-wheel angle
    brake: float = 0.0  # [0-1]
    powertrain_torque_front: float = 0.0  # [N*m] at the front carrier
    powertrain_torque_rear: float = 0.0  # [N*m] at the rear carrier
    driveline_inertia_front: float = 0.0  # [kg*m^2]
    driveline_inertia_rear: float = 0.0  # [kg*m^2]
    driveline_damping_front: float = 0.0  # [N*m*s/rad] dT/d(omega) of powertrain_torque_front, <= 0
    driveline_damping_rear: float = 0.0  # [N*m*s/rad] dT/d(omega) of powertrain_torque_rear, <= 0
    awd_capacity: float = 0.0  # [N*m]

    @classmethod
    def from_signals(cls, values: Mapping[str, float]) -> ChassisInputs:
        """The inputs from a mapping of signal names (the field names are the canonical signal names)."""
        return cls(**{f.name: values[f.name] for f in fields(cls)})


@dataclass
class Energy:
    """Energy bookkeeping over a run [J] (for the power-balance check)."""

    drive: float = 0.0  # work of the powertrain torques on the carriers
    #: per body-wrench effect, the work it takes out of the motion (aero_drag, rolling_resistance, road_grade =
    #: potential energy gained, plug-ins; negative for an effect that drives the car, e.g. a tail wind)
    effects: dict[str, float] = field(default_factory=dict)
    tire_long: float = 0.0  # F_x * slip velocity (incl. low-speed damping)
    tire_lat: float = 0.0  # -F_y * lateral contact velocity
    clutch: float = 0.0  # T_c * slip speed
    brake: float = 0.0
    shaft_damping: float = 0.0

    def dissipated(self) -> float:
        return (
            sum(self.effects.values()) + self.tire_long + self.tire_lat + self.clutch + self.brake + self.shaft_damping
        )


class Driveline(NamedTuple):
    """One substep's driveline solution (see ChassisModel._driveline)."""

    alpha_w: list[float]  # [rad/s^2] wheel accelerations
    alpha_c: tuple[float, float]  # [rad/s^2] front, rear carrier accelerations
    tc: float  # [N*m] pack torque, front -> rear
    tb: list[float]  # [N*m] brake torques
    slip: float  # [rad/s] pack slip at the start of the substep
    speeds: tuple[float, float]  # [rad/s] front, rear carrier speeds at the start of the substep
    t_in: tuple[float, float]  # [N*m] torque delivered to each carrier (powertrain -/+ pack)


class ChassisModel:
    """The ``chassis`` node's model. ``outputs()`` depends on the state only (no feedthrough)."""

    def __init__(self, vehicle: Vehicle, cosim_step: float, internal_step: float, initial_speed: float = 0.0):
        self.v = vehicle
        b, w, t = vehicle.body, vehicle.wheels, vehicle.tire
        self.dt, self.n_sub = cosim_step, max(1, int(round(cosim_step / internal_step)))
        self.h = cosim_step / self.n_sub
        self.m, self.iz, self.L, self.lf = b.mass, b.yaw_inertia, b.wheelbase, b.cg_to_front_axle
        self.lr = b.wheelbase - b.cg_to_front_axle
        self.r, self.jw = w.radius, w.inertia
        self.pos_x = (self.lf, self.lf, -self.lr, -self.lr)
        self.pos_y = (0.5 * b.track_front, -0.5 * b.track_front, 0.5 * b.track_rear, -0.5 * b.track_rear)
        self.tb_max = (w.brake_torque_max_front,) * 2 + (w.brake_torque_max_rear,) * 2
        self.mu = t.peak_friction
        self.b_shape, self.c_shape, self.e_shape = shape_b(t.shape_factor), t.shape_factor, t.curvature_factor
        self.k_peak = t.slip_at_peak
        c_y = t.shape_factor_lateral or t.shape_factor
        e_y = t.curvature_factor_lateral if t.shape_factor_lateral else t.curvature_factor
        self.lateral_shape = (shape_b(c_y), c_y, e_y)
        self.q_load = t.cornering_stiffness_load_sensitivity
        self.zeta_y = t.lateral_low_speed_damping_ratio
        on = vehicle.on
        self.slip_limited = on("tire_slip")
        self.lat_sat = on("tire_lateral_saturation")
        self.mu_y = self.mu * (
            vehicle.value("tire_lateral_saturation", "lateral_friction_scale") if self.lat_sat else 1
        )
        relax = on("tire_relaxation")
        self.sigma_x = vehicle.value("tire_relaxation", "relaxation_length_long") if relax else RELAXATION_FLOOR
        self.sigma_y = vehicle.value("tire_relaxation", "relaxation_length_lat") if relax else RELAXATION_FLOOR
        theta = vehicle.value("road_grade", "grade_angle") if on("road_grade") else 0.0
        self.g_cos = G * math.cos(theta)  # the grade's force is a body wrench; its cos(theta) acts on the loads
        # body-wrench effects (built-in and plug-ins), each with its own parameters: (name, wrench, values)
        self.wrenches = [
            (name, eff.wrench, dict(vehicle.effects[name].values))
            for name, eff in CATALOGUE.items()
            if eff.wrench is not None and name in vehicle.effects and on(name)
        ]
        self.load_transfer = on("load_transfer")
        self.compliance = on("driveline_compliance")
        self.k_shaft = vehicle.value("driveline_compliance", "stiffness")
        self.c_shaft = vehicle.value("driveline_compliance", "damping")
        self.h_cg, self.share_f = b.cg_height, b.roll_stiffness_share_front
        # per-substep gains of the load-transfer lags: exact first order, 1 = quasi-static (one-step lag)
        self.pitch_gain = -math.expm1(-self.h / b.pitch_time_constant) if b.pitch_time_constant > 0 else 1.0
        self.roll_gain = -math.expm1(-self.h / b.roll_time_constant) if b.roll_time_constant > 0 else 1.0
        # static cornering stiffness per tire and static loads
        fz_f, fz_r = 0.5 * self.m * G * self.lr / self.L, 0.5 * self.m * G * self.lf / self.L
        self.fz_static = (fz_f, fz_f, fz_r, fz_r)
        self.calpha_static = (  # [N/rad] per tire at its static load
            0.5 * t.cornering_stiffness_front,
            0.5 * t.cornering_stiffness_front,
            0.5 * t.cornering_stiffness_rear,
            0.5 * t.cornering_stiffness_rear,
        )
        self.zeta = t.low_speed_damping_ratio
        self.state = ChassisState(vx=initial_speed, wheel_speed=[initial_speed / self.r] * 4)
        self.state.carrier_speed = [initial_speed / self.r] * 2
        self.energy = Energy()
        self.pack_ratio = vehicle.coupling.rear_drive_ratio if vehicle.coupling else 1.0
        self.steer = 0.0  # [rad] steer of the last step, for the reported slip ratios
        self._trig_steer, self._trig_cs = 0.0, (1.0, 0.0)
        self.coupling_torque = 0.0  # [N*m] front -> rear, mean over the last co-simulation step
        self.axle_torque = [0.0, 0.0]  # [N*m] delivered to the front / rear carrier, mean over the last step
        self._carrier_speed_at_exchange = (initial_speed / self.r, initial_speed / self.r)  # [rad/s]
        self._carrier_speed_history: tuple = ()  # [rad/s] (front, rear) at the last two exchanges
        self._carrier_accel_predicted = (0.0, 0.0)  # [rad/s^2] see carrier_predictor
        self._t_exchange = 0.0  # [s] time of the last exchange
        self.wheel_speed_limit = RUNAWAY_LIMITS["wheel_surface_speed"] / self.r  # [rad/s]

    # ------------------------------------------------------------------------------------------
    def wheel_loads(self, ax: float, ay: float) -> list[float]:
        """F_z per wheel [N] for body accelerations ``ax``, ``ay`` [m/s^2], never negative.

        Longitudinal (seed 001): F_zf = m/L (g l_r - h a_x), split equally left/right. Lateral: each axle
        carries its roll-stiffness share of the roll moment m a_y h, dF_z = m a_y h share / track per wheel, so
        sum(y_i F_z,i) = -m a_y h and sum(x_i F_z,i) = -m a_x h (statics; tests/test_wheel_loads.py).
        """
        m, g_cos = self.m, self.g_cos
        fz_f, fz_r = 0.5 * m * g_cos * self.lr / self.L, 0.5 * m * g_cos * self.lf / self.L
        if not self.load_transfer:
            return [fz_f, fz_f, fz_r, fz_r]
        d_long = 0.5 * m * ax * self.h_cg / self.L
        d_lat_f = m * ay * self.h_cg / self.v.body.track_front * self.share_f
        d_lat_r = m * ay * self.h_cg / self.v.body.track_rear * (1.0 - self.share_f)
        return [
            max(fz_f - d_long - d_lat_f, 0.0),
            max(fz_f - d_long + d_lat_f, 0.0),
            max(fz_r + d_long - d_lat_r, 0.0),
            max(fz_r + d_long + d_lat_r, 0.0),
        ]

    def _trig(self, steer: float) -> tuple[float, float]:
        if steer != self._trig_steer:
            self._trig_steer, self._trig_cs = steer, (math.cos(steer), math.sin(steer))
        return self._trig_cs

    def contact_velocities(self, st: ChassisState, steer: float) -> tuple[list[float], list[float]]:
        """Wheel-frame contact-point velocities (v_xw, v_yw) [m/s] of the four wheels."""
        cd, sd = self._trig(steer)
        r, vx0, vy0 = st.yaw_rate, st.vx, st.vy
        px, py = self.pos_x, self.pos_y
        vx_l, vx_r = vx0 - r * py[0], vx0 - r * py[1]
        vy_f, vy_r = vy0 + r * px[0], vy0 + r * px[2]
        return (
            [vx_l * cd + vy_f * sd, vx_r * cd + vy_f * sd, vx0 - r * py[2], vx0 - r * py[3]],
            [-vx_l * sd + vy_f * cd, -vx_r * sd + vy_f * cd, vy_r, vy_r],
        )

    def forces(self, st: ChassisState, steer: float):
        """Tire forces in the wheel frame and loads: (fx, fy, fz, vxw, vyw) per wheel [N, m/s]."""
        return self._tire_state(st, steer)[:5]

    def _tire_state(self, st: ChassisState, steer: float):
        """forces() plus, per wheel, dF_x/dkappa [N] and the low-speed damping dF_x/d(omega r) [N*s/m]."""
        fz = self.wheel_loads(st.ax_load, st.ay_load)
        vxw, vyw = self.contact_velocities(st, steer)
        fx, fy, slope, damp = [0.0] * 4, [0.0] * 4, [0.0] * 4, [0.0] * 4
        for i in range(4):
            if fz[i] <= 0.0:
                continue
            c_alpha = cornering_stiffness(self.calpha_static[i], fz[i], self.fz_static[i], self.q_load)
            args = (
                st.kappa[i], st.slip_y[i], fz[i], self.mu, self.mu_y, self.k_peak, c_alpha,
                self.b_shape, self.c_shape, self.e_shape, self.slip_limited, self.lat_sat, self.lateral_shape,
            )  # fmt: skip
            fxi, fyi, slope[i] = tire_forces(*args)
            speed = abs(vxw[i])
            if speed < LOW_SPEED and (self.zeta > 0.0 or self.zeta_y > 0.0):
                fxi, fyi, damp[i], scale = self._low_speed_damping(
                    fxi, fyi, fz[i], c_alpha, speed, st.wheel_speed[i], vxw[i], vyw[i]
                )
                slope[i] *= scale
            fx[i], fy[i] = fxi, fyi
        return fx, fy, fz, vxw, vyw, slope, damp

    def _low_speed_damping(self, fx, fy, fz, c_alpha, speed, omega, vxw, vyw):
        """Damping of the wheel-tire spin mode and the lateral tire mode, fading out at LOW_SPEED.

        d_x = 2 zeta omega_n J / r^2 with omega_n^2 = r^2 C_k / (J sigma_x); d_y = 2 zeta_y omega_y m_i with
        omega_y^2 = C_alpha / (sigma_y m_i), m_i = F_z / g. The sum stays inside the friction ellipse
        (mu F_z, mu_y F_z), so the damping never lets a tire exceed its friction.
        Returns (F_x [N], F_y [N], dF_x/d(omega r) [N*s/m], ellipse scale [-]).
        """
        fade = 1.0 - speed / LOW_SPEED
        d_x = 0.0
        if self.zeta > 0.0:
            c_k = self.mu * fz * self.b_shape * self.c_shape / self.k_peak
            omega_n = math.sqrt(self.r * self.r * c_k / (self.jw * self.sigma_x))
            d_x = 2.0 * self.zeta * omega_n * self.jw / (self.r * self.r) * fade
            fx += d_x * (omega * self.r - vxw)
        if self.zeta_y > 0.0:
            m_i = fz / G
            fy -= 2.0 * self.zeta_y * math.sqrt(c_alpha * m_i / self.sigma_y) * fade * vyw
        if not self.slip_limited:
            return fx, fy, d_x, 1.0
        k = friction_ellipse_scale(fx, fy, self.mu * fz, self.mu_y * fz if self.lat_sat else math.inf)
        return fx * k, fy * k, d_x * k, k

    def effect_wrenches(self, st: ChassisState, fz) -> list[tuple[str, float, float, float]]:
        """(name, F_x [N], F_y [N], M_z [N*m]) of every enabled body-wrench effect, body frame at the CG."""
        if not self.wrenches:
            return []
        b = BodyState(st.t, st.x, st.y, st.yaw, st.vx, st.vy, st.yaw_rate, self.m, sum(fz))
        return [(name, *fn(b, values)) for name, fn, values in self.wrenches]

    def body_accelerations(self, st: ChassisState, u: ChassisInputs, fx, fy, wrenches) -> tuple[float, float, float]:
        """(a_x, a_y, dr/dt): body-frame accelerations [m/s^2] and yaw acceleration [rad/s^2] from the tyre
        forces and the effects' wrenches."""
        cd, sd = self._trig(u.steer)
        fxb = fyb = mz = 0.0
        for i in range(4):
            if i < 2:
                bx, by = fx[i] * cd - fy[i] * sd, fx[i] * sd + fy[i] * cd
            else:
                bx, by = fx[i], fy[i]
            fxb += bx
            fyb += by
            mz += self.pos_x[i] * by - self.pos_y[i] * bx
        for _, ex, ey, em in wrenches:
            fxb, fyb, mz = fxb + ex, fyb + ey, mz + em
        return fxb / self.m, fyb / self.m, mz / self.iz

    # ------------------------------------------------------------------------------------------
    def _brake_torques(self, st: ChassisState, u: ChassisInputs, fx: list[float], jw: list[float]) -> list[float]:
        """Brake torque per wheel [N*m]: the friction element between wheel and ground (slip = wheel speed)."""
        if u.brake <= 0.0:
            return [0.0] * 4
        drive = (0.5 * u.powertrain_torque_front, 0.5 * u.powertrain_torque_rear)
        return [
            friction_torque(drive[i // 2] - self.r * fx[i], st.wheel_speed[i], jw[i], self.h, u.brake * self.tb_max[i])
            for i in range(4)
        ]

    def _carrier_torques(self, u: ChassisInputs, speeds: tuple[float, float]) -> tuple[float, float]:
        """Powertrain torque at each carrier at the start of the substep [N*m]: T0 + D (omega - omega_0)."""
        w0, a = self._carrier_speed_at_exchange, self._carrier_accel_predicted
        tau = self.state.t - self._t_exchange + 0.5 * self.h  # mid-substep, as the powertrain evaluates it
        return (
            u.powertrain_torque_front + u.driveline_damping_front * (speeds[0] - w0[0] - a[0] * tau),
            u.powertrain_torque_rear + u.driveline_damping_rear * (speeds[1] - w0[1] - a[1] * tau),
        )

    def _driveline(self, st: ChassisState, u: ChassisInputs, fx: list[float], jw: list[float]) -> Driveline:
        """Wheel and carrier accelerations, the pack torque (friction element) and the brake torques.

        Implicit in the three stiff couplings: the pack (friction element), the powertrain's speed slope D
        (carrier inertia J - h D) and, with ``driveline_compliance``, the half-shaft spring-damper (backward
        Euler on the carrier-wheel twist), so no value of k, c, D or J makes the step unstable. ``fx`` [N] and
        ``jw`` [kg*m^2] are each wheel's tire force and inertia of the implicit wheel-tire coupling (substep);
        an open differential's two wheels act on its carrier as inertia 4/(1/J_1 + 1/J_2) against the load
        2 (L_1/J_1 + L_2/J_2)/(1/J_1 + 1/J_2) (equal torque to both wheels).
        """
        h = self.h
        tb = self._brake_torques(st, u, fx, jw)
        load = [self.r * fx[i] + tb[i] for i in range(4)]
        inv = [1.0 / j for j in jw]
        s_ax = (inv[0] + inv[1], inv[2] + inv[3])
        j_pair = (4.0 / s_ax[0], 4.0 / s_ax[1])
        res = tuple(2.0 * (load[2 * a] * inv[2 * a] + load[2 * a + 1] * inv[2 * a + 1]) / s_ax[a] for a in range(2))
        damping = (min(u.driveline_damping_front, 0.0), min(u.driveline_damping_rear, 0.0))
        jp = (u.driveline_inertia_front, u.driveline_inertia_rear)
        if self.compliance:
            speeds = (st.carrier_speed[0], st.carrier_speed[1])
            j_c = tuple(max(jp[a], 1e-3) - h * damping[a] for a in range(2))
        else:
            speeds = carrier_speeds(st.wheel_speed)
            j_c = tuple(j_pair[a] + jp[a] - h * damping[a] for a in range(2))
        t_pt = self._carrier_torques(u, speeds)
        # carrier a's net torque is e0[a] + sign[a] * (1 - b[a]) * T_c (sign -1 front, +1 rear)
        if self.compliance:
            w_mean = carrier_speeds(st.wheel_speed)
            cc = self.c_shaft + h * self.k_shaft
            shaft0, b = [0.0, 0.0], [0.0, 0.0]
            for a in range(2):
                den = 1.0 + h * cc * (1.0 / j_c[a] + 1.0 / j_pair[a])
                rel = st.carrier_speed[a] - w_mean[a]
                shaft0[a] = (
                    self.k_shaft * st.shaft_twist[a] + cc * (rel + h * t_pt[a] / j_c[a] + h * res[a] / j_pair[a])
                ) / den
                b[a] = h * cc / (j_c[a] * den)
            e0 = (t_pt[0] - shaft0[0], t_pt[1] - shaft0[1])
        else:
            b, e0 = [0.0, 0.0], (t_pt[0] - res[0], t_pt[1] - res[1])
        inv_eff = (1.0 - b[0]) / j_c[0] + (1.0 - b[1]) / j_c[1]
        j_eff = 1.0 / inv_eff
        t_free = j_eff * (e0[0] / j_c[0] - e0[1] / j_c[1])
        slip = speeds[0] - speeds[1]
        cap = max(u.awd_capacity, 0.0)
        tc = friction_torque(t_free, slip, j_eff, h, cap)
        st.coupling_locked = stuck(t_free, slip, j_eff, h, cap)
        alpha_c = ((e0[0] - (1.0 - b[0]) * tc) / j_c[0], (e0[1] + (1.0 - b[1]) * tc) / j_c[1])
        t_in = (t_pt[0] + h * damping[0] * alpha_c[0] - tc, t_pt[1] + h * damping[1] * alpha_c[1] + tc)
        alpha_w = [0.0] * 4
        if self.compliance:
            shaft = (shaft0[0] - b[0] * tc, shaft0[1] + b[1] * tc)
            for i in range(4):
                alpha_w[i] = (0.5 * shaft[i // 2] - load[i]) / jw[i]
        else:
            for i in range(4):
                a = i // 2
                alpha_w[i] = (0.5 * (t_in[a] - jp[a] * alpha_c[a]) - load[i]) / jw[i]
        return Driveline(alpha_w, alpha_c, tc, tb, slip, speeds, t_in)

    def _implicit_tire(self, st: ChassisState, steer: float, fx, vxw, slope, damp):
        """Linearly implicit wheel-tire coupling over one substep (stable for any relaxation length).

        F_x,new = F_x + C dk_0 + (C g + d) r h alpha_w, with C = dF_x/dkappa, d the low-speed damping and
        dk_0 = kappa (e - 1) + (omega r - v - h a_xw) g the relaxed slip's change without the wheel's own
        acceleration (g = (1 - e)/|v|, e = exp(-|v| h/sigma_x); a_xw the contact point's acceleration of the
        last substep, so a steadily accelerating car has no bias). Returns (F_x + C dk_0 [N],
        dF_x/dalpha_w [N*s^2], wheel inertia J + r dF_x/dalpha_w [kg*m^2])."""
        h, r = self.h, self.r
        cd, sd = self._trig(steer)
        a_front = st.ax * cd + st.ay * sd
        f0, dfda, jw = [0.0] * 4, [0.0] * 4, [0.0] * 4
        for i in range(4):
            speed = abs(vxw[i])
            a = speed * h / self.sigma_x
            if a < 1e-9:
                e, g = 1.0, h / self.sigma_x
            else:
                e, g = math.exp(-a), -math.expm1(-a) / speed
            a_xw = a_front if i < 2 else st.ax
            dk0 = st.kappa[i] * (e - 1.0) + (st.wheel_speed[i] * r - vxw[i] - h * a_xw) * g
            f0[i] = fx[i] + slope[i] * dk0
            dfda[i] = (slope[i] * g + damp[i]) * r * h
            jw[i] = self.jw + r * dfda[i]
        return f0, dfda, jw

    def _clip_fx(self, fx: float, fy: float, fz: float) -> float:
        """F_x [N] limited to what the friction ellipse leaves beside F_y (slip-limited tire only)."""
        if not self.slip_limited or fz <= 0.0:
            return fx if fz > 0.0 else 0.0
        fy_max = self.mu_y * fz if self.lat_sat else math.inf
        lim = self.mu * fz * math.sqrt(max(1.0 - (fy / fy_max) ** 2, 0.0))
        return max(-lim, min(lim, fx))

    # ------------------------------------------------------------------------------------------
    def substep(self, u: ChassisInputs) -> tuple[float, float, float]:
        """One internal step of length h; returns (coupling torque, front and rear carrier torque) [N*m]."""
        st, h, r = self.state, self.h, self.r
        fx, fy, fz, vxw, vyw, slope, damp = self._tire_state(st, u.steer)
        f0, dfda, jw = self._implicit_tire(st, u.steer, fx, vxw, slope, damp)
        d = self._driveline(st, u, f0, jw)
        for i in range(4):
            fx[i] = self._clip_fx(f0[i] + dfda[i] * d.alpha_w[i], fy[i], fz[i])
        wrenches = self.effect_wrenches(st, fz)
        ax, ay, dr = self.body_accelerations(st, u, fx, fy, wrenches)
        en = self.energy
        for name, ex, ey, em in wrenches:  # work the effect takes out of the body's motion
            en.effects[name] = en.effects.get(name, 0.0) - h * (ex * st.vx + ey * st.vy + em * st.yaw_rate)
        w_old = list(st.wheel_speed)
        for i in range(4):
            en.tire_long += h * fx[i] * (st.wheel_speed[i] * r - vxw[i])
            en.tire_lat += -h * fy[i] * vyw[i]
        # semi-implicit Euler: velocities first
        for i in range(4):
            st.wheel_speed[i] += h * d.alpha_w[i]
            en.brake += 0.5 * h * d.tb[i] * (w_old[i] + st.wheel_speed[i])
        if self.compliance:
            w_mean = carrier_speeds(st.wheel_speed)
            for a in range(2):
                st.carrier_speed[a] += h * d.alpha_c[a]
                rel = st.carrier_speed[a] - w_mean[a]
                en.shaft_damping += h * self.c_shaft * rel * rel
                st.shaft_twist[a] += h * rel  # backward Euler, as the shaft torque in _driveline
            speeds_new = (st.carrier_speed[0], st.carrier_speed[1])
        else:
            speeds_new = carrier_speeds(st.wheel_speed)
        slip_new = speeds_new[0] - speeds_new[1]
        en.clutch += 0.5 * h * d.tc * (d.slip + slip_new)  # exact work of a constant torque, linear speeds
        for a in range(2):
            en.drive += 0.5 * h * (d.t_in[a] + (d.tc if a == 0 else -d.tc)) * (d.speeds[a] + speeds_new[a])
        vx_dot = ax + st.vy * st.yaw_rate
        vy_dot = ay - st.vx * st.yaw_rate
        st.vx += h * vx_dot
        st.vy += h * vy_dot
        st.yaw_rate += h * dr
        cy, sy = math.cos(st.yaw), math.sin(st.yaw)
        st.x += h * (st.vx * cy - st.vy * sy)
        st.y += h * (st.vx * sy + st.vy * cy)
        st.yaw += h * st.yaw_rate
        st.ax, st.ay = ax, ay
        st.ax_load += (ax - st.ax_load) * self.pitch_gain
        st.ay_load += (ay - st.ay_load) * self.roll_gain
        # relaxed slips, exact over h for frozen contact velocities
        vxw, vyw = self.contact_velocities(st, u.steer)
        for i in range(4):
            speed = abs(vxw[i])
            st.kappa[i] = _relax(st.kappa[i], st.wheel_speed[i] * r - vxw[i], speed, self.sigma_x, h)
            st.slip_y[i] = _relax(st.slip_y[i], vyw[i], speed, self.sigma_y, h)
        st.t += h
        return d.tc, d.t_in[0], d.t_in[1]

    def step(self, u: ChassisInputs) -> None:
        """Advance one co-simulation step with inputs ``u`` held; checks the state stays finite."""
        tc_sum = tf_sum = tr_sum = 0.0
        self.steer = u.steer
        st = self.state
        # the powertrain sees the mean wheel speeds (also with compliance); predict as it does
        now = carrier_speeds(st.wheel_speed)
        hist = self._carrier_speed_history
        self._carrier_accel_predicted = tuple(
            carrier_predictor(tuple(w[a] for w in hist), now[a], self.dt) for a in range(2)
        )
        self._carrier_speed_history = (hist + (now,))[-2:]
        self._t_exchange = st.t
        self._carrier_speed_at_exchange = (st.carrier_speed[0], st.carrier_speed[1]) if self.compliance else now
        for _ in range(self.n_sub):
            tc, tf, tr = self.substep(u)
            tc_sum += tc
            tf_sum += tf
            tr_sum += tr
        n = self.n_sub
        self.coupling_torque, self.axle_torque = tc_sum / n, [tf_sum / n, tr_sum / n]
        self._check_finite()
        self._check_bounds()

    def _check_bounds(self) -> None:
        """A state beyond any road vehicle's reach (RUNAWAY_LIMITS) is a diverged run, not a result."""
        st = self.state
        values = [(n, getattr(st, n), RUNAWAY_LIMITS[n]) for n in ("vx", "vy", "yaw_rate", "ax", "ay")]
        values += [(f"wheel_speed_{w}", st.wheel_speed[i], self.wheel_speed_limit) for i, w in enumerate(WHEELS)]
        for name, val, limit in values:
            if abs(val) > limit:
                raise StateBoundsError(
                    f"chassis state '{name}' = {val:.6g} at t = {st.t:.6f} s is beyond the physical bound "
                    f"{limit:g} (the run diverged; a smaller cosim_step or internal_step may help)"
                )

    def _check_finite(self) -> None:
        st = self.state
        total = st.vx + st.vy + st.yaw_rate + st.x + st.y + st.yaw + st.ax + st.ay
        total += sum(st.wheel_speed) + sum(st.kappa) + sum(st.slip_y) + sum(st.carrier_speed) + sum(st.shaft_twist)
        if math.isfinite(total):  # fast path: a sum is finite only if every term is
            return
        for name in ("vx", "vy", "yaw_rate", "x", "y", "yaw", "ax", "ay"):
            if not math.isfinite(getattr(st, name)):
                raise NonFiniteStateError(f"chassis state '{name}' is {getattr(st, name)} at t = {st.t:.6f} s")
        for lst in ("wheel_speed", "kappa", "slip_y", "carrier_speed", "shaft_twist"):
            for i, val in enumerate(getattr(st, lst)):
                if not math.isfinite(val):
                    raise NonFiniteStateError(f"chassis state '{lst}[{i}]' is {val} at t = {st.t:.6f} s")

    def slip_ratios(self) -> list[float]:
        """Reported slip ratio per wheel: (w r - v_xw) / max(|w r|, |v_xw|, 0.1 m/s) [-], bounded to [-1, 1]."""
        st = self.state
        vxw, _ = self.contact_velocities(st, self.steer)
        out = []
        for i in range(4):
            wr = st.wheel_speed[i] * self.r
            out.append((wr - vxw[i]) / max(abs(wr), abs(vxw[i]), 0.1))
        return out

    def outputs(self) -> dict[str, float]:
        """Chassis signals at the current time (state only)."""
        st = self.state
        slips = self.slip_ratios()
        out = {
            "vx": st.vx,
            "vy": st.vy,
            "ax": st.ax,
            "ay": st.ay,
            "yaw_rate": st.yaw_rate,
            "x": st.x,
            "y": st.y,
            "yaw": st.yaw,
            "awd_torque": self.coupling_torque / self.pack_ratio,
            "drive_torque_front": self.axle_torque[0],
            "drive_torque_rear": self.axle_torque[1],
        }
        w = st.wheel_speed
        front, rear = carrier_speeds(w)
        out["awd_slip_speed"] = front - rear
        for i, name in enumerate(WHEELS):
            out[f"wheel_speed_{name}"] = w[i]
            out[f"wheel_slip_{name}"] = slips[i]
        return out


def _relax(s: float, drive: float, speed: float, sigma: float, h: float) -> float:
    """Exact solution over h of sigma ds/dt = drive - speed s, for drive and speed frozen."""
    a = speed * h / sigma
    if a < 1e-9:
        return s + h * drive / sigma
    e = math.exp(-a)
    return s * e + drive * (-math.expm1(-a)) / speed
