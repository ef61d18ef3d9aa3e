"""The chassis' compiled internal step (equations in awd_sim.models.chassis; records in chassis_records).

Arguments are record elements: ``p`` PARAMS, ``s`` STATE, ``u`` INPUTS, ``e`` ENERGY, ``w`` SCRATCH; ``qs`` is
the tuple of the one-element parameter records of every body-wrench effect in the catalogue (each effect's
wrench is bound through its record's type, awd_sim.models.body_effects.apply_wrenches), ``enabled`` which of
them act, ``work`` [J] and ``wrench`` [N, N*m] (one row each) their booked work
and last contribution (F_x, F_y, M_z, T_front, T_rear), ``body`` a one-element body_effects.BODY_STATE record.
"""

from __future__ import annotations

import math

from awd_sim.models.body_effects import apply_wrenches
from awd_sim.models.compiled import kernel
from awd_sim.models.exchange import predicted_acceleration
from awd_sim.models.friction import friction_torque, stuck
from awd_sim.models.tire import cornering_stiffness, friction_ellipse_scale, tire_forces

__all__ = [
    "wheel_loads",
    "contact_velocities",
    "tire_state",
    "forces",
    "substep",
    "cosim_step",
    "outputs",
    "state_status",
]

G = 9.80665  # standard gravity [m/s^2]
LOW_SPEED = 2.0  # [m/s] below this the wheel-tire mode gets extra damping
OK, NON_FINITE, OUT_OF_BOUNDS = 0, 1, 2  # state_status codes


@kernel
def wheel_loads(p, ax: float, ay: float, fz) -> None:
    """F_z per wheel [N] into ``fz`` for body accelerations ``ax``, ``ay`` [m/s^2], never negative (see
    ChassisModel.wheel_loads)."""
    m, g_cos = p.mass, p.g_cos
    fz_f, fz_r = 0.5 * m * g_cos * p.lr / p.wheelbase, 0.5 * m * g_cos * p.lf / p.wheelbase
    if not p.load_transfer:
        fz[0], fz[1], fz[2], fz[3] = fz_f, fz_f, fz_r, fz_r
        return
    d_long = 0.5 * m * ax * p.h_cg / p.wheelbase
    d_lat_f = m * ay * p.h_cg / p.track_front * p.share_f
    d_lat_r = m * ay * p.h_cg / p.track_rear * (1.0 - p.share_f)
    fz[0] = max(fz_f - d_long - d_lat_f, 0.0)
    fz[1] = max(fz_f - d_long + d_lat_f, 0.0)
    fz[2] = max(fz_r + d_long - d_lat_r, 0.0)
    fz[3] = max(fz_r + d_long + d_lat_r, 0.0)


@kernel
def _set_steer(w, steer: float) -> None:
    """cos and sin of the road-wheel angle ``steer`` [rad] into the scratch record, for the substep's kernels."""
    w.cos_steer, w.sin_steer = math.cos(steer), math.sin(steer)


@kernel
def contact_velocities(p, s, w) -> None:
    """Wheel-frame contact-point velocities (v_xw, v_yw) [m/s] of the four wheels into ``w.vxw``, ``w.vyw``
    (steer from w.cos_steer, w.sin_steer)."""
    cd, sd, vxw, vyw = w.cos_steer, w.sin_steer, w.vxw, w.vyw
    r, vx0, vy0 = s.yaw_rate, s.vx, s.vy
    px, py = p.pos_x, p.pos_y
    vx_l, vx_r = vx0 - r * py[0], vx0 - r * py[1]
    vy_f, vy_r = vy0 + r * px[0], vy0 + r * px[2]
    vxw[0], vxw[1] = vx_l * cd + vy_f * sd, vx_r * cd + vy_f * sd
    vxw[2], vxw[3] = vx0 - r * py[2], vx0 - r * py[3]
    vyw[0], vyw[1] = -vx_l * sd + vy_f * cd, -vx_r * sd + vy_f * cd
    vyw[2], vyw[3] = vy_r, vy_r


@kernel
def _low_speed_damping(p, fx, fy, fz, c_alpha, speed, omega, vxw, vyw):
    """Damping of the wheel-tire spin mode and the lateral tire mode, fading out at LOW_SPEED.

    d_x = 2 zeta omega_n J / r^2 with omega_n^2 = r^2 C_k / (J sigma_x); d_y = 2 zeta_y omega_y m_i with
    omega_y^2 = C_alpha / (sigma_y m_i), m_i = F_z / g. The sum stays inside the friction ellipse
    (mu F_z, mu_y F_z), so the damping never lets a tire exceed its friction.
    Returns (F_x [N], F_y [N], dF_x/d(omega r) [N*s/m], ellipse scale [-]).
    """
    fade = 1.0 - speed / LOW_SPEED
    d_x = 0.0
    r, jw = p.radius, p.wheel_inertia
    if p.zeta > 0.0:
        c_k = p.mu * fz * p.b_shape * p.c_shape / p.k_peak
        omega_n = math.sqrt(r * r * c_k / (jw * p.sigma_x))
        d_x = 2.0 * p.zeta * omega_n * jw / (r * r) * fade
        fx += d_x * (omega * r - vxw)
    if p.zeta_y > 0.0:
        m_i = fz / G
        fy -= 2.0 * p.zeta_y * math.sqrt(c_alpha * m_i / p.sigma_y) * fade * vyw
    if not p.slip_limited:
        return fx, fy, d_x, 1.0
    k = friction_ellipse_scale(fx, fy, p.mu * fz, p.mu_y * fz if p.lat_sat else math.inf)
    return fx * k, fy * k, d_x * k, k


@kernel
def tire_state(p, s, w) -> None:
    """Loads, contact velocities, tyre forces, dF_x/dkappa [N] and the low-speed damping dF_x/d(omega r) [N*s/m]
    per wheel into the scratch record ``w`` (fz, vxw, vyw, fx, fy, slope, damp)."""
    contact_velocities(p, s, w)
    _tire_state_at(p, s, w)


@kernel
def _tire_state_at(p, s, w) -> None:
    """tire_state for the contact velocities already in ``w`` (w.vxw, w.vyw)."""
    wheel_loads(p, s.ax_load, s.ay_load, w.fz)
    for i in range(4):
        w.fx[i], w.fy[i], w.slope[i], w.damp[i] = 0.0, 0.0, 0.0, 0.0
        fz = w.fz[i]
        if fz <= 0.0:
            continue
        c_alpha = cornering_stiffness(p.calpha_static[i], fz, p.fz_static[i], p.q_load)
        fxi, fyi, slope = tire_forces(
            s.kappa[i], s.slip_y[i], fz, p.mu, p.mu_y, p.k_peak, c_alpha, p.b_shape, p.c_shape, p.e_shape,
            p.slip_limited, p.lat_sat, p.by_shape, p.cy_shape, p.ey_shape,
        )  # fmt: skip
        speed = abs(w.vxw[i])
        if speed < LOW_SPEED and (p.zeta > 0.0 or p.zeta_y > 0.0):
            fxi, fyi, w.damp[i], scale = _low_speed_damping(
                p, fxi, fyi, fz, c_alpha, speed, s.wheel_speed[i], w.vxw[i], w.vyw[i]
            )
            slope *= scale
        w.fx[i], w.fy[i], w.slope[i] = fxi, fyi, slope


@kernel
def _implicit_tire(p, s, w) -> None:
    """Linearly implicit wheel-tire coupling over one substep (stable for any relaxation length).

    F_x,new = F_x + C dk_0 + (C g + d) r h alpha_w, with C = dF_x/dkappa, d the low-speed damping and
    dk_0 = kappa (e - 1) + (omega r - v - h a_xw) g the relaxed slip's change without the wheel's own
    acceleration (g = (1 - e)/|v|, e = exp(-|v| h/sigma_x), from w.decay_x and w.gain_x; a_xw the contact
    point's acceleration of the last substep, so a steadily accelerating car has no bias). Sets
    f0 = F_x + C dk_0 [N], dfda = dF_x/dalpha_w [N*s^2] and jw = J + r dF_x/dalpha_w [kg*m^2]."""
    h, r = p.h, p.radius
    a_front = s.ax * w.cos_steer + s.ay * w.sin_steer
    for i in range(4):
        speed = abs(w.vxw[i])
        if speed * h / p.sigma_x < 1e-9:
            e, g = 1.0, h / p.sigma_x
        else:
            e, g = w.decay_x[i], w.gain_x[i] / speed
        a_xw = a_front if i < 2 else s.ax
        dk0 = s.kappa[i] * (e - 1.0) + (s.wheel_speed[i] * r - w.vxw[i] - h * a_xw) * g
        w.f0[i] = w.fx[i] + w.slope[i] * dk0
        w.dfda[i] = (w.slope[i] * g + w.damp[i]) * r * h
        w.jw[i] = p.wheel_inertia + r * w.dfda[i]


@kernel
def _brake_torques(p, s, u, w) -> None:
    """Brake torque per wheel [N*m]: the friction element between wheel and ground (slip = wheel speed)."""
    for i in range(4):
        if u.brake <= 0.0:
            w.tb[i] = 0.0
            continue
        drive = 0.5 * (u.powertrain_torque_front if i < 2 else u.powertrain_torque_rear)
        w.tb[i] = friction_torque(drive - p.radius * w.f0[i], s.wheel_speed[i], w.jw[i], p.h, u.brake * p.tb_max[i])


@kernel
def _carrier_torque(s, torque: float, damping: float, speed: float, axle: int, h: float) -> float:
    """Powertrain torque at a carrier at the start of the substep [N*m]: T0 + D (omega - omega_0 - a tau)."""
    tau = s.t - s.t_exchange + 0.5 * h  # mid-substep, as the powertrain evaluates it
    return torque + damping * (speed - s.speed_at_exchange[axle] - s.accel_predicted[axle] * tau)


@kernel
def _driveline(p, s, u, w) -> None:
    """Wheel and carrier accelerations, the pack torque (friction element) and the brake torques into ``w``.

    Implicit in the three stiff couplings: the pack (friction element), the powertrain's speed slope D
    (carrier inertia J - h D) and, with ``driveline_compliance``, the half-shaft spring-damper (backward
    Euler on the carrier-wheel twist), so no value of k, c, D or J makes the step unstable. ``w.f0`` [N] and
    ``w.jw`` [kg*m^2] are each wheel's tire force and inertia of the implicit wheel-tire coupling (substep);
    an open differential's two wheels act on its carrier as inertia 4/(1/J_1 + 1/J_2) against the load
    2 (L_1/J_1 + L_2/J_2)/(1/J_1 + 1/J_2) (equal torque to both wheels).
    """
    h = p.h
    _brake_torques(p, s, u, w)
    l0, l1 = p.radius * w.f0[0] + w.tb[0], p.radius * w.f0[1] + w.tb[1]
    l2, l3 = p.radius * w.f0[2] + w.tb[2], p.radius * w.f0[3] + w.tb[3]
    i0, i1, i2, i3 = 1.0 / w.jw[0], 1.0 / w.jw[1], 1.0 / w.jw[2], 1.0 / w.jw[3]
    s_f, s_r = i0 + i1, i2 + i3
    jpair_f, jpair_r = 4.0 / s_f, 4.0 / s_r
    res_f, res_r = 2.0 * (l0 * i0 + l1 * i1) / s_f, 2.0 * (l2 * i2 + l3 * i3) / s_r
    damp_f, damp_r = min(u.driveline_damping_front, 0.0), min(u.driveline_damping_rear, 0.0)
    jp_f, jp_r = u.driveline_inertia_front, u.driveline_inertia_rear
    mean_f, mean_r = 0.5 * (s.wheel_speed[0] + s.wheel_speed[1]), 0.5 * (s.wheel_speed[2] + s.wheel_speed[3])
    if p.compliance:
        sp_f, sp_r = s.carrier_speed[0], s.carrier_speed[1]
        jc_f, jc_r = max(jp_f, 1e-3) - h * damp_f, max(jp_r, 1e-3) - h * damp_r
    else:
        sp_f, sp_r = mean_f, mean_r
        jc_f, jc_r = jpair_f + jp_f - h * damp_f, jpair_r + jp_r - h * damp_r
    tpt_f = _carrier_torque(s, u.powertrain_torque_front, u.driveline_damping_front, sp_f, 0, h) + w.t_eff[0]
    tpt_r = _carrier_torque(s, u.powertrain_torque_rear, u.driveline_damping_rear, sp_r, 1, h) + w.t_eff[1]
    # carrier a's net torque is e0[a] + sign[a] * (1 - b[a]) * T_c (sign -1 front, +1 rear)
    shaft_f = shaft_r = b_f = b_r = 0.0
    if p.compliance:
        cc = p.c_shaft + h * p.k_shaft
        den = 1.0 + h * cc * (1.0 / jc_f + 1.0 / jpair_f)
        rel = s.carrier_speed[0] - mean_f
        shaft_f = (p.k_shaft * s.shaft_twist[0] + cc * (rel + h * tpt_f / jc_f + h * res_f / jpair_f)) / den
        b_f = h * cc / (jc_f * den)
        den = 1.0 + h * cc * (1.0 / jc_r + 1.0 / jpair_r)
        rel = s.carrier_speed[1] - mean_r
        shaft_r = (p.k_shaft * s.shaft_twist[1] + cc * (rel + h * tpt_r / jc_r + h * res_r / jpair_r)) / den
        b_r = h * cc / (jc_r * den)
        e0_f, e0_r = tpt_f - shaft_f, tpt_r - shaft_r
    else:
        e0_f, e0_r = tpt_f - res_f, tpt_r - res_r
    j_eff = 1.0 / ((1.0 - b_f) / jc_f + (1.0 - b_r) / jc_r)
    t_free = j_eff * (e0_f / jc_f - e0_r / jc_r)
    slip = sp_f - sp_r
    cap = max(u.awd_capacity, 0.0)
    tc = friction_torque(t_free, slip, j_eff, h, cap)
    s.coupling_locked = stuck(t_free, slip, j_eff, h, cap)
    ac_f, ac_r = (e0_f - (1.0 - b_f) * tc) / jc_f, (e0_r + (1.0 - b_r) * tc) / jc_r
    tin_f, tin_r = tpt_f + h * damp_f * ac_f - tc, tpt_r + h * damp_r * ac_r + tc
    loads = (l0, l1, l2, l3)
    for i in range(4):
        if p.compliance:
            w.alpha_w[i] = (0.5 * (shaft_f - b_f * tc if i < 2 else shaft_r + b_r * tc) - loads[i]) / w.jw[i]
        elif i < 2:
            w.alpha_w[i] = (0.5 * (tin_f - jp_f * ac_f) - loads[i]) / w.jw[i]
        else:
            w.alpha_w[i] = (0.5 * (tin_r - jp_r * ac_r) - loads[i]) / w.jw[i]
    w.alpha_c[0], w.alpha_c[1] = ac_f, ac_r
    w.speeds[0], w.speeds[1] = sp_f, sp_r
    w.t_in[0], w.t_in[1] = tin_f, tin_r
    w.tc, w.slip = tc, slip


@kernel
def _clip_fx(p, fx: float, fy: float, fz: float) -> float:
    """F_x [N] limited to what the friction ellipse leaves beside F_y (slip-limited tire only)."""
    if not p.slip_limited or fz <= 0.0:
        return fx if fz > 0.0 else 0.0
    fy_max = p.mu_y * fz if p.lat_sat else math.inf
    lim = p.mu * fz * math.sqrt(max(1.0 - (fy / fy_max) ** 2, 0.0))
    return max(-lim, min(lim, fx))


@kernel
def _effect_wrenches(p, s, w, qs, enabled, wrench, body) -> None:
    """Every enabled effect's (F_x [N], F_y [N], M_z [N*m]) at the CG and (T_front, T_rear) [N*m] on the carriers
    into its row of ``wrench``; the carrier torques' sums into w.t_eff."""
    b = body[0]
    b.t, b.x, b.y, b.yaw, b.vx, b.vy, b.yaw_rate = s.t, s.x, s.y, s.yaw, s.vx, s.vy, s.yaw_rate
    b.mass = p.mass
    b.total_load = 0.0 + w.fz[0] + w.fz[1] + w.fz[2] + w.fz[3]
    if p.compliance:
        b.carrier_speed_front, b.carrier_speed_rear = s.carrier_speed[0], s.carrier_speed[1]
    else:
        b.carrier_speed_front = 0.5 * (s.wheel_speed[0] + s.wheel_speed[1])
        b.carrier_speed_rear = 0.5 * (s.wheel_speed[2] + s.wheel_speed[3])
    apply_wrenches(b, qs, enabled, wrench)
    w.t_eff[0] = w.t_eff[1] = 0.0
    for j in range(len(enabled)):
        if enabled[j]:
            w.t_eff[0] += wrench[j, 3]
            w.t_eff[1] += wrench[j, 4]


@kernel
def _body_accelerations(p, s, w, enabled, wrench) -> None:
    """(a_x, a_y, dr/dt) into ``w``: body-frame accelerations [m/s^2] and yaw acceleration [rad/s^2] from the tyre
    forces and the effects' wrenches."""
    cd, sd = w.cos_steer, w.sin_steer
    fxb = fyb = mz = 0.0
    for i in range(4):
        if i < 2:
            bx, by = w.fx[i] * cd - w.fy[i] * sd, w.fx[i] * sd + w.fy[i] * cd
        else:
            bx, by = w.fx[i], w.fy[i]
        fxb += bx
        fyb += by
        mz += p.pos_x[i] * by - p.pos_y[i] * bx
    for j in range(len(enabled)):
        if enabled[j]:
            fxb, fyb, mz = fxb + wrench[j, 0], fyb + wrench[j, 1], mz + wrench[j, 2]
    w.ax, w.ay, w.yaw_accel = fxb / p.mass, fyb / p.mass, mz / p.yaw_inertia


@kernel
def _decay(speed: float, sigma: float, h: float) -> tuple[float, float]:
    """(exp(-a), -expm1(-a)) of a = speed h / sigma, the relaxation over h ((1, 0) for a < 1e-9, unused); exp(-a)
    as 1 + expm1(-a) (within 1e-16 of it, one libm call instead of two: the loop 2.65 -> 2.53 ms)."""
    a = speed * h / sigma
    if a < 1e-9:
        return 1.0, 0.0
    em = math.expm1(-a)
    return 1.0 + em, -em


@kernel
def _decay_x(p, w) -> None:
    """_decay of the longitudinal relaxation at the contact velocities in ``w`` into w.decay_x, w.gain_x."""
    for i in range(4):
        w.decay_x[i], w.gain_x[i] = _decay(abs(w.vxw[i]), p.sigma_x, p.h)


@kernel
def _relax(sl: float, drive: float, speed: float, sigma: float, h: float, decay: float, gain: float) -> float:
    """Exact solution over h of sigma ds/dt = drive - speed s, for drive and speed frozen; (decay, gain) is
    _decay(speed, sigma, h)."""
    if speed * h / sigma < 1e-9:
        return sl + h * drive / sigma
    return sl * decay + drive * gain / speed


@kernel
def _book_work(p, s, e, w, enabled, wrench, work) -> None:
    """Effects' and tyres' work over the substep, before the speeds change [J]."""
    h, r = p.h, p.radius
    for j in range(len(enabled)):
        if enabled[j]:
            work[j] -= h * (wrench[j, 0] * s.vx + wrench[j, 1] * s.vy + wrench[j, 2] * s.yaw_rate)
    for i in range(4):
        e.tire_long += h * w.fx[i] * (s.wheel_speed[i] * r - w.vxw[i])
        e.tire_lat += -h * w.fy[i] * w.vyw[i]


@kernel
def _advance_driveline(p, s, e, w, enabled, wrench, work) -> None:
    """Semi-implicit Euler of wheel and carrier speeds (and shaft twist); books brake, shaft, pack, drive work and
    the shaft-torque effects' work."""
    h = p.h
    for i in range(4):
        w_old = s.wheel_speed[i]
        s.wheel_speed[i] += h * w.alpha_w[i]
        e.brake += 0.5 * h * w.tb[i] * (w_old + s.wheel_speed[i])
    mean_f, mean_r = 0.5 * (s.wheel_speed[0] + s.wheel_speed[1]), 0.5 * (s.wheel_speed[2] + s.wheel_speed[3])
    if p.compliance:
        for a in range(2):
            s.carrier_speed[a] += h * w.alpha_c[a]
            rel = s.carrier_speed[a] - (mean_f if a == 0 else mean_r)
            e.shaft_damping += h * p.c_shaft * rel * rel
            s.shaft_twist[a] += h * rel  # backward Euler, as the shaft torque in _driveline
        new_f, new_r = s.carrier_speed[0], s.carrier_speed[1]
    else:
        new_f, new_r = mean_f, mean_r
    slip_new = new_f - new_r
    e.clutch += 0.5 * h * w.tc * (w.slip + slip_new)  # exact work of a constant torque, linear speeds
    e.drive += 0.5 * h * (w.t_in[0] - w.t_eff[0] + w.tc) * (w.speeds[0] + new_f)
    e.drive += 0.5 * h * (w.t_in[1] - w.t_eff[1] + -w.tc) * (w.speeds[1] + new_r)
    for j in range(len(enabled)):  # work the carrier torque takes out of the motion, like a wrench's
        if enabled[j] and (wrench[j, 3] != 0.0 or wrench[j, 4] != 0.0):
            work[j] -= 0.5 * h * (wrench[j, 3] * (w.speeds[0] + new_f) + wrench[j, 4] * (w.speeds[1] + new_r))


@kernel
def _substep(p, s, u, e, w, qs, enabled, work, wrench, body, fresh: bool) -> None:
    """One internal step of length h (records); the pack and carrier torques stay in ``w``.

    Not ``fresh``: ``w`` holds what the previous substep left for this state and this steer (steer's cos and
    sin, the contact velocities and their longitudinal decay), as between the substeps of one cosim_step."""
    h, r = p.h, p.radius
    if fresh:
        _set_steer(w, u.steer)
        contact_velocities(p, s, w)
        _decay_x(p, w)
    _tire_state_at(p, s, w)
    _implicit_tire(p, s, w)
    _effect_wrenches(p, s, w, qs, enabled, wrench, body)
    _driveline(p, s, u, w)
    for i in range(4):
        w.fx[i] = _clip_fx(p, w.f0[i] + w.dfda[i] * w.alpha_w[i], w.fy[i], w.fz[i])
    _body_accelerations(p, s, w, enabled, wrench)
    _book_work(p, s, e, w, enabled, wrench, work)
    _advance_driveline(p, s, e, w, enabled, wrench, work)
    ax, ay, dr = w.ax, w.ay, w.yaw_accel
    vx_dot = ax + s.vy * s.yaw_rate
    vy_dot = ay - s.vx * s.yaw_rate
    s.vx += h * vx_dot
    s.vy += h * vy_dot
    s.yaw_rate += h * dr
    cy, sy = math.cos(s.yaw), math.sin(s.yaw)
    s.x += h * (s.vx * cy - s.vy * sy)
    s.y += h * (s.vx * sy + s.vy * cy)
    s.yaw += h * s.yaw_rate
    s.ax, s.ay = ax, ay
    s.ax_load += (ax - s.ax_load) * p.pitch_gain
    s.ay_load += (ay - s.ay_load) * p.roll_gain
    # relaxed slips, exact over h for frozen contact velocities
    contact_velocities(p, s, w)
    for i in range(4):
        speed = abs(w.vxw[i])
        dx, gx = _decay(speed, p.sigma_x, h)
        dy, gy = (dx, gx) if p.sigma_y == p.sigma_x else _decay(speed, p.sigma_y, h)
        w.decay_x[i], w.gain_x[i] = dx, gx  # the next substep's (same state and steer)
        s.kappa[i] = _relax(s.kappa[i], s.wheel_speed[i] * r - w.vxw[i], speed, p.sigma_x, h, dx, gx)
        s.slip_y[i] = _relax(s.slip_y[i], w.vyw[i], speed, p.sigma_y, h, dy, gy)
    s.t += h


@kernel
def _exchange(p, s) -> None:
    """At an exchange: predict the carrier accelerations as the powertrain does and remember the speeds."""
    now_f, now_r = 0.5 * (s.wheel_speed[0] + s.wheel_speed[1]), 0.5 * (s.wheel_speed[2] + s.wheel_speed[3])
    n, hist = s.history_count, s.history
    s.accel_predicted[0] = predicted_acceleration(n, hist[0, 0], hist[1, 0], now_f, p.dt)
    s.accel_predicted[1] = predicted_acceleration(n, hist[0, 1], hist[1, 1], now_r, p.dt)
    hist[0, 0], hist[0, 1] = hist[1, 0], hist[1, 1]
    hist[1, 0], hist[1, 1] = now_f, now_r
    s.history_count = min(n + 1, 2)
    s.t_exchange = s.t
    if p.compliance:
        s.speed_at_exchange[0], s.speed_at_exchange[1] = s.carrier_speed[0], s.carrier_speed[1]
    else:
        s.speed_at_exchange[0], s.speed_at_exchange[1] = now_f, now_r


@kernel
def state_status(p, s) -> int:
    """OK, NON_FINITE (a state is NaN/inf) or OUT_OF_BOUNDS (beyond RUNAWAY_LIMITS: a diverged run)."""
    total = s.vx + s.vy + s.yaw_rate + s.x + s.y + s.yaw + s.ax + s.ay
    for i in range(4):
        total += s.wheel_speed[i] + s.kappa[i] + s.slip_y[i]
    for a in range(2):
        total += s.carrier_speed[a] + s.shaft_twist[a]
    if not math.isfinite(total):
        return NON_FINITE
    if abs(s.vx) > p.limit_vx or abs(s.vy) > p.limit_vy or abs(s.yaw_rate) > p.limit_yaw_rate:
        return OUT_OF_BOUNDS
    if abs(s.ax) > p.limit_ax or abs(s.ay) > p.limit_ay:
        return OUT_OF_BOUNDS
    for i in range(4):
        if abs(s.wheel_speed[i]) > p.limit_wheel_speed:
            return OUT_OF_BOUNDS
    return OK


@kernel
def substep(p_arr, s_arr, u_arr, e_arr, w_arr, qs, enabled, work, wrench, body) -> None:
    """One internal step of length h (ChassisModel.substep) on one-element record arrays."""
    _substep(p_arr[0], s_arr[0], u_arr[0], e_arr[0], w_arr[0], qs, enabled, work, wrench, body, True)


@kernel
def cosim_step(p_arr, s_arr, u_arr, e_arr, w_arr, qs, enabled, work, wrench, body) -> int:
    """One co-simulation step (n_sub internal steps, inputs held) on one-element record arrays (Python passes
    arrays to numba fast, records slowly); returns state_status."""
    p, s, u, e, w = p_arr[0], s_arr[0], u_arr[0], e_arr[0], w_arr[0]
    s.steer = u.steer
    _exchange(p, s)
    tc_sum = tf_sum = tr_sum = 0.0
    for j in range(p.n_sub):
        _substep(p, s, u, e, w, qs, enabled, work, wrench, body, j == 0)
        tc_sum += w.tc
        tf_sum += w.t_in[0]
        tr_sum += w.t_in[1]
    n = p.n_sub
    s.coupling_torque, s.axle_torque[0], s.axle_torque[1] = tc_sum / n, tf_sum / n, tr_sum / n
    return state_status(p, s)


@kernel
def forces(p_arr, s_arr, steer: float, w_arr) -> None:
    """tire_state on one-element record arrays (what Python calls: arrays pass to numba fast, records do not)."""
    _set_steer(w_arr[0], steer)
    tire_state(p_arr[0], s_arr[0], w_arr[0])


@kernel
def outputs(p_arr, s_arr, w_arr, y_arr) -> None:
    """Chassis signals at the current time into the OUTPUTS record ``y`` (state only; ``w`` is scratch); takes
    one-element record arrays."""
    p, s, w, y = p_arr[0], s_arr[0], w_arr[0], y_arr[0]
    _set_steer(w, s.steer)
    contact_velocities(p, s, w)
    y.vx, y.vy, y.ax, y.ay, y.yaw_rate = s.vx, s.vy, s.ax, s.ay, s.yaw_rate
    y.x, y.y, y.yaw = s.x, s.y, s.yaw
    y.awd_torque = s.coupling_torque / p.pack_ratio
    y.drive_torque_front, y.drive_torque_rear = s.axle_torque[0], s.axle_torque[1]
    ws = s.wheel_speed
    y.awd_slip_speed = 0.5 * (ws[0] + ws[1]) - 0.5 * (ws[2] + ws[3])
    slips = w.fx  # scratch row: slip ratios (w r - v_xw) / max(|w r|, |v_xw|, 0.1 m/s), bounded to [-1, 1]
    for i in range(4):
        wr = ws[i] * p.radius
        slips[i] = (wr - w.vxw[i]) / max(abs(wr), abs(w.vxw[i]), 0.1)
    y.wheel_speed_fl, y.wheel_slip_fl = ws[0], slips[0]
    y.wheel_speed_fr, y.wheel_slip_fr = ws[1], slips[1]
    y.wheel_speed_rl, y.wheel_slip_rl = ws[2], slips[2]
    y.wheel_speed_rr, y.wheel_slip_rr = ws[3], slips[3]
