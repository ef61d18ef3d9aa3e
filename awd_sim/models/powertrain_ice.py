"""ICE powertrain: engine, torque converter, automatic transmission, final drive (seed 000 §2.1).

Power flow (seed 000 fig. 1, eqs 1-4, all speeds in rad/s, torques in N*m):

    eq 1  I_e alpha_e = T_e - T_c                 engine; T_c is the converter pump torque
    eq 2  I_t alpha_t = T_c' - T_d / N_t          turbine + gearbox (T_c' the turbine torque)
    eq 3  I_d alpha_d = T_d - T_a / N_f           differential
    eq 4  I_w alpha_w = T_a - r F_x               wheel (in awd_sim.models.chassis)

The gearbox and differential are rigid, so eqs 2-3 fold into the driveline: the powertrain hands the
chassis its torque at the front differential carrier, N_t N_f eta T_turbine, together with the
inertia it drags, (I_t + [I_e if locked]) (N_t N_f)^2 + I_d, which the chassis adds to the carrier.
That is exactly how eq 5 combines eqs 1-4 when the converter is locked:
F_x = [N_f T_e - (I_w + N_f^2 (I_e + I_t) + N_f^2 I_d) alpha_w] / r  (eq 5, N_f there being the
overall ratio). With the converter slipping, the engine is its own state (eq 1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from awd_sim.models.chassis import carrier_speeds
from awd_sim.models.lookup import Table1D, Table2D
from awd_sim.params import Vehicle

__all__ = ["IceState", "IcePowertrainModel", "converter_torques"]


@dataclass
class IceState:
    """Named states of the ICE powertrain."""

    engine_speed: float  # omega_e [rad/s]
    gear: int  # engaged gear, 1-based
    target_gear: int  # gear being shifted into (== gear when not shifting)
    shifting: bool = False  # a shift with shift_dynamics is under way
    shift_elapsed: float = 0.0  # time since the shift began [s]
    since_shift: float = 10.0  # time since the last shift ended [s]
    locked: bool = False  # lock-up clutch closed


def converter_torques(omega_e: float, omega_t: float, k_table: Table1D, tr_table: Table1D, k_scale: float):
    """(pump, turbine) torques [N*m] of the converter, seed 000 eq 1-2 'T_c'.

    SR = omega_t/omega_e. Drive (SR <= 1): T_pump = (omega_e / K(SR))^2, T_turbine = TR(SR) T_pump.
    Overrun (SR > 1): the converter acts as a fluid coupling with the roles swapped,
    T_pump = -(omega_t / K(1/SR))^2 and TR = 1.
    """
    if omega_e <= 1e-6 and omega_t <= 1e-6:
        return 0.0, 0.0
    if omega_t <= omega_e:
        sr = max(omega_t, 0.0) / omega_e
        tp = (omega_e / (k_scale * k_table(sr))) ** 2
        return tp, tr_table(sr) * tp
    sr = max(omega_e, 0.0) / omega_t
    tp = -((omega_t / (k_scale * k_table(sr))) ** 2)
    return tp, tp


class IcePowertrainModel:
    """The ``powertrain`` node's model for an ICE vehicle (front-based: drives the front carrier).

    Inputs each co-simulation step: ``throttle`` [0-1] and the wheel speeds [rad/s] (the front carrier
    speed of an open differential is the mean of its wheels). Outputs: ``powertrain_torque_front|rear``,
    ``driveline_inertia_front|rear``, ``engine_speed``, ``gear``.
    """

    IDLE_GAIN = 2.0  # idle governor gain [N*m per rad/s]
    MIN_TIME_BETWEEN_SHIFTS = 1.0  # [s], against hunting

    def __init__(self, vehicle: Vehicle, cosim_step: float, internal_step: float):
        if vehicle.ice is None:
            raise ValueError(f"{vehicle.source}: vehicle {vehicle.name!r} has no ICE powertrain")
        self.v = vehicle
        self.e, self.tc, self.tr = vehicle.ice.engine, vehicle.ice.torque_converter, vehicle.ice.transmission
        self.dt, self.n_sub = cosim_step, max(1, int(round(cosim_step / internal_step)))
        self.map = Table2D(self.e.map_speed, self.e.map_throttle, self.e.map_torque)
        self.k_table = Table1D(self.tc.speed_ratio, self.tc.capacity_factor)
        self.tr_table = Table1D(self.tc.speed_ratio, self.tc.torque_ratio)
        self.has_tc = vehicle.on("torque_converter")
        self.k_scale = vehicle.value("torque_converter", "capacity_scale") if self.has_tc else 1.0
        self.shift_dyn = vehicle.on("shift_dynamics")
        self.shift_time = vehicle.value("shift_dynamics", "shift_time")
        self.dip = vehicle.value("shift_dynamics", "torque_dip")
        self.nf = vehicle.driveline.final_drive_ratio
        self.state = IceState(engine_speed=self.e.idle_speed, gear=1, target_gear=1)

    def start_rolling(self, speed: float, throttle: float = 0.3) -> None:
        """Initial state of a run that starts at ``speed`` [m/s]: the gear the schedule holds at a cruising
        ``throttle``, the engine at the turbine speed, the lock-up closed where it would be."""
        st = self.state
        gear = 1 + sum(speed > self._upshift_speed(g, throttle) for g in range(1, len(self.tr.gear_ratios)))
        st.gear = st.target_gear = gear
        omega_t = speed / self.v.wheels.radius * self.nf * self._ratio(gear)
        st.engine_speed = max(omega_t, self.e.idle_speed)
        tc = self.tc
        st.locked = self.has_tc and tc.lockup_gear > 0 and gear >= tc.lockup_gear and omega_t > tc.lockup_speed
        st.since_shift = self.MIN_TIME_BETWEEN_SHIFTS

    # -- engine ------------------------------------------------------------------------------
    def engine_torque(self, omega_e: float, throttle: float) -> float:
        """T_e(omega_e, throttle) from the map, plus the idle governor below idle and fuel cut above max."""
        if omega_e >= self.e.max_speed:
            return min(0.0, self.map(omega_e, 0.0))
        t = self.map(omega_e, throttle)
        if omega_e < self.e.idle_speed:
            t = max(t, min(self.IDLE_GAIN * (self.e.idle_speed - omega_e), self.map(omega_e, 1.0)))
        return t

    # -- helpers -----------------------------------------------------------------------------
    def _upshift_speed(self, gear: int, throttle: float) -> float:
        """Vehicle speed [m/s] above which the schedule shifts up from ``gear`` at ``throttle`` [0-1]."""
        tr = self.tr
        lo, hi = tr.upshift_speed_low_throttle[gear - 1], tr.upshift_speed_full_throttle[gear - 1]
        return lo + throttle * (hi - lo)

    def _ratio(self, gear: int) -> float:
        return self.tr.gear_ratios[gear - 1]

    def _turbine_speed(self, carrier_front: float) -> float:
        return carrier_front * self.nf * self._ratio(self.state.gear)

    def _shift_factor(self) -> float:
        st = self.state
        if not st.shifting:
            return 1.0
        return 1.0 - self.dip * math.sin(math.pi * min(st.shift_elapsed / self.shift_time, 1.0))

    def _coupled(self) -> bool:
        """Engine rigidly tied to the gearbox input (lock-up closed, or no converter modelled)."""
        return self.state.locked or not self.has_tc

    # -- co-simulation interface -------------------------------------------------------------
    def outputs(self, throttle: float, wheel_speeds: tuple[float, float, float, float]) -> dict[str, float]:
        st = self.state
        carrier_f, _ = carrier_speeds(wheel_speeds)
        omega_t = self._turbine_speed(carrier_f)
        n, g = self.nf * self._ratio(st.gear), st.gear - 1
        eta = self.tr.gear_efficiencies[g]
        if self._coupled():
            omega_e = max(omega_t, self.e.idle_speed) if not self.has_tc else omega_t
            t_in = self.engine_torque(omega_e, throttle)
            launch_slip = not self.has_tc and omega_t < self.e.idle_speed  # ideal launch clutch slipping
            inertia = (self.tr.gear_inertias[g] + (0.0 if launch_slip else self.e.inertia)) * n * n
        else:
            omega_e = st.engine_speed
            _, t_in = converter_torques(omega_e, omega_t, self.k_table, self.tr_table, self.k_scale)
            inertia = self.tr.gear_inertias[g] * n * n
        t_out = n * t_in * (eta if t_in >= 0.0 else 1.0 / eta) * self._shift_factor()
        return {
            "powertrain_torque_front": t_out,
            "powertrain_torque_rear": 0.0,
            "driveline_inertia_front": inertia + self.v.driveline.diff_inertia_front,
            "driveline_inertia_rear": self.v.driveline.diff_inertia_rear,
            "driveline_damping_front": 0.0,  # dT/d(omega_carrier) [N*m*s/rad]; 0 = explicit exchange
            "driveline_damping_rear": 0.0,
            "engine_speed": omega_e,
            "gear": float(st.gear),
            "motor_speed_front": 0.0,
            "motor_speed_rear": 0.0,
        }

    def step(self, throttle: float, wheel_speeds: tuple[float, float, float, float]) -> None:
        """Advance engine speed, lock-up and shift state by one co-simulation step (inputs held)."""
        st = self.state
        carrier_f, _ = carrier_speeds(wheel_speeds)
        omega_t = self._turbine_speed(carrier_f)
        if self._coupled():
            st.engine_speed = max(omega_t, self.e.idle_speed) if not self.has_tc else omega_t
        else:
            h = self.dt / self.n_sub
            w = st.engine_speed
            for _ in range(self.n_sub):
                tp, _ = converter_torques(w, omega_t, self.k_table, self.tr_table, self.k_scale)
                w = max(w + h * (self.engine_torque(w, throttle) - tp) / self.e.inertia, 0.0)
            st.engine_speed = w
        self._update_lockup(omega_t)
        self._update_shift(throttle, carrier_f * self.v.wheels.radius)

    def _update_lockup(self, omega_t: float) -> None:
        st, tc = self.state, self.tc
        if not self.has_tc:
            return
        allowed = tc.lockup_gear > 0 and st.gear >= tc.lockup_gear and not st.shifting
        if not st.locked and allowed and omega_t > tc.lockup_speed and omega_t > 0.9 * st.engine_speed:
            st.locked = True
            st.engine_speed = omega_t
        elif st.locked and (not allowed or omega_t < tc.lockup_speed - 20.0):
            st.locked = False

    def _update_shift(self, throttle: float, speed: float) -> None:
        st, tr = self.state, self.tr
        if st.shifting:
            st.shift_elapsed += self.dt
            if st.shift_elapsed >= 0.5 * self.shift_time and st.gear != st.target_gear:
                self._change_ratio(st.target_gear)
            if st.shift_elapsed >= self.shift_time:
                st.shifting, st.shift_elapsed, st.since_shift = False, 0.0, 0.0
            return
        st.since_shift += self.dt
        if st.since_shift < self.MIN_TIME_BETWEEN_SHIFTS:
            return
        thr = min(max(throttle, 0.0), 1.0)
        new = st.gear
        if st.gear < len(tr.gear_ratios) and speed > self._upshift_speed(st.gear, thr):
            new = st.gear + 1
        elif st.gear > 1 and speed < self._upshift_speed(st.gear - 1, thr) - tr.downshift_hysteresis:
            new = st.gear - 1
        if new == st.gear:
            return
        st.locked = False
        if self.shift_dyn:
            st.target_gear, st.shifting, st.shift_elapsed = new, True, 0.0
        else:
            self._change_ratio(new)
            st.target_gear, st.since_shift = new, 0.0

    def _change_ratio(self, new: int) -> None:
        """Engage gear ``new``. The shift's inertia phase is not resolved: the shift clutches synchronise the
        engine so the converter keeps its speed ratio (omega_e scaled by N_new / N_old; the clutch's energy
        is not tracked)."""
        st = self.state
        st.engine_speed = max(st.engine_speed * self._ratio(new) / self._ratio(st.gear), self.e.idle_speed)
        st.gear = new
