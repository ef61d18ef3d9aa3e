"""A third-party truth: CommonRoad's multi-body model (``vehiclemodels.vehicle_dynamics_mb``, its own PAC2002-type
tyre ``vehiclemodels.utils.tire_model`` and parameter set 2, the BMW 320i) driven through lateral manoeuvres and
sampled into a log in the truthsim format (100 Hz CSV, REP-103, SI).

Written without reading awd_sim.  Sources: the package's own code and parameter files
(``commonroad-vehicle-models==3.0.2``), the datasheet schema of ``params/ice_suv.yaml`` (field names only, and its
powertrain numbers for the throttle front-end below) and ``msg_conventions/signals.yaml``.

The MB model (29 states) takes u = (steering velocity of the front wheels, longitudinal acceleration); its
acceleration input becomes a wheel torque T = m R_w u (drive: T_se = 0, all to the rear wheels; brake: T_sb = 0.66
to the front).  Adapter choices:

* steering: the programmed road-wheel angle is tracked dead-beat, u1 = (delta_prog(t_k) - delta_k) / 10 ms, held for
  the 10 ms (the MB's own limit |u1| <= 0.4 rad/s applies); the log's ``steer`` is the MB's steering state x3 at the
  sample (both front wheels have that angle in the MB; the mean road-wheel angle);
* longitudinal: the log needs throttle/brake (required inputs of the workbench), the MB an acceleration.  The truth's
  driver (truthsim's SpeedHold PI on vx) sets throttle/brake; a static front-end maps them to the MB input with the
  datasheet's powertrain numbers of the vehicle file (engine map at the locked-converter engine speed in a fixed
  gear, gear and final-drive ratios, gear efficiency; brake pedal x the four brakes' maximum torques):
  u2 = T_wheel / (m R_w).  No engine/driveline dynamics: the MB has none, so none is logged either;
* base_link = the MB's reference point, the sprung-mass centre of gravity (its vx = x4, vy = x11, yaw rate x6,
  position x1/x2, yaw x5); ax = dvx/dt - r vy = sum Fx / m and ay = dvy/dt + r vx = sum Fy_s / m_s (kinematic, the
  MB's own right-hand side at the sample, no gravity);
* wheel speeds: the MB's wheel spin states x24..x27 (its "left" wheels are the log's right ones: ``MB_WHEEL``);
  wheel slip by signals.yaml's definition
  (w R_w - u) / max(|w R_w|, |u|, 0.05) with the MB's own wheel-plane speed u;
* not logged (the MB does not produce them): engine_speed, gear, motor speeds, awd_pressure, awd_torque, drive
  torques; awd_pressure_cmd is logged as 0 (the BMW has no coupling, nothing is commanded);
* integration: classical RK4 at 1 ms with the inputs held over each 10 ms sample (zero-order hold).

Road friction (a truth condition, ``road_friction``): PAC2002's friction scaling lambda_mu on the peak factors,
p_dx1 and p_dy1 x mu (the cornering and slip stiffness K = p_k1 Fz are unchanged, as in PAC2002).

The tyre's camber shifts (``camber_shifts``, a case extra, default off): the package's PAC2002 multiplies its
horizontal and vertical camber shifts by sign(camber), not by camber (below).  No datasheet model has that force,
so a control or parameter case with it is no control: those cases zero p_hy1, p_hy3, p_vy1, p_vy3, and the
``cr_foreign_camber_*`` cases keep the package's tyre as it is (a foreign effect for the workbench).

Translation into the datasheet schema (``translate``; the committed file ``commonroad_bmw320i.yaml``) -- see there.

Properties of the MB found while writing this (kept: the MB is the truth): its planar terms put the "left" wheels at
-T/2 (``MB_WHEEL``); its tyre multiplies the camber shifts S_hy, S_vy by sign(camber) -- a lateral force of ~3.7 % Fz
per tyre switching with the camber's sign (the static camber is ~1 mrad): a ~1.4 Hz lateral limit cycle in straight
running (sprung-mass ay +-0.3 m/s^2, vy +-0.025 m/s, independent of the step size) and, in cornering, a yaw gain ~5 %
above the translated bicycle's at 25 m/s; its longitudinal MF adds S_vx = p_vx1 Fz inside the sine (a load-dependent
free-rolling slip).
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import yaml
from vehiclemodels.init_mb import init_mb
from vehiclemodels.parameters_vehicle2 import parameters_vehicle2
from vehiclemodels.utils import tire_model
from vehiclemodels.vehicle_dynamics_mb import vehicle_dynamics_mb

from .params import load_raw, set_dotted
from .powertrain import EngineMap

G = 9.81  # the MB model's own gravity constant
LOG_PERIOD = 0.01
DT = 1e-3
#: log wheel -> index of the MB's wheel (0 "LF", 1 "RF", 2 "LR", 3 "RR"; spin states x24..x27).  The MB's planar
#: terms put its "L" wheels at -T/2 (u_w_lf = (vx + T_f/2 r) cos(delta) + ..., yaw moment +(F_x_LF - F_x_RF) T_f/2)
#: in its x-y frame (CommonRoad's world frame: y left of x, yaw counter-clockwise, as REP-103): its "L" wheels are
#: the wheels on the right (-y) of that frame, and so of the log's.
MB_WHEEL = {"fl": 1, "fr": 0, "rl": 3, "rr": 2}
VEHICLE_FILE = Path(__file__).resolve().parent / "commonroad_bmw320i.yaml"
VEHICLE_NAME = "commonroad_bmw320i"

# program(t, meas) -> (throttle, brake, steer, awd_pressure_cmd), called every 10 ms (truthsim's signature)
Program = Callable[[float, dict], tuple]


# ---------------------------------------------------------------------------- the CommonRoad parameter set
def cr_parameters(road_friction: float = 1.0, camber_shifts: bool = True):
    """CommonRoad parameter set 2 (BMW 320i) with its tyre; a road friction scales the tyre's peak factors.

    ``camber_shifts=False`` zeroes the tyre's camber-signed horizontal/vertical shifts (p_hy1, p_hy3, p_vy1, p_vy3):
    the package's tyre without the force that switches with sign(camber) (see the module docstring), the tyre of
    every case but the ``cr_foreign_camber_*`` ones (``extras.camber_shifts``)."""
    p = copy.deepcopy(parameters_vehicle2())
    if road_friction != 1.0:
        p.tire.p_dx1 *= road_friction
        p.tire.p_dy1 *= road_friction
    if not camber_shifts:
        p.tire.p_hy1 = p.tire.p_hy3 = p.tire.p_vy1 = p.tire.p_vy3 = 0.0
    return p


def static_axle_loads(p) -> tuple[float, float]:
    """Static axle loads (N) as the MB's own initial state has them (init_mb): sprung mass split by its CG, plus the
    unsprung mass of each axle."""
    L = p.a + p.b
    return p.m_s * G * p.b / L + p.m_uf * G, p.m_s * G * p.a / L + p.m_ur * G


def tyre_cornering_stiffness(p, fz: float, d_alpha: float = 1e-6) -> float:
    """dFy/dalpha at alpha = 0, camber 0, pure slip, of one tyre at load fz (N/rad, positive), by central difference
    of the package's own tyre function (analytically -p_ky1 fz: B C D = K_y = p_ky1 fz, S_hy = S_vy = 0 at gamma =
    0; the combined-slip factor is 1 at kappa = 0)."""
    fp = tire_model.formula_lateral(d_alpha, 0.0, fz, p.tire)[0]
    fm = tire_model.formula_lateral(-d_alpha, 0.0, fz, p.tire)[0]
    return -(fp - fm) / (2 * d_alpha)  # the MB's tyre force opposes the slip angle


def axle_cornering_stiffness(p) -> tuple[float, float]:
    """Per axle (two tyres at half the static axle load each), N/rad."""
    fzf, fzr = static_axle_loads(p)
    return 2 * tyre_cornering_stiffness(p, fzf / 2), 2 * tyre_cornering_stiffness(p, fzr / 2)


def _peak_slip(fun, x_max: float) -> float:
    xs = np.linspace(1e-4, x_max, 20001)
    return float(xs[np.argmax([abs(fun(x)) for x in xs])])


def translate(p=None) -> dict:
    """The CommonRoad parameter set in the datasheet schema (raw ros__parameters dict).

    Lateral fields from the CommonRoad set; powertrain, driveline, coupling and the powertrain effects kept from
    params/ice_suv.yaml (the MB has no powertrain; they drive the throttle front-end and are hardly excited at
    constant speed).  Derivations:

    * mass m (total); yaw_inertia I_z (the MB's yaw equation uses I_z - I_xz^2 / I_Phi = I_z, I_xz = 0, about the
      sprung-mass CG, without the unsprung masses' share);
    * cg_to_front_axle = a, the sprung-mass CG (the MB's reference point and its yaw moment arms a, b); the total
      mass' CG is 0.016 m further back (unsprung masses at the axles); the datasheet has one CG, the static axle
      loads below are the MB's own;
    * cornering stiffness per axle = dFy/dalpha at alpha = 0 of the PAC2002 fit at the static axle load:
      K_y = -p_ky1 Fz per tyre (CommonRoad simplifies K_y0 to p_ky1 Fz: linear in load), so C_f = 21.92 x 5852 N =
      128 kN/rad, C_r = 21.92 x 4874 N = 107 kN/rad;
    * peak_friction p_dy1, shape_factor p_cy1, curvature_factor p_ey1: the LATERAL MF coefficients (the cases are
      lateral; the longitudinal ones are p_dx1 1.17, p_cx1 1.64, p_ex1 0.46); slip_at_peak: the longitudinal slip at
      the longitudinal peak (pure slip, camber 0);
    * wheel radius R_w, wheel inertia I_y_w, tracks T_f, T_r, cg_height h_cg (total mass);
    * roll_stiffness_share_front from the suspension: K_sf T_f^2 / 2 + K_tsf against K_sr T_r^2 / 2 + K_tsr;
    * effects: no aero drag, no rolling resistance, no grade (the MB has none); load transfer, tyre slip and
      lateral saturation on; tyre relaxation OFF (the MB's slip angles are instantaneous functions of the body
      velocities; its lateral compliance sits in the suspension joints and the unsprung masses instead);
    * brakes: the front/rear maxima of ice_suv are kept (the MB's brake split is 0.66 front, ice_suv's 0.625);
    * not representable: the camber-signed tyre shifts S_hy, S_vy (a lateral force of sign(gamma) 3.7 % Fz per
      tyre that switches with the camber's sign), roll/pitch/heave, the suspension's lateral compliance, the
      rear-wheel drive (the vehicle file's powertrain is front-based with a rear coupling, commanded 0 here).
    """
    p = p or cr_parameters()
    raw = load_raw()
    cf, cr = axle_cornering_stiffness(p)
    fz = sum(static_axle_loads(p)) / 4
    tp = p.tire
    slip_peak = _peak_slip(lambda k: tire_model.formula_longitudinal(-k, 0.0, fz, tp), 0.5)
    roll_f = p.K_sf * p.T_f**2 / 2 + p.K_tsf
    roll_r = p.K_sr * p.T_r**2 / 2 + p.K_tsr
    vals = {
        "vehicle.name": VEHICLE_NAME,
        "vehicle.body.mass": p.m,
        "vehicle.body.yaw_inertia": p.I_z,
        "vehicle.body.wheelbase": p.a + p.b,
        "vehicle.body.cg_to_front_axle": p.a,
        "vehicle.body.cg_height": p.h_cg,
        "vehicle.body.track_front": p.T_f,
        "vehicle.body.track_rear": p.T_r,
        "vehicle.body.roll_stiffness_share_front": roll_f / (roll_f + roll_r),
        "vehicle.wheels.radius": p.R_w,
        "vehicle.wheels.inertia": p.I_y_w,
        "vehicle.tire.peak_friction": tp.p_dy1,
        "vehicle.tire.slip_at_peak": slip_peak,
        "vehicle.tire.shape_factor": tp.p_cy1,
        "vehicle.tire.curvature_factor": tp.p_ey1,
        "vehicle.tire.cornering_stiffness_front": cf,
        "vehicle.tire.cornering_stiffness_rear": cr,
    }
    for k, v in vals.items():
        set_dotted(raw, k, round(v, 6) if isinstance(v, float) else v)
    eff = raw["/**"]["ros__parameters"]["effects"]
    eff["aero_drag"] = {"enabled": False}
    eff["rolling_resistance"] = {"enabled": False}
    eff["road_grade"] = {"enabled": False}
    eff["tire_lateral_saturation"] = {"enabled": True, "lateral_friction_scale": 1.0}
    eff["tire_relaxation"] = {"enabled": False}
    return raw


def write_vehicle_file(path: Path | str = VEHICLE_FILE) -> None:
    raw = translate()
    head = (
        "# CommonRoad vehicle parameter set 2 (BMW 320i, commonroad-vehicle-models 3.0.2) translated into the\n"
        "# datasheet schema of params/ice_suv.yaml by truthsim/commonroad.py (translate(): the derivation of each\n"
        "# field).  Lateral fields from the CommonRoad set; cornering stiffness per axle = dFy/dalpha at alpha = 0\n"
        "# of its PAC2002 fit at the static axle load (-p_ky1 Fz, p_ky1 = -21.92); powertrain fields: ice_suv's.\n"
        "# Generated: python -m truthsim.commonroad --write-vehicle\n"
    )
    with open(path, "w") as fh:
        fh.write(head)
        yaml.safe_dump(raw, fh, sort_keys=False, default_flow_style=None, width=110)


# ---------------------------------------------------------------------------- the throttle front-end
class FrontEnd:
    """Throttle/brake -> the MB's acceleration input, with the vehicle file's powertrain numbers (static)."""

    def __init__(self, raw: dict, p, gear: int):
        veh = raw["/**"]["ros__parameters"]["vehicle"]
        ice, wh = veh["ice"], veh["wheels"]
        self.eng = EngineMap(SimpleNamespace(**ice["engine"]))
        tr = ice["transmission"]
        self.ratio = tr["gear_ratios"][gear - 1] * veh["driveline"]["final_drive_ratio"]
        self.eff = tr["gear_efficiencies"][gear - 1]
        self.brake_max = 2 * (wh["brake_torque_max_front"] + wh["brake_torque_max_rear"])
        self.m, self.r = p.m, p.R_w

    def accel(self, vx: float, throttle: float, brake: float) -> float:
        w_eng = max(vx, 0.0) / self.r * self.ratio
        t_eng = self.eng.torque(w_eng, throttle)
        t_wheel = t_eng * self.ratio * (self.eff if t_eng >= 0 else 1.0 / self.eff)
        return (t_wheel - brake * self.brake_max) / (self.m * self.r)


# ---------------------------------------------------------------------------- simulation
def _rk4(x: list, u: list, dt: float, p) -> list:
    k1 = vehicle_dynamics_mb(list(x), u, p)
    k2 = vehicle_dynamics_mb([a + 0.5 * dt * b for a, b in zip(x, k1, strict=True)], u, p)
    k3 = vehicle_dynamics_mb([a + 0.5 * dt * b for a, b in zip(x, k2, strict=True)], u, p)
    k4 = vehicle_dynamics_mb([a + dt * b for a, b in zip(x, k3, strict=True)], u, p)
    return [a + dt / 6 * (b + 2 * c + 2 * d + e) for a, b, c, d, e in zip(x, k1, k2, k3, k4, strict=True)]


def _wheel_plane_speeds(x: list, p) -> list[float]:
    """The MB's own longitudinal wheel-plane speeds u_w (vehicle_dynamics_mb), clamped at 0 as there."""
    c, s = math.cos(x[2]), math.sin(x[2])
    vf = x[10] + p.a * x[5]
    u = [
        (x[3] + 0.5 * p.T_f * x[5]) * c + vf * s,
        (x[3] - 0.5 * p.T_f * x[5]) * c + vf * s,
        x[3] + 0.5 * p.T_r * x[5],
        x[3] - 0.5 * p.T_r * x[5],
    ]
    return [max(v, 0.0) for v in u]


def simulate(
    program: Program,
    t_end: float,
    t_pre: float = 2.0,
    v0: float = 25.0,
    gear: int = 6,
    road_friction: float = 1.0,
    p=None,
    raw: dict | None = None,
    dt: float = DT,
) -> dict:
    """Simulate from -t_pre to t_end; return the true 100 Hz arrays for t >= 0 (t = 0 the first sample)."""
    p = p or cr_parameters(road_friction)
    fe = FrontEnd(raw or translate(), p, gear)
    x = init_mb([0.0, 0.0, 0.0, v0, 0.0, 0.0, 0.0], p)
    n_sub = int(round(LOG_PERIOD / dt))
    n_pre = int(round(t_pre / LOG_PERIOD))
    n_log = int(round(t_end / LOG_PERIOD)) + 1
    rec: dict[str, list] = {}
    origin = None
    for k in range(-n_pre, n_log):
        t_k = k * LOG_PERIOD
        meas = {"vx": x[3], "vy": x[10], "yaw_rate": x[5], "front_minus_rear": 0.0}
        thr, brk, steer, _ = program(t_k, meas)
        thr, brk = min(max(thr, 0.0), 1.0), min(max(brk, 0.0), 1.0)
        u = [(steer - x[2]) / LOG_PERIOD, fe.accel(x[3], thr, brk)]
        if k >= 0:
            if origin is None:
                origin = (x[0], x[1], x[4])
            _record(rec, x, u, p, t_k, thr, brk, origin)
        if k == n_log - 1:
            break
        for _ in range(n_sub):
            x = _rk4(x, u, dt, p)
    out = {k: np.asarray(v, dtype=float) for k, v in rec.items()}
    return out


def _record(rec: dict, x: list, u: list, p, t: float, thr: float, brk: float, origin) -> None:
    f = vehicle_dynamics_mb(list(x), u, p)
    x0, y0, yaw0 = origin
    c, s = math.cos(yaw0), math.sin(yaw0)
    dx, dy = x[0] - x0, x[1] - y0
    row = {
        "t": t,
        "throttle": thr,
        "brake": brk,
        "steer": x[2],
        "awd_pressure_cmd": 0.0,
        "vx": x[3],
        "vy": x[10],
        "ax": f[3] - x[5] * x[10],
        "ay": f[10] + x[5] * x[3],
        "yaw_rate": x[5],
        "x": c * dx + s * dy,
        "y": -s * dx + c * dy,
        "yaw": x[4] - yaw0,
    }
    uw = _wheel_plane_speeds(x, p)
    for n, i in MB_WHEEL.items():
        row[f"wheel_speed_{n}"] = x[23 + i]
    for n, i in MB_WHEEL.items():
        vr = x[23 + i] * p.R_w
        row[f"wheel_slip_{n}"] = (vr - uw[i]) / max(abs(vr), abs(uw[i]), 0.05)
    # truth-only (not in the CSV table)
    row["roll"] = x[6]
    row["accel_input"] = u[1]
    for k, v in row.items():
        rec.setdefault(k, []).append(v)


def run_case(case, short: bool = False, dt: float = DT) -> tuple[dict, dict]:
    """One truthsim Case with ``truth == "commonroad"``: (true 100 Hz arrays, logged arrays with truthsim's sensor
    errors).  The front-end takes the translation's powertrain numbers (the truth car's, not the model file's)."""
    from .sensors import apply_sensors

    if case.truth_edits or set(case.extras) - {"road_friction", "camber_shifts"}:
        raise ValueError(f"{case.name}: the CommonRoad truth takes only extras.road_friction and camber_shifts")
    p = cr_parameters(float(case.extras.get("road_friction", 1.0)), bool(case.extras.get("camber_shifts", False)))
    ts = 0.6 if short else 1.0
    true = simulate(
        case.program(ts),
        case.duration * ts,
        t_pre=case.t_pre,
        v0=case.v0,
        gear=case.gear0,
        p=p,
        raw=load_raw(VEHICLE_FILE),
        dt=dt,
    )
    logged = apply_sensors(true, seed=case.seed)
    for k in ("t", "throttle", "brake", "steer", "awd_pressure_cmd"):
        logged[k] = true[k]
    return true, logged


if __name__ == "__main__":
    import argparse

    ap = argparse.ArgumentParser(description="CommonRoad MB truth adapter")
    ap.add_argument("--write-vehicle", action="store_true", help=f"(re)write {VEHICLE_FILE.name}")
    if ap.parse_args().write_vehicle:
        write_vehicle_file()
        print(f"wrote {VEHICLE_FILE}")
