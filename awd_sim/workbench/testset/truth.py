"""How a case's truth and model are built: the truth-model variant, the sensors, an effect switched off or a
parameter set (module doc of :mod:`awd_sim.workbench.testset`, steps 2-4)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from awd_sim.params import Vehicle, with_effect
from awd_sim.workbench.generator import DEFAULT_NOISE_BY_UNIT, SensorModel

REFINE = 10


#: absolute sensor bias standard deviation per unit (on top of the generator's noise-ratio bias)
BIAS_BY_UNIT = {"m/s": 0.03, "m/s^2": 0.05, "rad/s": 0.002, "rad": 0.002, "m": 0.1, "Pa": 2.0e4, "1": 0.002}


SCALE_SD = 0.015


def _tire_body(veh: Vehicle, **changes: float) -> Vehicle:
    tire = {k: v for k, v in changes.items() if hasattr(veh.tire, k)}
    body = {k: v for k, v in changes.items() if hasattr(veh.body, k)}
    return replace(veh, tire=replace(veh.tire, **tire), body=replace(veh.body, **body))


def truth_variant(veh: Vehicle, seed: int) -> tuple[Vehicle, dict[str, float]]:
    """``veh`` with the truth-model variant of the module doc (step 2) and the values drawn."""
    rng = np.random.default_rng([seed, 7])
    d = {
        "shape_factor_lateral": float(rng.uniform(1.25, 1.45)),
        "curvature_factor_lateral": float(rng.uniform(-0.3, 0.5)),
        "cornering_stiffness_load_sensitivity": float(rng.uniform(0.15, 0.25)),
        "pitch_time_constant": float(rng.uniform(0.05, 0.1)),
        "roll_time_constant": float(rng.uniform(0.05, 0.1)),
    }
    mass_factor = float(1.0 + rng.uniform(-0.03, 0.03))
    out = _tire_body(veh, **d)
    out = replace(out, body=replace(out.body, mass=veh.body.mass * mass_factor))
    return out, {**d, "mass_factor": mass_factor}


def sensors_for(seed: int) -> SensorModel:
    """Sensor model of a case (module doc, step 4)."""
    rng = np.random.default_rng([seed, 11])
    return SensorModel(
        seed=seed,
        time_offset=round(float(rng.uniform(0.01, 0.04)), 4),
        scale_sd=SCALE_SD,
        bias_by_unit=dict(BIAS_BY_UNIT),
        dropouts_per_s=0.15,
        noise_by_unit=dict(DEFAULT_NOISE_BY_UNIT),
    )


def _off(veh: Vehicle, *names: str) -> Vehicle:
    """``veh`` with the effects switched off and their values reset to the catalogue defaults (a model that lacks
    an effect does not know its true parameters; a diagnosis starts from the defaults)."""
    from awd_sim.effects import effect

    for n in names:
        keep = KNOWN_EFFECT_PARAMS.get(n, ())
        veh = with_effect(veh, n, False, **{p.name: p.default for p in effect(n).params if p.name not in keep})
    return veh


#: parameters of a missing effect that a user knows anyway (geometry, air): kept from the file
KNOWN_EFFECT_PARAMS = {"aero_drag": ("frontal_area", "air_density")}


def _set(veh: Vehicle, path: str, value: float) -> Vehicle:
    group, name = path.split(".")
    return replace(veh, **{group: replace(getattr(veh, group), **{name: value})})
