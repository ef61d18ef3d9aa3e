"""Parameter tree of the truth simulator.

The vehicle datasheet (params/ice_suv.yaml, ros__parameters layout) is read with pyyaml and mapped
onto dataclasses.  Truth-only settings (road friction, foreign effects, sensor errors, tyre shape
constants of the truth's own Magic Formula fit) live in :class:`TruthExtras`.

Overrides are applied by dotted path on the *raw* datasheet dictionary (``vehicle.body.mass``,
``effects.hydraulic_lag.time_constant``) or on the extras (``extras.side_wind_force``).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import yaml

REPO = Path(__file__).resolve().parents[1]
DATASHEET = REPO / "params" / "ice_suv.yaml"


@dataclass
class Body:
    mass: float
    yaw_inertia: float
    wheelbase: float
    cg_to_front_axle: float
    cg_height: float
    track_front: float
    track_rear: float
    roll_stiffness_share_front: float


@dataclass
class Wheels:
    radius: float
    inertia: float
    brake_torque_max_front: float
    brake_torque_max_rear: float


@dataclass
class Tire:
    peak_friction: float
    slip_at_peak: float
    shape_factor: float
    curvature_factor: float
    cornering_stiffness_front: float
    cornering_stiffness_rear: float
    low_speed_damping_ratio: float


@dataclass
class Driveline:
    final_drive_ratio: float
    diff_inertia_front: float
    diff_inertia_rear: float


@dataclass
class Engine:
    inertia: float
    idle_speed: float
    max_speed: float
    map_speed: list
    map_throttle: list
    idle_gain: float
    map_torque: list


@dataclass
class Converter:
    speed_ratio: list
    capacity_factor: list
    torque_ratio: list
    lockup_speed: float
    lockup_gear: int
    lockup_ramp_time: float
    coupling_zone: float


@dataclass
class Transmission:
    gear_ratios: list
    gear_inertias: list
    gear_efficiencies: list
    upshift_speed_low_throttle: list
    upshift_speed_full_throttle: list
    downshift_hysteresis: float
    min_time_between_shifts: float


@dataclass
class Coupling:
    outer_diameter: float
    inner_diameter: float
    piston_area: float
    n_surfaces: int
    friction_coefficient: float
    max_pressure: float
    rear_drive_ratio: float


@dataclass
class Effects:
    """Physical effects of the truth; a disabled effect is switched off in the truth too."""

    aero_enabled: bool = True
    drag_coefficient: float = 0.36
    frontal_area: float = 2.75
    air_density: float = 1.2
    rolling_enabled: bool = True
    rolling_coefficient: float = 0.012
    grade_angle: float = 0.0  # rad, + uphill
    lateral_friction_scale: float = 1.0
    relaxation_length_long: float = 0.25
    relaxation_length_lat: float = 0.5
    lag_time_constant: float = 0.06
    lag_dead_time: float = 0.02
    spring_preload: float = 1500.0
    converter_capacity_scale: float = 1.0
    shift_time: float = 0.4
    torque_dip: float = 0.6


@dataclass
class TruthExtras:
    """Settings the datasheet does not carry: conditions, foreign effects, truth-internal constants."""

    road_friction: float = 1.0
    # foreign effects (not in the project's catalogue)
    side_wind_force: float = 0.0  # N, + pushes the car to the left (y)
    side_wind_arm: float = 0.0  # m, point of action ahead of the CG (yaw moment = force * arm)
    rear_drag_c0: float = 0.0  # N m at the rear carrier
    rear_drag_c1: float = 0.0  # N m s/rad at the rear carrier
    deflated_wheel: str = ""  # "fl" | "fr" | "rl" | "rr"
    deflated_radius_drop: float = 0.0  # m
    deflated_stiffness_factor: float = 0.85  # cornering/slip stiffness factor of the deflated tyre
    # truth-internal model constants (own choices, not datasheet values)
    mf_shape_long: float = 1.65
    mf_curv_long: float = -0.2
    mf_shape_lat: float = 1.45
    mf_curv_lat: float = -0.3
    load_sens_mu: float = 0.08  # relative drop of peak friction per unit relative load rise
    load_sens_calpha: float = 0.75  # exponent of cornering stiffness vs load
    ackermann: float = 0.5  # fraction of Ackermann geometry
    coupling_w0: float = 0.5  # rad/s at the pack, tanh smooth-friction slip scale
    lockup_w0: float = 1.5  # rad/s
    brake_w0: float = 0.3  # rad/s
    converter_taper: float = 0.03  # SR width of the truth's coupling-point taper
    converter_reverse_k: float = 1.3  # K-factor multiplier when the turbine drives the pump
    torque_phase_time: float = 0.08  # s
    idle_kp: float = 1.5  # N m s/rad
    idle_ki: float = 6.0  # N m/rad
    tcu_period: float = 0.01  # s
    sensor_seed: int = 0
    sensor_noise: bool = True


@dataclass
class Params:
    body: Body
    wheels: Wheels
    tire: Tire
    driveline: Driveline
    engine: Engine
    converter: Converter
    transmission: Transmission
    coupling: Coupling
    effects: Effects
    extras: TruthExtras = field(default_factory=TruthExtras)


def load_raw(path: Path | str = DATASHEET) -> dict:
    with open(path) as fh:
        return yaml.safe_load(fh)


def _root(raw: dict) -> dict:
    return raw["/**"]["ros__parameters"]


def set_dotted(raw: dict, dotted: str, value: Any) -> None:
    """Set ``vehicle.body.mass`` / ``effects.x.y`` in a raw datasheet dict (ros__parameters layout)."""
    node = _root(raw)
    keys = dotted.split(".")
    for k in keys[:-1]:
        node = node.setdefault(k, {})
    node[keys[-1]] = value


def apply_edits(raw: dict, edits: dict) -> dict:
    out = copy.deepcopy(raw)
    for k, v in edits.items():
        if k.startswith("effects.") and isinstance(v, dict):
            _root(out)["effects"][k.split(".", 1)[1]] = copy.deepcopy(v)
        else:
            set_dotted(out, k, v)
    return out


def _mk(cls, d: dict):
    names = {f.name for f in fields(cls)}
    return cls(**{k: v for k, v in d.items() if k in names})


def from_raw(raw: dict, extras: dict | None = None) -> Params:
    root = _root(raw)
    veh = root["vehicle"]
    ice = veh["ice"]
    eff = root["effects"]
    e = Effects()
    a = eff.get("aero_drag", {})
    e.aero_enabled = bool(a.get("enabled", False))
    if e.aero_enabled:
        e.drag_coefficient = a["drag_coefficient"]
        e.frontal_area = a["frontal_area"]
        e.air_density = a["air_density"]
    rr = eff.get("rolling_resistance", {})
    e.rolling_enabled = bool(rr.get("enabled", False))
    if e.rolling_enabled:
        e.rolling_coefficient = rr["coefficient"]
    g = eff.get("road_grade", {})
    e.grade_angle = float(g.get("grade_angle", 0.0)) if g.get("enabled") else 0.0
    ls = eff.get("tire_lateral_saturation", {})
    if ls.get("enabled"):
        e.lateral_friction_scale = ls["lateral_friction_scale"]
    rl = eff.get("tire_relaxation", {})
    if rl.get("enabled"):
        e.relaxation_length_long = rl["relaxation_length_long"]
        e.relaxation_length_lat = rl["relaxation_length_lat"]
    hl = eff.get("hydraulic_lag", {})
    if hl.get("enabled"):
        e.lag_time_constant, e.lag_dead_time = hl["time_constant"], hl["dead_time"]
    else:
        e.lag_time_constant, e.lag_dead_time = 0.0, 0.0
    sp = eff.get("clutch_return_spring", {})
    e.spring_preload = sp["preload_force"] if sp.get("enabled") else 0.0
    tc = eff.get("torque_converter", {})
    if tc.get("enabled"):
        e.converter_capacity_scale = tc["capacity_scale"]
    sd = eff.get("shift_dynamics", {})
    if sd.get("enabled"):
        e.shift_time, e.torque_dip = sd["shift_time"], sd["torque_dip"]
    else:
        e.shift_time, e.torque_dip = 0.02, 0.0
    x = TruthExtras()
    for k, v in (extras or {}).items():
        if not hasattr(x, k):
            raise KeyError(f"unknown truth extra {k}")
        setattr(x, k, v)
    return Params(
        body=_mk(Body, veh["body"]),
        wheels=_mk(Wheels, veh["wheels"]),
        tire=_mk(Tire, veh["tire"]),
        driveline=_mk(Driveline, veh["driveline"]),
        engine=_mk(Engine, ice["engine"]),
        converter=_mk(Converter, ice["torque_converter"]),
        transmission=_mk(Transmission, ice["transmission"]),
        coupling=_mk(Coupling, veh["coupling"]),
        effects=e,
        extras=x,
    )


def load_params(edits: dict | None = None, extras: dict | None = None, path: Path | str = DATASHEET) -> Params:
    """Datasheet + dotted-path edits (raw layout) + truth extras -> Params."""
    raw = apply_edits(load_raw(path), edits or {})
    return from_raw(raw, extras)
