"""The effects catalogue: every physical effect a user may switch on or off.

Each :class:`Effect` names its equation, its parameters (unit, plausible range, default) and its
*signature*: which measured signals it changes and how. The signature is what the validation
workbench shows a user when it suspects an effect is missing, so it is written for them.

A vehicle params file lists every built-in effect under ``effects:`` with ``enabled: true|false`` and,
when enabled, a value for each of the effect's parameters (see :mod:`awd_sim.params`).

Plug-ins: an effect that acts as a force/moment on the body (``wrench``) or as a torque on a differential
carrier (``shaft_torque``) needs no code in the chassis. A user writes it in a file of their own that defines
``EFFECT = Effect(..., wrench=fn)`` (or ``shaft_torque=fn``) and names that file in
the vehicle params (``effects: {my_effect: {plugin: path/to/file.py, enabled: ..., <params>}}``), or ships it in
a package under the entry-point group ``awd_sim.effects``; :func:`load_plugin` registers it in the catalogue,
so the chassis adds its wrench, books its work, and the diagnosis considers it. Built-in ``aero_drag``,
``rolling_resistance`` and ``road_grade`` use the same interface (awd_sim.models.body_effects).

The third interface is a filter or delay on an exchanged command signal (``signal_filter=fn, signal=NAME,
filter_state=FIELDS``): NAME one of :data:`FILTERED_SIGNALS` (the canonical ``kind: input`` signals), FIELDS the
named fields of its own state record. The component that consumes NAME (:data:`FILTERED_SIGNALS`) calls
``fn(state, params, t, dt, value) -> filtered value`` once per co-simulation step and uses what it returns
(awd_sim.models.signal_filters); the recorded table keeps the command as published.
"""

from __future__ import annotations

import functools
import importlib.util
import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from importlib.metadata import entry_points
from pathlib import Path

import numpy as np

from awd_sim.conventions import INPUT_SIGNALS
from awd_sim.models import body_effects
from awd_sim.models.compiled import kernel, make_dtype, record, source_hash

__all__ = [
    "EffectParam",
    "Effect",
    "CATALOGUE",
    "effect",
    "by_marker",
    "register",
    "load_plugin",
    "PluginError",
    "params_record",
    "state_record",
    "FILTERED_SIGNALS",
]

#: the exchanged command signals a signal-filter plug-in may act on -> the component (node) that consumes it and
#: applies the filter: every canonical ``kind: input`` signal of msg_conventions/signals.yaml
FILTERED_SIGNALS: dict[str, str] = {
    "throttle": "powertrain",
    "brake": "chassis",
    "steer": "chassis",
    "awd_pressure_cmd": "awd_module",
}
assert tuple(FILTERED_SIGNALS) == INPUT_SIGNALS, "a new input signal needs its consumer here"


class PluginError(ValueError):
    """An effect plug-in could not be loaded; the message names the file and what was expected."""


@dataclass(frozen=True)
class EffectParam:
    """One parameter of an effect: name, SI unit, plausible range and default value. ``optional``: a model-form
    option a vehicle file may leave out (its default reproduces the model from before the option existed)."""

    name: str
    unit: str
    low: float
    high: float
    default: float
    doc: str
    optional: bool = False


@dataclass(frozen=True)
class Effect:
    """A named, switchable physical effect."""

    name: str
    summary: str
    equation: str
    signature: str
    params: tuple[EffectParam, ...] = field(default_factory=tuple)
    applies_to: tuple[str, ...] = ("ice", "ev")  # powertrain types it is meaningful for
    signals: tuple[str, ...] = ()  # canonical signals it changes most
    #: the parameter a diagnosis fits first (the others only if they pay for themselves); "" = the first one.
    #: Needed where parameters act only as a product (C_d * A * rho): splitting it would be arbitrary.
    primary: str = ""
    #: body-wrench plug-in: (body, params) -> (F_x [N], F_y [N], M_z [N*m]) on the body at the CG, compiled
    #: (body a body_effects.BODY_STATE record, params this effect's params_record); None for an effect that acts
    #: inside a submodel (tyre, converter, hydraulics, ...)
    wrench: Callable[..., tuple[float, float, float]] | None = None
    #: shaft-torque plug-in: (body, params) -> (T_front [N*m], T_rear [N*m]) on the front and rear differential
    #: carriers (positive drives the car forward), compiled like a wrench; body carries the carrier speeds
    shaft_torque: Callable[..., tuple[float, float]] | None = None
    #: signal-filter plug-in: (state, params, t [s], dt [s], value) -> the value the consumer of ``signal`` uses,
    #: called once per co-simulation step k with t = t_k = k dt, dt the co-simulation step and value the command
    #: published for step k (held over [t_k, t_k+1)); state this effect's state_record (it may change its fields),
    #: params its params_record; compiled like a wrench. Chained in catalogue order when several act on one signal.
    signal_filter: Callable[..., float] | None = None
    #: the signal a signal_filter acts on: a key of FILTERED_SIGNALS
    signal: str = ""
    #: the signal filter's state record, as make_dtype fields: (name, "f8" | "i8" | "b1" [, shape]); zeroed at
    #: the start of a run (the system at rest)
    filter_state: tuple[tuple, ...] = ()
    #: where a plug-in came from ("" = built in); a built-in effect must be listed in every vehicle file
    source: str = ""

    @property
    def acts_on_chassis(self) -> bool:
        """Whether the chassis evaluates this effect (a body wrench, a carrier torque or both)."""
        return self.wrench is not None or self.shaft_torque is not None

    @property
    def state_dtype(self) -> np.dtype:
        """The named record a signal filter keeps its state in (filter_state's fields)."""
        return make_dtype(list(self.filter_state))

    @functools.cached_property
    def marker(self) -> str:
        """Name of the first field of this effect's parameter record: identifies the effect to the compiled
        chassis (awd_sim.models.body_effects.apply_wrenches); a plug-in's includes a hash of its source file, read
        once (at registration, when its functions are compiled), not at every vehicle built."""
        if self.builtin or not Path(self.source).is_file():
            return f"effect_{self.name}"
        return f"effect_{self.name}_{source_hash([self.source])}"

    @property
    def params_dtype(self) -> np.dtype:
        """The named record its wrench receives: the marker, then one f8 field per parameter (SI, as declared)."""
        return make_dtype([(self.marker, "f8"), *((p.name, "f8") for p in self.params)])

    @property
    def builtin(self) -> bool:
        return not self.source

    @property
    def primary_param(self) -> str | None:
        """Name of the primary parameter (``primary`` or the first one); None for an effect without parameters."""
        if self.primary:
            return self.param(self.primary).name
        return self.params[0].name if self.params else None

    def param(self, name: str) -> EffectParam:
        for p in self.params:
            if p.name == name:
                return p
        raise KeyError(
            f"effect {self.name!r} has no parameter {name!r}; expected one of {[p.name for p in self.params]}"
        )


#: what the coupling's torque moves besides the torques themselves (which the diagnosis leaves out of its objective,
#: awd_sim.workbench.estimators.fit.EXCLUDED_SIGNALS): the torque it passes to the rear axle comes out of the front's,
#: so every wheel's slip and speed
_COUPLED_WHEELS = tuple(f"wheel_{q}_{w}" for q in ("slip", "speed") for w in ("fl", "fr", "rl", "rr"))

_CATALOGUE = (
    Effect(
        name="aero_drag",
        summary="Aerodynamic drag on the body.",
        equation="D_A = 1/2 * rho * C_d * A * v_x * |v_x|   (seed 000 eq 11)",
        signature="Decelerating force growing with v_x^2: ax lower at high speed, the vx trace bends over late in an "
        "acceleration run; residual of ax correlates with -vx^2; no effect at standstill.",
        params=(
            EffectParam("drag_coefficient", "1", 0.15, 1.2, 0.30, "drag coefficient C_d"),
            EffectParam("frontal_area", "m^2", 1.0, 6.0, 2.5, "projected frontal area A"),
            EffectParam("air_density", "kg/m^3", 1.0, 1.4, 1.2, "air density rho"),
        ),
        signals=("vx", "ax"),
        primary="drag_coefficient",
        wrench=body_effects.aero_drag,
    ),
    Effect(
        name="rolling_resistance",
        summary="Tire rolling resistance, a force opposing motion proportional to the wheel loads.",
        equation="R_x = f * sum(F_z) * tanh(v_x / 0.1 m/s)   (seed 000 eq 10, seed 001 F_rf + F_rr)",
        signature="Constant decelerating force: ax lower by about f*g at every speed; residual of ax is a constant "
        "offset, vx residual grows linearly in time.",
        params=(EffectParam("coefficient", "1", 0.005, 0.05, 0.012, "rolling resistance coefficient f"),),
        signals=("vx", "ax"),
        wrench=body_effects.rolling_resistance,
    ),
    Effect(
        name="road_grade",
        summary="Longitudinal road slope (positive uphill).",
        equation="F_g = m * g * sin(theta); wheel loads scale with cos(theta)   (seed 000 eq 12 'W sin(theta)')",
        signature="Constant force like rolling resistance but independent of the loads and present at standstill; "
        "uphill lowers ax by g*sin(theta) even when the car stands still with the brakes released.",
        params=(EffectParam("grade_angle", "rad", -0.3, 0.3, 0.0, "road slope angle theta, positive uphill"),),
        signals=("vx", "ax"),
        wrench=body_effects.road_grade,
    ),
    Effect(
        name="load_transfer",
        summary="Dynamic axle and wheel loads from longitudinal and lateral acceleration.",
        equation="F_zf = m/L (g l_r - h a_x), F_zr = m/L (g l_f + h a_x)   (seed 001); lateral: "
        "dF_z = m a_y h / track * share_axle",
        signature="Shifts traction between axles: a rear-driven car pulls harder at launch, a front-driven car "
        "spins its wheels earlier (wheel_slip_f* up, ax lower); in a slalom the inner wheels unload and the "
        "peak ay saturates earlier.",
        params=(),
        signals=("ax", "wheel_slip_fl", "wheel_slip_fr", "wheel_slip_rl", "wheel_slip_rr", "ay"),
    ),
    Effect(
        name="tire_slip",
        summary="Nonlinear longitudinal slip-traction curve with the friction limit mu*F_z (seed 001 fig. 3). "
        "Off: a linear, unlimited slip stiffness, i.e. the near-pure-rolling tire of seed 000 eqs 4-5.",
        equation="F_x = mu F_z sin(C atan(B k - E (B k - atan(B k)))), k = slip / slip_at_peak (combined with "
        "lateral slip, see awd_sim.models.tire)",
        signature="Traction limit: on low mu, wheel_slip rises to 0.1 and beyond and ax plateaus at about mu*g*share; "
        "off, the wheels never spin and ax follows the drive torque.",
        params=(),
        signals=("ax", "vx", "wheel_slip_fl", "wheel_slip_fr", "wheel_slip_rl", "wheel_slip_rr"),
    ),
    Effect(
        name="tire_lateral_saturation",
        summary="Lateral tire force saturates at the friction limit and is reduced by longitudinal force "
        "(combined slip). Off: linear cornering stiffness F_y = C_alpha alpha (seed 000 eq 7).",
        equation="F_y = mu_y F_z f(rho) * (alpha_n / rho), rho = hypot(k_n, alpha_n), mu_y = scale * mu",
        signature="Peaks of ay and yaw_rate are flattened in a hard slalom; the residual of ay is zero at low ay "
        "and grows with |ay|^3; a 2WD car loses front grip when it pulls hard.",
        params=(EffectParam("lateral_friction_scale", "1", 0.4, 1.6, 1.0, "mu_y / mu, lateral peak friction ratio"),),
        signals=("ay", "yaw_rate", "vy"),
    ),
    Effect(
        name="tire_relaxation",
        summary="Tire force builds up over a relaxation length instead of instantly.",
        equation="sigma dk'/dt + |v_x| k' = omega r - v_x (longitudinal),  sigma_y ds'/dt + |v_x| s' = v_y,wheel",
        signature="A lag of sigma/v_x between steering and ay / yaw_rate, largest at low speed; smooths wheel "
        "speed oscillations at launch. Off, a numerical floor of 0.02 m keeps the standstill start stable.",
        params=(
            EffectParam("relaxation_length_long", "m", 0.02, 1.0, 0.25, "longitudinal relaxation length sigma_x"),
            EffectParam("relaxation_length_lat", "m", 0.02, 1.5, 0.5, "lateral relaxation length sigma_y"),
        ),
        signals=("ay", "yaw_rate", "wheel_speed_fl", "wheel_speed_fr", "wheel_speed_rl", "wheel_speed_rr"),
        primary="relaxation_length_lat",
    ),
    Effect(
        name="hydraulic_lag",
        summary="The coupling's actual piston pressure follows the command with a dead time and a first-order lag.",
        equation="tau dp/dt = p_cmd(t - T_d) - p",
        signature="awd_pressure and awd_torque lag awd_pressure_cmd; at a 4WD step the rear axle torque "
        "(drive_torque_rear) rises late and the front wheels slip briefly; residual of awd_pressure looks like a "
        "delay.",
        params=(
            EffectParam("time_constant", "s", 0.005, 0.5, 0.05, "first-order time constant tau"),
            EffectParam("dead_time", "s", 0.0, 0.2, 0.01, "pure transport delay T_d"),
        ),
        applies_to=("ice",),
        signals=("awd_pressure", "awd_torque", "drive_torque_rear", "drive_torque_front", *_COUPLED_WHEELS),
        primary="time_constant",
    ),
    Effect(
        name="clutch_return_spring",
        summary="The return spring's force is subtracted from the piston force before the pack clamps.",
        equation="F_axial = max(0, P A - F_spring)   (seed 000 eq 15)",
        signature="No coupling torque below the pressure F_spring / A; awd_torque versus awd_pressure is offset to "
        "the right by that pressure; low-pressure AWD commands transmit nothing.",
        params=(EffectParam("preload_force", "N", 0.0, 8000.0, 1500.0, "return spring force F_spring"),),
        applies_to=("ice",),
        signals=("awd_torque", "drive_torque_rear", "drive_torque_front", *_COUPLED_WHEELS),
    ),
    Effect(
        name="torque_converter",
        summary="Hydrodynamic torque converter between engine and gearbox (seed 000 eq 1-2, T_c) with a lock-up "
        "clutch (friction element, capacity ramp, locks when its slip reaches zero). Off: engine rigidly coupled "
        "(an ideal launch clutch below idle speed).",
        equation="T_pump = (omega_e / K(SR))^2 min(1, (1 - SR)/coupling_zone), T_turbine = TR(SR) T_pump, "
        "SR = omega_turbine / omega_e (overrun SR > 1 mirrored with K x coast_capacity_scale, so T goes through 0 at "
        "SR = 1); lock-up above "
        "lockup_speed in gear >= lockup_gear: T_lu = clip(hold torque, +-capacity), loss T_lu * slip",
        signature="Torque multiplication at launch (ax higher in the first second), engine_speed flares above the "
        "turbine speed; off, engine_speed is tied to the wheel speeds.",
        params=(
            EffectParam("capacity_scale", "1", 0.5, 2.0, 1.0, "multiplier on the K-factor table"),
            EffectParam(
                "coast_capacity_scale",
                "1",
                0.5,
                3.0,
                1.0,
                "K-factor multiplier in overrun (the turbine drives the pump: coasting); a converter's overrun "
                "characteristic is usually weaker than its drive one (K larger)",
                optional=True,
            ),
        ),
        applies_to=("ice",),
        signals=("engine_speed", "ax", "vx"),
    ),
    Effect(
        name="driveline_compliance",
        summary="Torsional stiffness and damping of the half-shafts between the differential and the wheels.",
        equation="T_shaft = k (theta_carrier - theta_wheels) + c (omega_carrier - omega_wheels), per axle",
        signature="Oscillation of ax and wheel speeds (2-8 Hz shuffle) after a torque step or a shift; residual of "
        "ax oscillates and decays.",
        params=(
            EffectParam("stiffness", "N*m/rad", 2.0e3, 1.0e5, 2.0e4, "torsional stiffness k per axle"),
            EffectParam("damping", "N*m*s/rad", 5.0, 2.0e3, 150.0, "torsional damping c per axle"),
        ),
        signals=("ax", "wheel_speed_fl", "wheel_speed_fr", "wheel_speed_rl", "wheel_speed_rr"),
    ),
    Effect(
        name="shift_dynamics",
        summary="Gear shifts take time: an inertia phase of shift_time in which the slipping shift clutches bring "
        "the turbine to the new gear's speed (friction work booked), with a torque reduction on the engine. Off: "
        "the same energy-consistent shift with a short inertia phase (0.15 s) and no torque reduction.",
        equation="T_e' = T_e (1 - dip sin(pi u)), u = t / shift_time over the inertia phase, dip = torque_dip "
        "(x downshift_dip on a downshift); I_t d omega_t/dt = T_turbine - T_lo - T_hi, clutch torques set so omega_t "
        "reaches N_new N_f omega_carrier at its end (linearly, or along the cosine blend speed_blend); a torque phase "
        "of torque_phase_time (turbine rigid, torque handed over linearly); T_out = N_f sum N_i eta_i T_i",
        signature="Dips of ax at every upshift, lasting the shift time; vx shows flats at shift points; "
        "engine_speed moves continuously to the new gear's speed over the shift.",
        params=(
            EffectParam("shift_time", "s", 0.05, 1.5, 0.4, "duration of the inertia phase of a shift"),
            EffectParam("torque_dip", "1", 0.0, 1.0, 0.6, "torque reduction of the engine torque at mid-shift"),
            EffectParam(
                "downshift_dip",
                "1",
                0.0,
                1.0,
                1.0,
                "share of torque_dip applied on downshifts (0: the torque is cut on upshifts only)",
                optional=True,
            ),
            EffectParam(
                "torque_phase_time",
                "s",
                0.0,
                0.3,
                0.0,
                "torque phase of a shift, before the inertia phase on an upshift and after it on a downshift: the "
                "turbine stays on a gear's synchronous speed while the torque passes linearly to the oncoming clutch",
                optional=True,
            ),
            EffectParam(
                "speed_blend",
                "1",
                0.0,
                1.0,
                0.0,
                "shape of the turbine speed over the inertia phase: 0 linear, 1 cosine blend (1 - cos(pi u)) / 2 of "
                "the two gears' synchronous speeds (u the phase's elapsed share; no slip-speed jump at either end)",
                optional=True,
            ),
        ),
        applies_to=("ice",),
        signals=("ax", "vx", "engine_speed"),
    ),
)

CATALOGUE: dict[str, Effect] = {e.name: e for e in _CATALOGUE}


def params_record(eff: Effect, values: Mapping[str, float] | None = None) -> np.ndarray:
    """One-element record of ``eff``'s parameters: ``values`` where given, else the defaults."""
    values = values or {}
    return record(eff.params_dtype, **{p.name: float(values.get(p.name, p.default)) for p in eff.params})


def state_record(eff: Effect) -> np.ndarray:
    """One-element, zeroed record of ``eff``'s signal-filter state (Effect.filter_state)."""
    return record(eff.state_dtype)


def _tried(eff: Effect, fn: Callable, label: str, call: Callable, expected: str) -> tuple[Callable, object]:
    """``fn`` compiled (cache=True) and ``call(compiled)``'s result; a PluginError naming the file, the effect and
    ``label`` (which of its functions) when numba cannot compile it or the call fails."""
    compiled = fn if hasattr(fn, "py_func") else kernel(fn)
    try:
        return compiled, call(compiled)
    except Exception as e:  # a user's function: say which and why
        first = str(e).strip().splitlines()[0] if str(e).strip() else ""
        raise PluginError(
            f"{eff.source}: the {label} of effect {eff.name!r} cannot be compiled or evaluated: "
            f"{type(e).__name__}: {first} ({expected})"
        ) from None


def _compiled(eff: Effect, fn: Callable, n_out: int) -> Callable:
    """``fn`` (eff's wrench or shaft torque) compiled (cache=True) and tried once on a standing body with the
    default parameters, so a function numba cannot compile fails here, naming the plug-in, not deep in a run."""
    body = record(body_effects.BODY_STATE, mass=1000.0, total_load=9806.65)
    compiled, out = _tried(
        eff, fn, fn.__name__, lambda c: c(body[0], params_record(eff)[0]),
        f"it must take (body, params) records and return {n_out} floats, using arithmetic and math only",
    )  # fmt: skip
    try:
        ok = len(out) == n_out and all(np.isfinite(float(v)) for v in out)
    except TypeError:
        ok = False
    if not ok:
        raise PluginError(f"{eff.source}: the {fn.__name__} of effect {eff.name!r} must return {n_out} finite floats")
    return compiled


_STATE_FIELD = "(name, 'f8' | 'i8' | 'b1' [, shape])"


def _state_checked(eff: Effect) -> None:
    """A signal filter's ``signal`` and ``filter_state`` are what the interface expects (PluginError if not)."""
    if eff.signal_filter is None:
        if eff.signal or eff.filter_state:
            raise PluginError(f"{eff.source}: effect {eff.name!r} gives signal/filter_state but no signal_filter")
        return
    if eff.signal not in FILTERED_SIGNALS:
        raise PluginError(
            f"{eff.source}: the signal_filter of effect {eff.name!r} names signal {eff.signal!r}; expected one of "
            f"the exchanged command signals {list(FILTERED_SIGNALS)}"
        )
    fields = eff.filter_state
    if not fields:
        raise PluginError(
            f"{eff.source}: the signal_filter of effect {eff.name!r} declares no state; expected "
            f"filter_state=((name, type), ...), each field {_STATE_FIELD}"
        )
    for f in fields:
        ok = isinstance(f, tuple) and len(f) in (2, 3) and isinstance(f[0], str) and f[0].isidentifier()
        if not ok or f[1] not in ("f8", "i8", "b1"):
            raise PluginError(f"{eff.source}: filter_state field {f!r} of effect {eff.name!r}: expected {_STATE_FIELD}")
    try:
        eff.state_dtype  # noqa: B018 - a shape numpy cannot take fails here
    except (TypeError, ValueError) as e:
        raise PluginError(f"{eff.source}: filter_state of effect {eff.name!r}: {e}; expected {_STATE_FIELD}") from None


def _compiled_filter(eff: Effect, fn: Callable) -> Callable:
    """``fn`` (eff's signal filter) compiled (cache=True) and tried once on a zeroed state with the default
    parameters (t = 0 s, dt = 0.01 s, value 0), so a function numba cannot compile fails here, naming the plug-in."""
    compiled, out = _tried(
        eff, fn, f"signal_filter {fn.__name__}",
        lambda c: c(state_record(eff)[0], params_record(eff)[0], 0.0, 0.01, 0.0),
        "it must take (state, params, t, dt, value), state and params records, t, dt and value floats, and return "
        "one float, using arithmetic and math only",
    )  # fmt: skip
    ok = isinstance(out, float | int) and not isinstance(out, bool) and np.isfinite(float(out))
    if not ok:
        raise PluginError(
            f"{eff.source}: the signal_filter {fn.__name__} of effect {eff.name!r} must return one finite float"
        )
    return compiled


def register(eff: Effect) -> Effect:
    """Add a plug-in effect to the catalogue (idempotent for the same source), its functions compiled; returns it."""
    old = CATALOGUE.get(eff.name)
    if old is not None and old.source != eff.source:
        where = "built in" if old.builtin else f"from {old.source}"
        raise PluginError(f"{eff.source}: effect {eff.name!r} already exists ({where}); choose another name")
    _state_checked(eff)
    if not eff.acts_on_chassis and eff.signal_filter is None:
        raise PluginError(
            f"{eff.source}: effect {eff.name!r} has none of wrench(body, params), shaft_torque(body, params) and "
            "signal_filter(state, params, t, dt, value)"
        )
    wrench = _compiled(eff, eff.wrench, 3) if eff.wrench is not None else None
    shaft = _compiled(eff, eff.shaft_torque, 2) if eff.shaft_torque is not None else None
    filt = _compiled_filter(eff, eff.signal_filter) if eff.signal_filter is not None else None
    eff = replace(eff, wrench=wrench, shaft_torque=shaft, signal_filter=filt)
    CATALOGUE[eff.name] = eff
    return eff


def load_plugin(path: str | Path) -> Effect:
    """Import a user's effect file (it must define ``EFFECT``, an :class:`Effect` with a ``wrench``, a
    ``shaft_torque`` or a ``signal_filter``) and register it."""
    path = Path(path).resolve()
    if not path.is_file():
        raise PluginError(f"{path}: effect plug-in file not found (expected a Python file defining EFFECT)")
    # a named, registered module: numba's cache finds a compiled wrench's globals through sys.modules
    name = f"awd_sim_plugin_{path.stem}_{source_hash([path])}"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except Exception as e:  # a user's file: report what broke, where
        del sys.modules[name]
        raise PluginError(f"{path}: importing the effect plug-in failed: {type(e).__name__}: {e}") from None
    eff = getattr(module, "EFFECT", None)
    if not isinstance(eff, Effect):
        raise PluginError(f"{path}: expected a module-level EFFECT = awd_sim.effects.Effect(...)")
    return register(replace(eff, source=str(path)))


def _load_entry_points() -> None:
    """Effects shipped by installed packages under the entry-point group ``awd_sim.effects``."""
    for ep in entry_points(group="awd_sim.effects"):
        eff = ep.load()
        register(eff if eff.source else replace(eff, source=f"entry point {ep.value}"))


_load_entry_points()


def by_marker(dtype: np.dtype) -> Effect:
    """The catalogue entry whose parameter record has ``dtype``: found by its first field, the marker
    (Effect.marker), which is how the compiled code binds each effect's functions statically."""
    marker = next(iter(dtype.fields))
    for eff in CATALOGUE.values():
        if eff.marker == marker:
            return eff
    raise KeyError(f"no effect in the catalogue has the parameter-record marker {marker!r}")


def effect(name: str) -> Effect:
    """The catalogue entry ``name``; a KeyError lists the known names."""
    try:
        return CATALOGUE[name]
    except KeyError:
        raise KeyError(f"unknown effect {name!r}; the catalogue has {sorted(CATALOGUE)}") from None
