"""The one params loader: vehicle and scenario files in ROS 2 params-file YAML layout.

A file looks like::

    /**:
      ros__parameters:
        vehicle: {...}      # or scenario: {...}
        effects: {...}      # vehicle files only

so that ``--ros-args --params-file FILE`` hands the same values to every node. Every key is
checked before any simulation starts: a missing, unknown or out-of-range key, a wrong type or an
unknown effect raises :class:`ParamsError` naming the file, the key and what was expected.
Units are SI; each field's unit and range are in its ``spec`` metadata.
"""

from __future__ import annotations

import math
import types
import typing
from dataclasses import MISSING, asdict, dataclass, field, fields, is_dataclass, replace
from pathlib import Path
from typing import Any

import yaml

from awd_sim.effects import CATALOGUE, PluginError, load_plugin
from awd_sim.yamlfile import MAX_YAML_BYTES, load_yaml, read_text_file

__all__ = [
    "ParamsError",
    "spec",
    "Body",
    "Wheels",
    "Tire",
    "Driveline",
    "Engine",
    "TorqueConverter",
    "Transmission",
    "IcePowertrain",
    "Motor",
    "EvPowertrain",
    "Coupling",
    "EffectSetting",
    "Vehicle",
    "Scenario",
    "load_vehicle",
    "load_scenario",
    "vehicle_to_dict",
    "save_vehicle",
    "with_effect",
    "read_text_file",
    "load_yaml",
    "MAX_YAML_BYTES",
    "check_name",
]


class ParamsError(ValueError):
    """A params file is invalid; the message names the file, the key and what was expected."""


def spec(unit: str, doc: str, low: float | None = None, high: float | None = None, default: Any = MISSING):
    """Dataclass field with unit, doc and plausible range [low, high] metadata."""
    kw = {} if default is MISSING else {"default": default}
    return field(metadata={"unit": unit, "doc": doc, "low": low, "high": high}, **kw)


@dataclass(frozen=True)
class Body:
    """Rigid body and geometry (REP-103 body frame at the CG)."""

    mass: float = spec("kg", "total vehicle mass m", 300.0, 10000.0)
    yaw_inertia: float = spec("kg*m^2", "yaw moment of inertia I_z", 100.0, 20000.0)
    wheelbase: float = spec("m", "wheelbase L = l_f + l_r", 1.5, 5.0)
    cg_to_front_axle: float = spec("m", "distance l_f from the CG to the front axle", 0.3, 4.0)
    cg_height: float = spec("m", "CG height h above ground", 0.2, 1.5)
    track_front: float = spec("m", "front track width", 1.0, 2.5)
    track_rear: float = spec("m", "rear track width", 1.0, 2.5)
    roll_stiffness_share_front: float = spec("1", "front share of the lateral load transfer", 0.2, 0.8)
    pitch_time_constant: float = spec(
        "s", "first-order lag of the longitudinal load transfer behind a_x (0 = quasi-static)", 0.0, 1.0, 0.0
    )
    roll_time_constant: float = spec(
        "s", "first-order lag of the lateral load transfer behind a_y (0 = quasi-static)", 0.0, 1.0, 0.0
    )


@dataclass(frozen=True)
class Wheels:
    """Wheels and brakes (per wheel)."""

    radius: float = spec("m", "effective rolling radius r", 0.2, 0.6)
    inertia: float = spec("kg*m^2", "spin inertia of one wheel with its hub and brake disc I_w", 0.3, 5.0)
    brake_torque_max_front: float = spec("N*m", "brake torque of one front wheel at brake = 1", 0.0, 10000.0)
    brake_torque_max_rear: float = spec("N*m", "brake torque of one rear wheel at brake = 1", 0.0, 10000.0)


@dataclass(frozen=True)
class Tire:
    """Tire-road contact (see awd_sim.models.tire for the equations)."""

    peak_friction: float = spec("1", "road peak friction coefficient mu", 0.05, 1.5)
    slip_at_peak: float = spec("1", "longitudinal slip ratio at the force peak", 0.03, 0.3)
    shape_factor: float = spec("1", "Magic Formula shape factor C of the normalised curve", 1.0, 2.0)
    curvature_factor: float = spec("1", "Magic Formula curvature factor E (<= 1)", -3.0, 1.0)
    cornering_stiffness_front: float = spec("N/rad", "front axle cornering stiffness C_af at static load", 1e4, 5e5)
    cornering_stiffness_rear: float = spec("N/rad", "rear axle cornering stiffness C_ar at static load", 1e4, 5e5)
    low_speed_damping_ratio: float = spec("1", "damping ratio of the wheel-tire mode added below 2 m/s", 0.0, 2.0)
    lateral_low_speed_damping_ratio: float = spec(
        "1", "damping ratio of the lateral tire mode added below 2 m/s (0 = none)", 0.0, 2.0, 0.0
    )
    shape_factor_lateral: float = spec(
        "1", "Magic Formula shape factor C of the lateral curve (0 = same as shape_factor)", 0.0, 2.0, 0.0
    )
    curvature_factor_lateral: float = spec(
        "1", "Magic Formula curvature factor E of the lateral curve (with shape_factor_lateral > 0)", -3.0, 1.0, 0.0
    )
    cornering_stiffness_load_sensitivity: float = spec(
        "1",
        "q in C_alpha(F_z) = C_alpha,0 F_z/F_z0 (1 - q (F_z/F_z0 - 1)): degressive cornering stiffness (0 = linear)",
        0.0,
        0.5,
        0.0,
    )


@dataclass(frozen=True)
class Driveline:
    """Differentials and the AWD shafts (open differentials front and rear)."""

    final_drive_ratio: float = spec("1", "front final drive ratio N_f (ICE) ; unused by an EV", 1.0, 20.0)
    diff_inertia_front: float = spec("kg*m^2", "front differential inertia I_d at the carrier", 0.0, 5.0)
    diff_inertia_rear: float = spec("kg*m^2", "rear differential + propshaft inertia at the rear carrier", 0.0, 5.0)


@dataclass(frozen=True)
class Engine:
    """Engine torque map T_e(omega_e, throttle) and inertia (seed 000 eq 1)."""

    inertia: float = spec("kg*m^2", "engine inertia I_e", 0.02, 2.0)
    idle_speed: float = spec("rad/s", "idle speed held by the idle controller", 30.0, 200.0)
    max_speed: float = spec("rad/s", "rev limiter speed", 200.0, 1200.0)
    map_speed: list[float] = spec("rad/s", "engine speed breakpoints of the torque map (ascending)", 0.0, 1200.0)
    map_throttle: list[float] = spec("1", "throttle breakpoints of the torque map (ascending)", 0.0, 1.0)
    map_torque: list[float] = spec(
        "N*m", "torque map, row-major: len(map_throttle) rows of len(map_speed) values", -500.0, 2000.0
    )
    idle_gain: float = spec(
        "N*m*s/rad",
        "idle governor gain: T >= idle_gain (idle_speed - omega_e) below idle, up to full load",
        0,
        100,
        2.0,
    )


@dataclass(frozen=True)
class TorqueConverter:
    """Torque converter characteristic (seed 000 eq 1-2 T_c; effect torque_converter)."""

    speed_ratio: list[float] = spec("1", "turbine/pump speed ratio breakpoints SR (ascending, 0..1)", 0.0, 1.0)
    capacity_factor: list[float] = spec("rad/s/sqrt(N*m)", "K-factor K(SR): T_pump = (omega_e/K)^2", 1.0, 100.0)
    torque_ratio: list[float] = spec("1", "torque ratio TR(SR) = T_turbine / T_pump", 0.5, 4.0)
    lockup_speed: float = spec("rad/s", "turbine speed above which the lock-up clutch closes", 0.0, 1000.0)
    lockup_gear: int = spec("1", "lowest gear with lock-up allowed (0 = never)", 0, 10)
    lockup_ramp_time: float = spec(
        "s", "lock-up clutch capacity ramp 0 -> 2 max engine torque when it engages (friction element)", 0.01, 5.0, 0.2
    )
    lockup_min_speed_ratio: float = spec(
        "1",
        "speed ratio SR = omega_t / omega_e the converter must reach before the lock-up starts to engage (0: as soon "
        "as gear and turbine speed allow, the capacity ramp pulling the engine down)",
        0.0,
        0.99,
        0.0,
    )
    coupling_zone: float = spec(
        "1",
        "width of the coupling zone below SR = 1 where the pump torque falls linearly to 0 at SR = 1",
        0.005,
        0.2,
        0.02,
    )


@dataclass(frozen=True)
class Transmission:
    """Automatic transmission: ratios, inertias, efficiencies and shift schedule (seed 000 eq 2)."""

    gear_ratios: list[float] = spec("1", "ratio N_t of each gear, first gear first", 0.3, 8.0)
    gear_inertias: list[float] = spec("kg*m^2", "inertia I_t of the gearbox at its input, per gear", 0.0, 1.0)
    gear_efficiencies: list[float] = spec("1", "mechanical efficiency per gear", 0.5, 1.0)
    upshift_speed_low_throttle: list[float] = spec(
        "m/s", "vehicle speed to shift up from gear i at throttle 0", 0.0, 100.0
    )
    upshift_speed_full_throttle: list[float] = spec(
        "m/s", "vehicle speed to shift up from gear i at throttle 1", 0.0, 100.0
    )
    downshift_hysteresis: float = spec("m/s", "downshift speed = upshift speed of the lower gear minus this", 0.5, 20.0)
    downshift_speed_low_throttle: list[float] | None = spec(
        "m/s", "vehicle speed to shift down into gear i from i+1 at throttle 0 (default: upshift - hysteresis)",
        -20.0, 100.0, default=None,
    )  # fmt: skip
    downshift_speed_full_throttle: list[float] | None = spec(
        "m/s", "vehicle speed to shift down into gear i from i+1 at throttle 1 (default: upshift - hysteresis)",
        -20.0, 100.0, default=None,
    )  # fmt: skip
    min_time_between_shifts: float = spec(
        "s", "minimum time from the end of a shift to the next (anti-hunting)", 0, 10, 1.0
    )
    gear_signal: str = spec(
        "", "what the logged gear reports: 'engaged' (the new gear from the end of a shift) or 'target' (from its "
        "start, as many TCUs put it on the bus)", default="engaged",
    )  # fmt: skip
    control_period: float = spec(
        "s",
        "period of the transmission controller: the shift schedule is evaluated at multiples of it",
        1e-3,
        0.1,
        0.01,
    )


@dataclass(frozen=True)
class IcePowertrain:
    engine: Engine
    torque_converter: TorqueConverter
    transmission: Transmission


@dataclass(frozen=True)
class Motor:
    """One traction motor: T <= min(T_max, P_max / omega) (seed 001)."""

    torque_max: float = spec("N*m", "peak motor torque T_max", 0.0, 2000.0)
    power_max: float = spec("W", "peak motor power P_max", 0.0, 1.0e6)
    reduction_ratio: float = spec("1", "gear reduction from the motor to the axle carrier", 1.0, 20.0)
    inertia: float = spec("kg*m^2", "rotor inertia", 0.0, 1.0)
    efficiency: float = spec("1", "reduction gear efficiency", 0.5, 1.0)


@dataclass(frozen=True)
class EvPowertrain:
    """Dual-motor EV: a total torque demand split front:rear (seed 001 torque distribution)."""

    motor_front: Motor
    motor_rear: Motor
    torque_split_front: float = spec(
        "1", "front share of the drive torque demand (0 = 0:100 rear, 1 = 100:0)", 0.0, 1.0
    )
    system_torque_max: float = spec("N*m", "total drive torque demand at throttle 1, at the axles", 0.0, 20000.0)
    system_power_max: float = spec("W", "total battery power limit shared by both motors", 0.0, 1.0e6)


@dataclass(frozen=True)
class Coupling:
    """Electro-hydraulic multi-plate AWD coupling to the rear axle (seed 000 eqs 13-16)."""

    outer_diameter: float = spec("m", "friction plate outer diameter D_out", 0.05, 0.4)
    inner_diameter: float = spec("m", "friction plate inner diameter D_in", 0.02, 0.35)
    piston_area: float = spec("m^2", "piston area A", 1e-4, 2e-2)
    n_surfaces: int = spec("1", "number of friction surfaces n_c", 1, 40)
    friction_coefficient: float = spec("1", "clutch friction coefficient mu_c", 0.03, 0.3)
    max_pressure: float = spec("Pa", "pressure used for the fully engaged (4WD) mode", 1e5, 1e7)
    rear_drive_ratio: float = spec("1", "ratio from the pack (on the propshaft) to the rear carrier", 1.0, 6.0)


@dataclass(frozen=True)
class EffectSetting:
    """One effect as switched in a params file."""

    name: str
    enabled: bool
    values: dict[str, float]
    plugin: str = ""  # the plug-in file the effect comes from ("" = built in)


@dataclass(frozen=True)
class Vehicle:
    """A whole vehicle."""

    name: str
    powertrain_type: str  # "ice" or "ev"
    body: Body
    wheels: Wheels
    tire: Tire
    driveline: Driveline
    effects: dict[str, EffectSetting]
    ice: IcePowertrain | None = None
    ev: EvPowertrain | None = None
    coupling: Coupling | None = None
    source: str = ""
    #: catalogue effects a log's test conditions fix (a surveyed grade; awd_sim.workbench.replay.conditions): a
    #: diagnosis does not test them; never written to a params file
    stated: tuple[str, ...] = ()

    def on(self, name: str) -> bool:
        """Whether effect ``name`` is enabled (a registered plug-in the vehicle does not list is off)."""
        setting = self.effects.get(name)
        return setting is not None and setting.enabled

    def value(self, effect_name: str, param: str) -> float:
        """Parameter of an effect (the file's value, or the catalogue default when the effect is off or is a
        registered plug-in this vehicle does not list)."""
        setting = self.effects.get(effect_name)
        if setting is None or param not in setting.values:  # not listed, or an optional parameter left out
            return CATALOGUE[effect_name].param(param).default
        return setting.values[param]


@dataclass(frozen=True)
class Scenario:
    """A test manoeuvre for the driver."""

    name: str = spec("", "scenario name")
    kind: str = spec("", "acceleration | slalom | replay")
    duration: float = spec("s", "simulated time", 0.1, 3600.0)
    awd_mode: str = spec("", "2wd | 4wd | auto | pressure (the awd_pressure_cmd replayed)")
    cosim_step: float = spec("s", "co-simulation exchange step between the components", 1e-4, 0.05, default=0.01)
    internal_step: float = spec("s", "internal integration step of the chassis", 1e-5, 0.01, default=0.0025)
    throttle: float = spec("1", "acceleration: throttle after the step", 0.0, 1.0, default=1.0)
    step_time: float = spec("s", "acceleration: time of the throttle step", 0.0, 100.0, default=0.5)
    throttle_ramp_time: float = spec(
        "s", "acceleration: pedal travel time from 0 to throttle (0 = step)", 0.0, 10.0, 0.0
    )
    stop_speed: float = spec("m/s", "acceleration: end the run at this speed (0 = run for duration)", 0.0, 100.0, 0.0)
    initial_speed: float = spec("m/s", "initial longitudinal speed", 0.0, 60.0, default=0.0)
    initial_throttle: float = spec(
        "1", "rolling start: cruising throttle to start from (gear, speed control)", 0, 1, 0.1
    )
    target_speed: float = spec("m/s", "slalom: speed held by the speed controller", 0.0, 60.0, default=16.7)
    steer_amplitude: float = spec("rad", "slalom: road-wheel steer amplitude", 0.0, 0.5, default=0.03)
    steer_period: float = spec("s", "slalom: steering period", 0.3, 30.0, default=2.0)
    steer_start: float = spec("s", "slalom: time the sinusoidal steering starts", 0.0, 100.0, default=1.0)
    cone_spacing: float = spec("m", "slalom: cone spacing; > 0 sets steer_period = 2 spacing / target_speed", 0, 100, 0)
    speed_gain: float = spec("1/(m/s)", "slalom: proportional gain of the speed controller", 0.0, 10.0, default=0.5)
    speed_integral_gain: float = spec("1/m", "slalom: integral gain of the speed controller", 0.0, 10.0, default=0.2)
    replay_file: str = spec("", "replay: CSV (canonical table) with the inputs", default="")
    replay_longitudinal: str = spec(
        "",
        "replay: inputs (throttle, brake replayed) | follow_speed (driver tracks the log's vx) | auto",
        default="auto",
    )
    initial_gear: int = spec(
        "", "rolling start: gear at t = 0 (0 = from initial_engine_speed, else the schedule)", 0, 10, 0
    )
    initial_engine_speed: float = spec(
        "rad/s", "rolling start: engine speed at t = 0 (0 = the turbine speed of the gear)", 0.0, 1500.0, 0.0
    )
    initial_awd_pressure: float = spec(
        "Pa", "coupling piston pressure at t = 0 (its dead-time line holds it too)", 0.0, 1e7, 0.0
    )
    torque_split_front: float = spec("1", "EV: overrides the vehicle's front torque share (-1 = keep)", -1.0, 1.0, -1.0)
    awd_auto_gain: float = spec("Pa/(rad/s)", "auto mode: pressure per rad/s front-rear speed difference", 0, 1e7, 4e5)
    awd_auto_deadband: float = spec("rad/s", "auto mode: front-rear speed difference ignored", 0.0, 20.0, default=0.5)
    source: str = ""


# ---------------------------------------------------------------------------------------------
# generic checked construction of the dataclasses above
# ---------------------------------------------------------------------------------------------


def _fail(file: str, key: str, msg: str) -> ParamsError:
    return ParamsError(f"{file}: key '{key}': {msg}")


_NAME_CHARS = frozenset("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_-.")
NAME_MAX_LEN = 100


def check_name(name: Any, file: str, key: str) -> str:
    """``name`` if it is an identifier that is safe as a file name: 1..100 of the letters, digits, ``_``, ``-``
    and ``.``, no ``..`` and not starting with ``.`` (vehicle and scenario names become bag and CSV file names:
    a path separator, ``..`` or a newline would write elsewhere); else :class:`ParamsError` naming file and key."""
    expected = f"an identifier of 1..{NAME_MAX_LEN} letters, digits, '_', '-', '.' (it names the output files)"
    if not isinstance(name, str):
        raise _fail(file, key, f"expected {expected}, got {name!r}")
    bad = sorted(set(name) - _NAME_CHARS)
    if not name or len(name) > NAME_MAX_LEN or bad or ".." in name or name.startswith("."):
        why = f"character {bad[0]!r} not allowed" if bad else "empty" if not name else "not allowed"
        raise _fail(file, key, f"{name!r}: {why}; expected {expected}, not starting with '.' and without '..'")
    return name


def _check_number(v: Any, typ: type, file: str, key: str, meta: dict) -> Any:
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise _fail(file, key, f"expected a {typ.__name__} in {meta.get('unit') or '-'}, got {v!r}")
    if typ is int and not float(v).is_integer():
        raise _fail(file, key, f"expected an integer, got {v!r}")
    v = typ(v)
    if not math.isfinite(v):
        raise _fail(file, key, f"expected a finite number, got {v!r}")
    lo, hi = meta.get("low"), meta.get("high")
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        raise _fail(file, key, f"value {v} [{meta.get('unit')}] outside the plausible range [{lo}, {hi}]")
    return v


def _build(cls: type, data: Any, file: str, prefix: str) -> Any:
    if not isinstance(data, dict):
        raise _fail(file, prefix, f"expected a mapping for {cls.__name__}, got {type(data).__name__}")
    hints = typing.get_type_hints(cls)
    names = {f.name for f in fields(cls)}
    unknown = sorted(set(data) - names)
    if unknown:
        raise _fail(file, f"{prefix}.{unknown[0]}", f"unknown key; expected one of {sorted(names - {'source'})}")
    out = {}
    for f in fields(cls):
        key = f"{prefix}.{f.name}"
        if f.name not in data:
            if f.default is MISSING and f.default_factory is MISSING:
                raise _fail(file, key, f"missing; expected {f.metadata.get('doc', f.name)} [{f.metadata.get('unit')}]")
            continue
        out[f.name] = _value(hints[f.name], data[f.name], file, key, f.metadata)
    return cls(**out)


def _value(typ: Any, v: Any, file: str, key: str, meta: dict) -> Any:
    origin = typing.get_origin(typ)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(typ) if a is not type(None)]
        if v is None:
            return None
        return _value(args[0], v, file, key, meta)
    if is_dataclass(typ):
        return _build(typ, v, file, key)
    if origin is list:
        (item,) = typing.get_args(typ)
        if not isinstance(v, list) or not v:
            raise _fail(file, key, f"expected a non-empty list of numbers in {meta.get('unit')}, got {v!r}")
        return [_check_number(x, item, file, f"{key}[{i}]", meta) for i, x in enumerate(v)]
    if typ in (int, float):
        return _check_number(v, typ, file, key, meta)
    if typ is str:
        if not isinstance(v, str):
            raise _fail(file, key, f"expected a string, got {v!r}")
        return v
    if typ is bool:
        if not isinstance(v, bool):
            raise _fail(file, key, f"expected true or false, got {v!r}")
        return v
    raise TypeError(f"unsupported field type {typ}")


def _read(path: str | Path, section: str) -> tuple[dict, str]:
    file = str(path)
    raw = load_yaml(path, "a ROS 2 params file (YAML)", ParamsError)
    if not isinstance(raw, dict) or len(raw) != 1:
        raise ParamsError(f"{file}: expected a ROS 2 params file with one node key such as '/**:'")
    (node,) = raw
    body = raw[node]
    if not isinstance(body, dict) or "ros__parameters" not in body:
        raise _fail(file, str(node), "expected a 'ros__parameters' mapping")
    params = body["ros__parameters"]
    if not isinstance(params, dict) or section not in params:
        raise _fail(file, f"{node}.ros__parameters.{section}", "missing")
    return params, file


def _load_plugins(data: dict, file: str) -> dict[str, str]:
    """Register the plug-in effects a vehicle file names (``plugin:`` path, relative to the file); {name: abs path}."""
    plugins = {}
    for name, entry in data.items():
        if not isinstance(entry, dict) or "plugin" not in entry:
            continue
        rel = entry["plugin"]
        if not isinstance(rel, str) or not rel:
            raise _fail(file, f"effects.{name}.plugin", "expected the path of a Python file defining EFFECT")
        path = Path(rel) if Path(rel).is_absolute() else Path(file).resolve().parent / rel
        try:
            eff = load_plugin(path)
        except PluginError as e:
            raise _fail(file, f"effects.{name}.plugin", str(e)) from None
        if eff.name != name:
            raise _fail(file, f"effects.{name}.plugin", f"{path} defines effect {eff.name!r}, not {name!r}")
        plugins[name] = str(path.resolve())
    return plugins


def _effects(data: Any, file: str, ptype: str) -> dict[str, EffectSetting]:
    if not isinstance(data, dict):
        raise _fail(file, "effects", "expected a mapping of effect name to {enabled: ..., parameters}")
    plugins = _load_plugins(data, file)
    unknown = sorted(set(data) - set(CATALOGUE))
    if unknown:
        raise _fail(file, f"effects.{unknown[0]}", f"unknown effect; the catalogue has {sorted(CATALOGUE)}")
    missing = [n for n, e in CATALOGUE.items() if e.builtin and ptype in e.applies_to and n not in data]
    if missing:
        raise _fail(
            file,
            "effects",
            f"effect(s) {missing} not listed; every catalogue effect that applies to a {ptype!r} powertrain must "
            "be listed with 'enabled: true' and all its parameters, or 'enabled: false' (a missing effect is "
            "never taken as disabled)",
        )
    out = {}
    for name, eff in CATALOGUE.items():
        if not eff.builtin and name not in data:
            continue  # a plug-in another vehicle file registered
        key = f"effects.{name}"
        # only an effect for another powertrain may be left out: it can never be enabled on this vehicle
        entry = data.get(name, {"enabled": False})
        if not isinstance(entry, dict) or not isinstance(entry.get("enabled"), bool):
            raise _fail(file, f"{key}.enabled", "expected true or false")
        enabled = entry["enabled"]
        if enabled and ptype not in eff.applies_to:
            raise _fail(file, key, f"effect applies to {eff.applies_to} powertrains, not {ptype!r}")
        names = {p.name for p in eff.params}
        extra = sorted(set(entry) - names - {"enabled", "plugin"})
        if extra:
            raise _fail(file, f"{key}.{extra[0]}", f"unknown parameter; expected one of {sorted(names)}")
        values = {}
        for p in eff.params:
            if p.name not in entry and p.optional:
                values[p.name] = p.default
                continue
            if p.name not in entry:
                if enabled:
                    raise _fail(file, f"{key}.{p.name}", f"missing; expected {p.doc} [{p.unit}] in [{p.low}, {p.high}]")
                values[p.name] = p.default
                continue
            meta = {"unit": p.unit, "low": p.low, "high": p.high}
            values[p.name] = _check_number(entry[p.name], float, file, f"{key}.{p.name}", meta)
        out[name] = EffectSetting(name=name, enabled=enabled, values=values, plugin=plugins.get(name, ""))
    return out


def _vehicle_from(params: dict, file: str) -> Vehicle:
    v = dict(params["vehicle"]) if isinstance(params["vehicle"], dict) else None
    if v is None:
        raise _fail(file, "vehicle", "expected a mapping")
    unknown = sorted(set(params) - {"vehicle", "effects"})
    if unknown:
        raise _fail(file, unknown[0], "unknown section; expected 'vehicle' and 'effects'")
    ptype = v.get("powertrain_type")
    if ptype not in ("ice", "ev"):
        raise _fail(file, "vehicle.powertrain_type", f"expected 'ice' or 'ev', got {ptype!r}")
    required = {"ice": {"ice", "coupling"}, "ev": {"ev"}}[ptype]
    allowed = {"name", "powertrain_type", "body", "wheels", "tire", "driveline", "ice", "ev", "coupling"}
    bad = sorted(set(v) - allowed)
    if bad:
        raise _fail(file, f"vehicle.{bad[0]}", f"unknown key; expected one of {sorted(allowed)}")
    for k in sorted(required | {"name", "body", "wheels", "tire", "driveline"}):
        if k not in v:
            raise _fail(file, f"vehicle.{k}", "missing")
    if "effects" not in params:
        raise _fail(file, "effects", "missing; list every catalogue effect with enabled: true|false")
    veh = Vehicle(
        name=check_name(v["name"], file, "vehicle.name"),
        powertrain_type=ptype,
        body=_build(Body, v["body"], file, "vehicle.body"),
        wheels=_build(Wheels, v["wheels"], file, "vehicle.wheels"),
        tire=_build(Tire, v["tire"], file, "vehicle.tire"),
        driveline=_build(Driveline, v["driveline"], file, "vehicle.driveline"),
        ice=_build(IcePowertrain, v["ice"], file, "vehicle.ice") if "ice" in v else None,
        ev=_build(EvPowertrain, v["ev"], file, "vehicle.ev") if "ev" in v else None,
        coupling=_build(Coupling, v["coupling"], file, "vehicle.coupling") if "coupling" in v else None,
        effects=_effects(params["effects"], file, ptype),
        source=file,
    )
    _cross_checks(veh, file)
    return veh


def _cross_checks(veh: Vehicle, file: str) -> None:
    b = veh.body
    if b.cg_to_front_axle >= b.wheelbase:
        raise _fail(file, "vehicle.body.cg_to_front_axle", f"must be smaller than the wheelbase {b.wheelbase} m")
    if veh.coupling and veh.coupling.inner_diameter >= veh.coupling.outer_diameter:
        raise _fail(file, "vehicle.coupling.inner_diameter", "must be smaller than outer_diameter")
    if veh.ice:
        e, tc, tr = veh.ice.engine, veh.ice.torque_converter, veh.ice.transmission
        if len(e.map_torque) != len(e.map_speed) * len(e.map_throttle):
            raise _fail(
                file,
                "vehicle.ice.engine.map_torque",
                f"expected {len(e.map_throttle)}x{len(e.map_speed)} = {len(e.map_speed) * len(e.map_throttle)} values",
            )
        for k, arr in (("map_speed", e.map_speed), ("map_throttle", e.map_throttle)):
            if any(b <= a for a, b in zip(arr, arr[1:], strict=False)):
                raise _fail(file, f"vehicle.ice.engine.{k}", "breakpoints must be strictly ascending")
        if not (len(tc.speed_ratio) == len(tc.capacity_factor) == len(tc.torque_ratio)):
            raise _fail(
                file, "vehicle.ice.torque_converter", "speed_ratio, capacity_factor, torque_ratio lengths differ"
            )
        n = len(tr.gear_ratios)
        for k in ("gear_inertias", "gear_efficiencies"):
            if len(getattr(tr, k)) != n:
                raise _fail(file, f"vehicle.ice.transmission.{k}", f"expected {n} values, one per gear")
        for k in ("upshift_speed_low_throttle", "upshift_speed_full_throttle"):
            if len(getattr(tr, k)) != n - 1:
                raise _fail(file, f"vehicle.ice.transmission.{k}", f"expected {n - 1} values, one per upshift")
        _check_downshifts(tr, file)


def _check_downshifts(tr: Transmission, file: str) -> None:
    """Downshift lists: one value per upshift, each below the upshift speed at the same throttle (no hunting)."""
    n = len(tr.gear_ratios)
    for k, up in (("low_throttle", tr.upshift_speed_low_throttle), ("full_throttle", tr.upshift_speed_full_throttle)):
        down = getattr(tr, f"downshift_speed_{k}")
        if down is None:
            continue
        key = f"vehicle.ice.transmission.downshift_speed_{k}"
        if len(down) != n - 1:
            raise _fail(file, key, f"expected {n - 1} values, one per downshift (into gear 1 .. {n - 1})")
        for i, (d, u) in enumerate(zip(down, up, strict=True)):
            if d >= u:
                raise _fail(file, f"{key}[{i}]", f"{d} m/s must be below upshift_speed_{k}[{i}] = {u} m/s")


def load_vehicle(path: str | Path) -> Vehicle:
    """Load and validate a vehicle params file."""
    params, file = _read(path, "vehicle")
    return _vehicle_from(params, file)


def load_scenario(path: str | Path) -> Scenario:
    """Load and validate a scenario params file."""
    params, file = _read(path, "scenario")
    unknown = sorted(set(params) - {"scenario"})
    if unknown:
        raise _fail(file, unknown[0], "unknown section; expected 'scenario'")
    sc = _build(Scenario, params["scenario"], file, "scenario")
    check_name(sc.name, file, "scenario.name")
    if sc.kind not in ("acceleration", "slalom", "replay"):
        raise _fail(file, "scenario.kind", f"expected acceleration, slalom or replay, got {sc.kind!r}")
    if sc.awd_mode not in ("2wd", "4wd", "auto", "pressure"):
        raise _fail(file, "scenario.awd_mode", f"expected 2wd, 4wd, auto or pressure, got {sc.awd_mode!r}")
    if sc.replay_longitudinal not in ("auto", "inputs", "follow_speed"):
        raise _fail(
            file,
            "scenario.replay_longitudinal",
            f"expected auto, inputs or follow_speed, got {sc.replay_longitudinal!r}",
        )
    if sc.kind == "replay" and not sc.replay_file:
        raise _fail(file, "scenario.replay_file", "required for kind: replay")
    if sc.kind == "slalom" and sc.cone_spacing > 0.0:
        if sc.target_speed <= 0.0:
            raise _fail(file, "scenario.target_speed", "must be > 0 when cone_spacing is given")
        sc = replace(sc, steer_period=2.0 * sc.cone_spacing / sc.target_speed)
    if sc.internal_step > sc.cosim_step:
        raise _fail(file, "scenario.internal_step", f"must not exceed cosim_step {sc.cosim_step} s")
    ratio = sc.cosim_step / sc.internal_step
    if abs(ratio - round(ratio)) > 1e-9:
        raise _fail(file, "scenario.internal_step", "cosim_step must be an integer multiple of internal_step")
    if sc.replay_file and not Path(sc.replay_file).is_absolute():
        sc = replace(sc, replay_file=str((Path(file).parent / sc.replay_file).resolve()))
    return replace(sc, source=file)


def vehicle_to_dict(veh: Vehicle) -> dict:
    """The ROS 2 params-file mapping of ``veh`` (inverse of :func:`load_vehicle`)."""
    d = asdict(veh)
    effects = {
        n: {**({"plugin": s["plugin"]} if s["plugin"] else {}), "enabled": s["enabled"], **s["values"]}
        for n, s in d.pop("effects").items()
    }
    d.pop("source")
    d.pop("stated")
    d = {k: v for k, v in d.items() if v is not None}
    return {"/**": {"ros__parameters": {"vehicle": d, "effects": effects}}}


def save_vehicle(veh: Vehicle, path: str | Path) -> Path:
    """Write ``veh`` as a params file that :func:`load_vehicle` reads back to an equal Vehicle."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(yaml.safe_dump(vehicle_to_dict(veh), sort_keys=False))
    return path


def with_effect(veh: Vehicle, name: str, enabled: bool = True, **values: float) -> Vehicle:
    """A copy of ``veh`` with effect ``name`` switched and some of its parameters changed.

    Values are checked to be finite numbers but not against the catalogue's plausible range: fits and
    sensitivity runs may step outside it (a params file on disk is range-checked when loaded)."""
    from awd_sim.effects import effect

    eff = effect(name)
    # a registered plug-in the vehicle file does not list starts from its catalogue defaults
    old = veh.effects.get(name) or EffectSetting(name, False, {p.name: p.default for p in eff.params}, eff.source)
    new = dict(old.values)
    for k, v in values.items():
        p = eff.param(k)
        new[k] = _check_number(v, float, "<in memory>", f"effects.{name}.{k}", {"unit": p.unit})
    effects = dict(veh.effects)
    effects[name] = EffectSetting(name=name, enabled=enabled, values=new, plugin=old.plugin)
    return replace(veh, effects=effects)
