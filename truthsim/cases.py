"""Test cases of the truth: manoeuvre programs, truth settings, model-file edits, expectations.

Each case: the truth runs the datasheet with ``truth_edits`` (raw dotted paths) and ``extras``;
the vehicle file UNDER TEST is the datasheet with ``model_edits``.  ``expected`` lists the truth
values of the parameters the model file gets wrong or lacks.  Programs take a time scale ``ts``
(1.0 nominal, 0.6 with --short) so that the events stay inside the shortened window.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

BAR = 1e5
OFF = {"enabled": False}


# ---------------------------------------------------------------------------- program helpers
class SpeedHold:
    """Driver PI on vx (the truth's driver; the log carries the resulting throttle/brake)."""

    def __init__(self, v_target, ff=0.15, kp=0.25, ki=0.08):
        self.v_target, self.ff, self.kp, self.ki = v_target, ff, kp, ki
        self.integral = 0.0

    def __call__(self, t, meas):
        e = self.v_target(t) - meas["vx"]
        self.integral = min(max(self.integral + e * 0.01, -3.0), 6.0)
        u = self.ff + self.kp * e + self.ki * self.integral
        if u >= 0:
            return min(u, 1.0), 0.0
        return 0.0, min(-0.3 * u, 1.0)


class SlipLaw:
    """Truth AWD controller: preload + throttle feed-forward + front-rear carrier slip term."""

    def __init__(self, p0=4.5 * BAR, k_thr=10 * BAR, k_slip=3 * BAR):
        self.p0, self.k_thr, self.k_slip = p0, k_thr, k_slip

    def __call__(self, throttle, meas):
        return self.p0 + self.k_thr * throttle + self.k_slip * max(0.0, meas["front_minus_rear"])


def steps(points):
    """Piecewise-constant schedule [(t0, value), ...]."""

    def f(t):
        v = points[0][1]
        for t0, val in points:
            if t >= t0:
                v = val
        return v

    return f


def launch(ts, throttle=1.0, awd=None, t_go=0.5):
    awd = awd or SlipLaw()

    def prog(t, meas):
        if t < t_go * ts:
            return 0.0, 0.6, 0.0, awd(0.0, meas) if callable(awd) else awd
        thr = throttle(t) if callable(throttle) else throttle
        p = awd(thr, meas) if isinstance(awd, SlipLaw) else awd(t)
        return thr, 0.0, 0.0, p

    return prog


def launch_steps(ts, throttle, points):
    sched = steps([(t0 * ts, p) for t0, p in points])

    def prog(t, meas):
        if t < 0.5 * ts:
            return 0.0, 0.6, 0.0, sched(t)
        return throttle, 0.0, 0.0, sched(t)

    return prog


def coast(ts, p_cmd=0.0):
    def prog(t, meas):
        if t < 0.0:  # pre-roll: hold the start speed
            return 0.0, 0.0, 0.0, p_cmd
        return 0.0, 0.0, 0.0, p_cmd

    return prog


def steer_program(ts, v, steer_fn, awd=None):
    hold = SpeedHold(lambda t: v)
    awd = awd or SlipLaw()

    def prog(t, meas):
        thr, brk = hold(t, meas)
        return thr, brk, steer_fn(t), awd(thr, meas)

    return prog


def step_steer(ts, amp, t1=1.0, t2=4.5, rate=0.5):
    """Ramp-steps (rate in rad/s) to +amp at t1 and to -amp at t2 (scaled)."""

    def f(t):
        a1, a2 = t1 * ts, t2 * ts
        if t < a1:
            return 0.0
        if t < a2:
            return min(amp, (t - a1) * rate)
        return max(-amp, amp - (t - a2) * rate)

    return f


def slalom(ts, amp, freq, t0=1.0):
    def f(t):
        if t < t0 * ts:
            return 0.0
        return amp * math.sin(2 * math.pi * freq * (t - t0 * ts))

    return f


def sweep(ts, amp, f0, f1, t0=1.0, t_end=12.0):
    def f(t):
        a = t0 * ts
        if t < a:
            return 0.0
        T = (t_end - t0) * ts
        tau = min(t - a, T)
        k = (f1 - f0) / T
        return amp * math.sin(2 * math.pi * (f0 * tau + 0.5 * k * tau * tau))

    return f


# ---------------------------------------------------------------------------- case table
@dataclass
class Case:
    name: str
    category: str  # missing | parameter | alike | two_effect | foreign | control
    manoeuvre: str
    start: str  # rolling | standing
    text: str
    program: object  # factory(ts) -> program
    duration: float
    v0: float = 0.0
    gear0: int = 1
    t_pre: float = 1.0
    p0: float = 0.0
    mu: float = 1.0
    truth_edits: dict = field(default_factory=dict)
    extras: dict = field(default_factory=dict)
    model_edits: dict = field(default_factory=dict)
    expected: list = field(default_factory=list)
    verdict: str = "confident"
    alike: list = field(default_factory=list)
    seed: int = 0
    #: the test conditions the log's sidecar states (what the test team measured, e.g. a surveyed flat road:
    #: {"grade_angle": 0.0}); written as <case>.conditions.yaml with the road friction when mu != 1
    conditions: dict = field(default_factory=dict)
    #: the truth simulator: "truthsim" (this package's own, on the datasheet) or "commonroad" (CommonRoad's
    #: multi-body model with its own tyre and BMW 320i parameter set, truthsim/commonroad.py; the vehicle file under
    #: test is then the translation truthsim/commonroad_bmw320i.yaml with ``model_edits``, ``gear0`` the gear of the
    #: throttle front-end, ``extras.road_friction`` the truth's road)
    truth: str = "truthsim"


def _e(path, value):
    return {"parameter": path, "value": value}


GRADE_3PC = math.atan(0.03)


def all_cases() -> list[Case]:
    cs: list[Case] = []
    add = cs.append
    add(
        Case(
            "control_launch",
            "control",
            "full-throttle launch, slip-law AWD",
            "standing",
            "truth = datasheet; model file unedited",
            lambda ts: launch(ts, 1.0),
            12.0,
            verdict="consistent",
        )
    )
    add(
        Case(
            "control_rolling_4th",
            "control",
            "rolling at 14 m/s held in 4th (hysteresis; the up-schedule would pick 3rd), part-throttle tip-in",
            "rolling",
            "truth = datasheet; first logged gear 4 at 14 m/s and throttle 0.25",
            lambda ts: lambda t, m: (0.25 if t < 3 * ts else 0.4, 0.0, 0.0, 6 * BAR),
            10.0,
            v0=14.0,
            gear0=4,
            t_pre=2.5,
            p0=6 * BAR,
            verdict="consistent",
        )
    )
    add(
        Case(
            "control_low_mu",
            "control",
            "launch at throttle 0.55 on mu 0.4, slip-law AWD",
            "standing",
            "truth = datasheet on a low-friction surface (conditions.road_friction = 0.4)",
            lambda ts: launch(ts, 0.55),
            12.0,
            mu=0.4,
            extras={"road_friction": 0.4},
            verdict="consistent",
        )
    )
    add(
        Case(
            "missing_aero_drag",
            "missing",
            "coast-down from 30 m/s, throttle 0, coupling open",
            "rolling",
            "model file lacks aero drag; truth Cd 0.36, A 2.75 m^2, rho 1.2",
            lambda ts: coast(ts),
            20.0,
            v0=30.0,
            gear0=6,
            t_pre=1.0,
            model_edits={"effects.aero_drag": OFF},
            expected=[_e("effects.aero_drag.drag_coefficient", 0.36)],
        )
    )
    add(
        Case(
            "missing_rolling_resistance",
            "missing",
            "coast-down from 12 m/s, throttle 0",
            "rolling",
            "model file lacks rolling resistance; truth f = 0.013",
            lambda ts: coast(ts),
            15.0,
            v0=12.0,
            gear0=3,
            truth_edits={"effects.rolling_resistance": {"enabled": True, "coefficient": 0.013}},
            model_edits={"effects.rolling_resistance": OFF},
            expected=[_e("effects.rolling_resistance.coefficient", 0.013)],
            # a coast-down on a road of unstated grade: the missing force is constant, as a grade's (issue 17, 5:
            # physics alike on this log is never confident)
            alike=["road_grade", "rolling_resistance"],
        )
    )
    lag_steps = [
        (0.0, 0.0),
        (1.5, 9 * BAR),
        (3.0, 5 * BAR),
        (4.5, 14 * BAR),
        (6.0, 7 * BAR),
        (7.5, 0.0),
        (9.0, 11 * BAR),
    ]
    add(
        Case(
            "missing_hydraulic_lag",
            "missing",
            "launch at throttle 0.7 with pressure-command steps while the front spins and the pack slips",
            "standing",
            "model file lacks the hydraulic lag; truth tau 0.12 s, dead time 0.03 s",
            lambda ts: launch_steps(ts, 0.7, lag_steps),
            11.0,
            truth_edits={"effects.hydraulic_lag": {"enabled": True, "time_constant": 0.12, "dead_time": 0.03}},
            model_edits={"effects.hydraulic_lag": OFF},
            expected=[
                _e("effects.hydraulic_lag.time_constant", 0.12),
                _e("effects.hydraulic_lag.dead_time", 0.03),
            ],
        )
    )
    spring_steps = [(0.0, 0.0), (1.0, 6 * BAR), (2.5, 9 * BAR), (4.0, 12 * BAR), (5.5, 8.5 * BAR), (7.0, 16 * BAR)]
    add(
        Case(
            "missing_return_spring",
            "missing",
            "launch at throttle 0.8 with a pressure staircase 6-16 bar",
            "standing",
            "model file lacks the return spring; truth preload 3000 N",
            lambda ts: launch_steps(ts, 0.8, spring_steps),
            10.0,
            truth_edits={"effects.clutch_return_spring": {"enabled": True, "preload_force": 3000.0}},
            model_edits={"effects.clutch_return_spring": OFF},
            expected=[_e("effects.clutch_return_spring.preload_force", 3000.0)],
        )
    )
    add(
        Case(
            "missing_tire_relaxation",
            "missing",
            "step steer +-0.05 rad at 16 m/s (0.5 rad/s ramps), speed hold",
            "rolling",
            "model file lacks tyre relaxation; truth sigma_lat 0.6 m, sigma_long 0.3 m",
            lambda ts: steer_program(ts, 16.0, step_steer(ts, 0.05, rate=0.8)),
            8.0,
            v0=16.0,
            gear0=4,
            t_pre=2.0,
            truth_edits={
                "effects.tire_relaxation": {
                    "enabled": True,
                    "relaxation_length_long": 0.3,
                    "relaxation_length_lat": 0.6,
                }
            },
            model_edits={"effects.tire_relaxation": OFF},
            expected=[_e("effects.tire_relaxation.relaxation_length_lat", 0.6)],
        )
    )
    add(
        Case(
            "missing_lateral_saturation",
            "missing",
            "slalom 0.5 Hz, 0.10 rad at 18 m/s near the limit, speed hold",
            "rolling",
            "model file lacks lateral saturation; truth lateral_friction_scale 1.0",
            lambda ts: steer_program(ts, 18.0, slalom(ts, 0.10, 0.5)),
            12.0,
            v0=18.0,
            gear0=4,
            t_pre=2.0,
            model_edits={"effects.tire_lateral_saturation": OFF},
            expected=[_e("effects.tire_lateral_saturation.lateral_friction_scale", 1.0)],
        )
    )
    add(
        Case(
            "param_mass",
            "parameter",
            "full-throttle launch, slip-law AWD",
            "standing",
            "truth mass 2128 kg (+12 %); model file 1900 kg",
            lambda ts: launch(ts, 1.0),
            12.0,
            truth_edits={"vehicle.body.mass": 2128.0},
            expected=[_e("body.mass", 2128.0)],
        )
    )
    add(
        Case(
            "param_peak_friction",
            "parameter",
            "limit slalom 0.5 Hz, 0.11 rad at 18 m/s, speed hold",
            "rolling",
            "truth tyre peak friction 0.85 (road mu 1); model file 1.0",
            lambda ts: steer_program(ts, 18.0, slalom(ts, 0.11, 0.5)),
            12.0,
            v0=18.0,
            gear0=4,
            t_pre=2.0,
            truth_edits={"vehicle.tire.peak_friction": 0.85},
            expected=[_e("tire.peak_friction", 0.85)],
        )
    )
    add(
        Case(
            "param_cornering_stiffness",
            "parameter",
            "sine sweep 0.2-1.5 Hz, 0.025 rad at 22 m/s (ay < 4 m/s^2), speed hold",
            "rolling",
            "truth front axle cornering stiffness 115000 N/rad; model file 140000",
            lambda ts: steer_program(ts, 22.0, sweep(ts, 0.025, 0.2, 1.5, t_end=12.0)),
            12.0,
            v0=22.0,
            gear0=5,
            t_pre=2.0,
            truth_edits={"vehicle.tire.cornering_stiffness_front": 115000.0},
            expected=[_e("tire.cornering_stiffness_front", 115000.0)],
        )
    )
    add(
        Case(
            "param_converter_capacity",
            "parameter",
            "launch at throttle 0.6, slip-law AWD",
            "standing",
            "truth converter torque capacity x 0.85; model file 1.0",
            lambda ts: launch(ts, 0.6),
            10.0,
            truth_edits={"effects.torque_converter": {"enabled": True, "capacity_scale": 0.85}},
            # the truth scales the converter's torque, T = 0.85 (w / K)^2; the vehicle file's capacity_scale
            # multiplies K (awd_sim's effect catalogue: "multiplier on the K-factor table"), so the same converter
            # is K x 0.85^-1/2 = 1.0847 there (translation of the datasheet, added by the integrating developer)
            expected=[_e("effects.torque_converter.capacity_scale", 0.85**-0.5)],
        )
    )
    add(
        Case(
            "param_shift_dynamics",
            "parameter",
            "launch at throttle 0.9 through the 1-2 and 2-3 upshifts",
            "standing",
            "truth shift time 0.6 s, torque dip 0.4; model file 0.4 s, 0.6",
            lambda ts: launch(ts, 0.9),
            14.0,
            truth_edits={"effects.shift_dynamics": {"enabled": True, "shift_time": 0.6, "torque_dip": 0.4}},
            expected=[_e("effects.shift_dynamics.shift_time", 0.6), _e("effects.shift_dynamics.torque_dip", 0.4)],
        )
    )
    alike = ["road_grade", "rolling_resistance"]
    add(
        Case(
            "alike_grade",
            "alike",
            "launch at throttle 0.5 on a 3 % uphill grade",
            "standing",
            "truth: 3 % uphill (0.029991 rad); model file flat. Indistinguishable from +0.03 rolling resistance",
            lambda ts: launch(ts, 0.5),
            12.0,
            truth_edits={"effects.road_grade": {"enabled": True, "grade_angle": GRADE_3PC}},
            expected=[_e("effects.road_grade.grade_angle", GRADE_3PC)],
            verdict="ambiguous",
            alike=alike,
        )
    )
    add(
        Case(
            "alike_rolling",
            "alike",
            "launch at throttle 0.5 on the flat",
            "standing",
            "truth rolling resistance 0.042 (0.012 + 0.03); model file 0.012. Indistinguishable from a 3 % grade",
            lambda ts: launch(ts, 0.5),
            12.0,
            truth_edits={"effects.rolling_resistance": {"enabled": True, "coefficient": 0.042}},
            expected=[_e("effects.rolling_resistance.coefficient", 0.042)],
            verdict="ambiguous",
            alike=alike,
        )
    )
    add(
        Case(
            "two_effect_aero_mass",
            "two_effect",
            "full throttle from 15 m/s to ~35 m/s, then coast",
            "rolling",
            "model file lacks aero drag and has 1900 kg; truth Cd 0.36 and 2050 kg",
            lambda ts: lambda t, m: (1.0 if t < 9 * ts else 0.0, 0.0, 0.0, 5 * BAR),
            18.0,
            v0=15.0,
            gear0=3,
            t_pre=1.5,
            p0=5 * BAR,
            truth_edits={"vehicle.body.mass": 2050.0},
            model_edits={"effects.aero_drag": OFF},
            expected=[_e("effects.aero_drag.drag_coefficient", 0.36), _e("body.mass", 2050.0)],
        )
    )
    lag2 = [(0.0, 0.0), (1.2, 8 * BAR), (2.7, 13 * BAR), (4.2, 6 * BAR), (5.7, 15 * BAR), (7.2, 9 * BAR)]
    add(
        Case(
            "two_effect_lag_spring",
            "two_effect",
            "launch at throttle 0.75 with pressure-command steps",
            "standing",
            "truth tau 0.10 s, dead time 0.04 s and spring preload 2600 N; model file 0.06 s, 0.02 s, 1500 N",
            lambda ts: launch_steps(ts, 0.75, lag2),
            10.0,
            truth_edits={
                "effects.hydraulic_lag": {"enabled": True, "time_constant": 0.10, "dead_time": 0.04},
                "effects.clutch_return_spring": {"enabled": True, "preload_force": 2600.0},
            },
            expected=[
                _e("effects.hydraulic_lag.time_constant", 0.10),
                _e("effects.hydraulic_lag.dead_time", 0.04),
                _e("effects.clutch_return_spring.preload_force", 2600.0),
            ],
        )
    )
    add(
        Case(
            "foreign_side_wind",
            "foreign",
            "straight run at 25 m/s, steer 0, steady side wind",
            "rolling",
            "truth has a steady side-wind force 700 N (to the left) acting 0.4 m ahead of the CG (foreign)",
            lambda ts: steer_program(ts, 25.0, lambda t: 0.0, awd=SlipLaw(p0=5 * BAR)),
            10.0,
            v0=25.0,
            gear0=5,
            t_pre=0.3,
            extras={"side_wind_force": 700.0, "side_wind_arm": 0.4},
            verdict="unexplained",
        )
    )
    add(
        Case(
            "foreign_rear_drag",
            "foreign",
            "speed hold 20 m/s then coast, coupling open",
            "rolling",
            "truth has a rear-axle driveline drag 10 N m + 0.25 N m s/rad x w_rear_carrier (foreign)",
            lambda ts: lambda t, m: (0.22 if t < 4 * ts else 0.0, 0.0, 0.0, 0.0),
            14.0,
            v0=20.0,
            gear0=5,
            t_pre=2.0,
            extras={"rear_drag_c0": 10.0, "rear_drag_c1": 0.25},
            verdict="unexplained",
        )
    )
    add(
        Case(
            "foreign_tyre_pressure",
            "foreign",
            "step steer +-0.03 rad at 20 m/s with one soft tyre",
            "rolling",
            "truth rear-right tyre under-inflated: rolling radius -6 mm, slip/cornering stiffness x0.8 (foreign)",
            lambda ts: steer_program(ts, 20.0, step_steer(ts, 0.03, t1=1.5, t2=5.0), awd=SlipLaw(p0=6 * BAR)),
            9.0,
            v0=20.0,
            gear0=5,
            t_pre=2.0,
            extras={"deflated_wheel": "rr", "deflated_radius_drop": 0.006, "deflated_stiffness_factor": 0.8},
            verdict="unexplained",
        )
    )
    # appended last: the seeds of the cases above stay as they were
    # the manoeuvre that separates the alike pair (campaign diagnosis): the same car launched on a surveyed flat
    # road, its grade stated in the log's sidecar. A grade belongs to the test, rolling resistance to the car
    add(
        Case(
            "control_launch_flat",
            "control",
            "launch at throttle 0.35 on a surveyed flat road, slip-law AWD",
            "standing",
            "truth = datasheet (the alike_grade car on the flat); sidecar conditions.grade_angle = 0",
            lambda ts: launch(ts, 0.35),
            12.0,
            verdict="consistent",
            conditions={"grade_angle": 0.0},
        )
    )
    add(
        Case(
            "alike_rolling_launch_flat",
            "parameter",
            "launch at throttle 0.35 on a surveyed flat road, slip-law AWD",
            "standing",
            "truth rolling resistance 0.042 (the alike_rolling car); model file 0.012; sidecar "
            "conditions.grade_angle = 0. The manoeuvre that separates alike_rolling's pair in a campaign (the "
            "stated grade is held there); alone, at this throttle, rolling resistance already fits better",
            lambda ts: launch(ts, 0.35),
            12.0,
            truth_edits={"effects.rolling_resistance": {"enabled": True, "coefficient": 0.042}},
            expected=[_e("effects.rolling_resistance.coefficient", 0.042)],
            conditions={"grade_angle": 0.0},
        )
    )
    cs.extend(commonroad_cases())
    for i, c in enumerate(cs):
        c.seed = 1000 + i
    return cs + camber_shift_cases(cs)


# ---------------------------------------------------------------------------- third-party truth: CommonRoad MB
def _cr_translation() -> dict:
    """The translated BMW 320i (truthsim/commonroad_bmw320i.yaml, vehicle fields by their expected-path names)."""
    from pathlib import Path

    from .params import load_raw

    veh = load_raw(Path(__file__).resolve().parent / "commonroad_bmw320i.yaml")["/**"]["ros__parameters"]["vehicle"]
    return {f"{g}.{k}": v for g in ("body", "tire", "wheels") for k, v in veh[g].items()}


def cr_steer_program(ts, v, steer_fn):
    """Speed hold (feed-forward: the 6th-gear throttle of zero engine torque at 25 m/s) and a steer program; the BMW
    320i has no AWD coupling, nothing is commanded."""
    hold = SpeedHold(lambda t: v, ff=0.075)

    def prog(t, meas):
        thr, brk = hold(t, meas)
        return thr, brk, steer_fn(t), 0.0

    return prog


def commonroad_cases() -> list[Case]:
    """Lateral cases whose truth is CommonRoad's multi-body model (vehicle_dynamics_mb, PAC2002 tyre, BMW 320i) at
    25 m/s in the throttle front-end's 6th gear; the vehicle file under test is the translation with model_edits."""
    tr = _cr_translation()
    v, common = 25.0, {"v0": 25.0, "gear0": 6, "t_pre": 2.0, "truth": "commonroad"}
    tyre = {"camber_shifts": False}  # the package's tyre without its sign(camber) force (commonroad.py)
    sweep_text = "sine sweep 0.2-1.5 Hz, 0.012 rad at 25 m/s (ay < 3 m/s^2), speed hold"
    step_text = "step steer +-0.015 rad at 25 m/s (0.2 rad/s ramps, ay ~3.7 m/s^2), speed hold"

    def sweep_prog(ts):
        return cr_steer_program(ts, v, sweep(ts, 0.012, 0.2, 1.5, t_end=12.0))

    def step_prog(ts):
        return cr_steer_program(ts, v, step_steer(ts, 0.015, t1=1.0, t2=5.0, rate=0.2))

    out = [
        Case(
            "cr_control_sweep",
            "control",
            sweep_text,
            "rolling",
            "truth CommonRoad MB BMW 320i; model file = its translation (truthsim/commonroad_bmw320i.yaml)",
            sweep_prog,
            12.0,
            verdict="consistent",
            extras=tyre,
            **common,
        ),
        Case(
            "cr_control_step",
            "control",
            step_text,
            "rolling",
            "truth CommonRoad MB BMW 320i; model file = its translation",
            step_prog,
            9.0,
            verdict="consistent",
            extras=tyre,
            **common,
        ),
    ]
    iz, cr, a = tr["body.yaw_inertia"], tr["tire.cornering_stiffness_rear"], tr["body.cg_to_front_axle"]
    out += [
        Case(
            "cr_param_yaw_inertia",
            "parameter",
            sweep_text,
            "rolling",
            f"truth CommonRoad MB BMW 320i, yaw inertia {iz:.0f} kg m^2; model file +25 % ({1.25 * iz:.0f})",
            sweep_prog,
            12.0,
            model_edits={"vehicle.body.yaw_inertia": round(1.25 * iz, 3)},
            extras=tyre,
            expected=[_e("body.yaw_inertia", iz)],
            **common,
        ),
        Case(
            "cr_param_cornering_stiffness_rear",
            "parameter",
            sweep_text,
            "rolling",
            f"truth CommonRoad MB BMW 320i, rear axle cornering stiffness {cr:.0f} N/rad (PAC2002 at the static load); "
            f"model file -20 % ({0.8 * cr:.0f})",
            sweep_prog,
            12.0,
            model_edits={"vehicle.tire.cornering_stiffness_rear": round(0.8 * cr, 3)},
            extras=tyre,
            expected=[_e("tire.cornering_stiffness_rear", cr)],
            **common,
        ),
        Case(
            "cr_param_cg_position",
            "parameter",
            step_text,
            "rolling",
            f"truth CommonRoad MB BMW 320i, CG {a:.3f} m behind the front axle; model file 0.15 m further back "
            f"({a + 0.15:.3f})",
            step_prog,
            9.0,
            model_edits={"vehicle.body.cg_to_front_axle": round(a + 0.15, 6)},
            extras=tyre,
            expected=[_e("body.cg_to_front_axle", a)],
            **common,
        ),
        Case(
            "cr_param_road_friction",
            "parameter",
            "limit slalom 0.5 Hz, 0.04 rad at 25 m/s on a wet road (truth mu 0.7), speed hold",
            "rolling",
            "truth CommonRoad MB BMW 320i on a road of friction 0.7 (PAC2002 lambda_mu: p_dx1, p_dy1 x 0.7, cornering "
            f"stiffness unchanged), not stated to the workbench; model file peak friction {tr['tire.peak_friction']} "
            "(dry, p_dy1); the tyre-road peak of the truth is 0.7 p_dy1",
            lambda ts: cr_steer_program(ts, v, slalom(ts, 0.04, 0.5)),
            12.0,
            extras={"road_friction": 0.7} | tyre,
            # the slalom at constant speed loads the tyres laterally only: the road's friction is found as the
            # lateral peak, either by the peak friction or by the lateral-to-longitudinal ratio (mu_y = 0.7 p_dy1)
            expected=[
                _e("tire.peak_friction", round(0.7 * tr["tire.peak_friction"], 6)),
                _e("effects.tire_lateral_saturation.lateral_friction_scale", 0.7),
            ],
            **common,
        ),
    ]
    return out


def camber_shift_cases(cases: list[Case]) -> list[Case]:
    """Each CommonRoad case again with the package's tyre as it is (``camber_shifts`` on: a lateral force of
    sign(camber) 3.7 % Fz per tyre, a ~1.4 Hz limit cycle in straight running and ~5 % more yaw gain in a turn), a
    foreign effect for any datasheet model: right is no confident claim, or the case's own parameter found; each
    keeps its case's seed (the same sensor errors)."""
    out = []
    for c in cases:
        if c.truth != "commonroad":
            continue
        name = "cr_foreign_camber_" + c.name.removeprefix("cr_").removeprefix("control_").removeprefix("param_")
        text = c.text + "; the package's tyre with its sign(camber) shifts (foreign)"
        extras = c.extras | {"camber_shifts": True}
        out.append(replace(c, name=name, category="foreign", verdict="unexplained", text=text, extras=extras))
    return out
