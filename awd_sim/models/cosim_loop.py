"""The in-process co-simulation loop, compiled: the exchange order of awd_sim.simulation for steps k0..k1.

Each step k (t_k = k dt) runs exactly what the nodes do (the same kernels, the same inputs):

1. chassis and awd_module outputs at t_k (state only);
2. driver outputs from the chassis speed (and the replayed row k);
3. awd_controller: awd_pressure_cmd from the carrier speeds (or the replayed command);
4. powertrain outputs from throttle and carrier speeds (ICE: the step it will take, pending);
5. the table row k; then every component advances to t_{k+1} with those inputs held.

Signal-filter plug-ins (awd_sim.models.signal_filters) act where a command is consumed, as in the nodes: the
powertrain's throttle at step 4, the chassis' steer and brake and the coupling's awd_pressure_cmd at step 5; the
table row keeps the commands as published.

Arguments are the components' record arrays (awd_sim.simulation.loop_arguments), as the named tuples below:
``ch`` ChassisArgs, ``drv`` DriverArgs, ``ctl`` the controller's params, ``awd`` CouplingArgs, ``pt`` IceArgs or
EvArgs, ``flt`` signal_filters.InputFilters, ``table`` the TABLE records (one per step).
"""

from __future__ import annotations

from typing import NamedTuple

from awd_sim.conventions import TABLE_COLUMNS
from awd_sim.models import chassis_kernels as ck
from awd_sim.models.awd_controller import pressure_command
from awd_sim.models.compiled import copy_fields, kernel, make_dtype
from awd_sim.models.coupling import _outputs as awd_outputs
from awd_sim.models.coupling import _step as awd_step
from awd_sim.models.driver import driver_outputs, driver_step
from awd_sim.models.powertrain_ev import axle_torques
from awd_sim.models.powertrain_ice import _commit as ice_commit
from awd_sim.models.powertrain_ice import _outputs as ice_outputs
from awd_sim.models.powertrain_ice import commanded_gear
from awd_sim.models.signal_filters import filter_value

__all__ = [
    "TABLE", "ORDER", "run_ice", "run_ev", "run_ice_powertrain", "OK", "ChassisArgs", "DriverArgs", "CouplingArgs",
    "IceArgs", "EvArgs", "ice_args",
]  # fmt: skip

OK = ck.OK
#: the exchange order written into the kernels below: awd_sim.models.interconnect.schedule of the node blocks
ORDER = ("chassis", "awd_module", "driver", "awd_controller", "powertrain")
TABLE = make_dtype([(name, "f8") for name in TABLE_COLUMNS])  # one row per co-simulation step


class ChassisArgs(NamedTuple):
    """chassis_kernels.cosim_step's arguments (ChassisModel's records) and its OUTPUTS record ``y``."""

    p: object
    s: object
    u: object
    e: object
    w: object
    qs: tuple
    enabled: object
    work: object
    wrench: object
    body: object
    y: object


class DriverArgs(NamedTuple):
    """The driver's params, state, replay grid and outputs records, and whether it replays awd_pressure_cmd."""

    p: object
    s: object
    grid: object
    y: object
    replays_pressure: bool


class CouplingArgs(NamedTuple):
    """Whether the vehicle has an AWD coupling, and its params and state records (typed stand-ins if not)."""

    present: bool
    p: object
    s: object


class IceArgs(NamedTuple):
    """The ICE powertrain's records (state, pending step, ledgers) and the rear driveline inertia [kg*m^2]."""

    p: object
    s: object
    pending_state: object
    pending_energy: object
    energy: object
    inertia_rear: float


def ice_args(pt) -> IceArgs:
    """The IceArgs of an IcePowertrainModel (its records, which the model's Python face steps too)."""
    return IceArgs(pt._p, pt._s, pt._ps, pt._pe, pt._e, float(pt.v.driveline.diff_inertia_rear))


class EvArgs(NamedTuple):
    """The EV powertrain's params, reflected carrier inertias [kg*m^2] and motor reduction ratios [-]."""

    p: object
    inertia_front: float
    inertia_rear: float
    ratio_front: float
    ratio_rear: float


@kernel
def _grid_index(grid, k: int) -> int:
    """The replay grid's row for step k (a run without replay has a one-row grid)."""
    return min(k, len(grid) - 1)


@kernel
def _inputs_of_step(k, dt, ch, drv, ctl, awd, row) -> float:
    """Steps 1-3 at t_k: chassis and coupling outputs, driver, controller; fills ``row`` (t, the driver's, the
    chassis', awd_pressure, awd_capacity) and the chassis' steer, brake and awd_capacity inputs; returns
    awd_pressure_cmd."""
    t = k * dt
    ck.outputs(ch.p, ch.s, ch.w, ch.y)
    y = ch.y[0]
    pressure, capacity = awd_outputs(awd.p, awd.s) if awd.present else (0.0, 0.0)
    j = _grid_index(drv.grid, k)
    driver_outputs(drv.p, drv.s, drv.grid[j : j + 1], t, y.vx, drv.y)
    d = drv.y[0]
    replayed = d.awd_pressure_cmd if drv.replays_pressure else 0.0
    front = 0.5 * (y.wheel_speed_fl + y.wheel_speed_fr)
    rear = 0.5 * (y.wheel_speed_rl + y.wheel_speed_rr)
    p_cmd = pressure_command(ctl, front, rear, replayed)
    r = row[0]
    r.t, r.throttle, r.brake, r.steer = t, d.throttle, d.brake, d.steer
    r.awd_pressure_cmd, r.awd_pressure, r.awd_capacity = p_cmd, pressure, capacity
    copy_fields(r, y)
    u = ch.u[0]
    u.steer, u.brake, u.awd_capacity = d.steer, d.brake, capacity
    return p_cmd


@kernel
def _advance(k, dt, ch, drv, awd, flt, p_cmd) -> int:
    """Step 5 for the driver, the coupling and the chassis (the powertrain has stepped), the coupling's and the
    chassis' commands through their signal filters: the chassis' status."""
    t = k * dt
    j = _grid_index(drv.grid, k)
    driver_step(drv.p, drv.s, drv.grid[j : j + 1], ch.y[0].vx)
    if awd.present:
        awd_step(awd.p, awd.s, filter_value(flt.awd_pressure_cmd, t, dt, p_cmd))
    u = ch.u[0]
    u.steer = filter_value(flt.steer, t, dt, u.steer)
    u.brake = filter_value(flt.brake, t, dt, u.brake)
    return ck.cosim_step(ch.p, ch.s, ch.u, ch.e, ch.w, ch.qs, ch.enabled, ch.work, ch.wrench, ch.body)


@kernel
def run_ice(k0, k1, n_steps, dt, ch, drv, ctl, awd, pt, flt, table) -> int:
    """Steps k0 <= k < k1 of an ICE vehicle (rows k0..k1-1, and row n_steps when reached); returns k1, or the
    step at which the chassis state failed (its row written)."""
    for k in range(k0, min(k1, n_steps + 1)):
        row = table[k : k + 1]
        p_cmd = _inputs_of_step(k, dt, ch, drv, ctl, awd, row)
        y, r, u = ch.y[0], row[0], ch.u[0]
        wc = 0.5 * (y.wheel_speed_fl + y.wheel_speed_fr)
        throttle = filter_value(flt.throttle, k * dt, dt, r.throttle)
        torque, inertia, damping, we, gear = ice_outputs(pt.p, pt.s, pt.pending_state, pt.pending_energy,
                                                         throttle, wc, True)  # fmt: skip
        r.engine_speed, r.gear, r.motor_speed_front, r.motor_speed_rear = we, gear, 0.0, 0.0
        if k == n_steps:
            return k1
        u.powertrain_torque_front, u.powertrain_torque_rear = torque, 0.0
        u.driveline_inertia_front, u.driveline_inertia_rear = inertia, pt.inertia_rear
        u.driveline_damping_front, u.driveline_damping_rear = damping, 0.0
        ice_commit(pt.s, pt.pending_state, pt.energy, pt.pending_energy)
        if _advance(k, dt, ch, drv, awd, flt, p_cmd) != OK:
            return k
    return k1


@kernel
def run_ev(k0, k1, n_steps, dt, ch, drv, ctl, awd, pt, flt, table) -> int:
    """Steps k0 <= k < k1 of a dual-motor EV (see run_ice)."""
    for k in range(k0, min(k1, n_steps + 1)):
        row = table[k : k + 1]
        p_cmd = _inputs_of_step(k, dt, ch, drv, ctl, awd, row)
        y, r, u = ch.y[0], row[0], ch.u[0]
        cf = 0.5 * (y.wheel_speed_fl + y.wheel_speed_fr)
        cr = 0.5 * (y.wheel_speed_rl + y.wheel_speed_rr)
        t_f, t_r = axle_torques(pt.p, filter_value(flt.throttle, k * dt, dt, r.throttle), cf, cr)
        r.engine_speed, r.gear = 0.0, 0.0
        r.motor_speed_front, r.motor_speed_rear = cf * pt.ratio_front, cr * pt.ratio_rear
        if k == n_steps:
            return k1
        u.powertrain_torque_front, u.powertrain_torque_rear = t_f, t_r
        u.driveline_inertia_front, u.driveline_inertia_rear = pt.inertia_front, pt.inertia_rear
        u.driveline_damping_front = u.driveline_damping_rear = 0.0
        if _advance(k, dt, ch, drv, awd, flt, p_cmd) != OK:
            return k
    return k1


@kernel
def run_ice_powertrain(dt, pt, throttle_filter, times, throttle, carrier, gear, use_gear, engine_speed, shown_gear):
    """The ICE powertrain alone on measured boundary signals (an isolated replay): at each step k its outputs from
    the throttle through its filter (at ``times[k]`` [s]) and the front carrier speed ``carrier[k]`` [rad/s], then,
    but after the last, its step with them held; with ``use_gear`` it shifts into ``gear[k]`` (whole numbers,
    below 1 the schedule) instead of its schedule. Fills ``engine_speed`` [rad/s] and ``shown_gear``. The compiled
    twin of awd_sim.models.interconnect.run on a PowertrainBlock or PowertrainInGearBlock alone (bit for bit)."""
    n = len(throttle)
    for k in range(n):
        if use_gear:
            pt.s[0].gear_command = commanded_gear(gear[k])
        th = filter_value(throttle_filter, times[k], dt, throttle[k])
        torque, inertia, damping, we, shown = ice_outputs(pt.p, pt.s, pt.pending_state, pt.pending_energy,
                                                          th, carrier[k], True)  # fmt: skip
        engine_speed[k], shown_gear[k] = we, shown
        if k < n - 1:
            ice_commit(pt.s, pt.pending_state, pt.energy, pt.pending_energy)
