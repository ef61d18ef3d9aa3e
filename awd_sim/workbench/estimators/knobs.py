"""Scalar vehicle parameters addressed by dotted path with their bounds (:class:`Knob`, :func:`knob`), and the
check that a fitted value sits at a bound."""

from __future__ import annotations

import dataclasses
import typing
from collections.abc import Mapping
from dataclasses import dataclass

from awd_sim.effects import CATALOGUE
from awd_sim.params import Vehicle, with_effect

__all__ = ["Knob", "knob", "at_bounds", "bound_message"]


@dataclass(frozen=True)
class Knob:
    """One scalar parameter addressed by a dotted path, with its bounds [low, high] (its unit)."""

    path: str
    low: float
    high: float
    unit: str = ""

    def get(self, veh: Vehicle) -> float:
        parts = self.path.split(".")
        if parts[0] == "effects":
            return float(veh.value(parts[1], parts[2]))
        obj: typing.Any = veh
        for p in parts:
            obj = getattr(obj, p)
        return float(obj)

    def set(self, veh: Vehicle, value: float, enable: bool | None = None) -> Vehicle:
        """Copy of ``veh`` with this parameter at ``value`` (effects: enabled unchanged unless ``enable``)."""
        parts = self.path.split(".")
        if parts[0] == "effects":
            on = veh.on(parts[1]) if enable is None else enable
            return with_effect(veh, parts[1], on, **{parts[2]: float(value)})

        def rec(obj: typing.Any, ps: list[str]) -> typing.Any:
            if len(ps) == 1:
                return dataclasses.replace(obj, **{ps[0]: float(value)})
            return dataclasses.replace(obj, **{ps[0]: rec(getattr(obj, ps[0]), ps[1:])})

        return rec(veh, parts)

    def to_u(self, x: float) -> float:
        return (x - self.low) / (self.high - self.low)

    def to_x(self, u: float) -> float:
        return self.low + float(u) * (self.high - self.low)


def at_bounds(
    values: Mapping[str, float], bounds: Mapping[str, tuple[float, float]], rel: float = 1e-3
) -> dict[str, tuple[float, float]]:
    """The parameters whose fitted value lies within ``rel`` of its range's span at a bound, with that range: the
    data want a value outside the plausible range, so the fit is not a result (a unit error, a missing effect)."""
    out = {}
    for k, v in values.items():
        if k not in bounds:
            continue
        lo, hi = (float(b) for b in bounds[k])
        tol = rel * (hi - lo)
        if v <= lo + tol or v >= hi - tol:
            out[k] = (lo, hi)
    return out


def bound_message(hits: Mapping[str, tuple[float, float]], values: Mapping[str, float]) -> str:
    """One line naming every parameter at its bound (:func:`at_bounds`)."""
    parts = [f"{k} = {values[k]:.6g} at its bound of [{lo:g}, {hi:g}]" for k, (lo, hi) in hits.items()]
    return (
        "; ".join(parts) + ": the data want a value outside the plausible range (a unit error in the log, a missing "
        "effect?); not a calibrated value"
    )


def knob(path: str, vehicle: Vehicle, bounds: tuple[float, float] | None = None) -> Knob:
    """Resolve ``path`` on ``vehicle``; ValueError names the path and what was expected."""
    parts = path.split(".")
    if parts[0] == "effects":
        if len(parts) != 3 or parts[1] not in CATALOGUE:
            raise ValueError(f"parameter {path!r}: expected effects.<effect>.<param>, effects {sorted(CATALOGUE)}")
        try:
            p = CATALOGUE[parts[1]].param(parts[2])
        except KeyError as e:
            raise ValueError(f"parameter {path!r}: {e.args[0]}") from None
        lo, hi = bounds or (p.low, p.high)
        return Knob(path, float(lo), float(hi), p.unit)
    obj: typing.Any = vehicle
    meta: Mapping[str, typing.Any] = {}
    for i, name in enumerate(parts):
        if obj is None or not dataclasses.is_dataclass(obj):
            raise ValueError(f"parameter {path!r}: {'.'.join(parts[:i]) or 'vehicle'} has no field {name!r}")
        fmap = {f.name: f for f in dataclasses.fields(obj)}
        if name not in fmap:
            raise ValueError(f"parameter {path!r}: no field {name!r}; expected one of {sorted(fmap)}")
        meta = fmap[name].metadata
        obj = getattr(obj, name)
    if isinstance(obj, bool) or not isinstance(obj, float):
        raise ValueError(f"parameter {path!r}: expected a float field, got {type(obj).__name__} {obj!r}")
    lo, hi = bounds or (meta.get("low"), meta.get("high"))
    if lo is None or hi is None:
        raise ValueError(f"parameter {path!r}: no plausible range known; pass bounds=(low, high)")
    return Knob(path, float(lo), float(hi), str(meta.get("unit", "")))
