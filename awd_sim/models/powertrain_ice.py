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

import numpy as np

from awd_sim.models.chassis import G, carrier_speeds
from awd_sim.models.compiled import fields_of, kernel, make_dtype, record
from awd_sim.models.exchange import predicted_acceleration
from awd_sim.models.friction import friction_torque, stuck
from awd_sim.models.lookup import Table1D, Table2D, interp1, interp2
from awd_sim.models.tire import shape_b
from awd_sim.params import ParamsError, Vehicle

__all__ = [
    "ICE_PARAMS",
    "ICE_STATE",
    "ICE_ENERGY",
    "PowertrainEnergy",
    "IcePowertrainModel",
    "converter_torques",
    "commanded_gear",
    "check_cosim_stability",
    "exchange_spectral_radius",
]

LOCKUP_RELEASE_MARGIN = 20.0  # [rad/s] the lock-up opens below lockup_speed minus this
SLIPPING_START_SPEED_RATIO = 0.9  # a logged start below this speed ratio SR shows the converter slipping (open)
SHIFT_START_MATCH = 0.02  # a logged start this close (relative) to a neighbouring gear's synchronous speed
MIN_SHIFT_TIME = 0.15  # [s] inertia phase without shift_dynamics (a quick clutch-to-clutch shift)
STABILITY_MARGIN = 0.02  # spurious growth per co-simulation step the stability check accepts
ROAD_SPEED = 60.0  # [m/s] speed of the weakest tyre damping assumed by the co-simulation stability check
MAX_POINTS = 64  # breakpoints per table axis the parameters record holds
MAX_GEARS = 16  # gears the parameters record holds

#: parameters of one ICE powertrain, built once from the Vehicle (tables padded to MAX_POINTS, with lengths)
ICE_PARAMS = make_dtype([
    ("map_speed", "f8", (MAX_POINTS,)),  # [rad/s] engine map speed breakpoints
    ("map_throttle", "f8", (MAX_POINTS,)),  # [1] engine map throttle breakpoints
    ("map_torque", "f8", (MAX_POINTS, MAX_POINTS)),  # [N*m] map_torque[j, i] at (map_speed[i], map_throttle[j])
    ("n_speed", "i8"),
    ("n_throttle", "i8"),
    ("tc_speed_ratio", "f8", (MAX_POINTS,)),  # [1] converter SR breakpoints
    ("tc_capacity", "f8", (MAX_POINTS,)),  # K(SR) [rad/s/sqrt(N*m)]
    ("tc_torque_ratio", "f8", (MAX_POINTS,)),  # TR(SR) [1]
    ("n_tc", "i8"),
    ("gear_ratio", "f8", (MAX_GEARS,)),  # N_t per gear
    ("gear_inertia", "f8", (MAX_GEARS,)),  # I_t [kg*m^2] per gear
    ("gear_efficiency", "f8", (MAX_GEARS,)),  # eta per gear
    ("upshift_low", "f8", (MAX_GEARS,)),  # [m/s] up from gear i at throttle 0
    ("upshift_full", "f8", (MAX_GEARS,)),  # [m/s] up from gear i at throttle 1
    ("downshift_low", "f8", (MAX_GEARS,)),  # [m/s] down into gear i at throttle 0 (hysteresis applied)
    ("downshift_full", "f8", (MAX_GEARS,)),  # [m/s] down into gear i at throttle 1
    ("n_gears", "i8"),
    ("has_tc", "b1"),  # effect torque_converter (else an ideal launch clutch holds the engine at idle)
    ("shift_dyn", "b1"),  # effect shift_dynamics (torque reduction over the shift)
    ("k_scale", "f8"),  # converter capacity_scale (1 without the converter)
    ("k_coast", "f8"),  # converter coast_capacity_scale: K multiplier in overrun (1 without the converter)
    ("coupling_zone", "f8"),
    ("dip", "f8"),  # shift_dynamics torque_dip
    ("downshift_dip", "f8"),  # shift_dynamics downshift_dip: share of the dip on a downshift
    ("gear_target", "b1"),  # transmission gear_signal == "target": the gear output reports the target gear
    ("shift_duration", "f8"),  # [s] inertia phase: shift_time (or MIN_SHIFT_TIME) in whole co-simulation steps
    ("torque_phase", "f8"),  # [s] shift_dynamics torque_phase_time in whole co-simulation steps (0: none)
    ("speed_blend", "f8"),  # shift_dynamics speed_blend: 0 linear, 1 cosine turbine speed over the inertia phase
    ("final_drive", "f8"),  # N_f
    ("lockup_max", "f8"),  # [N*m] fully engaged lock-up capacity
    ("lockup_speed", "f8"),  # [rad/s]
    ("lockup_gear", "i8"),
    ("lockup_ramp_time", "f8"),  # [s]
    ("lockup_min_sr", "f8"),  # torque_converter lockup_min_speed_ratio: SR the lock-up waits for
    ("min_time_between_shifts", "f8"),  # [s]
    ("control_steps", "i8"),  # co-simulation steps per transmission controller period
    ("engine_inertia", "f8"),  # I_e [kg*m^2]
    ("idle_speed", "f8"),  # [rad/s]
    ("max_speed", "f8"),  # [rad/s]
    ("idle_gain", "f8"),  # [N*m*s/rad]
    ("wheel_radius", "f8"),  # [m]
    ("diff_inertia_front", "f8"),  # [kg*m^2]
    ("dt", "f8"),  # [s] co-simulation step
    ("h", "f8"),  # [s] internal step dt / n_sub
    ("n_sub", "i8"),
])  # fmt: skip

#: named states of the ICE powertrain (speeds in rad/s)
ICE_STATE = make_dtype([
    ("engine_speed", "f8"),  # omega_e, a state while the engine is free (converter open or slipping)
    ("turbine_speed", "f8"),  # omega_t at the gearbox input, a state during a shift's inertia phase
    ("gear", "i8"),  # engaged gear, 1-based (the old gear until the oncoming clutch locks)
    ("target_gear", "i8"),  # gear being shifted into (== gear when not shifting)
    ("shifting", "b1"),  # a shift under way: its torque phase (turbine rigid) or inertia phase (turbine free)
    ("shift_elapsed", "f8"),  # [s] time since the shift began
    ("shift_duration", "f8"),  # [s] length of this shift: its inertia phase plus its torque phase
    ("since_shift", "f8"),  # [s] time since the last shift ended
    ("locked", "b1"),  # lock-up clutch stuck (engine rigid with the turbine)
    ("lockup_capacity", "f8"),  # [N*m] lock-up clutch capacity (ramps while engaging; 0 = open)
    ("engine_free", "b1"),  # the engine was integrated as a free state in the last step
    ("turbine_free", "b1"),  # the turbine was integrated as a free state in the last step
    ("steps", "i8"),  # co-simulation steps taken (the transmission controller runs every control_period)
    ("carrier_older", "f8"),  # [rad/s] front carrier speed two exchanges ago
    ("carrier_old", "f8"),  # [rad/s] front carrier speed at the last exchange
    ("carrier_count", "i8"),  # how many of those two exist (0, 1, 2)
    ("gear_command", "i8"),  # gear given as an input (a replay in the logged gear: command_gear); 0: the schedule
])  # fmt: skip

#: powertrain energy ledger [J], see PowertrainEnergy
ICE_ENERGY = make_dtype([
    ("combustion", "f8"),  # work of T_e (after torque reduction) on the crankshaft
    ("output", "f8"),  # work of the published carrier torque at the carrier speed the powertrain saw
    ("converter", "f8"),  # T_pump omega_e - T_turbine omega_t >= 0
    ("lockup", "f8"),  # lock-up clutch T * slip >= 0
    ("shift_clutch", "f8"),  # shift clutches T * slip >= 0
    ("launch_clutch", "f8"),  # ideal launch clutch below idle (no converter) T * slip >= 0
    ("gearbox", "f8"),  # (1 - eta) gear losses, T_in omega_in - T_out omega_carrier >= 0
    ("lock_snap", "f8"),  # kinetic energy gained when a free body joins the carrier (co-simulation O(dt))
    ("inertia_switch", "f8"),  # 1/2 (I_t,new - I_t,old) omega_t^2 when the per-gear input inertia switches
])  # fmt: skip


class PowertrainEnergy:
    """Powertrain energy ledger over a run [J] (like chassis.Energy): read-only attribute view of an ICE_ENERGY record.

    combustion = output + dissipated() + change of the free engine/turbine kinetic energy - lock_snap
    - inertia_switch (kinetic energy of bodies rigid with the carrier is the chassis').
    """

    __slots__ = ("_arr",)

    def __init__(self, arr: np.ndarray | None = None):
        self._arr = record(ICE_ENERGY) if arr is None else arr

    def __getattr__(self, name: str) -> float:
        if name in ICE_ENERGY.names:
            return float(self._arr[0][name])
        raise AttributeError(name)

    def __repr__(self) -> str:
        return "PowertrainEnergy(" + ", ".join(f"{n}={getattr(self, n)!r}" for n in ICE_ENERGY.names) + ")"

    def dissipated(self) -> float:
        return self.converter + self.lockup + self.shift_clutch + self.launch_clutch + self.gearbox


# -- engine and converter -------------------------------------------------------------------------------------
@kernel
def converter_kernel(omega_e, omega_t, k_xs, k_ys, k_n, tr_xs, tr_ys, tr_n, k_scale, zone, k_coast):
    """(pump, turbine) torques [N*m] of the converter, seed 000 eq 1-2 'T_c' (K(SR) and TR(SR) as tables).

    SR = omega_t/omega_e. Drive (SR <= 1): T_pump = (omega_e / K(SR))^2 c(SR), T_turbine = TR(SR) T_pump.
    Overrun (SR > 1): a fluid coupling with the roles swapped, T_pump = -(omega_t / (k_coast K(1/SR)))^2 c(1/SR),
    TR = 1 (k_coast: the overrun characteristic's K multiplier, effect parameter coast_capacity_scale).
    Coupling point: c(x) = min(1, (1 - x) / zone), so both torques go through zero continuously at SR = 1.
    """
    if omega_e <= 1e-6 and omega_t <= 1e-6:
        return 0.0, 0.0
    if omega_t <= omega_e:
        sr = max(omega_t, 0.0) / omega_e
        q = omega_e / (k_scale * interp1(k_xs, k_ys, k_n, sr))
        tp = q * q * min(1.0, (1.0 - sr) / zone)
        return tp, interp1(tr_xs, tr_ys, tr_n, sr) * tp
    sr = max(omega_e, 0.0) / omega_t
    q = omega_t / (k_scale * k_coast * interp1(k_xs, k_ys, k_n, sr))
    tp = -(q * q) * min(1.0, (1.0 - sr) / zone)
    return tp, tp


def converter_torques(
    omega_e: float, omega_t: float, k_table: Table1D, tr_table: Table1D, k_scale: float, zone: float = 0.02,
    k_coast: float = 1.0,
) -> tuple[float, float]:  # fmt: skip
    """(pump, turbine) torques [N*m] of the converter with the K-factor and torque-ratio tables (converter_kernel)."""
    tp, tt = converter_kernel(
        float(omega_e), float(omega_t), k_table.xs, k_table.ys, k_table.n, tr_table.xs, tr_table.ys, tr_table.n,
        float(k_scale), float(zone), float(k_coast),
    )  # fmt: skip
    return float(tp), float(tt)


@kernel
def _converter(p, omega_e, omega_t):
    return converter_kernel(
        omega_e, omega_t, p.tc_speed_ratio, p.tc_capacity, p.n_tc, p.tc_speed_ratio, p.tc_torque_ratio, p.n_tc,
        p.k_scale, p.coupling_zone, p.k_coast,
    )  # fmt: skip


@kernel
def _engine_map(p, omega_e, throttle):
    return interp2(p.map_speed, p.n_speed, p.map_throttle, p.n_throttle, p.map_torque, omega_e, throttle)


@kernel
def _engine_torque(p, omega_e, throttle):
    """T_e(omega_e, throttle) from the map, plus the idle governor below idle and fuel cut above max."""
    if omega_e >= p.max_speed:
        return min(0.0, _engine_map(p, omega_e, 0.0))
    t = _engine_map(p, omega_e, throttle)
    if omega_e < p.idle_speed:
        t = max(t, min(p.idle_gain * (p.idle_speed - omega_e), _engine_map(p, omega_e, 1.0)))
    return t


# -- gearbox and schedule -------------------------------------------------------------------------------------
@kernel
def _ratio(p, gear):
    return p.gear_ratio[gear - 1]


@kernel
def _eta(p, gear, torque):
    """Torque factor of the gear: eta driving, 1/eta when the carrier drives the engine."""
    eta = p.gear_efficiency[gear - 1]
    return eta if torque >= 0.0 else 1.0 / eta


@kernel
def _by_ratio(p, a, b):
    """(lower-ratio gear, higher-ratio gear) of gears a, b (a first on a tie, like a stable sort)."""
    if _ratio(p, b) < _ratio(p, a):
        return b, a
    return a, b


@kernel
def _upshift_speed(p, gear, throttle):
    """Vehicle speed [m/s] above which the schedule shifts up from ``gear`` at ``throttle`` [0-1]."""
    lo, hi = p.upshift_low[gear - 1], p.upshift_full[gear - 1]
    return lo + throttle * (hi - lo)


@kernel
def _downshift_speed(p, gear, throttle):
    """Vehicle speed [m/s] below which the schedule shifts down from ``gear + 1`` into ``gear``."""
    lo, hi = p.downshift_low[gear - 1], p.downshift_full[gear - 1]
    return lo + throttle * (hi - lo)


@kernel
def _schedule_speed(p_arr, gear, throttle, up):
    """_upshift_speed (``up``) or _downshift_speed [m/s] on the one-element ICE_PARAMS array ``p_arr``, for the
    Python faces (Python passes arrays to numba fast, records slowly: 0.5 instead of 6.7 us a call)."""
    p = p_arr[0]
    return _upshift_speed(p, gear, throttle) if up else _downshift_speed(p, gear, throttle)


@kernel
def _inertia_phase(p, s):
    """(t0, t1) [s after the shift began] of the inertia phase of the shift under way: the torque phase
    (p.torque_phase) comes before it on an upshift, after it on a downshift."""
    if s.target_gear > s.gear:
        return p.torque_phase, s.shift_duration
    return 0.0, s.shift_duration - p.torque_phase


@kernel
def _in_torque_phase(p, s, elapsed):
    """Whether ``elapsed`` [s] of the shift under way lies in its torque phase (both phases are whole steps)."""
    if not s.shifting or p.torque_phase <= 0.0:
        return False
    t0, t1 = _inertia_phase(p, s)
    return elapsed < t0 - 0.25 * p.h or elapsed > t1 - 0.25 * p.h


@kernel
def _rigid_gear(p, s, elapsed):
    """The gear the turbine is rigid with: the engaged one, or the new one in a downshift's torque phase."""
    if _in_torque_phase(p, s, elapsed) and s.target_gear < s.gear:
        return s.target_gear
    return s.gear


@kernel
def _reduction(p, s, elapsed):
    """Torque-reduction factor on T_e during a shift: 1 - dip sin(pi u), u the share of the inertia phase
    elapsed (dip x downshift_dip on a downshift)."""
    if not (s.shifting and p.shift_dyn):
        return 1.0
    dip = p.dip * (p.downshift_dip if s.target_gear < s.gear else 1.0)
    t0, t1 = _inertia_phase(p, s)
    return 1.0 - dip * math.sin(math.pi * min(max((elapsed - t0) / (t1 - t0), 0.0), 1.0))


@kernel
def _torque_phase_flow(p, s, drive, elapsed):
    """(t_lo, t_hi, t_out) in a torque phase: the turbine rigid with _rigid_gear while the off-going clutch hands
    the (driving) torque linearly over to the oncoming one; the slipping clutch is the lower-ratio one (the new gear
    of an upshift, the old gear of a downshift), the other is locked and carries the rest."""
    t0, t1 = _inertia_phase(p, s)
    up = s.target_gear > s.gear
    x = elapsed / t0 if up else (elapsed - t1) / (s.shift_duration - t1)  # share handed over, 0 -> 1
    x = min(max(x, 0.0), 1.0)
    t_lo = (x if up else 1.0 - x) * max(drive, 0.0)
    t_hi = drive - t_lo
    g_lo, g_hi = _by_ratio(p, s.gear, s.target_gear)
    t_out = p.final_drive * (
        _ratio(p, g_lo) * _eta(p, g_lo, t_lo) * t_lo + _ratio(p, g_hi) * _eta(p, g_hi, t_hi) * t_hi
    )
    return t_lo, t_hi, t_out


@kernel
def _inertia_torque(p, s, wc, wt, drive, i_free, elapsed):
    """Net shift-clutch torque [N*m] of the inertia phase: omega_t brought to the new gear's synchronous speed
    omega_b at its end along the blend c(u) = u + b ((1 - cos pi u) / 2 - u) of the way from the old one (u the
    phase's elapsed share, b = speed_blend): each internal step closes the share (c(u1) - c(u0)) / (1 - c(u0)) of
    the remaining gap omega_b - omega_t (b = 0: the gap closed linearly over the remaining time). Closing a share
    of the gap keeps the torque's sensitivity to the carrier speed near the linear law's (at most about twice it,
    near the end); tracking a target speed each internal step made it I_t N^2 / h and the co-simulation diverged."""
    h = p.h
    t0, t1 = _inertia_phase(p, s)
    sync = p.final_drive * _ratio(p, s.target_gear) * wc
    if p.speed_blend <= 0.0:
        return drive - i_free * (sync - wt) / max(t1 - elapsed, h)
    u0 = min(max((elapsed - t0) / (t1 - t0), 0.0), 1.0)
    u1 = min(max((elapsed + h - t0) / (t1 - t0), 0.0), 1.0)
    c0 = u0 + p.speed_blend * (0.5 * (1.0 - math.cos(math.pi * u0)) - u0)
    c1 = u1 + p.speed_blend * (0.5 * (1.0 - math.cos(math.pi * u1)) - u1)
    share = (c1 - c0) / (1.0 - c0) if c0 < 1.0 - 1e-12 else 1.0
    return drive - i_free * share * (sync - wt) / h


# -- one internal step ----------------------------------------------------------------------------------------
@kernel
def _flow(p, s, throttle, wc, we, wt, elapsed):
    """Torques [N*m] and accelerations [rad/s^2] over one internal step h with the carrier speed wc held:
    (t_comb, t_pump, t_turb, t_lockup, t_in, t_lo, t_hi, t_out, alpha_e, alpha_t, held) — combustion after
    torque reduction, pump (effective, incl. the implicit term), turbine, lock-up (engine -> turbine), gearbox
    input, shift clutch of the lower ratio (>= 0) and of the higher ratio (<= 0), front carrier; held: the
    lock-up clutch sticks over this step (slip ends at zero)."""
    h = p.h
    f = _reduction(p, s, elapsed)
    t_lu = tp = tt = alpha_e = 0.0
    held = False
    if p.has_tc and not s.locked:  # engine free behind the converter, implicit in omega_e
        t_comb = f * _engine_torque(p, we, throttle)
        tp, tt = _converter(p, we, wt)
        dw = 1e-3 * max(we, 1.0)
        slope = (_converter(p, we + dw, wt)[0] - f * _engine_torque(p, we + dw, throttle) - tp + t_comb) / dw
        j_e = p.engine_inertia + 0.5 * h * max(slope, 0.0)  # linearised trapezoidal rule: second order, A-stable
        cap = 0.0 if s.shifting else s.lockup_capacity
        t_lu = friction_torque(t_comb - tp, we - wt, j_e, h, cap)
        held = stuck(t_comb - tp, we - wt, j_e, h, cap)
        alpha_e = (t_comb - tp - t_lu) / j_e
        tp = t_comb - t_lu - p.engine_inertia * alpha_e  # the pump torque the implicit step applied
        drive = tt + t_lu
    else:  # engine rigid with the turbine (locked) or held at idle by the ideal launch clutch
        t_comb = f * _engine_torque(p, we, throttle)
        drive = t_comb
    g = s.gear
    if not s.shifting:
        t_out = p.final_drive * _ratio(p, g) * _eta(p, g, drive) * drive
        return t_comb, tp, tt, t_lu, drive, 0.0, 0.0, t_out, alpha_e, 0.0, held
    if _in_torque_phase(p, s, elapsed):
        t_lo, t_hi, t_out = _torque_phase_flow(p, s, drive, elapsed)
        return t_comb, tp, tt, t_lu, drive, t_lo, t_hi, t_out, alpha_e, 0.0, False
    joined = (not p.has_tc) and wt >= p.idle_speed
    i_free = p.gear_inertia[g - 1] + (p.engine_inertia if joined else 0.0)
    t_net = _inertia_torque(p, s, wc, wt, drive, i_free, elapsed)
    t_lo, t_hi = max(t_net, 0.0), min(t_net, 0.0)
    g_lo, g_hi = _by_ratio(p, g, s.target_gear)
    t_out = p.final_drive * (
        _ratio(p, g_lo) * _eta(p, g_lo, t_lo) * t_lo + _ratio(p, g_hi) * _eta(p, g_hi, t_hi) * t_hi
    )
    alpha_t = (drive - t_net) / i_free
    return t_comb, tp, tt, t_lu, drive, t_lo, t_hi, t_out, (alpha_e if not joined else alpha_t), alpha_t, False


@kernel
def _start_speeds(p, s, wc):
    """(omega_e, omega_t, lock_snap) at the start of the step: free bodies from the state, rigid ones from the
    carrier speed wc; lock_snap [J] the kinetic energy a body that was free and is now rigid gains."""
    i_t = p.gear_inertia[s.gear - 1]
    wt_rigid = wc * p.final_drive * _ratio(p, _rigid_gear(p, s, s.shift_elapsed))
    snap = 0.0
    if s.shifting and s.turbine_free and not _in_torque_phase(p, s, s.shift_elapsed):
        wt = s.turbine_speed
    else:
        wt = wt_rigid
        if s.turbine_free:
            snap += 0.5 * i_t * (wt * wt - s.turbine_speed * s.turbine_speed)
            if not p.has_tc:  # the engine went through the inertia phase with the turbine
                w1, w0 = max(wt, p.idle_speed), max(s.turbine_speed, p.idle_speed)
                snap += 0.5 * p.engine_inertia * (w1 * w1 - w0 * w0)
    if not p.has_tc:
        return max(wt, p.idle_speed), wt, snap
    if s.locked:
        if s.engine_free:
            snap += 0.5 * p.engine_inertia * (wt * wt - s.engine_speed * s.engine_speed)
        return wt, wt, snap
    return (s.engine_speed if s.engine_free else wt), wt, snap


@kernel
def _book(p, led, s, wc, t_comb, t_pump, t_turb, t_lockup, t_in, t_lo, t_hi, t_out, we, wt, we1, wt1):
    """Work over one internal step: constant torques, linear speeds -> exact with the mean speeds."""
    h, nf = p.h, p.final_drive
    wem, wtm = 0.5 * (we + we1), 0.5 * (wt + wt1)
    led.combustion += h * t_comb * wem
    led.output += h * t_out * wc
    if p.has_tc and not s.locked:
        led.converter += h * (t_pump * wem - t_turb * wtm)
        led.lockup += h * t_lockup * (wem - wtm)
    elif not p.has_tc:
        led.launch_clutch += h * t_in * (wem - wtm)
    if s.shifting:
        lo, hi = _by_ratio(p, s.gear, s.target_gear)
        w_lo, w_hi = nf * _ratio(p, lo) * wc, nf * _ratio(p, hi) * wc
        led.shift_clutch += h * (t_lo * (wtm - w_lo) + t_hi * (wtm - w_hi))
        led.gearbox += h * (t_lo * w_lo + t_hi * w_hi - t_out * wc)
    else:
        led.gearbox += h * (t_in * wtm - t_out * wc)


@kernel
def _update_lockup(p, s, omega_t):
    """Lock-up command: engage (capacity ramp) in gear >= lockup_gear above lockup_speed once the speed ratio is
    above lockup_min_speed_ratio (default 0: at once), open otherwise (and during a shift)."""
    if not p.has_tc:
        return
    allowed = 0 < p.lockup_gear <= s.gear and not s.shifting
    if not allowed or omega_t < p.lockup_speed - LOCKUP_RELEASE_MARGIN:
        s.locked, s.lockup_capacity = False, 0.0
    elif not s.locked and (s.lockup_capacity > 0.0 or omega_t > p.lockup_speed):
        if s.lockup_capacity > 0.0 or omega_t > p.lockup_min_sr * s.engine_speed:
            s.lockup_capacity = min(s.lockup_capacity + p.lockup_max * p.dt / p.lockup_ramp_time, p.lockup_max)


@kernel
def _begin_shift(p, s, new):
    """A shift from the engaged gear into ``new`` begins: the lock-up opens, the shift's clock starts."""
    s.locked, s.lockup_capacity = False, 0.0
    s.target_gear, s.shifting, s.shift_elapsed = new, True, 0.0
    s.shift_duration = p.shift_duration + p.torque_phase


@kernel
def commanded_gear(gear):
    """The gear command [-] of a gear input (a logged gear, a float): the nearest whole gear, or 0 (the schedule
    decides) below 1 or NaN."""
    return int(round(gear)) if gear >= 1.0 else 0


@kernel
def _update_shift(p, s, throttle, speed):
    """Shift schedule; a shift (_begin_shift) opens the lock-up and starts its torque phase, if any, or its inertia
    phase (shift_time, else MIN_SHIFT_TIME)."""
    if s.shifting:
        s.shift_elapsed += p.dt
        if s.shift_elapsed >= s.shift_duration - 0.5 * p.dt:
            s.gear, s.shifting, s.shift_elapsed, s.since_shift = s.target_gear, False, 0.0, 0.0
        return
    s.since_shift += p.dt
    if s.gear_command >= 1:  # the gear is an input (a replay in the logged gear): it decides, not the schedule
        if s.gear_command != s.gear:
            _begin_shift(p, s, min(s.gear_command, p.n_gears))
        return
    if s.since_shift < p.min_time_between_shifts or s.steps % p.control_steps != 0:
        return
    thr = min(max(throttle, 0.0), 1.0)
    new = s.gear
    if s.gear < p.n_gears and speed > _upshift_speed(p, s.gear, thr):
        new = s.gear + 1
    elif s.gear > 1 and speed < _downshift_speed(p, s.gear - 1, thr):
        new = s.gear - 1
    if new != s.gear:
        _begin_shift(p, s, new)


@kernel
def _advance(p, s, led, throttle, wc):
    """Integrate one co-simulation step (inputs held) on the state ``s`` in place, booking the energy into the
    (zeroed) ledger ``led``; returns the mean carrier torque over the step [N*m]."""
    h = p.h
    we, wt, snap = _start_speeds(p, s, wc)
    led.lock_snap += snap
    engine_free, sync = p.has_tc and not s.locked, wc * p.final_drive * _ratio(p, s.target_gear)
    torque, lock = 0.0, False
    torque_phase = _in_torque_phase(p, s, s.shift_elapsed)  # a whole step is in it or not
    rigid_turbine = torque_phase or not s.shifting
    t_end = _inertia_phase(p, s)[1] if s.shifting else 0.0
    accel = predicted_acceleration(s.carrier_count, s.carrier_older, s.carrier_old, wc, p.dt)  # as the chassis
    dwt = p.final_drive * _ratio(p, _rigid_gear(p, s, s.shift_elapsed)) * accel if rigid_turbine else 0.0
    for j in range(p.n_sub):
        elapsed = s.shift_elapsed + j * h
        # a turbine rigid with the carrier follows the carrier's predicted (extrapolated) speed
        t_comb, t_pump, t_turb, t_lu, t_in, t_lo, t_hi, t_out, alpha_e, alpha_t, held = _flow(
            p, s, throttle, wc, we, wt + 0.5 * h * dwt, elapsed
        )
        we1, wt1 = we + h * alpha_e, wt + h * (alpha_t if not rigid_turbine else dwt)
        if s.shifting and not torque_phase and t_end - elapsed <= 1.001 * h:
            wt1 = sync  # the last internal step of the inertia phase lands on the synchronous speed
        lock = held
        if lock:
            we1 = wt1  # the lock-up holds: its slip ends at zero (friction element)
        if not p.has_tc:
            we1 = max(wt1, p.idle_speed)
        _book(p, led, s, wc, t_comb, t_pump, t_turb, t_lu, t_in, t_lo, t_hi, t_out, we, wt, we1, wt1)
        torque += t_out
        we, wt = we1, wt1
    s.engine_speed, s.turbine_speed = we, wt
    s.engine_free, s.turbine_free = engine_free, s.shifting and not torque_phase
    s.carrier_older, s.carrier_old, s.carrier_count = s.carrier_old, wc, min(s.carrier_count + 1, 2)
    s.steps += 1
    s.locked = s.locked or lock
    gear = s.gear
    _update_lockup(p, s, wt)
    _update_shift(p, s, throttle, wc * p.wheel_radius)
    if s.gear != gear:  # the oncoming clutch locked: the input inertia is the new gear's from now on
        led.inertia_switch += 0.5 * (p.gear_inertia[s.gear - 1] - p.gear_inertia[gear - 1]) * wt * wt
    return torque / p.n_sub


@kernel
def _damping(p, s, throttle, wc, we):
    """D = dT0/d omega_carrier [N*m*s/rad] <= 0: n^2 eta dT_turbine/d omega_t (converter slipping),
    n^2 eta dT_e/d omega_e (engine rigid), 0 while a shift clutch slips."""
    if s.shifting:
        return 0.0
    n = p.final_drive * _ratio(p, s.gear)
    wt = n * wc
    dw = 1e-3 * max(abs(wt), 1.0)
    if p.has_tc and not s.locked:
        tt = _converter(p, we, wt)[1]
        slope = (_converter(p, we, wt + dw)[1] - _converter(p, we, wt - dw)[1]) / (2.0 * dw)
    elif s.locked or wt >= p.idle_speed:
        tt = _engine_map(p, wt, throttle)
        slope = (_engine_map(p, wt + dw, throttle) - _engine_map(p, wt - dw, throttle)) / (2.0 * dw)
    else:
        return 0.0
    return min(n * n * _eta(p, s.gear, tt) * slope, 0.0)


@kernel
def _zero(led):
    led.combustion = led.output = led.converter = led.lockup = led.shift_clutch = 0.0
    led.launch_clutch = led.gearbox = led.lock_snap = led.inertia_switch = 0.0


@kernel
def _outputs(params, state, pending_state, pending_energy, throttle, wc, advance):
    """The signals at t_k: (mean carrier torque of the pending step, front driveline inertia, damping, engine
    speed, gear). With ``advance`` the pending step is (re)computed: the state copied into ``pending_state`` and
    advanced, its energy booked into ``pending_energy``; else the torque is NaN (the caller keeps the last)."""
    p, s = params[0], state[0]
    torque = math.nan
    if advance:
        pending_state[0] = state[0]
        _zero(pending_energy[0])
        torque = _advance(p, pending_state[0], pending_energy[0], throttle, wc)
    we = _start_speeds(p, s, wc)[0]
    g = s.gear
    n = p.final_drive * _ratio(p, g)
    if _in_torque_phase(p, s, s.shift_elapsed):  # the turbine rigid with the carrier through _rigid_gear
        n_r = p.final_drive * _ratio(p, _rigid_gear(p, s, s.shift_elapsed))
        inertia = p.gear_inertia[g - 1] * n_r * n_r
    elif s.shifting:
        inertia = 0.0
    else:
        engine_rigid = s.locked or ((not p.has_tc) and n * wc >= p.idle_speed)
        inertia = (p.gear_inertia[g - 1] + (p.engine_inertia if engine_rigid else 0.0)) * n * n
    shown = s.target_gear if p.gear_target else g  # the gear signal's convention (transmission.gear_signal)
    return torque, inertia + p.diff_inertia_front, _damping(p, s, throttle, wc, we), we, shown


@kernel
def _commit(state, pending_state, energy, pending_energy):
    """The pending step becomes the state; its energy is added to the run's ledger."""
    state[0] = pending_state[0]
    e, d = energy[0], pending_energy[0]
    e.combustion += d.combustion
    e.output += d.output
    e.converter += d.converter
    e.lockup += d.lockup
    e.shift_clutch += d.shift_clutch
    e.launch_clutch += d.launch_clutch
    e.gearbox += d.gearbox
    e.lock_snap += d.lock_snap
    e.inertia_switch += d.inertia_switch


def _padded(values, size: int, what: str, source: str) -> np.ndarray:
    if len(values) > size:
        raise ValueError(f"{source}: {what} has {len(values)} entries, the compiled powertrain holds at most {size}")
    out = np.zeros(size)
    out[: len(values)] = values
    return out


class IcePowertrainModel:
    """The ``powertrain`` node's model for an ICE vehicle (front-based: drives the front carrier).

    Inputs each co-simulation step: ``throttle`` [0-1] and the wheel speeds [rad/s] (the front carrier
    speed of an open differential is the mean of its wheels). Outputs: ``powertrain_torque_front|rear``,
    ``driveline_inertia_front|rear``, ``driveline_damping_front|rear``, ``engine_speed``, ``gear``.
    The per-step arithmetic is the kernels above on an ICE_PARAMS, an ICE_STATE and ICE_ENERGY records;
    ``state`` is the attribute view of the state record (reads and assignments write through).
    """

    def __init__(self, vehicle: Vehicle, cosim_step: float, internal_step: float, check: bool = True):
        if vehicle.ice is None:
            raise ValueError(f"{vehicle.source}: vehicle {vehicle.name!r} has no ICE powertrain")
        self.v = vehicle
        self.e, self.tc, self.tr = vehicle.ice.engine, vehicle.ice.torque_converter, vehicle.ice.transmission
        self.dt, self.n_sub = cosim_step, max(1, int(round(cosim_step / internal_step)))
        self.h = cosim_step / self.n_sub
        self.has_tc = vehicle.on("torque_converter")
        self.k_scale = vehicle.value("torque_converter", "capacity_scale") if self.has_tc else 1.0
        self.k_coast = vehicle.value("torque_converter", "coast_capacity_scale") if self.has_tc else 1.0
        self.shift_dyn = vehicle.on("shift_dynamics")
        self.shift_time = vehicle.value("shift_dynamics", "shift_time")
        self.dip = vehicle.value("shift_dynamics", "torque_dip")
        self.downshift_dip = vehicle.value("shift_dynamics", "downshift_dip")
        self.torque_phase = vehicle.value("shift_dynamics", "torque_phase_time") if self.shift_dyn else 0.0
        self.speed_blend = vehicle.value("shift_dynamics", "speed_blend") if self.shift_dyn else 0.0
        self.nf = vehicle.driveline.final_drive_ratio
        self.lockup_max = 2.0 * max(self.e.map_torque)  # [N*m] fully engaged lock-up capacity
        self.control_steps = max(1, round(self.tr.control_period / cosim_step))  # steps per controller period
        self._p = self._params(vehicle.source or vehicle.name)
        self._pr = self._p[0]  # the parameters record, for the Python-side helpers
        # at rest the engine idles free of the standing turbine (through the open converter)
        self._s = (record(ICE_STATE, engine_speed=self.e.idle_speed, gear=1, target_gear=1,
                                     since_shift=10.0, engine_free=self.has_tc))  # fmt: skip
        self._ps = record(ICE_STATE)  # the pending step's state
        self._e, self._pe = (record(ICE_ENERGY)), (record(ICE_ENERGY))
        self._state = fields_of(self._s)
        self.energy = PowertrainEnergy(self._e)
        self._key: tuple | None = None  # (throttle, carrier speed) of the pending step
        self._torque = 0.0  # its mean carrier torque [N*m]
        if check and self.has_tc:
            check_cosim_stability(vehicle, cosim_step, internal_step)

    def _params(self, source: str) -> np.ndarray:
        """The ICE_PARAMS record of this vehicle and step (tables padded, downshift speeds defaulted)."""
        e, tc, tr = self.e, self.tc, self.tr
        hyst = tr.downshift_hysteresis
        down_lo = tr.downshift_speed_low_throttle or [u - hyst for u in tr.upshift_speed_low_throttle]
        down_hi = tr.downshift_speed_full_throttle or [u - hyst for u in tr.upshift_speed_full_throttle]
        tables = {
            "map_speed": e.map_speed, "map_throttle": e.map_throttle, "tc_speed_ratio": tc.speed_ratio,
            "tc_capacity": tc.capacity_factor, "tc_torque_ratio": tc.torque_ratio,
        }  # fmt: skip
        gears = {
            "gear_ratio": tr.gear_ratios, "gear_inertia": tr.gear_inertias, "gear_efficiency": tr.gear_efficiencies,
            "upshift_low": tr.upshift_speed_low_throttle, "upshift_full": tr.upshift_speed_full_throttle,
            "downshift_low": down_lo, "downshift_full": down_hi,
        }  # fmt: skip
        arrays = {k: _padded(v, MAX_POINTS, k, source) for k, v in tables.items()}
        arrays.update({k: _padded(v, MAX_GEARS, k, source) for k, v in gears.items()})
        n_sp, n_th = len(e.map_speed), len(e.map_throttle)
        grid = np.zeros((MAX_POINTS, MAX_POINTS))
        grid[:n_th, :n_sp] = Table2D(e.map_speed, e.map_throttle, e.map_torque).rows  # (validates the grid)
        shift_time = self.shift_time if self.shift_dyn else MIN_SHIFT_TIME
        if tr.gear_signal not in ("engaged", "target"):
            raise ParamsError(f"{source}: key 'ice.transmission.gear_signal': expected 'engaged' or 'target', got "
                             f"{tr.gear_signal!r}")  # fmt: skip
        return record(
            ICE_PARAMS, **arrays, map_torque=grid, n_speed=n_sp, n_throttle=n_th, n_tc=len(tc.speed_ratio),
            n_gears=len(tr.gear_ratios), has_tc=self.has_tc, shift_dyn=self.shift_dyn, k_scale=self.k_scale,
            k_coast=self.k_coast,
            coupling_zone=tc.coupling_zone, dip=self.dip, downshift_dip=self.downshift_dip,
            gear_target=tr.gear_signal == "target",
            shift_duration=self.dt * max(1, round(shift_time / self.dt)),
            torque_phase=self.dt * round(self.torque_phase / self.dt), speed_blend=self.speed_blend,
            final_drive=self.nf, lockup_max=self.lockup_max, lockup_speed=tc.lockup_speed,
            lockup_gear=tc.lockup_gear, lockup_ramp_time=tc.lockup_ramp_time, lockup_min_sr=tc.lockup_min_speed_ratio,
            min_time_between_shifts=tr.min_time_between_shifts, control_steps=self.control_steps,
            engine_inertia=e.inertia, idle_speed=e.idle_speed, max_speed=e.max_speed, idle_gain=e.idle_gain,
            wheel_radius=self.v.wheels.radius, diff_inertia_front=self.v.driveline.diff_inertia_front,
            dt=self.dt, h=self.h, n_sub=self.n_sub,
        )  # fmt: skip

    # -- state -------------------------------------------------------------------------------------------------
    @property
    def state(self) -> np.record:
        """The ICE_STATE record (attribute access by name; assignments write through)."""
        return self._state

    @state.setter
    def state(self, value) -> None:
        """Copy the values of another ICE_STATE record (or one-element array) into this model's state."""
        self._s[0] = value[0] if isinstance(value, np.ndarray) else value
        self._key = None

    def start_logged(self, speed: float, throttle: float, start: dict) -> None:
        """Start as a log shows it: ``start`` the logged start state (simulation.logged_start's ``initial_gear``
        and ``initial_engine_speed``, 0 or absent where not logged). Rolling at ``speed`` [m/s] > 0, or standing
        with a logged engine speed (the engine starts there): :meth:`start_rolling`; at rest without one the
        model's own start (the engine idling free)."""
        gear, we = start.get("initial_gear") or None, start.get("initial_engine_speed") or None
        if speed > 0 or we:
            self.start_rolling(max(speed, 0.0), throttle, gear=gear, engine_speed=we)

    def start_rolling(
        self, speed: float, throttle: float = 0.3, gear: int | None = None, engine_speed: float | None = None
    ) -> None:
        """Initial state of a run that starts at ``speed`` [m/s]: ``gear`` if given, else the gear whose turbine
        speed is closest to ``engine_speed`` [rad/s] if given, else the gear the schedule holds at ``throttle``;
        the engine at ``engine_speed`` (or the turbine speed), the lock-up closed where it would be."""
        st, n = self.state, len(self.tr.gear_ratios)
        self._key = None
        omega_c = speed / self.v.wheels.radius
        if gear is None and engine_speed is not None:
            gear = min(range(1, n + 1), key=lambda g: abs(omega_c * self.nf * self._ratio(g) - engine_speed))
        if gear is None:
            gear = 1 + sum(speed > self._upshift_speed(g, throttle) for g in range(1, n))
        st.gear = st.target_gear = min(max(int(gear), 1), n)
        omega_t = omega_c * self.nf * self._ratio(int(st.gear))
        lock_ok = self._locks(int(st.gear), omega_t)
        if engine_speed is not None and abs(engine_speed - omega_t) > (1.0 - SLIPPING_START_SPEED_RATIO) * omega_t:
            lock_ok = False  # the log shows the converter slipping
        st.locked = lock_ok
        st.lockup_capacity = self.lockup_max if lock_ok else 0.0
        st.engine_speed = (
            engine_speed if (engine_speed is not None and not lock_ok) else max(omega_t, self.e.idle_speed)
        )
        st.turbine_speed = omega_t
        st.engine_free = self.has_tc and not lock_ok
        st.since_shift = self.tr.min_time_between_shifts
        old_gear = self._shift_under_way(omega_c, int(st.gear), engine_speed)
        if old_gear:
            new, st.gear = int(st.gear), old_gear
            _begin_shift(self._pr, self._s[0], new)
            st.engine_free = self.has_tc
            st.turbine_speed = omega_c * self.nf * self._ratio(old_gear)
            st.engine_speed = engine_speed

    def command_gear(self, gear: float) -> None:
        """Follow ``gear`` (:func:`commanded_gear`: the nearest whole gear) instead of the shift schedule: a shift
        into it begins at the end of the next step where it differs from the engaged gear and none is under way
        (its torque and inertia phases as the schedule's shifts); below 1 or NaN: the schedule again. The
        powertrain replayed in a log's gear."""
        self._s[0]["gear_command"] = commanded_gear(float(gear))
        self._key = None

    @property
    def shift_length(self) -> float:
        """[s] length of one shift: its inertia phase plus its torque phase (in whole co-simulation steps)."""
        return float(self._pr["shift_duration"] + self._pr["torque_phase"])

    def _locks(self, gear: int, omega_t: float) -> bool:
        """Whether the lock-up would be closed in ``gear`` at turbine speed ``omega_t`` [rad/s]."""
        return self.has_tc and 0 < self.tc.lockup_gear <= gear and omega_t > self.tc.lockup_speed

    def _shift_under_way(self, omega_c: float, gear: int, engine_speed: float | None) -> int:
        """The gear a logged start is shifting from (0: none). With ``gear`` the target gear from a shift's start
        (transmission gear_signal "target"), an engine on a neighbouring gear's synchronous speed (within
        SHIFT_START_MATCH) where that gear would hold the lock-up closed is still rigid in it: the shift to
        ``gear`` has just begun (truthsim's coast from 12 m/s: logged 4th, the engine on 3rd's 191 rad/s)."""
        if engine_speed is None or self.tr.gear_signal != "target":
            return 0
        w_new = omega_c * self.nf * self._ratio(gear)
        for old in (gear - 1, gear + 1):
            if not 1 <= old <= len(self.tr.gear_ratios):
                continue
            w_old = omega_c * self.nf * self._ratio(old)
            near = abs(engine_speed - w_old) <= SHIFT_START_MATCH * w_old
            if self._locks(old, w_old) and near and abs(engine_speed - w_old) < abs(engine_speed - w_new):
                return old
        return 0

    # -- engine, converter, schedule (Python faces of the kernels) ---------------------------------------------
    def engine_torque(self, omega_e: float, throttle: float) -> float:
        """T_e(omega_e, throttle) from the map, plus the idle governor below idle and fuel cut above max."""
        return float(_engine_torque(self._pr, float(omega_e), float(throttle)))

    def _converter(self, omega_e: float, omega_t: float) -> tuple[float, float]:
        tp, tt = _converter(self._pr, float(omega_e), float(omega_t))
        return float(tp), float(tt)

    def _upshift_speed(self, gear: int, throttle: float) -> float:
        """Vehicle speed [m/s] above which the schedule shifts up from ``gear`` at ``throttle`` [0-1]."""
        return float(_schedule_speed(self._p, int(gear), float(throttle), True))

    def _downshift_speed(self, gear: int, throttle: float) -> float:
        """Vehicle speed [m/s] below which the schedule shifts down from ``gear + 1`` into ``gear``."""
        return float(_schedule_speed(self._p, int(gear), float(throttle), False))

    def _ratio(self, gear: int) -> float:
        return self.tr.gear_ratios[gear - 1]

    # -- co-simulation interface -------------------------------------------------------------------------------
    def outputs(self, throttle: float, wheel_speeds: tuple[float, float, float, float]) -> dict[str, float]:
        """Signals at t_k: the carrier torque is the mean over the step this powertrain takes with these inputs
        (computed on a copy of the state, kept pending until step() commits it)."""
        throttle, wc = float(throttle), float(carrier_speeds(wheel_speeds)[0])
        key = (throttle, wc)
        advance = key != self._key
        torque, inertia, damping, we, g = _outputs(self._p, self._s, self._ps, self._pe, throttle, wc, advance)
        if advance:
            self._key, self._torque = key, float(torque)
        return {
            "powertrain_torque_front": self._torque,
            "powertrain_torque_rear": 0.0,
            "driveline_inertia_front": float(inertia),
            "driveline_inertia_rear": self.v.driveline.diff_inertia_rear,
            "driveline_damping_front": float(damping),
            "driveline_damping_rear": 0.0,
            "engine_speed": float(we),
            "gear": float(g),
            "motor_speed_front": 0.0,
            "motor_speed_rear": 0.0,
        }

    def step(self, throttle: float, wheel_speeds: tuple[float, float, float, float]) -> None:
        """Advance engine, turbine, lock-up and shift state by one co-simulation step (inputs held)."""
        throttle, wc = float(throttle), float(carrier_speeds(wheel_speeds)[0])
        if (throttle, wc) != self._key:
            _outputs(self._p, self._s, self._ps, self._pe, throttle, wc, True)
        _commit(self._s, self._ps, self._e, self._pe)
        self._key = None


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
    road = _road_damping(v)  # [N*m*s/rad]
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


def _road_damping(v: Vehicle) -> float:
    """R = r^2 C_kappa / ROAD_SPEED [N*m*s/rad], the weakest tyre damping of the front wheels (static load)."""
    t = v.tire
    fz_front = G * v.body.mass * (v.body.wheelbase - v.body.cg_to_front_axle) / v.body.wheelbase
    c_kappa = t.peak_friction * fz_front * shape_b(t.shape_factor) * t.shape_factor / t.slip_at_peak
    return v.wheels.radius**2 * c_kappa / ROAD_SPEED


@kernel
def _exchange_column(p, n, eta, a, b, c, d, j_c, damping, road, de, dc):
    """(engine, carrier) deviation after one co-simulated step from (de, dc): exchange_spectral_radius' loops."""
    h, x, t_mean = p.h, de, 0.0
    for _ in range(p.n_sub):
        t_mean += n * eta * (c * x + d * n * dc) / p.n_sub
        x += h * (-a * x - b * n * dc) / (p.engine_inertia + h * max(a, 0.0))
    w = dc
    for _ in range(p.n_sub):
        w += h * (t_mean + damping * (w - dc) - road * w) / (j_c - h * damping + h * road)
    return x, w


@kernel
def _spectral_radii(p, gear, sr, omega_e, wheel_inertia, road):
    """exchange_spectral_radius (with the Jacobian) compiled: the same arithmetic in the same order on the
    ICE_PARAMS record ``p``; ``wheel_inertia`` [kg*m^2] I_w, ``road`` [N*m*s/rad] R (:func:`_road_damping`)."""
    n, eta = p.final_drive * p.gear_ratio[gear - 1], p.gear_efficiency[gear - 1]
    wt = sr * omega_e
    dw = 1e-3 * max(omega_e, 1.0)
    tp0, tt0 = _converter(p, omega_e, wt)
    tpe, tte = _converter(p, omega_e + dw, wt)
    tpt, ttt = _converter(p, omega_e, wt + dw)
    a = (tpe - tp0 - _engine_torque(p, omega_e + dw, 1.0) + _engine_torque(p, omega_e, 1.0)) / dw
    b, c, d = (tpt - tp0) / dw, (tte - tt0) / dw, (ttt - tt0) / dw
    j_c = 2 * wheel_inertia + p.gear_inertia[gear - 1] * n * n + p.diff_inertia_front
    damping = min(n * n * eta * d, 0.0)
    m11, m21 = _exchange_column(p, n, eta, a, b, c, d, j_c, damping, road, 1.0, 0.0)
    m12, m22 = _exchange_column(p, n, eta, a, b, c, d, j_c, damping, road, 0.0, 1.0)
    i_e = p.engine_inertia
    a11, a12, a21, a22 = -a / i_e, -b * n / i_e, n * eta * c / j_c, (n * n * eta * d - road) / j_c
    tr, det = a11 + a22, a11 * a22 - a12 * a21
    disc = tr * tr - 4.0 * det
    re_max = 0.5 * (tr + math.sqrt(disc)) if disc >= 0.0 else 0.5 * tr
    tr_m, det_m = m11 + m22, m11 * m22 - m12 * m21
    disc_m = tr_m * tr_m - 4.0 * det_m
    if disc_m >= 0.0:
        rho = max(abs(0.5 * (tr_m + math.sqrt(disc_m))), abs(0.5 * (tr_m - math.sqrt(disc_m))))
    else:
        rho = math.sqrt(det_m)
    return rho, math.exp(re_max * p.dt)


@kernel
def _worst_growth(p_arr, wheel_inertia, road):
    """(worst rho_cosim - max(rho_exact, 1), its gear, SR index, engine speed index 0-2) over the grid of
    check_cosim_stability (gears, SR table points but the last, idle / 0.5 max / 0.9 max engine speed)."""
    p = p_arr[0]
    worst, gear, i_sr, i_we = -1.0, 0, -1, -1
    for g in range(1, p.n_gears + 1):
        for i in range(p.n_tc - 1):
            for k in range(3):
                we = p.idle_speed if k == 0 else (0.5 if k == 1 else 0.9) * p.max_speed
                rho, rho_exact = _spectral_radii(p, g, p.tc_speed_ratio[i], we, wheel_inertia, road)
                if rho - max(rho_exact, 1.0) > worst:
                    worst, gear, i_sr, i_we = rho - max(rho_exact, 1.0), g, i, k
    return worst, gear, i_sr, i_we


def _exchange_key(vehicle: Vehicle, cosim_step: float, internal_step: float) -> tuple:
    """Exactly the inputs of the stability check's answer: the engine map and idle/max speeds, the converter tables,
    the gear ratios, inertias and efficiencies, the final drive, the carrier inertia's parts, the road damping R
    (the one number through which the mass, axle position and tyre curve enter) and the steps. The shift schedule,
    the lock-up, the yaw inertia, the cornering stiffness, the CG height, aero, the coupling do not enter."""
    return (_ice_part(vehicle.ice), vehicle.value("torque_converter", "capacity_scale"),
            vehicle.driveline.final_drive_ratio, vehicle.driveline.diff_inertia_front, vehicle.wheels.inertia,
            _road_damping(vehicle), cosim_step, internal_step)  # fmt: skip


def _worst_exchange_growth(vehicle: Vehicle, cosim_step: float, internal_step: float) -> tuple[float, str]:
    """(worst spurious growth, where) of check_cosim_stability, computed (one compiled call, :func:`_worst_growth`)
    once per distinct :func:`_exchange_key` (a batch or a diagnosis builds many vehicles that differ elsewhere)."""
    key = _exchange_key(vehicle, cosim_step, internal_step)
    if key not in _GROWTH:
        pt = IcePowertrainModel(vehicle, cosim_step, internal_step, check=False)
        worst, g, i_sr, i_we = _worst_growth(pt._p, float(vehicle.wheels.inertia), _road_damping(vehicle))
        where = ""
        if i_sr >= 0:
            e = vehicle.ice.engine
            we = (e.idle_speed, 0.5 * e.max_speed, 0.9 * e.max_speed)[i_we]
            where = f"gear {g}, SR {pt.tc.speed_ratio[i_sr]:.2f}, engine speed {we:.0f} rad/s"
        _GROWTH[key] = (float(worst), where)
    return _GROWTH[key]


_GROWTH: dict[tuple, tuple[float, str]] = {}
_LAST_ICE: tuple = (None, ())  # the last IcePowertrain keyed and its key part (a batch's variants share one object)


def _ice_part(ice) -> tuple:
    """The powertrain part of :func:`_exchange_key` (engine map and speeds, converter tables, gears), remembered
    for the last ``ice`` object (the parameter dataclasses are frozen)."""
    global _LAST_ICE
    last = _LAST_ICE  # one read: another thread may replace it
    if last[0] is not ice:
        e, tc, tr = ice.engine, ice.torque_converter, ice.transmission
        engine = (e.inertia, e.idle_speed, e.max_speed, e.idle_gain, *map(tuple, (e.map_speed, e.map_throttle)))
        tables = tuple(map(tuple, (e.map_torque, tc.speed_ratio, tc.capacity_factor, tc.torque_ratio)))
        gears = tuple(map(tuple, (tr.gear_ratios, tr.gear_inertias, tr.gear_efficiencies)))
        part = (engine, tables, tc.coupling_zone, gears)
        last = _LAST_ICE = (ice, part)
    return last[1]


def check_cosim_stability(
    vehicle: Vehicle, cosim_step: float, internal_step: float, margin: float = STABILITY_MARGIN
) -> float:
    """Worst spurious growth per step, rho_cosim - max(rho_exact, 1), of the engine/converter/carrier exchange
    over gears, SR table points and engine speeds (idle, 1/2 and 9/10 of max) at full throttle; ValueError
    naming the file, the step and the limit ``margin`` if it is exceeded."""
    worst, where = _worst_exchange_growth(vehicle, cosim_step, internal_step)
    if worst > margin:
        raise ValueError(
            f"{vehicle.source or vehicle.name}: cosim_step {cosim_step} s is outside the stable region of the "
            f"engine/converter/carrier exchange (spurious growth {worst:.3f} per step > limit {margin} "
            f"at {where}); use a smaller cosim_step"
        )
    return worst
