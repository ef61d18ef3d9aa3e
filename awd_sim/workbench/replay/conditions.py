"""Test conditions of a log: what the road and the load were, given with the log, never by editing the vehicle.

A proving-ground log is recorded on a surface, on a slope, with a payload, in air of some density. These are
properties of the *test*, not of the car: the vehicle file stays the car's, and the conditions travel with the log
in a sidecar ``<log stem>.conditions.yaml`` next to it (found automatically; ``--conditions FILE`` names another):

    conditions:
      road_friction: 0.4     # [1] peak tyre-road friction coefficient of the surface (sets tire.peak_friction)
      grade_angle: 0.03      # [rad] road slope, positive uphill (switches road_grade on at this angle)
      payload: 150.0         # [kg] added at the CG (body.mass + payload)
      air_density: 1.15      # [kg/m^3] (aero_drag.air_density)

Every key is optional; an unknown key or a value outside its range is an error naming the file and the key.
:func:`apply_conditions` gives the vehicle *for this log*; every workbench command replays that vehicle, and a
calibrated or diagnosed vehicle file is written without the conditions (they belong to the next log's sidecar).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, fields
from pathlib import Path

from awd_sim.params import ParamsError, Vehicle, with_effect
from awd_sim.workbench.estimators.hypotheses import set_value
from awd_sim.yamlfile import load_yaml

__all__ = [
    "Conditions",
    "load_conditions",
    "sidecar_for",
    "apply_conditions",
    "remove_conditions",
    "conditions_for_log",
]

#: key -> (unit, low, high)
RANGES = {
    "road_friction": ("1", 0.05, 1.5),
    "grade_angle": ("rad", -0.3, 0.3),
    "payload": ("kg", -500.0, 5000.0),
    "air_density": ("kg/m^3", 0.9, 1.5),
}


@dataclass(frozen=True)
class Conditions:
    """Test conditions of one log (module doc); None = not given (the vehicle file's value stands)."""

    road_friction: float | None = None
    grade_angle: float | None = None
    payload: float | None = None
    air_density: float | None = None
    source: str = ""

    def describe(self) -> str:
        given = []
        for f in fields(self):
            if f.name in RANGES and getattr(self, f.name) is not None:
                unit = RANGES[f.name][0]
                given.append(f"{f.name} {getattr(self, f.name):g}" + ("" if unit == "1" else f" {unit}"))
        return f"conditions ({self.source}): " + ", ".join(given) if given else ""


def sidecar_for(log: str | Path) -> Path:
    """``<log stem>.conditions.yaml`` beside a log file, or ``conditions.yaml`` inside a bag directory."""
    p = Path(log)
    return p / "conditions.yaml" if p.is_dir() else p.with_name(p.stem + ".conditions.yaml")


def load_conditions(path: str | Path) -> Conditions:
    """The ``conditions:`` mapping of ``path`` (module doc); ParamsError naming the file and the key."""
    doc = load_yaml(path, "a conditions YAML file", ParamsError)
    if not isinstance(doc, dict) or set(doc) != {"conditions"} or not isinstance(doc["conditions"], dict):
        raise ParamsError(f"{path}: expected one mapping 'conditions:' with keys {sorted(RANGES)}")
    out = {}
    for k, v in doc["conditions"].items():
        if k not in RANGES:
            raise ParamsError(f"{path}: key 'conditions.{k}': unknown condition; expected one of {sorted(RANGES)}")
        unit, lo, hi = RANGES[k]
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) or not lo <= v <= hi:
            raise ParamsError(f"{path}: key 'conditions.{k}': expected a number in [{lo}, {hi}] {unit}, got {v!r}")
        out[k] = float(v)
    return Conditions(**out, source=str(path))


def conditions_for_log(log: str | Path, explicit: str | Path | None = None) -> Conditions | None:
    """The conditions of ``log``: ``explicit`` if given, else its sidecar if it exists, else None."""
    if explicit is not None:
        return load_conditions(explicit)
    side = sidecar_for(log)
    return load_conditions(side) if side.is_file() else None


def apply_conditions(vehicle: Vehicle, cond: Conditions | None) -> Vehicle:
    """``vehicle`` as driven on this log: road friction, grade, payload and air density set from ``cond``."""
    if cond is None:
        return vehicle
    v = vehicle
    if cond.road_friction is not None:
        v = set_value(v, "tire.peak_friction", cond.road_friction)
    if cond.grade_angle is not None:
        v = with_effect(v, "road_grade", True, grade_angle=cond.grade_angle)
        v = dataclasses.replace(v, stated=(*v.stated, "road_grade"))  # surveyed: not a hypothesis on this log
    if cond.payload is not None:
        v = set_value(v, "body.mass", v.body.mass + cond.payload)
    if cond.air_density is not None:
        if not v.on("aero_drag"):
            raise ParamsError(f"{cond.source}: key 'conditions.air_density': the vehicle has aero_drag switched off")
        v = set_value(v, "effects.aero_drag.air_density", cond.air_density)
    return v


def remove_conditions(new: Vehicle, file_vehicle: Vehicle, cond: Conditions | None) -> Vehicle:
    """``new`` (a vehicle fitted on a log driven under ``cond``) as the car's file again: road friction, grade and
    air density back to ``file_vehicle``'s, the payload taken off the mass. A finding about one of these (a road
    friction fitted on a log with a given one) is kept as a change relative to the condition."""
    if cond is None:
        return new
    v = new
    if cond.road_friction is not None:
        ratio = new.tire.peak_friction / cond.road_friction
        v = set_value(v, "tire.peak_friction", file_vehicle.tire.peak_friction * ratio)
    if cond.grade_angle is not None:
        on = file_vehicle.on("road_grade")
        v = with_effect(v, "road_grade", on, **({"grade_angle": file_vehicle.value("road_grade", "grade_angle")}
                                                if on else {}))  # fmt: skip
    if cond.payload is not None:
        v = set_value(v, "body.mass", new.body.mass - cond.payload)
    if cond.air_density is not None:
        v = set_value(v, "effects.aero_drag.air_density", file_vehicle.value("aero_drag", "air_density"))
    return dataclasses.replace(v, stated=file_vehicle.stated)
