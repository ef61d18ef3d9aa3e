"""The test cases (:class:`Case`, the expected answers :class:`Expected`): the table :func:`cases` and
:func:`by_name`."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import pandas as pd

from awd_sim.conventions import data_dir
from awd_sim.params import Scenario, Vehicle, load_scenario, load_vehicle, with_effect
from awd_sim.workbench.testset.manoeuvres import (
    accelerate_brake,
    coast_down,
    pressure_steps,
    step_steer,
    tip_in,
)
from awd_sim.workbench.testset.truth import (
    _off,
    _set,
)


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


def by_name(name: str, short: bool = False, seed_base: int = 100) -> Case:
    for c in cases(short, seed_base):
        if c.name == name:
            return c
    raise KeyError(f"no test case {name!r}; the set has {[c.name for c in cases(short)]}")
