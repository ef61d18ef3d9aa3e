"""Physics of the CommonRoad truth adapter (truthsim/commonroad.py) against analytic results, not its own output.

The truth is CommonRoad's multi-body model with its PAC2002 tyre and the BMW 320i set; the checks: the translation
(cornering stiffness = dFy/dalpha at the static axle load), the steady-state bicycle (yaw rate v delta / (L + K v^2)
with K from the translated stiffnesses, ay = v r), straight running, the log's REP-103 signs and kinematics, the
throttle front-end and the road-friction scaling.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

vehiclemodels = pytest.importorskip("vehiclemodels")

from vehiclemodels.utils import tire_model  # noqa: E402

from truthsim import commonroad as cr  # noqa: E402
from truthsim.cases import SpeedHold, all_cases  # noqa: E402
from truthsim.params import load_raw  # noqa: E402

G = 9.81


def _veh(raw):
    return raw["/**"]["ros__parameters"]["vehicle"]


def _prog(v, steer_fn):
    hold = SpeedHold(lambda t: v, ff=0.075)

    def prog(t, m):
        thr, brk = hold(t, m)
        return thr, brk, steer_fn(t), 0.0

    return prog


def _ramp(delta, t0=0.0, rate=0.2):
    return lambda t: math.copysign(min(abs(delta), max(0.0, t - t0) * rate), delta)


@pytest.fixture(scope="module")
def translation():
    return _veh(cr.translate())


def test_committed_vehicle_file_is_the_translation(translation):
    assert _veh(load_raw(cr.VEHICLE_FILE)) == translation
    assert translation["name"] == "commonroad_bmw320i"


def test_cornering_stiffness_is_pac2002_slope_at_static_load(translation):
    p = cr.cr_parameters()
    fzf, fzr = cr.static_axle_loads(p)
    assert fzf + fzr == pytest.approx(p.m * G, rel=1e-6)  # m = m_s + m_uf + m_ur to 6e-8
    # PAC2002 as CommonRoad simplifies it: K_y = p_ky1 Fz per tyre, the axle has two tyres at half its load
    assert translation["tire"]["cornering_stiffness_front"] == pytest.approx(-p.tire.p_ky1 * fzf, rel=1e-6)
    assert translation["tire"]["cornering_stiffness_rear"] == pytest.approx(-p.tire.p_ky1 * fzr, rel=1e-6)
    assert translation["tire"]["cornering_stiffness_front"] == pytest.approx(128279, abs=1)
    assert translation["tire"]["cornering_stiffness_rear"] == pytest.approx(106818, abs=1)
    # the slope at 1 mrad is still the linear one (0.2 %), and the tyre force opposes the slip angle
    fy = tire_model.formula_lateral(1e-3, 0.0, fzf / 2, p.tire)[0]
    assert fy == pytest.approx(p.tire.p_ky1 * fzf / 2 * 1e-3, rel=2e-3)
    b = translation["body"]
    assert b["cg_to_front_axle"] == pytest.approx(p.a) and b["wheelbase"] == pytest.approx(p.a + p.b)
    assert b["mass"] == pytest.approx(p.m) and b["yaw_inertia"] == pytest.approx(p.I_z)


def _steady(p, v, delta, t_end=5.0):
    out = cr.simulate(_prog(v, _ramp(delta)), t_end, t_pre=1.0, v0=v, p=p)
    sl = slice(-100, None)
    return {k: float(np.mean(out[k][sl])) for k in ("vx", "vy", "ay", "yaw_rate", "steer")}, out


@pytest.mark.parametrize("delta", [0.01, -0.01])
def test_steady_state_bicycle_without_camber_shifts(translation, delta):
    """r = v delta / (L + K v^2), K = m/L (b/C_f - a/C_r) about the MB's reference point; ay = v r; left steer ->
    positive yaw rate and ay (the tyre's camber-signed shifts off: the pure bicycle physics of the MB)."""
    b, ty = translation["body"], translation["tire"]
    L, a = b["wheelbase"], b["cg_to_front_axle"]
    K = b["mass"] / L * ((L - a) / ty["cornering_stiffness_front"] - a / ty["cornering_stiffness_rear"])
    s, _ = _steady(cr.cr_parameters(camber_shifts=False), 25.0, delta)
    r_expect = s["vx"] * s["steer"] / (L + K * s["vx"] ** 2)
    assert s["steer"] == pytest.approx(delta, rel=1e-9)
    assert s["yaw_rate"] == pytest.approx(r_expect, rel=0.015)
    assert s["ay"] == pytest.approx(s["vx"] * s["yaw_rate"], rel=0.01)
    assert math.copysign(1, s["yaw_rate"]) == math.copysign(1, delta) == math.copysign(1, s["ay"])


def test_steady_state_full_tyre_within_model_form_gap(translation):
    """With the full tyre (camber-signed shifts S_hy, S_vy on) the yaw gain at 25 m/s is above the translated
    bicycle's: the shifts act like extra front cornering stiffness. The documented gap of the translation is < 8 %."""
    b, ty = translation["body"], translation["tire"]
    L, a = b["wheelbase"], b["cg_to_front_axle"]
    K = b["mass"] / L * ((L - a) / ty["cornering_stiffness_front"] - a / ty["cornering_stiffness_rear"])
    s, _ = _steady(cr.cr_parameters(), 25.0, 0.01)
    r_bicycle = s["vx"] * s["steer"] / (L + K * s["vx"] ** 2)
    assert 1.0 < s["yaw_rate"] / r_bicycle < 1.08
    assert s["ay"] == pytest.approx(s["vx"] * s["yaw_rate"], rel=0.01)


def test_straight_running_and_wheel_speeds(translation):
    """Zero steer: no yaw, no side slip; the wheels roll at w = vx / R_w. Without the tyre's camber-signed shifts
    exactly; with them the MB keeps a lateral limit cycle of ~1.4 Hz (the shifts switch with the sign of the camber,
    ~1 mrad at the static ride height; independent of the step size): vy and yaw rate within the log's sensor noise
    (0.02 m/s, 0.002 rad/s), the sprung mass' ay +-0.33 m/s^2 about a zero mean."""
    bare = cr.simulate(_prog(25.0, lambda t: 0.0), 3.0, t_pre=1.0, v0=25.0, p=cr.cr_parameters(camber_shifts=False))
    assert np.abs(bare["vy"]).max() < 1e-3 and np.abs(bare["yaw_rate"]).max() < 1e-4
    assert np.abs(bare["ay"]).max() < 0.01
    out = cr.simulate(_prog(25.0, lambda t: 0.0), 3.0, t_pre=1.0, v0=25.0)
    assert np.abs(out["vy"]).max() < 0.05
    assert np.abs(out["yaw_rate"]).max() < 3e-3
    assert abs(np.mean(out["ay"])) < 0.03 and np.abs(out["ay"]).max() < 0.5
    assert np.abs(out["vx"] - 25.0).max() < 0.1
    for n in ("fl", "fr", "rl", "rr"):  # rolling at (almost) zero slip
        w = out[f"wheel_speed_{n}"]
        np.testing.assert_allclose(w, out["vx"] / translation["wheels"]["radius"], rtol=3e-3)


def test_log_kinematics_and_wheel_sides(translation):
    """The logged ay, ax are the kinematic accelerations of the logged velocities (REP-103: ay = dvy/dt + r vx), the
    logged yaw and position integrate the logged rates, and in a left turn the right-hand (outer) wheels spin faster
    by T r / R_w."""
    _, out = _steady(cr.cr_parameters(), 25.0, 0.012, t_end=4.0)
    t, vx, vy, r = out["t"], out["vx"], out["vy"], out["yaw_rate"]
    ay = np.gradient(vy, t) + r * vx
    ax = np.gradient(vx, t) - r * vy
    sl = slice(5, -5)
    assert np.abs(ay[sl] - out["ay"][sl]).max() < 0.03
    assert np.abs(ax[sl] - out["ax"][sl]).max() < 0.03
    yaw = np.concatenate([[0.0], np.cumsum(0.5 * (r[1:] + r[:-1]) * np.diff(t))])
    assert np.abs(yaw - out["yaw"]).max() < 1e-4
    xd = vx * np.cos(out["yaw"]) - vy * np.sin(out["yaw"])
    yd = vx * np.sin(out["yaw"]) + vy * np.cos(out["yaw"])
    x = np.concatenate([[0.0], np.cumsum(0.5 * (xd[1:] + xd[:-1]) * np.diff(t))])
    y = np.concatenate([[0.0], np.cumsum(0.5 * (yd[1:] + yd[:-1]) * np.diff(t))])
    assert np.abs(x - out["x"]).max() < 0.01 and np.abs(y - out["y"]).max() < 0.01
    assert out["y"][-1] > 1.0 and r[-1] > 0.1  # left steer turns left
    b, R = translation["body"], translation["wheels"]["radius"]
    dw_rear = out["wheel_speed_rr"][-100:] - out["wheel_speed_rl"][-100:]
    dw_front = out["wheel_speed_fr"][-100:] - out["wheel_speed_fl"][-100:]
    r_mean, delta = np.mean(r[-100:]), np.mean(out["steer"][-100:])
    # kinematically T r / R_w (front: x cos(delta)); the MB's tyre adds a load-dependent rolling slip (its S_vx =
    # p_vx1 Fz sits inside the sine of the longitudinal MF: the outer, loaded wheel rolls at a smaller slip) and the
    # driven rear wheels a drive-slip difference of the unequal loads: up to 13 % more than the kinematic value
    kin_f = b["track_front"] * r_mean * math.cos(delta) / R
    kin_r = b["track_rear"] * r_mean / R
    assert kin_f < np.mean(dw_front) < 1.15 * kin_f
    assert kin_r < np.mean(dw_rear) < 1.15 * kin_r


def test_throttle_front_end_by_hand():
    """6th gear at 25 m/s: engine speed v / R_w x 0.77 x 3.2; torque from the datasheet map at throttle 0.5 between
    its 150 and 250 rad/s points; a = T_e i_total eta / (m R_w)."""
    raw = load_raw(cr.VEHICLE_FILE)
    p = cr.cr_parameters()
    fe = cr.FrontEnd(raw, p, 6)
    w = 25.0 / p.R_w * 0.77 * 3.2
    t_e = 92.5 + (w - 150.0) / 100.0 * (105.0 - 92.5)
    assert fe.accel(25.0, 0.5, 0.0) == pytest.approx(t_e * 0.77 * 3.2 * 0.96 / (p.m * p.R_w), rel=1e-9)
    assert fe.accel(25.0, 0.0, 1.0) < -9.0  # full brake: 4 brakes' maxima (10 kN m) / (m R_w)


def test_road_friction_scales_the_peak_not_the_stiffness():
    wet, dry = cr.cr_parameters(0.7), cr.cr_parameters()
    fz = 3000.0
    alphas = np.linspace(0.0, 0.3, 3001)
    peak = max(abs(tire_model.formula_lateral(a, 0.0, fz, wet.tire)[0]) for a in alphas)
    assert peak == pytest.approx(0.7 * dry.tire.p_dy1 * fz, rel=1e-3)
    assert cr.tyre_cornering_stiffness(wet, fz) == pytest.approx(cr.tyre_cornering_stiffness(dry, fz), rel=1e-6)


def test_cases_log_only_what_the_mb_produces(tmp_path):
    from truthsim.make_cases import write_case

    case = next(c for c in all_cases() if c.name == "cr_control_step")
    entry = write_case(case, tmp_path, short=True)
    head = (tmp_path / "cr_control_step.csv").read_text().splitlines()[0].split(",")
    assert "engine_speed" not in head and "gear" not in head and "awd_torque" not in head
    assert {"t", "throttle", "brake", "steer", "awd_pressure_cmd", "vx", "vy", "ax", "ay", "yaw_rate"} <= set(head)
    assert entry["truth"]["simulator"] == "commonroad" and entry["verdict"] == "consistent"
    veh = _veh(load_raw(tmp_path / "cr_control_step.vehicle.yaml"))
    assert veh["name"] == "commonroad_bmw320i"
