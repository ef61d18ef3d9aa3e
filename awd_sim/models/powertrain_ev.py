"""Dual-motor EV powertrain with a front:rear torque distribution (seed 001).

Each motor: T_m <= min(T_max, P_max / omega_m) (seed 001's motor limits), reduction ratio G and gear
efficiency eta to its axle carrier. The driver's demand is a total axle torque
T_dem = throttle * system_torque_max, limited by the shared battery power
(T_f w_f + T_r w_r <= system_power_max), then distributed front:rear by torque_split_front
(0 = 0:100, 0.5 = 50:50, 1 = 100:0 as in seed 001 Table 2); each axle's share is then clipped by its
own motor's limits. The per-step arithmetic is the kernel :func:`axle_torques` on an EV_PARAMS record.
"""

from __future__ import annotations

from awd_sim.models.chassis import carrier_speeds
from awd_sim.models.compiled import kernel, make_dtype, record
from awd_sim.params import Motor, Vehicle

__all__ = ["EV_PARAMS", "torque_limit", "motor_torque_limit", "axle_torques", "EvPowertrainModel"]

#: parameters of the dual-motor EV powertrain (per motor: front_*, rear_*)
EV_PARAMS = make_dtype([
    ("split_front", "f8"),  # torque_split_front s
    ("system_torque_max", "f8"),  # [N*m] total axle torque at throttle 1
    ("system_power_max", "f8"),  # [W] shared battery power limit
    ("front_torque_max", "f8"),  # [N*m] at the motor shaft
    ("front_power_max", "f8"),  # [W]
    ("front_ratio", "f8"),  # reduction ratio G, motor -> carrier
    ("front_efficiency", "f8"),
    ("rear_torque_max", "f8"),
    ("rear_power_max", "f8"),
    ("rear_ratio", "f8"),
    ("rear_efficiency", "f8"),
])  # fmt: skip


@kernel
def torque_limit(torque_max: float, power_max: float, omega_m: float) -> float:
    """T_max(omega) = min(T_max, P_max / |omega|) [N*m] at the motor shaft."""
    w = abs(omega_m)
    return torque_max if w * torque_max <= power_max else power_max / w


def motor_torque_limit(m: Motor, omega_m: float) -> float:
    """T_max(omega) = min(T_max, P_max / |omega|) [N*m] at the motor shaft of motor ``m`` (:func:`torque_limit`)."""
    return float(torque_limit(m.torque_max, m.power_max, float(omega_m)))


@kernel
def axle_torques(params, throttle: float, cf: float, cr: float) -> tuple[float, float]:
    """(front, rear) carrier torques [N*m] at the carrier speeds ``cf``, ``cr`` [rad/s]."""
    p = params[0]
    demand = min(max(throttle, 0.0), 1.0) * p.system_torque_max
    s = p.split_front
    w_weighted = s * abs(cf) + (1.0 - s) * abs(cr)  # sum T_a w_a = demand * w_weighted <= P_max
    if demand * w_weighted > p.system_power_max:
        demand = p.system_power_max / w_weighted
    t_f = min(
        s * demand,
        torque_limit(p.front_torque_max, p.front_power_max, cf * p.front_ratio) * p.front_ratio * p.front_efficiency,
    )
    t_r = min(
        (1 - s) * demand,
        torque_limit(p.rear_torque_max, p.rear_power_max, cr * p.rear_ratio) * p.rear_ratio * p.rear_efficiency,
    )
    return t_f, t_r


class EvPowertrainModel:
    """The ``powertrain`` node's model for a dual-motor EV (no internal state)."""

    def __init__(self, vehicle: Vehicle, cosim_step: float, internal_step: float):
        if vehicle.ev is None:
            raise ValueError(f"{vehicle.source}: vehicle {vehicle.name!r} has no EV powertrain")
        self.v, self.ev = vehicle, vehicle.ev
        ev, mf, mr = self.ev, self.ev.motor_front, self.ev.motor_rear
        params = record(
            EV_PARAMS, split_front=ev.torque_split_front, system_torque_max=ev.system_torque_max,
            system_power_max=ev.system_power_max, front_torque_max=mf.torque_max, front_power_max=mf.power_max,
            front_ratio=mf.reduction_ratio, front_efficiency=mf.efficiency, rear_torque_max=mr.torque_max,
            rear_power_max=mr.power_max, rear_ratio=mr.reduction_ratio, rear_efficiency=mr.efficiency,
        )  # fmt: skip
        self._p = params
        # constant reflected inertias [kg*m^2] at the carriers
        self.inertia_front = mf.inertia * mf.reduction_ratio**2 + vehicle.driveline.diff_inertia_front
        self.inertia_rear = mr.inertia * mr.reduction_ratio**2 + vehicle.driveline.diff_inertia_rear

    def outputs(self, throttle: float, wheel_speeds: tuple[float, float, float, float]) -> dict[str, float]:
        cf, cr = carrier_speeds(wheel_speeds)
        t_f, t_r = axle_torques(self._p, float(throttle), float(cf), float(cr))
        return {
            "powertrain_torque_front": float(t_f),
            "powertrain_torque_rear": float(t_r),
            "driveline_inertia_front": self.inertia_front,
            "driveline_inertia_rear": self.inertia_rear,
            "driveline_damping_front": 0.0,  # torque-limited motors: no speed slope modelled
            "driveline_damping_rear": 0.0,
            "engine_speed": 0.0,
            "gear": 0.0,
            "motor_speed_front": cf * self.ev.motor_front.reduction_ratio,
            "motor_speed_rear": cr * self.ev.motor_rear.reduction_ratio,
        }

    def step(self, throttle: float, wheel_speeds: tuple[float, float, float, float]) -> None:
        """Stateless: nothing to advance."""
