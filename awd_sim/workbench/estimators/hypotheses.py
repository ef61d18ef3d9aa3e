"""Hypotheses a diagnosis tests: what may be missing or wrong in a vehicle model.

Three kinds (:func:`hypotheses`):

* **missing effect** -- every catalogue effect applicable to the powertrain that is OFF in the vehicle: switched
  on, its primary parameter fitted (the others only if they pay for themselves, :mod:`awd_sim.workbench.verdict`);
  start at the vehicle file's values for that effect (the catalogue defaults when the file gives none);
* **effect parameter** -- every parameter of an effect that is ON (one hypothesis per parameter; aero_drag only
  through C_d, since C_d A rho act as one product);
* **vehicle parameter** -- base parameters nobody knows exactly: mass, yaw inertia, CG position and height, front
  and rear cornering stiffness, rolling radius, road friction, engine (driveline) inertia, rear driveline inertia
  and the shift schedule (one factor on every up- and downshift speed). Bounds: a relative band around the
  file's value (:data:`BASE_PARAMETERS`), clipped to the params ``spec`` range.

Not hypotheses (deliberately): the lateral tyre curve shape, the load sensitivity of the cornering stiffness and
the pitch/roll lags of the load transfer -- the test set's truth-model variant (:mod:`awd_sim.workbench.testset`)
uses them as the "model-form" difference no hypothesis covers.

Each hypothesis declares its *observables*: the signals it moves (the catalogue's ``signals`` for effects, a
table here for base parameters); the diagnosis reports the NRMSE of those before and after.
"""

from __future__ import annotations

import dataclasses
import typing
from dataclasses import dataclass

import numpy as np

from awd_sim.effects import CATALOGUE
from awd_sim.models.interconnect import WHEEL_SLIPS, WHEEL_SPEEDS
from awd_sim.params import Vehicle, with_effect

__all__ = ["Param", "Hypothesis", "hypotheses", "BASE_PARAMETERS", "get_value", "set_value"]

_LAT = ("ay", "yaw_rate", "vy", "yaw", "y")

#: base parameter path -> (relative bounds (low, high) x file value, observables, text, powertrain or "")
BASE_PARAMETERS: dict[str, tuple[tuple[float, float], tuple[str, ...], str, str]] = {
    "body.mass": ((0.8, 1.25), ("vx", "ax", "x", "engine_speed", *WHEEL_SPEEDS), "mass", ""),
    "body.yaw_inertia": ((0.6, 1.6), ("yaw_rate", "ay", "vy", "yaw"), "yaw inertia", ""),
    "body.cg_to_front_axle": ((0.85, 1.15), ("yaw_rate", "ay", "vy", "ax", *WHEEL_SLIPS), "CG to front axle", ""),
    "body.cg_height": ((0.6, 1.5), ("ax", "ay", *WHEEL_SLIPS), "CG height", ""),
    "tire.cornering_stiffness_front": ((0.5, 1.6), _LAT, "front cornering stiffness", ""),
    "tire.cornering_stiffness_rear": ((0.5, 1.6), _LAT, "rear cornering stiffness", ""),
    "wheels.radius": ((0.95, 1.05), (*WHEEL_SPEEDS, "engine_speed", "vx", *WHEEL_SLIPS), "rolling radius", ""),
    "tire.peak_friction": ((0.4, 1.3), ("ax", "ay", *WHEEL_SLIPS), "road friction", ""),
    "ice.engine.inertia": ((0.5, 2.0), ("engine_speed", "ax"), "engine inertia", "ice"),
    "driveline.diff_inertia_rear": ((0.3, 3.0), ("ax", "wheel_speed_rl", "wheel_speed_rr"), "rear driveline inertia",
                                    ""),
    "ice.transmission.shift_speed_scale": ((0.8, 1.25), ("gear", "engine_speed", "ax", "vx"), "shift schedule", "ice"),
}  # fmt: skip


@dataclass(frozen=True)
class Param:
    """One fitted parameter: dotted ``path`` (``effects.E.P`` or a dataclass path), bounds [low, high] in SI,
    unit and the model's ``nominal`` value (for a switched-on effect: the start value)."""

    path: str
    low: float
    high: float
    unit: str
    nominal: float

    @property
    def short(self) -> str:
        return self.path.split(".")[-1]

    def to_u(self, x: float) -> float:
        return (x - self.low) / (self.high - self.low)

    def to_x(self, u: float) -> float:
        return self.low + float(np.clip(u, 0.0, 1.0)) * (self.high - self.low)


@dataclass(frozen=True)
class Hypothesis:
    """A testable statement about the model (module doc): ``name`` (``E`` for a missing effect, ``E.P`` for an
    effect parameter, the dataclass path for a base parameter), ``kind``, fitted ``params`` (primary first),
    the effect it switches on, its observables and a text for the user."""

    name: str
    kind: str  # "missing effect" | "effect parameter" | "vehicle parameter"
    params: tuple[Param, ...]
    switch_on: str | None
    observables: tuple[str, ...]
    text: str

    @property
    def k_structure(self) -> int:
        """Extra degrees of freedom of the structure: 1 for an effect that has to be switched on."""
        return 1 if self.switch_on else 0

    def vehicle(self, base: Vehicle, values: typing.Sequence[float] | None = None, n: int | None = None) -> Vehicle:
        """``base`` with this hypothesis applied at ``values`` (SI, for the first ``n`` params; default: nominal)."""
        v = base
        if self.switch_on:
            v = with_effect(v, self.switch_on, True)
        vals = [p.nominal for p in self.params] if values is None else list(values)
        for p, x in zip(self.params[: len(vals) if n is None else n], vals, strict=False):
            v = set_value(v, p.path, float(x))
        return v

    def describe(self, values: dict[str, float], nominal: dict[str, float]) -> str:
        """'rear cornering stiffness 25 % too high (model 162500, fit 130000 N/rad)' style text."""
        p = self.params[0] if self.params else None
        if self.kind == "missing effect":
            if p is None:
                return f"{self.switch_on} missing (no parameter)"
            return f"{self.switch_on} missing: {p.short} = {values[p.path]:.4g} {p.unit}".rstrip()
        x, x0 = values[p.path], nominal[p.path]
        if x0 != 0 and x != 0:
            rel = x0 / x - 1.0
            how = "too high" if rel > 0 else "too low"
            return (
                f"{self.text} {abs(rel) * 100:.0f} % {how} in the model (model {x0:.4g}, fit {x:.4g} {p.unit})".rstrip()
            )
        return f"{self.text}: model {x0:.4g}, fit {x:.4g} {p.unit}".rstrip()


def _field_meta(veh: Vehicle, path: str) -> tuple[float | None, float | None, str]:
    obj: typing.Any = veh
    meta: typing.Mapping = {}
    for name in path.split("."):
        fmap = {f.name: f for f in dataclasses.fields(obj)}
        meta = fmap[name].metadata
        obj = getattr(obj, name)
    return meta.get("low"), meta.get("high"), str(meta.get("unit", ""))


def get_value(veh: Vehicle, path: str) -> float:
    """Value of ``path`` on ``veh`` (``effects.E.P``, a dataclass path, or the virtual shift_speed_scale = 1)."""
    parts = path.split(".")
    if parts[0] == "effects":
        return float(veh.value(parts[1], parts[2]))
    if path == "ice.transmission.shift_speed_scale":
        return 1.0
    obj: typing.Any = veh
    for p in parts:
        obj = getattr(obj, p)
    return float(obj)


def _scale_list(xs: list[float] | None, f: float) -> list[float] | None:
    return None if xs is None else [x * f for x in xs]


def set_value(veh: Vehicle, path: str, value: float) -> Vehicle:
    """Copy of ``veh`` with ``path`` at ``value`` (dataclasses.replace; effects keep their on/off state).

    ``ice.transmission.shift_speed_scale``: every up- and downshift speed multiplied by ``value``."""
    parts = path.split(".")
    if parts[0] == "effects":
        return with_effect(veh, parts[1], veh.on(parts[1]), **{parts[2]: float(value)})
    if path == "ice.transmission.shift_speed_scale":
        tr = veh.ice.transmission
        tr = dataclasses.replace(
            tr,
            upshift_speed_low_throttle=_scale_list(tr.upshift_speed_low_throttle, value),
            upshift_speed_full_throttle=_scale_list(tr.upshift_speed_full_throttle, value),
            downshift_speed_low_throttle=_scale_list(tr.downshift_speed_low_throttle, value),
            downshift_speed_full_throttle=_scale_list(tr.downshift_speed_full_throttle, value),
            downshift_hysteresis=tr.downshift_hysteresis * value,
        )
        return dataclasses.replace(veh, ice=dataclasses.replace(veh.ice, transmission=tr))

    def rec(obj: typing.Any, ps: list[str]) -> typing.Any:
        if len(ps) == 1:
            return dataclasses.replace(obj, **{ps[0]: float(value)})
        return dataclasses.replace(obj, **{ps[0]: rec(getattr(obj, ps[0]), ps[1:])})

    return rec(veh, parts)


def _effect_param(veh: Vehicle, e: str, p: str) -> Param:
    ep = CATALOGUE[e].param(p)
    return Param(f"effects.{e}.{p}", ep.low, ep.high, ep.unit, float(veh.value(e, p)))


def hypotheses(vehicle: Vehicle, only: typing.Iterable[str] | None = None) -> list[Hypothesis]:
    """Every hypothesis for ``vehicle`` (module doc), optionally only those whose name (or effect) is in ``only``."""
    out: list[Hypothesis] = []
    ptype = vehicle.powertrain_type
    for name, e in CATALOGUE.items():
        if ptype not in e.applies_to or name in vehicle.stated:  # stated: fixed by the log's test conditions
            continue
        if not vehicle.on(name):  # switched on with its model-form options (optional) at their defaults
            prim = e.primary_param
            order = ([prim] if prim else []) + [p.name for p in e.params if p.name != prim and not p.optional]
            params = tuple(_effect_param(vehicle, name, p) for p in order)
            out.append(Hypothesis(name, "missing effect", params, name, e.signals, e.summary))
            continue
        names = [e.primary_param] if name == "aero_drag" else [p.name for p in e.params]
        for p in names:
            par = _effect_param(vehicle, name, p)
            text = f"{name} {p}"
            out.append(Hypothesis(f"{name}.{p}", "effect parameter", (par,), None, e.signals, text))
    for path, ((flo, fhi), obs, text, pt) in BASE_PARAMETERS.items():
        if pt and pt != ptype:
            continue
        if path.startswith("ice.") and vehicle.ice is None:
            continue
        x0 = get_value(vehicle, path)
        if path == "ice.transmission.shift_speed_scale":
            lo, hi, unit = flo, fhi, "1"
        else:
            slo, shi, unit = _field_meta(vehicle, path)
            lo, hi = x0 * flo, x0 * fhi
            lo = max(lo, slo) if slo is not None else lo
            hi = min(hi, shi) if shi is not None else hi
            if path == "body.cg_to_front_axle":
                hi = min(hi, 0.95 * vehicle.body.wheelbase)
        if not hi > lo:
            continue
        out.append(Hypothesis(path, "vehicle parameter", (Param(path, lo, hi, unit, x0),), None, obs, text))
    if only is not None:
        keep = set(only)
        out = [h for h in out if h.name in keep or h.name.split(".")[0] in keep]
    return out
