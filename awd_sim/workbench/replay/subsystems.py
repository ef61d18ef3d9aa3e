"""Isolated replays: each subsystem run open loop on the measured signals at its boundary (issue 17).

A full-vehicle replay lets one subsystem's model-form error show up in every signal: a different shift law moves
engine speed, wheel speeds and vx alike. The validation hierarchy of ASME V&V 10 (component -> subsystem ->
system) judges each part on its own boundary first: the part is driven by the *measured* inputs it sees in the
car, and only its own outputs are compared. Which part fails is then a statement about that part alone.

Each :class:`Subsystem` declares its measured ``inputs`` and predicted ``outputs`` (canonical names of
``msg_conventions/signals.yaml``) and the catalogue effects and vehicle parameters that live inside it
(``effects``, ``params``: what a diagnosis of that subsystem may change). A component-level replay is a chain of
the blocks of :mod:`awd_sim.models.interconnect` (:data:`CHAINS`), stepped by its one scheduler: its inputs are
the chain's boundary (every input no block of it writes, from the blocks' declarations), taken from the log
instead of from the neighbouring models; the blocks are the objects the nodes step (awd_sim.models.blocks). Any
chain of :data:`CHAIN_BLOCKS` replays the same way (:func:`replay_chain`):

* ``hydraulics`` (component): ``awd_pressure_cmd`` -> ``awd_pressure``; :class:`AwdModule` (hydraulic lag, dead
  time; the vehicle's awd_pressure_cmd signal filters applied as in the coupling);
* ``clutch_pack`` (component): measured ``awd_pressure`` and slip speed (mean front minus mean rear wheel speed,
  the ``awd_slip_speed`` of the chassis) -> ``awd_torque`` = T_c(p) sign(slip) / rear_drive_ratio at the pack
  (seed 000 eqs 13-16, return spring included); compared only where the pack slips (|slip| >= :data:`SLIP_MIN`),
  since a stuck pack passes the torque the drivelines' dynamics ask for, which the pack alone does not know;
* ``powertrain_in_gear`` (component): ``throttle``, the measured wheel speeds and the logged ``gear`` ->
  ``engine_speed``: the powertrain below with the shift schedule's decisions taken from the log (each shift begun
  when the log shows it, :func:`_gear_command`), so engine, converter and shift execution are judged alone;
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

import functools
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pandas as pd

from awd_sim.conventions import INPUT_SIGNALS, OUTPUT_SIGNALS
from awd_sim.models import interconnect
from awd_sim.models.blocks import AwdModuleBlock, ClutchPackBlock, PowertrainBlock, PowertrainInGearBlock
from awd_sim.models.coupling import AwdModule
from awd_sim.models.interconnect import WHEEL_SPEEDS
from awd_sim.models.powertrain_ice import IcePowertrainModel
from awd_sim.models.signal_filters import SignalFilters
from awd_sim.params import Vehicle
from awd_sim.simulation import logged_start
from awd_sim.workbench.residual.measurement import Measurement

__all__ = ["Subsystem", "SUBSYSTEMS", "subsystem", "replayable", "replay_subsystem", "replay_chain", "CHAIN_BLOCKS",
           "SLIP_MIN", "REPLAY_STEP"]  # fmt: skip

SLIP_MIN = 0.5  # [rad/s] pack slip speed above which the clutch pack passes its capacity (wheel-speed noise ~0.1)
SCALE_SLIP = 0.04  # [1] ... plus this share of the carrier speed: two sensors' scale errors (2 % sd each) apart
#: the powertrain replay profiles the measured carrier speed's scale error (its sensors' 2 % sd, two averaged):
#: the replay is run at each of these scale factors and the one closest to the logged engine speed kept
CARRIER_SCALES = tuple(1.0 + 0.005 * i for i in range(-6, 7))
REPLAY_STEP = 0.01  # [s] step of the component replays (the default co-simulation step)

Replay = Callable[[Vehicle, dict, float, dict, tuple], dict]  # (vehicle, inputs, dt, start, judged outputs)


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


def _block(name: str, vehicle: Vehicle, u: dict, dt: float, start: dict) -> interconnect.Block:
    """Block ``name`` of a replay on ``vehicle``, started in the log's state ``start`` (its first inputs ``u``)."""
    if name == "awd_module":
        awd = AwdModule(vehicle, dt)
        if start.get("initial_awd_pressure", 0.0) > 0:
            awd.start(start["initial_awd_pressure"])
        return AwdModuleBlock(awd, SignalFilters(vehicle, "awd_pressure_cmd"), dt)
    if name == "clutch_pack":
        on = vehicle.on("clutch_return_spring")
        return ClutchPackBlock(vehicle.coupling, vehicle.value("clutch_return_spring", "preload_force") if on else 0.0,
                               SLIP_MIN, SCALE_SLIP)  # fmt: skip
    if name in ("powertrain", "powertrain_in_logged_gear"):
        pt = IcePowertrainModel(vehicle, dt, min(0.0025, dt))
        v0 = 0.5 * (float(u["wheel_speed_fl"][0]) + float(u["wheel_speed_fr"][0])) * vehicle.wheels.radius
        pt.start_logged(v0 if v0 > 0.2 else 0.0, float(u["throttle"][0]), start)  # below 0.2 m/s: sensor noise
        kind = PowertrainBlock if name == "powertrain" else PowertrainInGearBlock
        return kind(pt, SignalFilters(vehicle, "throttle"), dt)
    raise KeyError(f"no isolated replay of block {name!r}; expected one of {list(CHAIN_BLOCKS)}")


#: the blocks an isolated replay can chain (the lateral and vehicle replays run the compiled whole-car loop)
CHAIN_BLOCKS = ("awd_module", "clutch_pack", "powertrain", "powertrain_in_logged_gear")


def _run_chain(names: tuple[str, ...], vehicle: Vehicle, u: dict, dt: float, start: dict, record: tuple) -> dict:
    """``names`` stepped by the one scheduler (awd_sim.models.interconnect.run) on the boundary signals ``u``
    (``t`` [s] and every input of :func:`interconnect.boundary`, on the ``dt`` grid; the throttle clipped to
    [0, 1]); the filters see the time since the log's first row."""
    if "throttle" in u:
        u = {**u, "throttle": np.clip(u["throttle"], 0.0, 1.0)}
    blocks = [_block(n, vehicle, u, dt, start) for n in names]
    for b in blocks:
        if isinstance(b, PowertrainInGearBlock):
            u = {**u, "gear": _gear_command(u["gear"], b.model, dt)}
    times = u["t"] - u["t"][0]
    if (
        len(blocks) == 1
        and isinstance(blocks[0], PowertrainBlock)
        and set(record) <= set(PowertrainBlock.COMPILED_OUTPUTS)
    ):
        y = blocks[0].run_compiled(times, u)  # interconnect.run's compiled twin for this block (bit for bit)
        return {k: y[k] for k in record}
    return interconnect.run(blocks, u["t"].size - 1, dt, u, record, times=times)


def _gear_command(gear: np.ndarray, pt: IcePowertrainModel, dt: float) -> np.ndarray:
    """The logged gear (held, on the ``dt`` grid) as the gear to shift into at each step, so that a shift begins
    when the log shows it: a step ahead where the log reports a shift's target from its start (transmission
    gear_signal "target"; the command of step k acts at the end of step k), and one shift length more where it
    reports the engaged gear, from a shift's end (the replayed model's, IcePowertrainModel.shift_length); the last
    value held. On the model's own log either way the replay is the model's run, bit for bit (test)."""
    lead = 1
    if pt.tr.gear_signal != "target":
        lead += int(round(pt.shift_length / dt))
    return np.concatenate([gear[lead:], np.full(min(lead, gear.size), gear[-1])])


def _powertrain(vehicle: Vehicle, u: dict, dt: float, start: dict, record: tuple, chain: str = "powertrain") -> dict:
    """The run (of ``CHAINS[chain]``) at the carrier-speed scale of :data:`CARRIER_SCALES`, refined by half a
    step, whose engine speed is closest (least squares) to the logged one, when it is logged (the wheel-speed
    sensors' scale error moves every shift point); at ``start["carrier_scale"]`` when that is given (a fit holds
    the starting model's)."""
    if "carrier_scale" in start:
        scales: tuple[float, ...] = (start["carrier_scale"],)
    else:
        scales = CARRIER_SCALES if "engine_speed" in u else (1.0,)
    runs = [_powertrain_at(vehicle, u, dt, start, q, chain, record) for q in scales]
    if len(runs) == 1:
        return runs[0]
    we = u["engine_speed"]
    ok = np.isfinite(we)

    def ssr(y: dict) -> float:
        return float(np.sum((y["engine_speed"][ok] - we[ok]) ** 2))

    best = min(runs, key=ssr)  # then a half step either side: a shift point moves with the scale
    q, half = float(best["carrier_scale"][0]), 0.5 * (CARRIER_SCALES[1] - CARRIER_SCALES[0])
    refined = (_powertrain_at(vehicle, u, dt, start, q + d, chain, record) for d in (-half, half))
    return min([best, *refined], key=ssr)


def _powertrain_at(vehicle: Vehicle, u: dict, dt: float, start: dict, scale: float, chain: str, record: tuple) -> dict:
    scaled = {**u, **{c: scale * u[c] for c in WHEEL_SPEEDS}}
    y = _run_chain(CHAINS[chain], vehicle, scaled, dt, start, record)
    return {**y, "carrier_scale": np.full(u["t"].size, scale)}


def replay_chain(
    names: tuple[str, ...], measured: pd.DataFrame | Measurement, vehicle: Vehicle, record: tuple[str, ...] = ()
) -> pd.DataFrame:
    """Any chain of :data:`CHAIN_BLOCKS` replayed open loop: every input that no block of the chain writes
    (:func:`interconnect.boundary`) taken from ``measured``, on the :data:`REPLAY_STEP` grid from the log's first
    row, each block started in the log's state (:func:`awd_sim.simulation.logged_start`). Returns ``t`` [s] and
    ``record`` (default: the chain's outputs that the canonical table carries). E.g. ("awd_module",
    "clutch_pack"): the measured command and wheel speeds -> predicted pressure -> pack torque. ValueError
    naming the boundary signals the log lacks."""
    tab = measured.table if isinstance(measured, Measurement) else measured
    need = interconnect.boundary(names)
    missing = [c for c in need if not _logged(tab, c)]
    if missing:
        raise ValueError(f"chain {list(names)}: boundary input(s) {missing} not in the log")
    record = record or tuple(s for s in interconnect.produced(names) if s in OUTPUT_SIGNALS)
    u = _inputs(tab, need, REPLAY_STEP)
    return pd.DataFrame({"t": u["t"], **_run_chain(names, vehicle, u, REPLAY_STEP, logged_start(tab), record)})


#: the blocks of each component-level replay; their judged outputs are outputs those blocks declare
CHAINS = {
    "hydraulics": ("awd_module",),
    "clutch_pack": ("clutch_pack",),
    "powertrain": ("powertrain",),
    "powertrain_in_gear": ("powertrain_in_logged_gear",),
}
SUBSYSTEMS: tuple[Subsystem, ...] = (
    Subsystem("hydraulics", "component", interconnect.boundary(CHAINS["hydraulics"]), ("awd_pressure",),
              ("hydraulic_lag",), (), "AWD actuator: commanded -> actual piston pressure"),
    Subsystem("clutch_pack", "component", interconnect.boundary(CHAINS["clutch_pack"]), ("awd_torque",),
              ("clutch_return_spring",), (),
              "multi-plate pack: pressure and slip -> transmitted torque (eqs 13-16), where it slips"),
    Subsystem("powertrain_in_gear", "component", interconnect.boundary(CHAINS["powertrain_in_gear"]),
              ("engine_speed",), ("torque_converter", "shift_dynamics", "driveline_compliance"),
              ("ice.engine.inertia",),
              "engine, converter and shifts in the logged gear: the shift schedule's decisions taken from the log"),
    Subsystem("powertrain", "subsystem", interconnect.boundary(CHAINS["powertrain"]), ("engine_speed", "gear"),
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
#: the parts whose chain holds the coupling or a powertrain block: they need a coupling, an ICE (module doc)
_COUPLING_PARTS = tuple(n for n, c in CHAINS.items() if {"awd_module", "clutch_pack"} & set(c))
_POWERTRAIN_PARTS = tuple(n for n, c in CHAINS.items() if {"powertrain", "powertrain_in_logged_gear"} & set(c))
#: the powertrain parts profile the carrier-speed scale (:func:`_powertrain`); the others run their chain once
_REPLAYS: dict[str, Replay] = {
    **{n: functools.partial(_run_chain, CHAINS[n]) for n in _COUPLING_PARTS},
    **{n: functools.partial(_powertrain, chain=n) for n in _POWERTRAIN_PARTS},
}
assert all(set(sub.outputs) <= set(interconnect.produced(CHAINS[sub.name])) for sub in SUBSYSTEMS if sub.name in CHAINS)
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
    if sub.name in _COUPLING_PARTS and vehicle.coupling is None:
        return "the vehicle has no AWD coupling"
    if sub.name in _POWERTRAIN_PARTS and vehicle.powertrain_type != "ice":
        return "isolated replay of an EV powertrain not implemented (judged in the vehicle replay)"
    missing = [c for c in sub.inputs if not _logged(tab, c)]
    if missing:
        return f"boundary input(s) {missing} not in the log"
    if not any(_logged(tab, c) for c in sub.outputs):
        return f"none of its outputs {list(sub.outputs)} in the log"
    return None


def _inputs(tab: pd.DataFrame, names: tuple[str, ...], dt: float) -> dict:
    """The measured ``names`` on a ``dt`` grid from the log's first row, gaps bridged linearly (ends held); the
    gear, a whole number, held from its last sample (its first one before that)."""
    t_log = tab["t"].to_numpy(dtype=float)
    t = t_log[0] + dt * np.arange(int(np.floor((t_log[-1] - t_log[0]) / dt + 1e-9)) + 1)
    out = {"t": t}
    for c in names:
        y = tab[c].to_numpy(dtype=float) if c in tab.columns else np.zeros_like(t_log)
        ok = np.isfinite(y)
        if not ok.any():
            out[c] = np.zeros_like(t)
        elif c == "gear":
            i = np.searchsorted(t_log[ok], t + 1e-9, side="right") - 1
            out[c] = np.round(y[ok][np.maximum(i, 0)])
        else:
            out[c] = np.interp(t, t_log[ok], y[ok])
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
    if sub.name in _POWERTRAIN_PARTS and _logged(tab, "engine_speed"):
        u["engine_speed"] = _inputs(tab, ("engine_speed",), REPLAY_STEP)["engine_speed"]
    start = {**logged_start(tab), **(nuisance or {})}
    y = _REPLAYS[sub.name](vehicle, u, REPLAY_STEP, start, sub.outputs)
    out = pd.DataFrame({"t": u["t"], **{k: v for k, v in y.items() if k in sub.outputs}})
    out.attrs["nuisance"] = {k: float(v[0]) for k, v in y.items() if k not in sub.outputs}
    return out
