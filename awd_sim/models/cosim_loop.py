"""The in-process co-simulation loop, compiled: the exchange order of awd_sim.simulation for steps k0..k1.

Each step k (t_k = k dt) runs exactly what the nodes do (the same kernels, the same inputs):

1. chassis and awd_module outputs at t_k (state only);
2. driver outputs from the chassis speed (and the replayed row k);
3. awd_controller: awd_pressure_cmd from the carrier speeds (or the replayed command);
4. powertrain outputs from throttle and carrier speeds (ICE: the step it will take, pending);
5. the table row k; then every component advances to t_{k+1} with those inputs held.

Arguments are the components' record arrays (awd_sim.simulation.loop_arguments): ``ch`` the chassis tuple of
chassis_kernels.cosim_step plus its OUTPUTS record, ``drv`` (params, state, replay grid, outputs, replays
awd_pressure_cmd), ``ctl`` the controller params, ``awd`` (has coupling, params, state), ``pt`` the powertrain's
(ICE: params, state, pending state, pending energy, energy, rear driveline inertia; EV: params, front and rear
inertia, front and rear motor ratio), ``table`` the TABLE records (one per step).
"""

from __future__ import annotations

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

__all__ = ["TABLE", "run_ice", "run_ev", "OK"]

OK = ck.OK
TABLE = make_dtype([(name, "f8") for name in TABLE_COLUMNS])  # one row per co-simulation step


@kernel
def _grid_row(grid, k):
    """The replay grid's row k as a one-element array (a run without replay has a one-row grid)."""
    j = min(k, len(grid) - 1)
    return grid[j : j + 1]


@kernel
def _inputs_of_step(k, dt, ch, drv, ctl, awd, row) -> float:
    """Steps 1-3 at t_k: chassis and coupling outputs, driver, controller; fills ``row`` (t, the driver's, the
    chassis', awd_pressure) and the chassis' steer, brake and awd_capacity inputs; returns awd_pressure_cmd."""
    t = k * dt
    p_ch, s_ch, u_ch, w_ch, y_ch = ch[0], ch[1], ch[2], ch[4], ch[10]
    ck.outputs(p_ch, s_ch, w_ch, y_ch)
    y = y_ch[0]
    pressure, capacity = awd_outputs(awd[1], awd[2]) if awd[0] else (0.0, 0.0)
    driver_outputs(drv[0], drv[1], _grid_row(drv[2], k), t, y.vx, drv[3])
    d = drv[3][0]
    replayed = d.awd_pressure_cmd if drv[4] else 0.0
    front = 0.5 * (y.wheel_speed_fl + y.wheel_speed_fr)
    rear = 0.5 * (y.wheel_speed_rl + y.wheel_speed_rr)
    p_cmd = pressure_command(ctl, front, rear, replayed)
    r = row[0]
    r.t, r.throttle, r.brake, r.steer = t, d.throttle, d.brake, d.steer
    r.awd_pressure_cmd, r.awd_pressure = p_cmd, pressure
    copy_fields(r, y)
    u = u_ch[0]
    u.steer, u.brake, u.awd_capacity = d.steer, d.brake, capacity
    return p_cmd


@kernel
def _advance(k, dt, ch, drv, awd, p_cmd) -> int:
    """Step 5 for the driver, the coupling and the chassis (the powertrain has stepped): the chassis' status."""
    y = ch[10][0]
    driver_step(drv[0], drv[1], _grid_row(drv[2], k), y.vx)
    if awd[0]:
        awd_step(awd[1], awd[2], p_cmd)
    return ck.cosim_step(ch[0], ch[1], ch[2], ch[3], ch[4], ch[5], ch[6], ch[7], ch[8], ch[9])


@kernel
def run_ice(k0, k1, n_steps, dt, ch, drv, ctl, awd, pt, table) -> int:
    """Steps k0 <= k < k1 of an ICE vehicle (rows k0..k1-1, and row n_steps when reached); returns k1, or the
    step at which the chassis state failed (its row written)."""
    for k in range(k0, min(k1, n_steps + 1)):
        row = table[k : k + 1]
        p_cmd = _inputs_of_step(k, dt, ch, drv, ctl, awd, row)
        y, r, u = ch[10][0], row[0], ch[2][0]
        wc = 0.5 * (y.wheel_speed_fl + y.wheel_speed_fr)
        torque, inertia, damping, we, gear = ice_outputs(pt[0], pt[1], pt[2], pt[3], r.throttle, wc, True)
        r.engine_speed, r.gear, r.motor_speed_front, r.motor_speed_rear = we, gear, 0.0, 0.0
        if k == n_steps:
            return k1
        u.powertrain_torque_front, u.powertrain_torque_rear = torque, 0.0
        u.driveline_inertia_front, u.driveline_inertia_rear = inertia, pt[5]
        u.driveline_damping_front, u.driveline_damping_rear = damping, 0.0
        ice_commit(pt[1], pt[2], pt[4], pt[3])
        if _advance(k, dt, ch, drv, awd, p_cmd) != OK:
            return k
    return k1


@kernel
def run_ev(k0, k1, n_steps, dt, ch, drv, ctl, awd, pt, table) -> int:
    """Steps k0 <= k < k1 of a dual-motor EV (see run_ice)."""
    for k in range(k0, min(k1, n_steps + 1)):
        row = table[k : k + 1]
        p_cmd = _inputs_of_step(k, dt, ch, drv, ctl, awd, row)
        y, r, u = ch[10][0], row[0], ch[2][0]
        cf = 0.5 * (y.wheel_speed_fl + y.wheel_speed_fr)
        cr = 0.5 * (y.wheel_speed_rl + y.wheel_speed_rr)
        t_f, t_r = axle_torques(pt[0], r.throttle, cf, cr)
        r.engine_speed, r.gear, r.motor_speed_front, r.motor_speed_rear = 0.0, 0.0, cf * pt[3], cr * pt[4]
        if k == n_steps:
            return k1
        u.powertrain_torque_front, u.powertrain_torque_rear = t_f, t_r
        u.driveline_inertia_front, u.driveline_inertia_rear = pt[1], pt[2]
        u.driveline_damping_front = u.driveline_damping_rear = 0.0
        if _advance(k, dt, ch, drv, awd, p_cmd) != OK:
            return k
    return k1
