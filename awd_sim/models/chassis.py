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
(awd_sim.effects, awd_sim.models.body_effects); a shaft-torque plug-in adds (T_front, T_rear) to the carriers,
beside the powertrain's; their work is booked per effect.

Compiled: the arithmetic is awd_sim.models.chassis_kernels (numba, one implementation, records of
awd_sim.models.chassis_records); this class is its Python face, which the node and the in-process loop both use.

Integration: fixed internal step h, semi-implicit Euler (speeds first, then positions); relaxed tire slips are
integrated exactly over h for frozen contact velocities (awd_sim.models.tire). The stiff couplings are
linearly implicit: the wheel-tyre slip (F_x at the end-of-step slip through dF_x/dkappa, the same force on
wheel and body), the friction elements, the half-shaft spring-damper (backward Euler on the twist) and the
powertrain's published slope D = dT/dw (carrier inertia J - h D). The powertrain torque is applied about the
carrier speed both sides extrapolate (awd_sim.models.exchange.predicted_acceleration), which makes the exchange
second order.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields

import numpy as np

from awd_sim.effects import CATALOGUE, params_record
from awd_sim.models import chassis_kernels as k
from awd_sim.models.body_effects import BODY_STATE
from awd_sim.models.chassis_records import (
    ENERGY,
    INPUT_NAMES,
    INPUTS,
    OUTPUT_NAMES,
    OUTPUTS,
    RUNAWAY_LIMITS,
    SCRATCH,
    WHEELS,
    G,
    chassis_params,
    initial_state,
)
from awd_sim.models.compiled import fields_of, record
from awd_sim.params import Vehicle

__all__ = [
    "WHEELS",
    "carrier_speeds",
    "ChassisInputs",
    "Energy",
    "ChassisModel",
    "NonFiniteStateError",
    "StateBoundsError",
    "RUNAWAY_LIMITS",
    "G",
]


def carrier_speeds(wheel_speeds) -> tuple:
    """(front, rear) differential-carrier speeds [rad/s] of open differentials: the mean of each axle's wheels
    (``wheel_speeds`` ordered as WHEELS; floats or numpy arrays)."""
    w = wheel_speeds
    return 0.5 * (w[0] + w[1]), 0.5 * (w[2] + w[3])


class NonFiniteStateError(FloatingPointError):
    """The chassis state turned NaN or infinite; the message names the time and the state."""


class StateBoundsError(NonFiniteStateError):
    """The chassis state left the physically possible range (a diverged run); names time, state and bound."""


@dataclass
class ChassisInputs:
    """Inputs held over one co-simulation step (the field names are the canonical signal names)."""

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
        """The inputs from a mapping of signal names."""
        return cls(**{f.name: values[f.name] for f in fields(cls)})


assert tuple(f.name for f in fields(ChassisInputs)) == INPUT_NAMES  # one list of the chassis inputs


@dataclass
class Energy:
    """Energy bookkeeping over a run [J] (for the power-balance check); a snapshot of the chassis' ledger."""

    drive: float = 0.0  # work of the powertrain torques on the carriers
    #: per chassis effect (wrench or shaft torque), the work it takes out of the motion (aero_drag,
    #: rolling_resistance, road_grade = potential energy gained, plug-ins; negative for an effect that drives the
    #: car, e.g. a tail wind)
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


def _wrench_effects(vehicle: Vehicle) -> tuple[tuple, tuple, np.ndarray]:
    """(effects, their parameter records, enabled mask) of every chassis effect (wrench, shaft torque) in the
    catalogue: all of them go to the kernel (one compiled specialisation per catalogue, not per vehicle); those
    the vehicle switches on act."""
    effects = tuple(eff for eff in CATALOGUE.values() if eff.acts_on_chassis)
    values = [dict(vehicle.effects[e.name].values) if e.name in vehicle.effects else None for e in effects]
    records = tuple(params_record(e, v) for e, v in zip(effects, values, strict=True))
    enabled = np.array([e.name in vehicle.effects and vehicle.on(e.name) for e in effects], dtype=np.bool_)
    return effects, records, enabled


class ChassisModel:
    """The ``chassis`` node's model. ``outputs()`` depends on the state only (no feedthrough).

    ``state`` is the named state record (``state.vx``, ``state.wheel_speed[2]``; assignments write through).
    """

    def __init__(self, vehicle: Vehicle, cosim_step: float, internal_step: float, initial_speed: float = 0.0):
        self.v = vehicle
        self._p = chassis_params(vehicle, cosim_step, internal_step)
        p = fields_of(self._p)
        self.dt, self.n_sub, self.h, self.r = cosim_step, int(p.n_sub), float(p.h), float(p.radius)
        self.compliance, self.k_shaft = bool(p.compliance), float(p.k_shaft)
        self._s = initial_state(self.r, initial_speed)
        self.state = fields_of(self._s)
        self._u, self._e, self._w, self._y = record(INPUTS), record(ENERGY), record(SCRATCH), record(OUTPUTS)
        effects, self._effect_params, self._enabled = _wrench_effects(vehicle)
        self._names = tuple(e.name for e in effects)
        self._work = np.zeros(len(effects))  # [J] per effect
        self._wrench = np.zeros((len(effects), 5))  # F_x, F_y [N], M_z, T_front, T_rear [N*m] per effect
        self._args = (self._p, self._s, self._u, self._e, self._w, self._effect_params, self._enabled)
        self._args += (self._work, self._wrench, record(BODY_STATE))

    # ------------------------------------------------------------------------------------------
    @property
    def energy(self) -> Energy:
        """The energy ledger so far [J] (a snapshot)."""
        e = self._e[0]
        work = {n: float(self._work[j]) for j, n in enumerate(self._names) if self._enabled[j]}
        return Energy(float(e["drive"]), work, *(float(e[n]) for n in ENERGY.names[1:]))

    @property
    def coupling_torque(self) -> float:
        """[N*m] front -> rear, mean over the last co-simulation step."""
        return float(self._s[0]["coupling_torque"])

    @property
    def axle_torque(self) -> list[float]:
        """[N*m] delivered to the front / rear carrier, mean over the last co-simulation step."""
        return [float(x) for x in self._s[0]["axle_torque"]]

    def wheel_loads(self, ax: float, ay: float) -> list[float]:
        """F_z per wheel [N] for body accelerations ``ax``, ``ay`` [m/s^2], never negative.

        Longitudinal (seed 001): F_zf = m/L (g l_r - h a_x), split equally left/right. Lateral: each axle
        carries its roll-stiffness share of the roll moment m a_y h, dF_z = m a_y h share / track per wheel, so
        sum(y_i F_z,i) = -m a_y h and sum(x_i F_z,i) = -m a_x h (statics; tests/test_wheel_loads.py).
        """
        fz = np.zeros(4)
        k.wheel_loads(self._p[0], ax, ay, fz)
        return fz.tolist()

    def forces(self, steer: float) -> tuple[list[float], ...]:
        """Tire forces in the wheel frame and loads of the current state: (fx, fy, fz, vxw, vyw) per wheel
        [N, m/s]."""
        k.forces(self._p, self._s, steer, self._w)
        w = self._w[0]
        return tuple(w[n].tolist() for n in ("fx", "fy", "fz", "vxw", "vyw"))

    def substep(self, u: ChassisInputs) -> None:
        """One internal step of length h with inputs ``u`` (tests; a run uses step())."""
        self._set_inputs(u)
        k.substep(*self._args)

    def step(self, u: ChassisInputs) -> None:
        """Advance one co-simulation step with inputs ``u`` held; checks the state stays finite and bounded."""
        self._set_inputs(u)
        if k.cosim_step(*self._args) != k.OK:
            self._check_finite()
            self._check_bounds()

    def _set_inputs(self, u: ChassisInputs) -> None:
        x = self._u[0]
        for name in INPUT_NAMES:
            x[name] = getattr(u, name)

    def _check_bounds(self) -> None:
        """A state beyond any road vehicle's reach (RUNAWAY_LIMITS) is a diverged run, not a result."""
        st, limit_w = self.state, RUNAWAY_LIMITS["wheel_surface_speed"] / self.r
        values = [(n, getattr(st, n), RUNAWAY_LIMITS[n]) for n in ("vx", "vy", "yaw_rate", "ax", "ay")]
        values += [(f"wheel_speed_{w}", st.wheel_speed[i], limit_w) for i, w in enumerate(WHEELS)]
        for name, val, limit in values:
            if abs(val) > limit:
                raise StateBoundsError(
                    f"chassis state '{name}' = {val:.6g} at t = {st.t:.6f} s is beyond the physical bound "
                    f"{limit:g} (the run diverged; a smaller cosim_step or internal_step may help)"
                )

    def _check_finite(self) -> None:
        st = self.state
        for name in ("vx", "vy", "yaw_rate", "x", "y", "yaw", "ax", "ay"):
            if not np.isfinite(getattr(st, name)):
                raise NonFiniteStateError(f"chassis state '{name}' is {getattr(st, name)} at t = {st.t:.6f} s")
        for lst in ("wheel_speed", "kappa", "slip_y", "carrier_speed", "shaft_twist"):
            for i, val in enumerate(getattr(st, lst)):
                if not np.isfinite(val):
                    raise NonFiniteStateError(f"chassis state '{lst}[{i}]' is {val} at t = {st.t:.6f} s")

    def outputs(self) -> dict[str, float]:
        """Chassis signals at the current time (state only)."""
        k.outputs(self._p, self._s, self._w, self._y)
        return dict(zip(OUTPUT_NAMES, self._y[0].item(), strict=True))
