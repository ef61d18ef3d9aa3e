"""ICE powertrain: engine, torque converter, automatic transmission, final drive (seed 000 §2.1).

Power flow (seed 000 fig. 1, eqs 1-4, all speeds in rad/s, torques in N*m):

    eq 1  I_e alpha_e = T_e - T_c                 engine; T_c is the converter pump torque
    eq 2  I_t alpha_t = T_c' - T_d / N_t          turbine + gearbox (T_c' the turbine torque)
    eq 3  I_d alpha_d = T_d - T_a / N_f           differential
    eq 4  I_w alpha_w = T_a - r F_x               wheel (in awd_sim.models.chassis)

With a gear engaged the gearbox and differential are rigid, so eqs 2-3 fold into the driveline: the
powertrain hands the chassis its torque at the front differential carrier, T0 = n eta T_in (n = N_t N_f),
the inertia it drags, (I_t + [I_e if locked]) n^2 + I_d, and the slope D = dT0/d omega_carrier <= 0 (interface
Jacobian, applied implicitly by the chassis). Locked, this is eq 5:
F_x = [N_f T_e - (I_w + N_f^2 (I_e + I_t) + N_f^2 I_d) alpha_w] / r (N_f there the overall ratio).
Converter slipping, the engine is its own state (eq 1), integrated implicitly in its own speed.

Friction elements (awd_sim.models.friction): the lock-up clutch (engine - turbine) engages by a capacity ramp
and locks only when its slip reaches zero; a shift is an inertia phase in which the turbine (eq 2) is a free
state brought from the old to the new gear's synchronous speed by the two shift clutches: the lower-ratio one
carries T >= 0 (slip >= 0), the higher-ratio one T <= 0. Every shift and lock-up books its friction work
T * slip >= 0 in :class:`PowertrainEnergy`; no speed is ever rescaled. shift_dynamics' torque reduction
scales the combustion torque T_e. Published torques are the mean over the step the powertrain then takes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import NamedTuple

from awd_sim.models.chassis import G, carrier_predictor, carrier_speeds
from awd_sim.models.friction import friction_torque, stuck
from awd_sim.models.lookup import Table1D, Table2D
from awd_sim.models.tire import shape_b
from awd_sim.params import Vehicle

__all__ = [
    "IceState",
    "PowertrainEnergy",
    "IcePowertrainModel",
    "converter_torques",
    "check_cosim_stability",
    "exchange_spectral_radius",
]

LOCKUP_RELEASE_MARGIN = 20.0  # [rad/s] the lock-up opens below lockup_speed minus this
LOCKUP_START_SPEED_RATIO = 0.9  # the lock-up starts engaging only above this speed ratio SR
MIN_SHIFT_TIME = 0.15  # [s] inertia phase without shift_dynamics (a quick clutch-to-clutch shift)
STABILITY_MARGIN = 0.02  # spurious growth per co-simulation step the stability check accepts
ROAD_SPEED = 60.0  # [m/s] speed of the weakest tyre damping assumed by the co-simulation stability check


@dataclass
class IceState:
    """Named states of the ICE powertrain (speeds in rad/s)."""

    engine_speed: float  # omega_e, a state while the engine is free (converter open or slipping)
    turbine_speed: float = 0.0  # omega_t at the gearbox input, a state during a shift's inertia phase
    gear: int = 1  # engaged gear, 1-based (the old gear until the oncoming clutch locks)
    target_gear: int = 1  # gear being shifted into (== gear when not shifting)
    shifting: bool = False  # inertia phase under way: turbine free, shift clutches slipping
    shift_elapsed: float = 0.0  # [s] time since the shift began
    shift_duration: float = 0.0  # [s] length of this shift's inertia phase
    since_shift: float = 10.0  # [s] time since the last shift ended
    locked: bool = False  # lock-up clutch stuck (engine rigid with the turbine)
    lockup_capacity: float = 0.0  # [N*m] lock-up clutch capacity (ramps while engaging; 0 = open)
    engine_free: bool = False  # the engine was integrated as a free state in the last step
    turbine_free: bool = False  # the turbine was integrated as a free state in the last step
    steps: int = 0  # co-simulation steps taken (the transmission controller runs every control_period)
    carrier_speed_history: tuple[float, ...] = ()  # [rad/s] front carrier speed at the last two exchanges


@dataclass
class PowertrainEnergy:
    """Powertrain energy ledger over a run [J] (like chassis.Energy).

    combustion = output + dissipated() + change of the free engine/turbine kinetic energy - lock_snap
    - inertia_switch (kinetic energy of bodies rigid with the carrier is the chassis').
    """

    combustion: float = 0.0  # work of T_e (after torque reduction) on the crankshaft
    output: float = 0.0  # work of the published carrier torque at the carrier speed the powertrain saw
    converter: float = 0.0  # T_pump omega_e - T_turbine omega_t >= 0
    lockup: float = 0.0  # lock-up clutch T * slip >= 0
    shift_clutch: float = 0.0  # shift clutches T * slip >= 0
    launch_clutch: float = 0.0  # ideal launch clutch below idle (no converter) T * slip >= 0
    gearbox: float = 0.0  # (1 - eta) gear losses, T_in omega_in - T_out omega_carrier >= 0
    lock_snap: float = 0.0  # kinetic energy gained when a free body joins the carrier (co-simulation O(dt))
    inertia_switch: float = 0.0  # 1/2 (I_t,new - I_t,old) omega_t^2 when the per-gear input inertia switches

    def dissipated(self) -> float:
        return self.converter + self.lockup + self.shift_clutch + self.launch_clutch + self.gearbox

    def add(self, other: PowertrainEnergy) -> None:
        for f in fields(self):
            setattr(self, f.name, getattr(self, f.name) + getattr(other, f.name))


class _Flow(NamedTuple):
    """One internal step's torques [N*m] and accelerations [rad/s^2]."""

    t_comb: float  # combustion torque after torque reduction
    t_pump: float  # converter pump torque (effective, incl. the implicit term)
    t_turb: float  # converter turbine torque
    t_lockup: float  # lock-up clutch, engine -> turbine
    t_in: float  # torque into the gearbox input (turbine side)
    t_lo: float  # shift clutch of the lower ratio (>= 0)
    t_hi: float  # shift clutch of the higher ratio (<= 0)
    t_out: float  # torque at the front carrier
    alpha_e: float
    alpha_t: float
    held: bool = False  # the lock-up clutch sticks over this step (slip ends at zero)


class _Pending(NamedTuple):
    key: tuple
    state: IceState
    energy: PowertrainEnergy
    torque: float  # mean carrier torque over the step [N*m]


def converter_torques(
    omega_e: float, omega_t: float, k_table: Table1D, tr_table: Table1D, k_scale: float, zone: float = 0.02
) -> tuple[float, float]:
    """(pump, turbine) torques [N*m] of the converter, seed 000 eq 1-2 'T_c'.

    SR = omega_t/omega_e. Drive (SR <= 1): T_pump = (omega_e / K(SR))^2 c(SR), T_turbine = TR(SR) T_pump.
    Overrun (SR > 1): a fluid coupling with the roles swapped, T_pump = -(omega_t / K(1/SR))^2 c(1/SR), TR = 1.
    Coupling point: c(x) = min(1, (1 - x) / zone), so both torques go through zero continuously at SR = 1.
    """
    if omega_e <= 1e-6 and omega_t <= 1e-6:
        return 0.0, 0.0
    if omega_t <= omega_e:
        sr = max(omega_t, 0.0) / omega_e
        tp = (omega_e / (k_scale * k_table(sr))) ** 2 * min(1.0, (1.0 - sr) / zone)
        return tp, tr_table(sr) * tp
    sr = max(omega_e, 0.0) / omega_t
    tp = -((omega_t / (k_scale * k_table(sr))) ** 2) * min(1.0, (1.0 - sr) / zone)
    return tp, tp


class IcePowertrainModel:
    """The ``powertrain`` node's model for an ICE vehicle (front-based: drives the front carrier).

    Inputs each co-simulation step: ``throttle`` [0-1] and the wheel speeds [rad/s] (the front carrier
    speed of an open differential is the mean of its wheels). Outputs: ``powertrain_torque_front|rear``,
    ``driveline_inertia_front|rear``, ``driveline_damping_front|rear``, ``engine_speed``, ``gear``.
    """

    def __init__(self, vehicle: Vehicle, cosim_step: float, internal_step: float, check: bool = True):
        if vehicle.ice is None:
            raise ValueError(f"{vehicle.source}: vehicle {vehicle.name!r} has no ICE powertrain")
        self.v = vehicle
        self.e, self.tc, self.tr = vehicle.ice.engine, vehicle.ice.torque_converter, vehicle.ice.transmission
        self.dt, self.n_sub = cosim_step, max(1, int(round(cosim_step / internal_step)))
        self.h = cosim_step / self.n_sub
        self.map = Table2D(self.e.map_speed, self.e.map_throttle, self.e.map_torque)
        self.k_table = Table1D(self.tc.speed_ratio, self.tc.capacity_factor)
        self.tr_table = Table1D(self.tc.speed_ratio, self.tc.torque_ratio)
        self.has_tc = vehicle.on("torque_converter")
        self.k_scale = vehicle.value("torque_converter", "capacity_scale") if self.has_tc else 1.0
        self.shift_dyn = vehicle.on("shift_dynamics")
        self.shift_time = vehicle.value("shift_dynamics", "shift_time")
        self.dip = vehicle.value("shift_dynamics", "torque_dip")
        self.nf = vehicle.driveline.final_drive_ratio
        self.lockup_max = 2.0 * max(self.e.map_torque)  # [N*m] fully engaged lock-up capacity
        self.control_steps = max(1, round(self.tr.control_period / cosim_step))  # steps per controller period
        self.state = IceState(engine_speed=self.e.idle_speed)
        self.energy = PowertrainEnergy()
        self._pending: _Pending | None = None
        if check and self.has_tc:
            check_cosim_stability(vehicle, cosim_step, internal_step)

    def start_rolling(
        self, speed: float, throttle: float = 0.3, gear: int | None = None, engine_speed: float | None = None
    ) -> None:
        """Initial state of a run that starts at ``speed`` [m/s]: ``gear`` if given, else the gear whose turbine
        speed is closest to ``engine_speed`` [rad/s] if given, else the gear the schedule holds at ``throttle``;
        the engine at ``engine_speed`` (or the turbine speed), the lock-up closed where it would be."""
        st, n = self.state, len(self.tr.gear_ratios)
        omega_c = speed / self.v.wheels.radius
        if gear is None and engine_speed is not None:
            gear = min(range(1, n + 1), key=lambda g: abs(omega_c * self.nf * self._ratio(g) - engine_speed))
        if gear is None:
            gear = 1 + sum(speed > self._upshift_speed(g, throttle) for g in range(1, n))
        st.gear = st.target_gear = min(max(int(gear), 1), n)
        omega_t = omega_c * self.nf * self._ratio(st.gear)
        tc = self.tc
        lock_ok = self.has_tc and 0 < tc.lockup_gear <= st.gear and omega_t > tc.lockup_speed
        if engine_speed is not None and abs(engine_speed - omega_t) > (1.0 - LOCKUP_START_SPEED_RATIO) * omega_t:
            lock_ok = False  # the log shows the converter slipping
        st.locked = lock_ok
        st.lockup_capacity = self.lockup_max if lock_ok else 0.0
        st.engine_speed = (
            engine_speed if (engine_speed is not None and not lock_ok) else max(omega_t, self.e.idle_speed)
        )
        st.turbine_speed = omega_t
        st.engine_free = self.has_tc and not lock_ok
        st.since_shift = self.tr.min_time_between_shifts

    # -- engine and converter -----------------------------------------------------------------
    def engine_torque(self, omega_e: float, throttle: float) -> float:
        """T_e(omega_e, throttle) from the map, plus the idle governor below idle and fuel cut above max."""
        if omega_e >= self.e.max_speed:
            return min(0.0, self.map(omega_e, 0.0))
        t = self.map(omega_e, throttle)
        if omega_e < self.e.idle_speed:
            t = max(t, min(self.e.idle_gain * (self.e.idle_speed - omega_e), self.map(omega_e, 1.0)))
        return t

    def _converter(self, omega_e: float, omega_t: float) -> tuple[float, float]:
        return converter_torques(omega_e, omega_t, self.k_table, self.tr_table, self.k_scale, self.tc.coupling_zone)

    # -- helpers -----------------------------------------------------------------------------
    def _upshift_speed(self, gear: int, throttle: float) -> float:
        """Vehicle speed [m/s] above which the schedule shifts up from ``gear`` at ``throttle`` [0-1]."""
        tr = self.tr
        lo, hi = tr.upshift_speed_low_throttle[gear - 1], tr.upshift_speed_full_throttle[gear - 1]
        return lo + throttle * (hi - lo)

    def _downshift_speed(self, gear: int, throttle: float) -> float:
        """Vehicle speed [m/s] below which the schedule shifts down from ``gear + 1`` into ``gear``."""
        tr = self.tr
        if tr.downshift_speed_low_throttle is None:
            lo = tr.upshift_speed_low_throttle[gear - 1] - tr.downshift_hysteresis
        else:
            lo = tr.downshift_speed_low_throttle[gear - 1]
        if tr.downshift_speed_full_throttle is None:
            hi = tr.upshift_speed_full_throttle[gear - 1] - tr.downshift_hysteresis
        else:
            hi = tr.downshift_speed_full_throttle[gear - 1]
        return lo + throttle * (hi - lo)

    def _ratio(self, gear: int) -> float:
        return self.tr.gear_ratios[gear - 1]

    def _eta(self, gear: int, torque: float) -> float:
        """Torque factor of the gear: eta driving, 1/eta when the carrier drives the engine."""
        eta = self.tr.gear_efficiencies[gear - 1]
        return eta if torque >= 0.0 else 1.0 / eta

    def _reduction(self, st: IceState, elapsed: float) -> float:
        """Torque-reduction factor on T_e during a shift: 1 - dip sin(pi t / shift_time)."""
        if not (st.shifting and self.shift_dyn):
            return 1.0
        return 1.0 - self.dip * math.sin(math.pi * min(elapsed / st.shift_duration, 1.0))

    # -- one internal step ---------------------------------------------------------------------
    def _flow(self, st: IceState, throttle: float, wc: float, we: float, wt: float, elapsed: float) -> _Flow:
        """Torques and accelerations over one internal step h with the carrier speed wc held."""
        h, e = self.h, self.e
        f = self._reduction(st, elapsed)
        t_lu = tp = tt = alpha_e = 0.0
        held = False
        if self.has_tc and not st.locked:  # engine free behind the converter, implicit in omega_e
            t_comb = f * self.engine_torque(we, throttle)
            tp, tt = self._converter(we, wt)
            dw = 1e-3 * max(we, 1.0)
            slope = (self._converter(we + dw, wt)[0] - f * self.engine_torque(we + dw, throttle) - tp + t_comb) / dw
            j_e = e.inertia + 0.5 * h * max(slope, 0.0)  # linearised trapezoidal rule: second order, A-stable
            cap = 0.0 if st.shifting else st.lockup_capacity
            t_lu = friction_torque(t_comb - tp, we - wt, j_e, h, cap)
            held = stuck(t_comb - tp, we - wt, j_e, h, cap)
            alpha_e = (t_comb - tp - t_lu) / j_e
            tp = t_comb - t_lu - e.inertia * alpha_e  # the pump torque the implicit step applied
            drive = tt + t_lu
        else:  # engine rigid with the turbine (locked) or held at idle by the ideal launch clutch
            t_comb = drive = f * self.engine_torque(we, throttle)
        g = st.gear
        if not st.shifting:
            t_out = self.nf * self._ratio(g) * self._eta(g, drive) * drive
            return _Flow(t_comb, tp, tt, t_lu, drive, 0.0, 0.0, t_out, alpha_e, 0.0, held)
        joined = not self.has_tc and wt >= e.idle_speed
        i_free = self.tr.gear_inertias[g - 1] + (e.inertia if joined else 0.0)
        tau = max(st.shift_duration - elapsed, h)
        t_net = drive - i_free * (self.nf * self._ratio(st.target_gear) * wc - wt) / tau
        t_lo, t_hi = max(t_net, 0.0), min(t_net, 0.0)
        g_lo, g_hi = sorted((g, st.target_gear), key=self._ratio)
        t_out = self.nf * (
            self._ratio(g_lo) * self._eta(g_lo, t_lo) * t_lo + self._ratio(g_hi) * self._eta(g_hi, t_hi) * t_hi
        )
        alpha_t = (drive - t_net) / i_free
        return _Flow(t_comb, tp, tt, t_lu, drive, t_lo, t_hi, t_out, alpha_e if not joined else alpha_t, alpha_t)

    def _start_speeds(self, st: IceState, wc: float, led: PowertrainEnergy) -> tuple[float, float]:
        """(omega_e, omega_t) at the start of the step: free bodies from the state, rigid ones from the carrier
        speed wc; a body that was free and is now rigid books its speed change as ``lock_snap``."""
        e, i_t = self.e, self.tr.gear_inertias[st.gear - 1]
        wt_rigid = wc * self.nf * self._ratio(st.gear)
        if st.shifting and st.turbine_free:
            wt = st.turbine_speed
        else:
            wt = wt_rigid
            if st.turbine_free:
                led.lock_snap += 0.5 * i_t * (wt * wt - st.turbine_speed**2)
                if not self.has_tc:  # the engine went through the inertia phase with the turbine
                    led.lock_snap += (
                        0.5 * e.inertia * (max(wt, e.idle_speed) ** 2 - max(st.turbine_speed, e.idle_speed) ** 2)
                    )
        if not self.has_tc:
            return max(wt, e.idle_speed), wt
        if st.locked:
            if st.engine_free:
                led.lock_snap += 0.5 * e.inertia * (wt * wt - st.engine_speed**2)
            return wt, wt
        return (st.engine_speed if st.engine_free else wt), wt

    def _advance(self, throttle: float, wheel_speeds: tuple[float, float, float, float]) -> _Pending:
        """Integrate one co-simulation step (inputs held) on a copy of the state; book the energy."""
        st, led, h = replace(self.state), PowertrainEnergy(), self.h
        wc, _ = carrier_speeds(wheel_speeds)
        we, wt = self._start_speeds(st, wc, led)
        engine_free, sync = self.has_tc and not st.locked, wc * self.nf * self._ratio(st.target_gear)
        torque, lock = 0.0, False
        rigid_turbine = not st.shifting
        accel = carrier_predictor(st.carrier_speed_history, wc, self.dt)  # [rad/s^2], as the chassis predicts
        dwt = self.nf * self._ratio(st.gear) * accel if rigid_turbine else 0.0
        for j in range(self.n_sub):
            elapsed = st.shift_elapsed + j * h
            # a turbine rigid with the carrier follows the carrier's predicted (extrapolated) speed
            fl = self._flow(st, throttle, wc, we, wt + 0.5 * h * dwt, elapsed)
            we1, wt1 = we + h * fl.alpha_e, wt + h * (fl.alpha_t if not rigid_turbine else dwt)
            if st.shifting and st.shift_duration - elapsed <= 1.001 * h:
                wt1 = sync  # the last internal step of the inertia phase lands on the synchronous speed
            lock = fl.held
            if lock:
                we1 = wt1  # the lock-up holds: its slip ends at zero (friction element)
            if not self.has_tc:
                we1 = max(wt1, self.e.idle_speed)
            self._book(led, st, fl, wc, we, wt, we1, wt1)
            torque += fl.t_out
            we, wt = we1, wt1
        st.engine_speed, st.turbine_speed = we, wt
        st.engine_free, st.turbine_free = engine_free, st.shifting
        st.carrier_speed_history = (st.carrier_speed_history + (wc,))[-2:]
        st.steps += 1
        st.locked = st.locked or lock
        gear = st.gear
        self._update_lockup(st, wt)
        self._update_shift(st, throttle, wc * self.v.wheels.radius)
        if st.gear != gear:  # the oncoming clutch locked: the input inertia is the new gear's from now on
            i_t = self.tr.gear_inertias
            led.inertia_switch += 0.5 * (i_t[st.gear - 1] - i_t[gear - 1]) * wt * wt
        return _Pending((throttle, wc), st, led, torque / self.n_sub)

    def _book(self, led: PowertrainEnergy, st: IceState, fl: _Flow, wc: float, we, wt, we1, wt1) -> None:
        """Work over one internal step: constant torques, linear speeds -> exact with the mean speeds."""
        h, nf = self.h, self.nf
        wem, wtm = 0.5 * (we + we1), 0.5 * (wt + wt1)
        led.combustion += h * fl.t_comb * wem
        led.output += h * fl.t_out * wc
        if self.has_tc and not st.locked:
            led.converter += h * (fl.t_pump * wem - fl.t_turb * wtm)
            led.lockup += h * fl.t_lockup * (wem - wtm)
        elif not self.has_tc:
            led.launch_clutch += h * fl.t_in * (wem - wtm)
        if st.shifting:
            lo, hi = sorted((st.gear, st.target_gear), key=self._ratio)
            w_lo, w_hi = nf * self._ratio(lo) * wc, nf * self._ratio(hi) * wc
            led.shift_clutch += h * (fl.t_lo * (wtm - w_lo) + fl.t_hi * (wtm - w_hi))
            led.gearbox += h * (fl.t_lo * w_lo + fl.t_hi * w_hi - fl.t_out * wc)
        else:
            led.gearbox += h * (fl.t_in * wtm - fl.t_out * wc)

    # -- co-simulation interface -------------------------------------------------------------
    def _pending_for(self, throttle: float, wheel_speeds: tuple[float, float, float, float]) -> _Pending:
        wc, _ = carrier_speeds(wheel_speeds)
        if self._pending is None or self._pending.key != (throttle, wc):
            self._pending = self._advance(throttle, wheel_speeds)
        return self._pending

    def outputs(self, throttle: float, wheel_speeds: tuple[float, float, float, float]) -> dict[str, float]:
        """Signals at t_k: the carrier torque is the mean over the step this powertrain takes with these inputs."""
        st = self.state
        wc, _ = carrier_speeds(wheel_speeds)
        we, _ = self._start_speeds(st, wc, PowertrainEnergy())
        g = st.gear
        n = self.nf * self._ratio(g)
        if st.shifting:
            inertia = 0.0
        else:
            engine_rigid = st.locked or (not self.has_tc and n * wc >= self.e.idle_speed)
            inertia = (self.tr.gear_inertias[g - 1] + (self.e.inertia if engine_rigid else 0.0)) * n * n
        return {
            "powertrain_torque_front": self._pending_for(throttle, wheel_speeds).torque,
            "powertrain_torque_rear": 0.0,
            "driveline_inertia_front": inertia + self.v.driveline.diff_inertia_front,
            "driveline_inertia_rear": self.v.driveline.diff_inertia_rear,
            "driveline_damping_front": self._damping(throttle, wc, we),
            "driveline_damping_rear": 0.0,
            "engine_speed": we,
            "gear": float(g),
            "motor_speed_front": 0.0,
            "motor_speed_rear": 0.0,
        }

    def _damping(self, throttle: float, wc: float, we: float) -> float:
        """D = dT0/d omega_carrier [N*m*s/rad] <= 0: n^2 eta dT_turbine/d omega_t (converter slipping),
        n^2 eta dT_e/d omega_e (engine rigid), 0 while a shift clutch slips."""
        st = self.state
        if st.shifting:
            return 0.0
        n = self.nf * self._ratio(st.gear)
        wt = n * wc
        dw = 1e-3 * max(abs(wt), 1.0)
        if self.has_tc and not st.locked:
            tt = self._converter(we, wt)[1]
            slope = (self._converter(we, wt + dw)[1] - self._converter(we, wt - dw)[1]) / (2.0 * dw)
        elif st.locked or wt >= self.e.idle_speed:
            tt = self.map(wt, throttle)
            slope = (self.map(wt + dw, throttle) - self.map(wt - dw, throttle)) / (2.0 * dw)
        else:
            return 0.0
        return min(n * n * self._eta(st.gear, tt) * slope, 0.0)

    def step(self, throttle: float, wheel_speeds: tuple[float, float, float, float]) -> None:
        """Advance engine, turbine, lock-up and shift state by one co-simulation step (inputs held)."""
        p = self._pending_for(throttle, wheel_speeds)
        self.state, self._pending = p.state, None
        self.energy.add(p.energy)

    def _update_lockup(self, st: IceState, omega_t: float) -> None:
        """Lock-up command: engage (capacity ramp) in gear >= lockup_gear above lockup_speed, open otherwise."""
        tc = self.tc
        if not self.has_tc:
            return
        allowed = 0 < tc.lockup_gear <= st.gear and not st.shifting
        if not allowed or omega_t < tc.lockup_speed - LOCKUP_RELEASE_MARGIN:
            st.locked, st.lockup_capacity = False, 0.0
        elif not st.locked and (st.lockup_capacity > 0.0 or omega_t > tc.lockup_speed):
            if st.lockup_capacity > 0.0 or omega_t > LOCKUP_START_SPEED_RATIO * st.engine_speed:
                st.lockup_capacity = min(st.lockup_capacity + self.lockup_max * self.dt / tc.lockup_ramp_time,
                                         self.lockup_max)  # fmt: skip

    def _update_shift(self, st: IceState, throttle: float, speed: float) -> None:
        """Shift schedule; a shift opens the lock-up and starts an inertia phase (shift_time, else MIN_SHIFT_TIME)."""
        tr = self.tr
        if st.shifting:
            st.shift_elapsed += self.dt
            if st.shift_elapsed >= st.shift_duration - 0.5 * self.dt:
                st.gear, st.shifting, st.shift_elapsed, st.since_shift = st.target_gear, False, 0.0, 0.0
            return
        st.since_shift += self.dt
        if st.since_shift < tr.min_time_between_shifts or st.steps % self.control_steps:
            return
        thr = min(max(throttle, 0.0), 1.0)
        new = st.gear
        if st.gear < len(tr.gear_ratios) and speed > self._upshift_speed(st.gear, thr):
            new = st.gear + 1
        elif st.gear > 1 and speed < self._downshift_speed(st.gear - 1, thr):
            new = st.gear - 1
        if new == st.gear:
            return
        st.locked, st.lockup_capacity = False, 0.0
        st.target_gear, st.shifting, st.shift_elapsed = new, True, 0.0
        st.shift_duration = self.dt * max(1, round((self.shift_time if self.shift_dyn else MIN_SHIFT_TIME) / self.dt))


def _radius(m11: float, m12: float, m21: float, m22: float) -> float:
    """Largest eigenvalue magnitude of a real 2x2 matrix."""
    tr, det = m11 + m22, m11 * m22 - m12 * m21
    disc = tr * tr - 4.0 * det
    if disc >= 0.0:
        return max(abs(0.5 * (tr + math.sqrt(disc))), abs(0.5 * (tr - math.sqrt(disc))))
    return math.sqrt(det)


def exchange_spectral_radius(
    pt: IcePowertrainModel, gear: int, sr: float, omega_e: float, jacobian: bool = True
) -> tuple[float, float]:
    """(co-simulated, exact) spectral radius of the linearised one-step map of (delta omega_e, delta omega_c).

    Linearised at (gear, SR, omega_e, full throttle): I_e de/dt = -a e - b n w, J dw/dt = n eta (c e + d n w)
    - R w, with a = d(T_p - T_e)/d omega_e, b = dT_p/d omega_t, c = dT_t/d omega_e, d = dT_t/d omega_t,
    J = 2 I_w + I_t n^2 + I_d, R = r^2 C_kappa / ROAD_SPEED (weakest tyre damping). Co-simulated: the engine
    implicit in max(a, 0) with w held; the published torque the step mean; the carrier implicit in
    D = n^2 eta d (``jacobian``, else D = 0) and R with e held. Exact: exp(A dt) of the continuous system.
    """
    v, e, h = pt.v, pt.e, pt.h
    n, eta = pt.nf * pt._ratio(gear), pt.tr.gear_efficiencies[gear - 1]
    wt = sr * omega_e
    dw = 1e-3 * max(omega_e, 1.0)
    tp0, tt0 = pt._converter(omega_e, wt)
    tpe, tte = pt._converter(omega_e + dw, wt)
    tpt, ttt = pt._converter(omega_e, wt + dw)
    a = (tpe - tp0 - pt.engine_torque(omega_e + dw, 1.0) + pt.engine_torque(omega_e, 1.0)) / dw
    b, c, d = (tpt - tp0) / dw, (tte - tt0) / dw, (ttt - tt0) / dw
    j_c = 2 * v.wheels.inertia + pt.tr.gear_inertias[gear - 1] * n * n + v.driveline.diff_inertia_front
    damping = min(n * n * eta * d, 0.0) if jacobian else 0.0
    t = v.tire
    fz_front = G * v.body.mass * (v.body.wheelbase - v.body.cg_to_front_axle) / v.body.wheelbase
    c_kappa = t.peak_friction * fz_front * shape_b(t.shape_factor) * t.shape_factor / t.slip_at_peak
    road = v.wheels.radius**2 * c_kappa / ROAD_SPEED  # [N*m*s/rad]
    cols = []
    for de, dc in ((1.0, 0.0), (0.0, 1.0)):
        x, t_mean = de, 0.0
        for _ in range(pt.n_sub):
            t_mean += n * eta * (c * x + d * n * dc) / pt.n_sub
            x += h * (-a * x - b * n * dc) / (e.inertia + h * max(a, 0.0))
        w = dc
        for _ in range(pt.n_sub):
            w += h * (t_mean + damping * (w - dc) - road * w) / (j_c - h * damping + h * road)
        cols.append((x, w))
    (m11, m21), (m12, m22) = cols
    a11, a12, a21, a22 = -a / e.inertia, -b * n / e.inertia, n * eta * c / j_c, (n * n * eta * d - road) / j_c
    tr, det = a11 + a22, a11 * a22 - a12 * a21
    disc = tr * tr - 4.0 * det
    re_max = 0.5 * (tr + math.sqrt(disc)) if disc >= 0.0 else 0.5 * tr
    return _radius(m11, m12, m21, m22), math.exp(re_max * pt.dt)


def check_cosim_stability(
    vehicle: Vehicle, cosim_step: float, internal_step: float, margin: float = STABILITY_MARGIN
) -> float:
    """Worst spurious growth per step, rho_cosim - max(rho_exact, 1), of the engine/converter/carrier exchange
    over gears, SR table points and engine speeds (idle, 1/2 and 9/10 of max) at full throttle; ValueError
    naming the file, the step and the limit ``margin`` if it is exceeded."""
    pt = IcePowertrainModel(vehicle, cosim_step, internal_step, check=False)
    worst, where = -1.0, ""
    e = vehicle.ice.engine
    for g in range(1, len(pt.tr.gear_ratios) + 1):
        for sr in pt.tc.speed_ratio[:-1]:
            for we in (e.idle_speed, 0.5 * e.max_speed, 0.9 * e.max_speed):
                rho, rho_exact = exchange_spectral_radius(pt, g, sr, we)
                if rho - max(rho_exact, 1.0) > worst:
                    worst, where = rho - max(rho_exact, 1.0), f"gear {g}, SR {sr:.2f}, engine speed {we:.0f} rad/s"
    if worst > margin:
        raise ValueError(
            f"{vehicle.source or vehicle.name}: cosim_step {cosim_step} s is outside the stable region of the "
            f"engine/converter/carrier exchange (spurious growth {worst:.3f} per step > limit {margin} "
            f"at {where}); use a smaller cosim_step"
        )
    return worst
