"""Dual-motor EV powertrain with a front:rear torque distribution (seed 001).

Each motor: T_m <= min(T_max, P_max / omega_m) (seed 001's motor limits), reduction ratio G and gear
efficiency eta to its axle carrier. The driver's demand is a total axle torque
T_dem = throttle * system_torque_max, limited by the shared battery power
(T_f w_f + T_r w_r <= system_power_max), then distributed front:rear by torque_split_front
(0 = 0:100, 0.5 = 50:50, 1 = 100:0 as in seed 001 Table 2); each axle's share is then clipped by its
own motor's limits.
"""

from __future__ import annotations

from awd_sim.models.chassis import carrier_speeds
from awd_sim.params import Motor, Vehicle

__all__ = ["motor_torque_limit", "EvPowertrainModel"]


def motor_torque_limit(m: Motor, omega_m: float) -> float:
    """T_max(omega) = min(T_max, P_max / |omega|) [N*m] at the motor shaft."""
    w = abs(omega_m)
    return m.torque_max if w * m.torque_max <= m.power_max else m.power_max / w


class EvPowertrainModel:
    """The ``powertrain`` node's model for a dual-motor EV (no internal state)."""

    def __init__(self, vehicle: Vehicle, cosim_step: float, internal_step: float):
        if vehicle.ev is None:
            raise ValueError(f"{vehicle.source}: vehicle {vehicle.name!r} has no EV powertrain")
        self.v, self.ev = vehicle, vehicle.ev

    def outputs(self, throttle: float, wheel_speeds: tuple[float, float, float, float]) -> dict[str, float]:
        ev, mf, mr = self.ev, self.ev.motor_front, self.ev.motor_rear
        cf, cr = carrier_speeds(wheel_speeds)
        demand = min(max(throttle, 0.0), 1.0) * ev.system_torque_max
        s = ev.torque_split_front
        w_weighted = s * abs(cf) + (1.0 - s) * abs(cr)  # sum T_a w_a = demand * w_weighted <= P_max
        if demand * w_weighted > ev.system_power_max:
            demand = ev.system_power_max / w_weighted
        t_f = min(s * demand, motor_torque_limit(mf, cf * mf.reduction_ratio) * mf.reduction_ratio * mf.efficiency)
        t_r = min(
            (1 - s) * demand, motor_torque_limit(mr, cr * mr.reduction_ratio) * mr.reduction_ratio * mr.efficiency
        )
        return {
            "powertrain_torque_front": t_f,
            "powertrain_torque_rear": t_r,
            "driveline_inertia_front": mf.inertia * mf.reduction_ratio**2 + self.v.driveline.diff_inertia_front,
            "driveline_inertia_rear": mr.inertia * mr.reduction_ratio**2 + self.v.driveline.diff_inertia_rear,
            "driveline_damping_front": 0.0,  # torque-limited motors: no speed slope modelled
            "driveline_damping_rear": 0.0,
            "engine_speed": 0.0,
            "gear": 0.0,
            "motor_speed_front": cf * mf.reduction_ratio,
            "motor_speed_rear": cr * mr.reduction_ratio,
        }

    def step(self, throttle: float, wheel_speeds: tuple[float, float, float, float]) -> None:
        """Stateless: nothing to advance."""
