"""Isolated replays: each subsystem run open loop on the measured signals at its boundary (issue 17).

A full-vehicle replay lets one subsystem's model-form error show up in every signal: a different shift law moves
engine speed, wheel speeds and vx alike. The validation hierarchy of ASME V&V 10 (component -> subsystem ->
system) judges each part on its own boundary first: the part is driven by the *measured* inputs it sees in the
car, and only its own outputs are compared. Which part fails is then a statement about that part alone.

Each :class:`Subsystem` declares its measured ``inputs`` and predicted ``outputs`` (canonical names of
``msg_conventions/signals.yaml``) and the catalogue effects and vehicle parameters that live inside it
(``effects``, ``params``: what a diagnosis of that subsystem may change). The replays step the same component
models the in-process loop and the nodes step (awd_sim.models: one implementation), with every input taken from
the log instead of from the neighbouring models:

* ``hydraulics`` (component): ``awd_pressure_cmd`` -> ``awd_pressure``; :class:`AwdModule` (hydraulic lag, dead
  time; the vehicle's awd_pressure_cmd signal filters applied as in the coupling);
* ``clutch_pack`` (component): measured ``awd_pressure`` and slip speed (mean front minus mean rear wheel speed,
  the ``awd_slip_speed`` of the chassis) -> ``awd_torque`` = T_c(p) sign(slip) / rear_drive_ratio at the pack
  (seed 000 eqs 13-16, return spring included); compared only where the pack slips (|slip| >= :data:`SLIP_MIN`),
  since a stuck pack passes the torque the drivelines' dynamics ask for, which the pack alone does not know;
* ``powertrain`` (subsystem): ``throttle`` and the measured wheel speeds -> ``engine_speed``, ``gear``;
  :class:`IcePowertrainModel` stepped with the measured front carrier speed (engine, converter, lock-up, shift
  logic; it starts in the logged gear and engine speed);
* ``lateral`` (subsystem): ``steer`` (and the AWD command) with the measured ``vx`` tracked by the speed-following
  driver -> ``ay``, ``yaw_rate``, ``vy`` (tyres, load transfer, yaw inertia);
* ``vehicle`` (system): the full open-loop replay of :func:`awd_sim.workbench.replay.openloop.simulate_open_loop`.

A subsystem is *not testable* on a log that lacks one of its inputs or all of its outputs (the reason is said).
Deterministic: no randomness, no wall clock.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pandas as pd

from awd_sim.conventions import INPUT_SIGNALS, OUTPUT_SIGNALS
from awd_sim.models.coupling import AwdModule, clutch_capacity
from awd_sim.models.powertrain_ice import IcePowertrainModel
from awd_sim.models.signal_filters import SignalFilters
from awd_sim.params import Vehicle
from awd_sim.simulation import logged_start
from awd_sim.workbench.residual.measurement import Measurement

__all__ = ["Subsystem", "SUBSYSTEMS", "subsystem", "replayable", "replay_subsystem", "SLIP_MIN", "REPLAY_STEP"]

SLIP_MIN = 0.5  # [rad/s] pack slip speed above which the clutch pack passes its capacity (wheel-speed noise ~0.1)
SCALE_SLIP = 0.04  # [1] ... plus this share of the carrier speed: two sensors' scale errors (2 % sd each) apart
#: the powertrain replay profiles the measured carrier speed's scale error (its sensors' 2 % sd, two averaged):
#: the replay is run at each of these scale factors and the one closest to the logged engine speed kept
CARRIER_SCALES = tuple(1.0 + 0.005 * i for i in range(-6, 7))
REPLAY_STEP = 0.01  # [s] step of the component replays (the default co-simulation step)
WHEELS = ("fl", "fr", "rl", "rr")
WHEEL_SPEEDS = tuple(f"wheel_speed_{w}" for w in WHEELS)

Replay = Callable[[Vehicle, dict, float, dict], dict]


@dataclass(frozen=True)
class Subsystem:
    """One part of the vehicle with its measured boundary (module doc). ``level``: component | subsystem |
    system; ``needs``: inputs without which it cannot run; ``optional``: inputs used when logged."""

    name: str
    level: str
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    effects: tuple[str, ...]
    params: tuple[str, ...]
    text: str
    optional: tuple[str, ...] = ()


def _hydraulics(vehicle: Vehicle, u: dict, dt: float, start: dict) -> dict:
    awd = AwdModule(vehicle, dt)
    if start.get("initial_awd_pressure", 0.0) > 0:
        awd.start(start["initial_awd_pressure"])
    filt = SignalFilters(vehicle, "awd_pressure_cmd")
    cmd, t = u["awd_pressure_cmd"], u["t"]
    p = np.empty_like(cmd)
    for k in range(cmd.size):  # the coupling's own order: outputs at t_k, then the step with the command of t_k
        p[k] = awd.outputs()["awd_pressure"]
        awd.step(filt(t[k] - t[0], dt, cmd[k]))
    return {"awd_pressure": p}


def _clutch_pack(vehicle: Vehicle, u: dict, dt: float, start: dict) -> dict:
    c = vehicle.coupling
    f_spring = vehicle.value("clutch_return_spring", "preload_force") if vehicle.on("clutch_return_spring") else 0.0
    front, rear = 0.5 * (u["wheel_speed_fl"] + u["wheel_speed_fr"]), 0.5 * (u["wheel_speed_rl"] + u["wheel_speed_rr"])
    slip = front - rear
    cap = np.array([clutch_capacity(p, c, f_spring) for p in u["awd_pressure"]])  # at the pack [N*m]
    # a stuck pack reads as a slip of the wheel-speed sensors' scale errors (SCALE_SLIP of the speed)
    slipping = np.abs(slip) >= SLIP_MIN + SCALE_SLIP * 0.5 * np.abs(front + rear)
    torque = np.where(slipping, cap * np.sign(slip), np.nan)
    return {"awd_torque": torque}


def _powertrain(vehicle: Vehicle, u: dict, dt: float, start: dict) -> dict:
    """The run at the carrier-speed scale of :data:`CARRIER_SCALES`, refined by half a step, whose engine speed is
    closest (least squares) to the logged one, when it is logged (the wheel-speed sensors' scale error moves every
    shift point); at ``start["carrier_scale"]`` when that is given (a fit holds the starting model's)."""
    if "carrier_scale" in start:
        scales: tuple[float, ...] = (start["carrier_scale"],)
    else:
        scales = CARRIER_SCALES if "engine_speed" in u else (1.0,)
    runs = [_powertrain_at(vehicle, u, dt, start, q) for q in scales]
    if len(runs) == 1:
        return runs[0]
    we = u["engine_speed"]
    ok = np.isfinite(we)

    def ssr(y: dict) -> float:
        return float(np.sum((y["engine_speed"][ok] - we[ok]) ** 2))

    best = min(runs, key=ssr)  # then a half step either side: a shift point moves with the scale
    q, half = float(best["carrier_scale"][0]), 0.5 * (CARRIER_SCALES[1] - CARRIER_SCALES[0])
    return min([best, *(_powertrain_at(vehicle, u, dt, start, q + d) for d in (-half, half))], key=ssr)


def _powertrain_at(vehicle: Vehicle, u: dict, dt: float, start: dict, scale: float) -> dict:
    pt = IcePowertrainModel(vehicle, dt, min(0.0025, dt))
    ws = scale * np.column_stack([u[c] for c in WHEEL_SPEEDS])
    thr = np.clip(u["throttle"], 0.0, 1.0)
    v0 = float(np.mean(ws[0, :2])) * vehicle.wheels.radius
    pt.start_logged(v0 if v0 > 0.2 else 0.0, float(thr[0]), start)  # below 0.2 m/s the wheel speeds are noise
    filt = SignalFilters(vehicle, "throttle")
    t = u["t"]
    we_out, gear_out = np.empty(thr.size), np.empty(thr.size)
    for k in range(thr.size):
        wk = tuple(float(x) for x in ws[k])
        th = filt(t[k] - t[0], dt, thr[k])
        y = pt.outputs(th, wk)
        we_out[k], gear_out[k] = y["engine_speed"], y["gear"]
        pt.step(th, wk)
    return {"engine_speed": we_out, "gear": gear_out, "carrier_scale": np.full(thr.size, scale)}


SUBSYSTEMS: tuple[Subsystem, ...] = (
    Subsystem("hydraulics", "component", ("awd_pressure_cmd",), ("awd_pressure",),
              ("hydraulic_lag",), (), "AWD actuator: commanded -> actual piston pressure"),
    Subsystem("clutch_pack", "component", ("awd_pressure", *WHEEL_SPEEDS), ("awd_torque",),
              ("clutch_return_spring",), (),
              "multi-plate pack: pressure and slip -> transmitted torque (eqs 13-16), where it slips"),
    Subsystem("powertrain", "subsystem", ("throttle", *WHEEL_SPEEDS), ("engine_speed", "gear"),
              ("torque_converter", "shift_dynamics", "driveline_compliance"),
              ("ice.transmission.shift_speed_scale", "ice.engine.inertia"),
              "engine, converter, gearbox and shift logic on the measured wheel speeds"),
    Subsystem("lateral", "subsystem", ("steer", "vx"), ("ay", "yaw_rate", "vy"),
              ("tire_lateral_saturation", "tire_relaxation"),
              ("tire.cornering_stiffness_front", "tire.cornering_stiffness_rear", "body.yaw_inertia",
               "tire.peak_friction", "body.mass", "body.cg_to_front_axle"),
              "tyres and body in yaw and sideslip, the measured vx tracked", optional=("awd_pressure_cmd",)),
    Subsystem("vehicle", "system", ("throttle", "brake", "steer"),
              ("vx", "ax", "ay", "yaw_rate", "vy", *WHEEL_SPEEDS, "engine_speed", "gear", "awd_pressure", "awd_torque"),
              (), (), "the whole car, open loop on the driver's inputs", optional=("awd_pressure_cmd",)),
)  # fmt: skip
_REPLAYS: dict[str, Replay] = {"hydraulics": _hydraulics, "clutch_pack": _clutch_pack, "powertrain": _powertrain}
assert all(s in (*INPUT_SIGNALS, *OUTPUT_SIGNALS) for sub in SUBSYSTEMS for s in (*sub.inputs, *sub.outputs))


def subsystem(name: str) -> Subsystem:
    """The :data:`SUBSYSTEMS` entry ``name`` (KeyError naming the known ones)."""
    for s in SUBSYSTEMS:
        if s.name == name:
            return s
    raise KeyError(f"unknown subsystem {name!r}; expected one of {[s.name for s in SUBSYSTEMS]}")


def _logged(tab: pd.DataFrame, c: str) -> bool:
    return c in tab.columns and bool(np.isfinite(tab[c].to_numpy(dtype=float)).any())


def replayable(sub: Subsystem, measured: pd.DataFrame | Measurement, vehicle: Vehicle) -> str | None:
    """None if ``sub`` can be replayed and judged on ``measured`` for ``vehicle``, else why not (one line)."""
    tab = measured.table if isinstance(measured, Measurement) else measured
    if sub.name in ("hydraulics", "clutch_pack") and vehicle.coupling is None:
        return "the vehicle has no AWD coupling"
    if sub.name == "powertrain" and vehicle.powertrain_type != "ice":
        return "isolated replay of an EV powertrain not implemented (judged in the vehicle replay)"
    missing = [c for c in sub.inputs if not _logged(tab, c)]
    if missing:
        return f"boundary input(s) {missing} not in the log"
    if not any(_logged(tab, c) for c in sub.outputs):
        return f"none of its outputs {list(sub.outputs)} in the log"
    return None


def _inputs(tab: pd.DataFrame, names: tuple[str, ...], dt: float) -> dict:
    """The measured ``names`` on a ``dt`` grid from the log's first row, gaps bridged linearly (ends held)."""
    t_log = tab["t"].to_numpy(dtype=float)
    t = t_log[0] + dt * np.arange(int(np.floor((t_log[-1] - t_log[0]) / dt + 1e-9)) + 1)
    out = {"t": t}
    for c in names:
        y = tab[c].to_numpy(dtype=float) if c in tab.columns else np.zeros_like(t_log)
        ok = np.isfinite(y)
        out[c] = np.interp(t, t_log[ok], y[ok]) if ok.any() else np.zeros_like(t)
    return out


def replay_subsystem(
    sub: Subsystem | str, measured: pd.DataFrame | Measurement, vehicle: Vehicle, nuisance: dict | None = None
) -> pd.DataFrame:
    """The table (``t`` on the log's time base [s] and ``sub``'s outputs) of ``sub`` replayed on ``measured``'s
    boundary signals (module doc). ValueError (the :func:`replayable` reason) if it cannot run on this log.
    ``nuisance``: input nuisance terms held instead of profiled (``attrs["nuisance"]`` of an earlier replay)."""
    sub = subsystem(sub) if isinstance(sub, str) else sub
    tab = measured.table if isinstance(measured, Measurement) else measured
    why = replayable(sub, tab, vehicle)
    if why is not None:
        raise ValueError(f"subsystem {sub.name}: {why}")
    if sub.name in ("lateral", "vehicle"):
        from awd_sim.workbench.replay.openloop import simulate_open_loop

        mode = "follow_speed" if sub.name == "lateral" else "auto"
        sim = simulate_open_loop(tab, vehicle, longitudinal=mode)
        return sim[["t", *[c for c in sub.outputs if c in sim.columns]]]
    u = _inputs(tab, (*sub.inputs, *sub.optional), REPLAY_STEP)
    if sub.name == "powertrain" and _logged(tab, "engine_speed"):
        u["engine_speed"] = _inputs(tab, ("engine_speed",), REPLAY_STEP)["engine_speed"]
    y = _REPLAYS[sub.name](vehicle, u, REPLAY_STEP, {**logged_start(tab), **(nuisance or {})})
    out = pd.DataFrame({"t": u["t"], **{k: v for k, v in y.items() if k in sub.outputs}})
    out.attrs["nuisance"] = {k: float(v[0]) for k, v in y.items() if k not in sub.outputs}
    return out
