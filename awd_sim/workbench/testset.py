"""A diagnosis test set without the inverse crime: the truth differs from the model in ways no hypothesis covers.

Every case has a *model* (what the user has: a reference vehicle with something missing or wrong) and a *truth*
(what the proving ground measured). The truth is built from the model's reference vehicle by

1. the hidden change the case is about (an effect the model lacks, a base parameter the model has wrong, two
   of those, or a change outside every hypothesis);
2. a **truth-model variant** that no hypothesis can express (drawn per case from ``numpy.random.default_rng``
   of the case seed): another lateral tyre curve (``Tire.shape_factor_lateral`` U(1.25, 1.45),
   ``curvature_factor_lateral`` U(-0.3, 0.5)), degressive cornering stiffness
   (``cornering_stiffness_load_sensitivity`` U(0.15, 0.25)), pitch and roll lags of the load transfer
   (``Body.pitch_time_constant``, ``roll_time_constant`` U(0.05, 0.1) s), and the mass off by U(-3, +3) %;
   these tyre/body parameters are excluded from the hypotheses (:mod:`awd_sim.workbench.hypotheses`);
3. a finer solver: the truth runs at the scenario's steps / :data:`REFINE` (1 ms / 0.25 ms for the ICE
   scenarios), the diagnosed model at the defaults (10 ms / 2.5 ms);
4. imperfect sensors (:class:`awd_sim.workbench.generator.SensorModel`): noise, mixed rates, a per-signal scale
   error N(0, 1.5 %), biases (noise-ratio and absolute per unit), a log time offset U(10, 40) ms, dropouts.

Manoeuvres: acceleration (4WD, 2WD), roll-away (throttle step after 3 s released), slalom (normal, limit,
low-speed), AWD pressure steps (2WD run, bench command sequence), and replays of generated input tables:
tip-in at a rolling start, step steer at 20 m/s, coast-down from 30 m/s, and a front-drive run that brakes, drives
and brakes again (the CG height's manoeuvre).

Which cases can be found at all is decided by an oracle that knows the change (:func:`signature`: the true model
fits the log significantly better than the starting model); a case whose change the log does not carry is right
when nothing is claimed. Physics that one log cannot separate (``Case.alike``, with the reason) makes an ambiguous
verdict naming both right as well.

:func:`cases` lists the cases (``short=True``: shorter logs for CI); :func:`make_case` generates one
(truth table, measurement, generator record). Expected answers are in :class:`Expected` (hypothesis name as
in :mod:`awd_sim.workbench.hypotheses`, the fitted parameter's path, the true value in SI).
"""

from __future__ import annotations

import dataclasses
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import pandas as pd

from awd_sim.conventions import data_dir
from awd_sim.params import Scenario, Vehicle, load_scenario, load_vehicle, with_effect
from awd_sim.workbench.generator import DEFAULT_NOISE_BY_UNIT, Generated, SensorModel, generate
from awd_sim.workbench.measurement import Measurement, measurement_from_table

__all__ = [
    "REFINE",
    "Expected",
    "Case",
    "cases",
    "make_case",
    "truth_variant",
    "step_steer",
    "tip_in",
    "coast_down",
    "accelerate_brake",
    "campaign_logs",
]

REFINE = 10
#: absolute sensor bias standard deviation per unit (on top of the generator's noise-ratio bias)
BIAS_BY_UNIT = {"m/s": 0.03, "m/s^2": 0.05, "rad/s": 0.002, "rad": 0.002, "m": 0.1, "Pa": 2.0e4, "1": 0.002}
SCALE_SD = 0.015


@dataclass(frozen=True)
class Expected:
    """The answer a diagnosis should give: hypothesis ``name``, fitted ``parameter`` path, its ``value`` (SI)."""

    name: str
    parameter: str
    value: float


@dataclass(frozen=True)
class Case:
    """One test case (module doc). ``category``: missing | parameter | two | foreign | control."""

    name: str
    category: str
    truth_text: str
    model: Vehicle
    truth: Vehicle
    scenario: Scenario
    seed: int
    expected: tuple[Expected, ...] = ()
    inputs: pd.DataFrame | None = field(default=None, compare=False)
    gen_kwargs: dict = field(default_factory=dict, compare=False)
    #: hypotheses this log cannot separate from the hidden change, by physics (``alike_why``): an ambiguous verdict
    #: that names the expected one and one of these is right
    alike: tuple[str, ...] = ()
    alike_why: str = ""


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


# -- manoeuvres ------------------------------------------------------------------------------------------------


def _replay(name: str, duration: float, v0: float, awd: str = "4wd", throttle0: float = 0.1) -> Scenario:
    return Scenario(
        name=name, kind="replay", duration=duration, awd_mode=awd, initial_speed=v0, initial_throttle=throttle0,
        replay_longitudinal="inputs", replay_file="<generated>",
    )  # fmt: skip


def _table(t: np.ndarray, throttle: np.ndarray, steer: np.ndarray, brake: np.ndarray | None = None) -> pd.DataFrame:
    z = np.zeros_like(t)
    return pd.DataFrame(
        {"t": t, "throttle": throttle, "brake": z if brake is None else brake, "steer": steer, "awd_pressure_cmd": z}
    )


def step_steer(duration: float = 8.0, v0: float = 20.0, delta: float = 0.03, t_step: float = 2.0):
    """Step steer (0.15 s ramp to ``delta`` rad at ``t_step``) at a rolling start, throttle held at 0.25."""
    t = np.arange(0.0, duration + 1e-9, 0.01)
    steer = delta * np.clip((t - t_step) / 0.15, 0.0, 1.0)
    return _replay("step_steer", duration, v0, throttle0=0.25), _table(t, np.full_like(t, 0.25), steer)


def tip_in(duration: float = 8.0, v0: float = 8.0, t_step: float = 1.5):
    """Throttle 0.1 -> 0.8 in 0.1 s at ``t_step`` from a rolling start at ``v0`` (driveline shuffle)."""
    t = np.arange(0.0, duration + 1e-9, 0.01)
    thr = 0.1 + 0.7 * np.clip((t - t_step) / 0.1, 0.0, 1.0)
    return _replay("tip_in", duration, v0, throttle0=0.1), _table(t, thr, np.zeros_like(t))


def coast_down(duration: float = 20.0, v0: float = 30.0):
    """Throttle released at ``v0``: the car coasts (drag, rolling resistance, engine braking)."""
    t = np.arange(0.0, duration + 1e-9, 0.01)
    return _replay("coast_down", duration, v0, throttle0=0.0), _table(t, np.zeros_like(t), np.zeros_like(t))


def _pulses(t: np.ndarray, pulses: tuple[tuple[float, float, float], ...], ramp_s: float = 0.2) -> np.ndarray:
    """A pedal of ``(t_on, t_off, level)`` pulses with ``ramp_s`` ramps [0-1]."""
    out = np.zeros_like(t)
    for t_on, t_off, level in pulses:
        out += level * (np.clip((t - t_on) / ramp_s, 0.0, 1.0) - np.clip((t - t_off) / ramp_s, 0.0, 1.0))
    return out


def accelerate_brake(
    duration: float = 8.5,
    v0: float = 12.0,
    throttle: tuple = ((2.0, 5.5, 1.0),),
    brake: tuple = ((0.5, 1.5, 0.52), (6.0, 8.0, 0.52)),
):
    """Front-drive (2WD) rolling start at ``v0``: brake pulses (about -0.6 g) around a full-throttle pulse (about
    +0.3 g), each ``(t_on, t_off, level)`` with 0.2 s ramps. The front axle carries m (g l_r -+ a h) / L: the
    height's share changes sign between driving and braking while the static split's does not, and the open
    coupling lets each braked axle slip as its own load says."""
    t = np.arange(0.0, duration + 1e-9, 0.01)
    thr, brk = _pulses(t, throttle), _pulses(t, brake)
    return _replay("accelerate_brake", duration, v0, awd="2wd", throttle0=0.0), _table(t, thr, np.zeros_like(t), brk)


def pressure_steps(t: np.ndarray) -> np.ndarray:
    """A test-bench AWD pressure command sequence [Pa] (2WD run: the coupling slips at every step)."""
    return np.select([t < 1.5, t < 3.0, t < 4.5, t < 6.0], [0.0, 2e6, 0.6e6, 3e6], 1e6)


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


def cases(short: bool = False, seed_base: int = 100) -> list[Case]:
    """The test set (module doc); ``short``: CI lengths (about 60 % of the bench durations). ``seed_base``: the
    first case's seed (the others follow in order); another base draws every case's truth variant, mass and
    sensors afresh: a replication on truths nobody tuned the diagnosis on."""
    P = data_dir("params")
    ice = load_vehicle(P / "ice_suv.yaml")
    f = 0.6 if short else 1.0
    acc4 = replace(load_scenario(P / "scenarios" / "ice_acceleration_4wd.yaml"), duration=round(20.0 * f, 1))
    acc2 = replace(load_scenario(P / "scenarios" / "ice_acceleration_2wd.yaml"), duration=round(12.0 * f, 1))
    roll = replace(acc4, step_time=3.0, duration=round(12.0 * f, 1))
    slalom = replace(load_scenario(P / "scenarios" / "ice_slalom_4wd.yaml"), duration=round(12.0 * f, 1))
    limit = replace(slalom, steer_amplitude=0.08)
    low = replace(slalom, initial_speed=6.0, target_speed=6.0, steer_amplitude=0.15, steer_period=1.2)
    psteps = replace(acc2, duration=8.0)
    ss_sc, ss_in = step_steer(duration=round(10.0 * f, 1))
    ti_sc, ti_in = tip_in(duration=round(10.0 * f, 1))
    cd_sc, cd_in = coast_down(duration=round(20.0 * f, 1))
    ab_sc, ab_in = accelerate_brake()
    ps = {"pressure_profile": pressure_steps}

    def E(name: str, parameter: str, value: float) -> Expected:
        return Expected(name, parameter, value)

    def eff(e: str, p: str, v: float) -> Expected:
        return E(e, f"effects.{e}.{p}", v)

    out: list[Case] = []

    def add(name, cat, text, model, truth, sc, exp=(), inputs=None, kw=None, alike=(), why=""):
        seed = seed_base + len(out)
        out.append(Case(name, cat, text, model, truth, sc, seed, tuple(exp), inputs, dict(kw or {}), alike, why))

    cd = ice.value("aero_drag", "drag_coefficient")
    # missing effects: off in the model, on (at the reference file's or a stated value) in the truth
    add(
        "aero_drag/accel",
        "missing",
        "aero drag Cd 0.36, model has none",
        _off(ice, "aero_drag"),
        ice,
        acc4,
        [eff("aero_drag", "drag_coefficient", cd)],
    )
    add(
        "aero_drag/coast",
        "missing",
        "aero drag Cd 0.36, model has none",
        _off(ice, "aero_drag"),
        ice,
        cd_sc,
        [eff("aero_drag", "drag_coefficient", cd)],
        cd_in,
    )
    add(
        "rolling_resistance/coast",
        "missing",
        "rolling resistance f 0.012, model has none",
        _off(ice, "rolling_resistance"),
        ice,
        cd_sc,
        [eff("rolling_resistance", "coefficient", 0.012)],
        cd_in,
        alike=("road_grade",),
        why="on a flat coast-down that never stops both are a constant force proportional to the mass",
    )
    add(
        "road_grade/roll-away",
        "missing",
        "downhill grade -0.03 rad",
        ice,
        with_effect(ice, "road_grade", True, grade_angle=-0.03),
        roll,
        [eff("road_grade", "grade_angle", -0.03)],
    )
    add(
        "hydraulic_lag/pressure-steps",
        "missing",
        "coupling lag tau 0.12 s, dead time 0.03 s",
        _off(ice, "hydraulic_lag"),
        with_effect(ice, "hydraulic_lag", True, time_constant=0.12, dead_time=0.03),
        psteps,
        [eff("hydraulic_lag", "time_constant", 0.12)],
        kw=ps,
    )
    add(
        "clutch_return_spring/pressure-steps",
        "missing",
        "return spring 3000 N",
        _off(ice, "clutch_return_spring"),
        with_effect(ice, "clutch_return_spring", True, preload_force=3000.0),
        psteps,
        [eff("clutch_return_spring", "preload_force", 3000.0)],
        kw=ps,
    )
    add(
        "tire_relaxation/low-speed-slalom",
        "missing",
        "lateral relaxation length 0.8 m",
        _off(ice, "tire_relaxation"),
        with_effect(ice, "tire_relaxation", True, relaxation_length_long=0.25, relaxation_length_lat=0.8),
        low,
        [eff("tire_relaxation", "relaxation_length_lat", 0.8)],
    )
    add(
        "tire_lateral_saturation/limit-slalom",
        "missing",
        "lateral friction limit (scale 1.0), model linear",
        _off(ice, "tire_lateral_saturation"),
        ice,
        limit,
        [eff("tire_lateral_saturation", "lateral_friction_scale", 1.0)],
    )
    add(
        "driveline_compliance/tip-in",
        "missing",
        "half-shaft stiffness 8000 N m/rad, damping 60",
        ice,
        with_effect(ice, "driveline_compliance", True, stiffness=8000.0, damping=60.0),
        ti_sc,
        [eff("driveline_compliance", "stiffness", 8000.0)],
        ti_in,
    )
    add(
        "shift_dynamics/accel",
        "missing",
        "shifts of 0.5 s with 60 % torque dip",
        _off(ice, "shift_dynamics"),
        with_effect(ice, "shift_dynamics", True, shift_time=0.5, torque_dip=0.6),
        acc4,
        [eff("shift_dynamics", "shift_time", 0.5)],
    )
    add(
        "torque_converter/accel",
        "missing",
        "torque converter (capacity 1.0), model rigidly coupled",
        _off(ice, "torque_converter"),
        ice,
        acc4,
        [eff("torque_converter", "capacity_scale", 1.0)],
    )
    add(
        "load_transfer/accel-2wd",
        "missing",
        "dynamic axle loads, model static",
        _off(ice, "load_transfer"),
        ice,
        acc2,
        [E("load_transfer", "", float("nan"))],
        alike=("tire.peak_friction",),
        why="a traction-limited front-drive launch transmits F = mu F_z0 / (1 + mu h / L) either way",
    )
    add(
        "tire_slip/accel-2wd",
        "missing",
        "nonlinear slip curve with the friction limit, model linear",
        _off(ice, "tire_slip"),
        ice,
        acc2,
        [E("tire_slip", "", float("nan"))],
    )
    # base parameters wrong in the model (the truth has the reference file's value)
    cr, cf, h, m = (
        ice.tire.cornering_stiffness_rear,
        ice.tire.cornering_stiffness_front,
        ice.body.cg_height,
        ice.body.mass,
    )
    add(
        "cornering_stiffness_rear+25%/step-steer",
        "parameter",
        "model C_r 25 % too high",
        _set(ice, "tire.cornering_stiffness_rear", 1.25 * cr),
        ice,
        ss_sc,
        [E("tire.cornering_stiffness_rear", "tire.cornering_stiffness_rear", cr)],
        ss_in,
    )
    add(
        "cornering_stiffness_front-25%/slalom",
        "parameter",
        "model C_f 25 % too low",
        _set(ice, "tire.cornering_stiffness_front", 0.75 * cf),
        ice,
        slalom,
        [E("tire.cornering_stiffness_front", "tire.cornering_stiffness_front", cf)],
    )
    add(
        "cg_height+20%/accel-2wd",
        "parameter",
        "model CG height 20 % too high",
        _set(ice, "body.cg_height", 1.2 * h),
        ice,
        acc2,
        [E("body.cg_height", "body.cg_height", h)],
        alike=("tire.peak_friction",),
        why="a traction-limited front-drive launch transmits F = mu F_z0 / (1 + mu h / L): h and mu trade",
    )
    add(
        "mass+8%/accel",
        "parameter",
        "model mass 8 % too high",
        _set(ice, "body.mass", 1.08 * m),
        ice,
        acc4,
        [E("body.mass", "body.mass", m)],
    )  # the value is replaced by the truth variant's mass in make_case
    # two effects at once
    add(
        "aero_drag+shift_dynamics/accel",
        "two",
        "no aero drag and instantaneous shifts in the model",
        _off(ice, "aero_drag", "shift_dynamics"),
        with_effect(ice, "shift_dynamics", True, shift_time=0.5, torque_dip=0.6),
        acc4,
        [eff("aero_drag", "drag_coefficient", cd), eff("shift_dynamics", "shift_time", 0.5)],
    )
    add(
        "hydraulic_lag+return_spring/pressure-steps",
        "two",
        "no coupling lag and no return spring in the model",
        _off(ice, "hydraulic_lag", "clutch_return_spring"),
        with_effect(
            with_effect(ice, "hydraulic_lag", True, time_constant=0.12, dead_time=0.03),
            "clutch_return_spring",
            True,
            preload_force=3000.0,
        ),
        psteps,
        [eff("hydraulic_lag", "time_constant", 0.12), eff("clutch_return_spring", "preload_force", 3000.0)],
        kw=ps,
    )
    # outside every hypothesis: a progressive steering ratio (road wheels turn delta (1 + 120 delta^2))
    add(
        "steering-nonlinearity/limit-slalom",
        "foreign",
        "road wheels turn delta (1 + 120 delta^2), log records delta",
        ice,
        ice,
        limit,
        kw={"steer_nonlinearity": 120.0},
    )
    # nothing wrong
    add("control/accel", "control", "nothing wrong (truth variant, finer steps, sensors only)", ice, ice, acc4)
    add("control/slalom", "control", "nothing wrong (truth variant, finer steps, sensors only)", ice, ice, slalom)
    # added 2026-12-16 (after the cases above, whose seeds stay): the catalogue on more manoeuvres; every case
    # tried is kept, found or not
    ss6_sc, ss6_in = step_steer(duration=round(10.0 * f, 1), delta=0.06)
    kd_sc, kd_in = tip_in(duration=round(10.0 * f, 1), v0=16.0)  # a kickdown, the lock-up closes again
    add(
        "torque_converter/tip-in",
        "missing",
        "torque converter (capacity 1.0), model rigidly coupled",
        _off(ice, "torque_converter"),
        ice,
        ti_sc,
        [eff("torque_converter", "capacity_scale", 1.0)],
        ti_in,
    )
    add(
        "tire_lateral_saturation/step-steer",
        "missing",
        "lateral friction limit (scale 1.0), model linear",
        _off(ice, "tire_lateral_saturation"),
        ice,
        ss6_sc,
        [eff("tire_lateral_saturation", "lateral_friction_scale", 1.0)],
        ss6_in,
    )
    add(
        "tire_relaxation/step-steer",
        "missing",
        "lateral relaxation length 0.8 m",
        _off(ice, "tire_relaxation"),
        with_effect(ice, "tire_relaxation", True, relaxation_length_long=0.25, relaxation_length_lat=0.8),
        ss_sc,
        [eff("tire_relaxation", "relaxation_length_lat", 0.8)],
        ss_in,
    )
    add(
        "hydraulic_lag/accel-4wd",
        "missing",
        "coupling lag tau 0.12 s, dead time 0.03 s",
        _off(ice, "hydraulic_lag"),
        with_effect(ice, "hydraulic_lag", True, time_constant=0.12, dead_time=0.03),
        acc4,
        [eff("hydraulic_lag", "time_constant", 0.12)],
    )
    add(
        "shift_dynamics/tip-in",
        "missing",
        "shifts of 0.5 s with 60 % torque dip",
        _off(ice, "shift_dynamics"),
        with_effect(ice, "shift_dynamics", True, shift_time=0.5, torque_dip=0.6),
        kd_sc,
        [eff("shift_dynamics", "shift_time", 0.5)],
        kd_in,
    )
    add(
        "aero_drag/step-steer",
        "missing",
        "aero drag Cd 0.36, model has none",
        _off(ice, "aero_drag"),
        ice,
        ss_sc,
        [eff("aero_drag", "drag_coefficient", cd)],
        ss_in,
        alike=("rolling_resistance",),
        why="at a nearly constant speed drag is a constant force, as rolling resistance is",
    )
    add(
        "driveline_compliance/tip-in-kickdown",
        "missing",
        "half-shaft stiffness 8000 N m/rad, damping 60",
        ice,
        with_effect(ice, "driveline_compliance", True, stiffness=8000.0, damping=60.0),
        kd_sc,
        [eff("driveline_compliance", "stiffness", 8000.0)],
        kd_in,
    )
    add(
        "load_transfer/accel-4wd",
        "missing",
        "dynamic axle loads, model static",
        _off(ice, "load_transfer"),
        ice,
        acc4,
        [E("load_transfer", "", float("nan"))],
    )
    add(
        "tire_slip/accel-4wd",
        "missing",
        "nonlinear slip curve with the friction limit, model linear",
        _off(ice, "tire_slip"),
        ice,
        acc4,
        [E("tire_slip", "", float("nan"))],
    )
    add(
        "clutch_return_spring/accel-4wd",
        "missing",
        "return spring 3000 N",
        _off(ice, "clutch_return_spring"),
        with_effect(ice, "clutch_return_spring", True, preload_force=3000.0),
        acc4,
        [eff("clutch_return_spring", "preload_force", 3000.0)],
    )
    add(
        "cg_height+20%/accel-4wd",
        "parameter",
        "model CG height 20 % too high",
        _set(ice, "body.cg_height", 1.2 * h),
        ice,
        acc4,
        [E("body.cg_height", "body.cg_height", h)],
    )
    add(
        "cg_height+20%/accel-brake",
        "parameter",
        "model CG height 20 % too high",
        _set(ice, "body.cg_height", 1.2 * h),
        ice,
        ab_sc,
        [E("body.cg_height", "body.cg_height", h)],
        ab_in,
    )
    return out  # fmt: skip


@dataclass
class MadeCase:
    """A generated case: the truth vehicle as run (variant applied), its table, the measurement."""

    case: Case
    truth_vehicle: Vehicle
    variant: dict[str, float]
    generated: Generated
    measurement: Measurement
    expected: tuple[Expected, ...]


def make_case(case: Case, refine: int = REFINE) -> MadeCase:
    """Generate ``case`` (module doc): truth vehicle with its variant at refined steps, seen by its sensors."""
    truth, variant = truth_variant(case.truth, case.seed)
    expected = tuple(
        dataclasses.replace(e, value=truth.body.mass) if e.parameter == "body.mass" else e for e in case.expected
    )
    g = generate(truth, case.scenario, sensors_for(case.seed), refine=refine, inputs=case.inputs, **case.gen_kwargs)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        meas = measurement_from_table(g.measured, case.name)
    return MadeCase(case, truth, variant, g, meas, expected)


def by_name(name: str, short: bool = False, seed_base: int = 100) -> Case:
    for c in cases(short, seed_base):
        if c.name == name:
            return c
    raise KeyError(f"no test case {name!r}; the set has {[c.name for c in cases(short)]}")


Maker = Callable[[Case], MadeCase]


def true_model(made: MadeCase) -> Vehicle:
    """The model with the hidden change at its true values (what 'the true parameters achieve'): the case's truth
    vehicle before the truth-model variant, with the variant's mass only where the mass is the hidden change."""
    v = made.case.truth
    if any(e.parameter == "body.mass" for e in made.expected):
        v = replace(v, body=replace(v.body, mass=made.truth_vehicle.body.mass))
    return v


#: a signal counts as excited when the std of its true trace is at least this many sensor-noise sigmas
EXCITED_SIGMAS = 10.0
MOTION = ("vx", "ax", "ay", "yaw_rate")


def excited(truth: pd.DataFrame, signal: str) -> bool:
    from awd_sim.conventions import conventions

    sigma = DEFAULT_NOISE_BY_UNIT.get(conventions().signals[signal].unit, 0.0)
    return signal in truth.columns and float(np.std(truth[signal].to_numpy())) >= EXCITED_SIGMAS * max(sigma, 1e-12)


@dataclass
class Score:
    """How a diagnosis (or a loop of them) did on one case (see :func:`score`)."""

    name: str
    category: str
    verdicts: list[str]
    named: list[str]
    statements: list[str]
    right: bool
    values: dict[str, tuple[float, float, float, float]]  # parameter -> (fitted, low95, high95, true)
    covered: dict[str, bool]
    within15: dict[str, bool]
    nrmse: dict[str, tuple[float, float, float]]  # signal -> (before, after, true model), against the truth
    r_after: dict[str, float]
    wall_s: float
    n_sims: int
    #: parameter -> the interval's parts (diagnosis.HypothesisResult.interval_parts)
    interval_parts: dict[str, dict[str, float]] = field(default_factory=dict)
    #: missing/parameter cases: whether the log carries the hidden change's signature, and the criterion gain of
    #: the true model over the starting one (:func:`signature`)
    detectable: bool | None = None
    signature_gain: float = float("nan")
    #: the first round's ambiguous set (empty unless that verdict was ambiguous)
    ambiguous: list[str] = field(default_factory=list)
    #: missing/parameter cases: the first round confident on an expected hypothesis
    found: bool = False
    #: the case's hypotheses alike by physics (:attr:`Case.alike`)
    alike: tuple[str, ...] = ()
    #: r of the same signals as ``r_after`` for the true model (:func:`true_model`) against the log
    r_true: dict[str, float] = field(default_factory=dict)
    #: the first round's criterion gap between the second-best hypothesis and the best
    gap: float = float("nan")

    def coverage(self, kind: str = "total") -> dict[str, tuple[bool, float]]:
        """Per parameter with a known truth: (the truth inside the 95 % interval, relative half-width |half / true|).

        ``kind``: "total" (the reported interval), "statistical" (1.96 statistical_sd, offset profiled, no
        model-form part) or "offset-fixed" (1.96 statistical_sd_offset_fixed: the intervals before 2026-12)."""
        out = {}
        for k, (x, lo, hi, true) in self.values.items():
            if not np.isfinite(true):
                continue
            if kind == "total":
                half, ok = 0.5 * (hi - lo), lo <= true <= hi
            else:
                part = self.interval_parts.get(k, {})
                sd = part.get("statistical_sd" if kind == "statistical" else "statistical_sd_offset_fixed", np.nan)
                half = 1.96 * sd
                ok = abs(x - true) <= half
            out[k] = (bool(ok), float(half / abs(true)) if true != 0 else float("inf"))
        return out

    def row(self) -> str:
        vals = "; ".join(
            f"{k.split('.')[-1]} {v[0]:.4g} [{v[1]:.4g}, {v[2]:.4g}] true {v[3]:.4g}" for k, v in self.values.items()
        )
        nr = "; ".join(f"{s} {a:.4f}/{b:.4f}/{c:.4f}" for s, (a, b, c) in list(self.nrmse.items())[:3])
        sig = "-" if self.detectable is None else f"{'yes' if self.detectable else 'no'} ({self.signature_gain:.0f})"
        return (
            f"| {self.name} | {sig} | {'/'.join(self.verdicts)} | {', '.join(self.named) or '-'} | "
            f"{'yes' if self.right else 'NO'} | {vals or '-'} | {nr or '-'} | {self.wall_s:.0f} |"
        )


def _names_any(names: list[str], wanted) -> bool:
    """Whether ``names`` (hypothesis names) contain one of ``wanted`` or a parameter of it ("rolling_resistance"
    is named by "rolling_resistance.coefficient" when the model has the effect on)."""
    return any(n == w or n.startswith(w + ".") for n in names for w in wanted)


def signature(made: MadeCase, processes: int | None = 2) -> tuple[bool, float]:
    """Whether the log carries the hidden change's signature, judged by an oracle that knows the change: the
    starting model is not consistent with the log, and the true model (:func:`true_model`) fits it better by at
    least ``verdict.DELTA_SIGNIFICANT`` in the information criterion, N_eff ln(Q_start / Q_true) (Q the mean squared
    residual in floor units, both with the diagnosis' nuisance terms: ``diagnose`` without hypotheses). Returns
    (detectable, the criterion gain). A change the log does not carry cannot be found; claiming nothing is right."""
    from awd_sim.workbench import verdict as V
    from awd_sim.workbench.diagnosis import diagnose

    start = diagnose(made.measurement, made.case.model, effects=[], processes=processes)
    true = diagnose(made.measurement, true_model(made), effects=[], processes=processes)
    q0, q1 = start.floor["baseline_ratio"], true.floor["baseline_ratio"]
    gain = float(start.floor["n_eff_baseline"] * np.log(q0 / q1)) if q0 > 0 and q1 > 0 else float("nan")
    return start.verdict != "consistent" and gain >= V.DELTA_SIGNIFICANT, gain


def score(made: MadeCase, rounds: int = 1, processes: int | None = 2) -> Score:
    """Diagnose ``made`` (and apply/re-diagnose up to ``rounds`` times while the verdict is confident), judge it.

    Right: missing/parameter -> confident on the expected hypothesis; where the log does not carry the change
    (:func:`signature`) also claiming nothing, and for a case with ``alike`` hypotheses also an ambiguous verdict
    that names the expected one and one of those; two -> every expected hypothesis named
    confidently within ``rounds``; foreign -> unexplained (or ambiguous, never confident); control -> consistent.
    NRMSE of the applied hypotheses' observables (present, excited) against the noise-free truth table: model,
    after the last applied round, and the true model (:func:`true_model`)."""
    import time

    from awd_sim.workbench.compare import compare
    from awd_sim.workbench.diagnosis import apply, diagnose
    from awd_sim.workbench.openloop import simulate_open_loop

    case, meas, truth = made.case, made.measurement, made.generated.truth
    veh = case.model
    verdicts, named, statements, values, obs, parts = [], [], [], {}, [], {}
    n_sims, t0 = 0, time.perf_counter()
    ambiguous: list[str] = []
    gap = float("nan")
    for k in range(rounds):
        d = diagnose(meas, veh, processes=processes)
        n_sims += d.n_simulations
        verdicts.append(d.verdict)
        if k == 0 and len(d.effects) > 1:
            gap = d.effects[1].bic - d.effects[0].bic
        if d.verdict == "ambiguous":
            named.append("{" + ",".join(d.ambiguous) + "}")
            ambiguous = list(d.ambiguous) if k == 0 else ambiguous
        if d.verdict != "confident":
            break
        b = d.best
        named.append(b.name)
        if d.pair.get("applied"):  # the best and a partner fitted together, both applied
            named += [n for n in d.pair["names"] if n != b.name]
        statements.append(b.statement())
        obs += [s for s in b.hypothesis.observables if s not in obs]
        if d.pair.get("applied"):  # what was applied: the pair's values and intervals, not the best alone's
            for path, x in d.pair["values"].items():
                lo, hi = d.pair.get("intervals", {}).get(path, (float("nan"), float("nan")))
                values[path] = (x, lo, hi, float("nan"))
                parts[path] = dict(d.pair.get("interval_parts", {}).get(path, {}))
        else:
            for p in b.hypothesis.params[:1]:
                lo, hi = b.interval.get(p.short, (float("nan"), float("nan")))
                values[p.path] = (b.values[p.short], lo, hi, float("nan"))
                parts[p.path] = dict(b.interval_parts.get(p.short, {}))
        veh = apply(d, veh)
    wall = time.perf_counter() - t0
    exp = {e.name: e for e in made.expected}
    for path, (x, lo, hi, _) in list(values.items()):
        e = next((e for e in made.expected if e.parameter == path), None)
        values[path] = (x, lo, hi, e.value if e else float("nan"))
    covered = {k: bool(v[1] <= v[3] <= v[2]) for k, v in values.items() if np.isfinite(v[3])}
    within = {k: bool(abs(v[0] - v[3]) <= 0.15 * abs(v[3])) for k, v in values.items() if np.isfinite(v[3])}
    cat = case.category
    detectable, gain = signature(made, processes) if cat in ("missing", "parameter") else (None, float("nan"))
    found = cat in ("missing", "parameter") and bool(named) and verdicts[0] == "confident" and named[0] in exp
    if cat in ("missing", "parameter"):
        if not detectable:  # the log does not carry it: right is not to claim anything else
            right = found or "confident" not in verdicts
        elif case.alike:  # physics the log cannot separate from something else: naming the set is right too
            right = found or (_names_any(ambiguous, exp) and _names_any(ambiguous, case.alike))
        else:
            right = found
    elif cat == "two":
        right = set(exp) <= set(named)
    elif cat == "foreign":
        right = "confident" not in verdicts
    else:
        right = verdicts[0] == "consistent"
    nrmse: dict[str, tuple[float, float, float]] = {}
    r_after: dict[str, float] = {}
    r_true: dict[str, float] = {}
    if named and veh is not case.model:
        sigs = [s for s in obs if s in truth.columns and s in meas.table.columns and excited(truth, s)]
        before = compare(truth, simulate_open_loop(meas, case.model))
        after_sim = simulate_open_loop(meas, veh)
        after = compare(truth, after_sim)
        true_sim = simulate_open_loop(meas, true_model(made))
        true = compare(truth, true_sim)
        for s in sigs:
            if s in before.signals and s in after.signals and s in true.signals:
                nrmse[s] = tuple(x.signals[s].metrics.nrmse for x in (before, after, true))  # type: ignore[assignment]
        am = compare(meas, after_sim, time_offset="auto")
        r_after = {s: am.signals[s].metrics.r for s in MOTION if s in am.signals and excited(truth, s)}
        tm = compare(meas, true_sim, time_offset="auto")
        r_true = {s: tm.signals[s].metrics.r for s in r_after if s in tm.signals}
    return Score(case.name, cat, verdicts, named, statements, right, values, covered, within, nrmse, r_after, wall,
                 n_sims, parts, detectable, gain, ambiguous, found, case.alike, r_true, gap)  # fmt: skip


#: the campaign car's truth-model variant seed (campaign_logs); its logs' sensors are seeded from it + 1 on
CAMPAIGN_SEED = 100


def _campaign_replay(k: int, duration: float) -> tuple[Scenario, pd.DataFrame]:
    """The k-th replay of :func:`campaign_logs`, ``duration`` [s] long."""
    if k % 4 == 0:
        return tip_in(duration=duration, v0=8.0)
    if k % 4 == 1:
        return step_steer(duration=duration)
    if k % 4 == 2:
        return coast_down(duration=duration)
    return tip_in(duration=duration, v0=14.0, t_step=2.0)


def campaign_logs(out: str | Path, n: int, duration: float = 6.0) -> tuple[list[Path], Path]:
    """A campaign of one car (bench/bench_campaign.py, tests): ``n`` logs of ``duration`` [s] as ``<out>/log_KK.csv``,
    each with a sidecar stating a flat track (grade_angle 0); (the logs, the model's vehicle file). The car: the ICE
    SUV with the truth-model variant of :data:`CAMPAIGN_SEED` at :data:`REFINE`; each log its own sensors
    (:func:`sensors_for`); the model lacks its aero drag. The replays cycle through tip-in at 8 m/s, step steer
    at 20 m/s, coast-down from 30 m/s and tip-in at 14 m/s."""
    from awd_sim.params import save_vehicle
    from awd_sim.table import save_csv

    ice = load_vehicle(data_dir("params") / "ice_suv.yaml")
    truth, _ = truth_variant(ice, CAMPAIGN_SEED)
    model = _off(ice, "aero_drag")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for k in range(n):
        sc, inputs = _campaign_replay(k, duration)
        sc = dataclasses.replace(sc, name=f"log_{k:02d}")
        g = generate(truth, sc, sensors_for(CAMPAIGN_SEED + 1 + k), refine=REFINE, inputs=inputs)
        p = save_csv(g.measured, out / f"log_{k:02d}.csv")
        (out / f"log_{k:02d}.conditions.yaml").write_text("conditions:\n  grade_angle: 0.0\n")
        paths.append(p)
    return paths, save_vehicle(model, out / "model.vehicle.yaml")
