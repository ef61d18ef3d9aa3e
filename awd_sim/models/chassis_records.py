"""Named records of the chassis (awd_sim.models.compiled): parameters, state, inputs, energy, outputs, scratch.

Per-wheel fields are ordered as WHEELS = (fl, fr, rl, rr); per-axle fields as (front, rear).
"""

from __future__ import annotations

import math

import numpy as np

from awd_sim.models.compiled import make_dtype, record
from awd_sim.models.tire import shape_b
from awd_sim.params import Vehicle

__all__ = [
    "WHEELS",
    "G",
    "RELAXATION_FLOOR",
    "RUNAWAY_LIMITS",
    "PARAMS",
    "STATE",
    "INPUTS",
    "ENERGY",
    "SCRATCH",
    "OUTPUTS",
    "OUTPUT_NAMES",
    "INPUT_NAMES",
    "chassis_params",
    "initial_state",
]

G = 9.80665  # standard gravity [m/s^2]
WHEELS = ("fl", "fr", "rl", "rr")
RELAXATION_FLOOR = 0.02  # [m] relaxation length used when the effect tire_relaxation is off

#: |value| beyond which a state is a numerical runaway, not a vehicle: SI units (m/s, rad/s, m/s^2)
RUNAWAY_LIMITS = {"vx": 150.0, "vy": 60.0, "yaw_rate": 15.0, "ax": 150.0, "ay": 150.0, "wheel_surface_speed": 250.0}

_W, _A = (4,), (2,)  # per wheel, per axle

PARAMS = make_dtype(
    [
        ("mass", "f8"),  # [kg]
        ("yaw_inertia", "f8"),  # [kg*m^2]
        ("wheelbase", "f8"),  # [m]
        ("lf", "f8"),  # [m] CG to front axle
        ("lr", "f8"),  # [m] CG to rear axle
        ("track_front", "f8"),  # [m]
        ("track_rear", "f8"),  # [m]
        ("h_cg", "f8"),  # [m] CG height
        ("share_f", "f8"),  # [-] front share of the roll stiffness
        ("pitch_gain", "f8"),  # [-] per-substep gain of the pitch lag (1 = quasi-static)
        ("roll_gain", "f8"),  # [-] per-substep gain of the roll lag
        ("g_cos", "f8"),  # [m/s^2] g cos(grade) acting on the wheel loads
        ("radius", "f8"),  # [m] wheel radius
        ("wheel_inertia", "f8"),  # [kg*m^2] per wheel
        ("pos_x", "f8", _W),  # [m] wheel x from the CG
        ("pos_y", "f8", _W),  # [m] wheel y from the CG
        ("tb_max", "f8", _W),  # [N*m] brake torque at brake = 1
        ("mu", "f8"),  # [-] longitudinal peak friction
        ("mu_y", "f8"),  # [-] lateral peak friction
        ("b_shape", "f8"),  # longitudinal curve B, C, E
        ("c_shape", "f8"),
        ("e_shape", "f8"),
        ("by_shape", "f8"),  # lateral curve B_y, C_y, E_y
        ("cy_shape", "f8"),
        ("ey_shape", "f8"),
        ("k_peak", "f8"),  # [-] slip at the peak
        ("q_load", "f8"),  # [-] cornering-stiffness load sensitivity
        ("zeta", "f8"),  # [-] low-speed damping ratio of the wheel-tyre spin mode
        ("zeta_y", "f8"),  # [-] low-speed damping ratio of the lateral tyre mode
        ("sigma_x", "f8"),  # [m] relaxation lengths
        ("sigma_y", "f8"),
        ("fz_static", "f8", _W),  # [N] static wheel loads
        ("calpha_static", "f8", _W),  # [N/rad] per tyre at its static load
        ("slip_limited", "b1"),  # effect tire_slip
        ("lat_sat", "b1"),  # effect tire_lateral_saturation
        ("load_transfer", "b1"),  # effect load_transfer
        ("compliance", "b1"),  # effect driveline_compliance
        ("k_shaft", "f8"),  # [N*m/rad] half-shaft stiffness per axle
        ("c_shaft", "f8"),  # [N*m*s/rad] half-shaft damping per axle
        ("pack_ratio", "f8"),  # [-] rear drive ratio of the coupling
        ("dt", "f8"),  # [s] co-simulation step
        ("h", "f8"),  # [s] internal step
        ("n_sub", "i8"),  # internal steps per co-simulation step
        ("limit_vx", "f8"),  # RUNAWAY_LIMITS, wheel speed in rad/s
        ("limit_vy", "f8"),
        ("limit_yaw_rate", "f8"),
        ("limit_ax", "f8"),
        ("limit_ay", "f8"),
        ("limit_wheel_speed", "f8"),
    ]
)

STATE = make_dtype(
    [
        ("x", "f8"),  # [m] odom
        ("y", "f8"),  # [m] odom
        ("yaw", "f8"),  # [rad]
        ("vx", "f8"),  # [m/s] body
        ("vy", "f8"),  # [m/s] body
        ("yaw_rate", "f8"),  # [rad/s]
        ("wheel_speed", "f8", _W),  # [rad/s]
        ("kappa", "f8", _W),  # relaxed longitudinal slip [-]
        ("slip_y", "f8", _W),  # relaxed lateral slip v_yw/|v_xw| [-]
        ("carrier_speed", "f8", _A),  # [rad/s] front, rear (compliance)
        ("shaft_twist", "f8", _A),  # [rad] front, rear (compliance)
        ("coupling_locked", "b1"),  # the pack stuck over the last internal step (inspection only)
        ("ax", "f8"),  # [m/s^2] body acceleration of the last internal step
        ("ay", "f8"),  # [m/s^2]
        ("ax_load", "f8"),  # [m/s^2] a_x the wheel loads follow (lagged by the pitch time constant)
        ("ay_load", "f8"),  # [m/s^2] a_y the wheel loads follow (lagged by the roll time constant)
        ("t", "f8"),  # [s]
        ("steer", "f8"),  # [rad] steer of the last co-simulation step (for the reported slip ratios)
        ("coupling_torque", "f8"),  # [N*m] front -> rear, mean over the last co-simulation step
        ("axle_torque", "f8", _A),  # [N*m] delivered to the front / rear carrier, mean over the last step
        ("speed_at_exchange", "f8", _A),  # [rad/s] carrier speeds at the last exchange
        ("accel_predicted", "f8", _A),  # [rad/s^2] exchange.predicted_acceleration, front / rear
        ("t_exchange", "f8"),  # [s] time of the last exchange
        ("history", "f8", (2, 2)),  # [rad/s] mean carrier speeds [older, old][front, rear] of past exchanges
        ("history_count", "i8"),  # how many of the two past exchanges exist
    ]
)

INPUT_NAMES = (
    "steer",  # [rad] front road-wheel angle
    "brake",  # [0-1]
    "powertrain_torque_front",  # [N*m] at the front carrier
    "powertrain_torque_rear",  # [N*m] at the rear carrier
    "driveline_inertia_front",  # [kg*m^2]
    "driveline_inertia_rear",  # [kg*m^2]
    "driveline_damping_front",  # [N*m*s/rad] dT/d(omega) of powertrain_torque_front, <= 0
    "driveline_damping_rear",  # [N*m*s/rad] dT/d(omega) of powertrain_torque_rear, <= 0
    "awd_capacity",  # [N*m]
)
INPUTS = make_dtype([(name, "f8") for name in INPUT_NAMES])

ENERGY = make_dtype(
    [  # [J] over a run; the per-effect work is a separate array (one entry per body-wrench effect)
        ("drive", "f8"),  # work of the powertrain torques on the carriers
        ("tire_long", "f8"),  # F_x * slip velocity (incl. low-speed damping)
        ("tire_lat", "f8"),  # -F_y * lateral contact velocity
        ("clutch", "f8"),  # T_c * slip speed
        ("brake", "f8"),
        ("shaft_damping", "f8"),
    ]
)

OUTPUT_NAMES = (
    "vx", "vy", "ax", "ay", "yaw_rate", "x", "y", "yaw", "awd_torque", "drive_torque_front", "drive_torque_rear",
    "awd_slip_speed", *(f"{kind}_{w}" for w in WHEELS for kind in ("wheel_speed", "wheel_slip")),
)  # fmt: skip
OUTPUTS = make_dtype([(name, "f8") for name in OUTPUT_NAMES])

SCRATCH = make_dtype(
    [  # one internal step's intermediate values (no state)
        ("cos_steer", "f8"),  # [-] cos and sin of the road-wheel angle of this substep
        ("sin_steer", "f8"),
        ("fx", "f8", _W),  # [N] tyre forces, wheel frame
        ("fy", "f8", _W),
        ("fz", "f8", _W),
        ("vxw", "f8", _W),  # [m/s] contact-point velocities, wheel frame
        ("vyw", "f8", _W),
        ("decay_x", "f8", _W),  # [-] exp(-a), a = |v_xw| h / sigma_x, at these contact velocities (_decay)
        ("gain_x", "f8", _W),  # [-] -expm1(-a), same a
        ("slope", "f8", _W),  # [N] dF_x/dkappa
        ("damp", "f8", _W),  # [N*s/m] low-speed damping dF_x/d(omega r)
        ("f0", "f8", _W),  # [N] F_x + C dk_0 (implicit wheel-tyre coupling)
        ("dfda", "f8", _W),  # [N*s^2] dF_x/dalpha_w
        ("jw", "f8", _W),  # [kg*m^2] wheel inertia incl. the tyre's implicit term
        ("alpha_w", "f8", _W),  # [rad/s^2] wheel accelerations
        ("tb", "f8", _W),  # [N*m] brake torques
        ("alpha_c", "f8", _A),  # [rad/s^2] carrier accelerations
        ("speeds", "f8", _A),  # [rad/s] carrier speeds at the start of the substep
        ("t_in", "f8", _A),  # [N*m] torque delivered to each carrier (powertrain + effects -/+ pack)
        ("t_eff", "f8", _A),  # [N*m] shaft-torque effects on each carrier
        ("tc", "f8"),  # [N*m] pack torque, front -> rear
        ("slip", "f8"),  # [rad/s] pack slip at the start of the substep
        ("ax", "f8"),  # [m/s^2] body accelerations of this substep
        ("ay", "f8"),
        ("yaw_accel", "f8"),  # [rad/s^2]
    ]
)


def _lag_gain(h: float, time_constant: float) -> float:
    """Per-substep gain of an exact first-order lag (1 = quasi-static, a one-step lag)."""
    return -math.expm1(-h / time_constant) if time_constant > 0 else 1.0


def chassis_params(vehicle: Vehicle, cosim_step: float, internal_step: float) -> np.ndarray:
    """The chassis parameter record of ``vehicle`` at the given steps [s]."""
    b, w, t, on = vehicle.body, vehicle.wheels, vehicle.tire, vehicle.on
    n_sub = max(1, int(round(cosim_step / internal_step)))
    h = cosim_step / n_sub
    lf, lr = b.cg_to_front_axle, b.wheelbase - b.cg_to_front_axle
    c_y = t.shape_factor_lateral or t.shape_factor
    e_y = t.curvature_factor_lateral if t.shape_factor_lateral else t.curvature_factor
    lat_sat, relax = on("tire_lateral_saturation"), on("tire_relaxation")
    theta = vehicle.value("road_grade", "grade_angle") if on("road_grade") else 0.0
    fz_f, fz_r = 0.5 * b.mass * G * lr / b.wheelbase, 0.5 * b.mass * G * lf / b.wheelbase
    return record(
        PARAMS,
        mass=b.mass, yaw_inertia=b.yaw_inertia, wheelbase=b.wheelbase, lf=lf, lr=lr,
        track_front=b.track_front, track_rear=b.track_rear, h_cg=b.cg_height, share_f=b.roll_stiffness_share_front,
        pitch_gain=_lag_gain(h, b.pitch_time_constant), roll_gain=_lag_gain(h, b.roll_time_constant),
        g_cos=G * math.cos(theta), radius=w.radius, wheel_inertia=w.inertia,
        pos_x=(lf, lf, -lr, -lr),
        pos_y=(0.5 * b.track_front, -0.5 * b.track_front, 0.5 * b.track_rear, -0.5 * b.track_rear),
        tb_max=(w.brake_torque_max_front,) * 2 + (w.brake_torque_max_rear,) * 2,
        mu=t.peak_friction,
        mu_y=t.peak_friction * (vehicle.value("tire_lateral_saturation", "lateral_friction_scale") if lat_sat else 1),
        b_shape=shape_b(t.shape_factor), c_shape=t.shape_factor, e_shape=t.curvature_factor,
        by_shape=shape_b(c_y), cy_shape=c_y, ey_shape=e_y,
        k_peak=t.slip_at_peak, q_load=t.cornering_stiffness_load_sensitivity,
        zeta=t.low_speed_damping_ratio, zeta_y=t.lateral_low_speed_damping_ratio,
        sigma_x=vehicle.value("tire_relaxation", "relaxation_length_long") if relax else RELAXATION_FLOOR,
        sigma_y=vehicle.value("tire_relaxation", "relaxation_length_lat") if relax else RELAXATION_FLOOR,
        fz_static=(fz_f, fz_f, fz_r, fz_r),
        calpha_static=(0.5 * t.cornering_stiffness_front,) * 2 + (0.5 * t.cornering_stiffness_rear,) * 2,
        slip_limited=on("tire_slip"), lat_sat=lat_sat, load_transfer=on("load_transfer"),
        compliance=on("driveline_compliance"),
        k_shaft=vehicle.value("driveline_compliance", "stiffness"),
        c_shaft=vehicle.value("driveline_compliance", "damping"),
        pack_ratio=vehicle.coupling.rear_drive_ratio if vehicle.coupling else 1.0,
        dt=cosim_step, h=h, n_sub=n_sub,
        limit_vx=RUNAWAY_LIMITS["vx"], limit_vy=RUNAWAY_LIMITS["vy"], limit_yaw_rate=RUNAWAY_LIMITS["yaw_rate"],
        limit_ax=RUNAWAY_LIMITS["ax"], limit_ay=RUNAWAY_LIMITS["ay"],
        limit_wheel_speed=RUNAWAY_LIMITS["wheel_surface_speed"] / w.radius,
    )  # fmt: skip


def initial_state(radius: float, speed: float = 0.0) -> np.ndarray:
    """State record of a car rolling straight at ``speed`` [m/s] (wheels at their rolling speed)."""
    w = speed / radius
    return record(STATE, vx=speed, wheel_speed=(w,) * 4, carrier_speed=(w, w), speed_at_exchange=(w, w))
