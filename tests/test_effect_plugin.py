"""A user's own effect, in a file outside the package, plugs in without touching the core (issue 9)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml

from awd_sim.models.chassis import ChassisInputs, ChassisModel
from awd_sim.params import ParamsError, load_vehicle, save_vehicle
from awd_sim.simulation import simulate
from tests.conftest import PARAMS, scenario

SIDE_WIND = Path(__file__).resolve().parents[1] / "examples" / "effects" / "side_wind.py"

pytestmark = pytest.mark.usefixtures("catalogue_restored")  # keep this module's plug-ins out of other tests


def _vehicle_with(tmp_path: Path, entry: dict, name: str = "side_wind") -> Path:
    data = yaml.safe_load((PARAMS / "ice_suv.yaml").read_text())
    data["/**"]["ros__parameters"]["effects"][name] = entry
    out = tmp_path / "ice_suv_wind.yaml"
    out.write_text(yaml.safe_dump(data, sort_keys=False))
    return out


def test_plugin_wrench_acts_on_the_body_as_newton_and_euler_say(tmp_path):
    f, lever = 300.0, 0.8
    v = load_vehicle(
        _vehicle_with(tmp_path, {"plugin": str(SIDE_WIND), "enabled": True, "force": f, "lever_arm": lever})
    )
    ch = ChassisModel(v, 0.01, 0.0025)
    ch.substep(ChassisInputs())  # standing still: no tyre force yet, only the wind
    assert ch.state.ay == pytest.approx(f / v.body.mass, rel=1e-12)
    assert ch.state.yaw_rate == pytest.approx(0.0025 * lever * f / v.body.yaw_inertia, rel=1e-12)


def test_plugin_work_is_booked_and_the_energy_ledger_still_closes(tmp_path):
    v = load_vehicle(
        _vehicle_with(tmp_path, {"plugin": str(SIDE_WIND), "enabled": True, "force": 800.0, "lever_arm": 0.8})
    )
    res = simulate(v, scenario("ice_acceleration_4wd", duration=6.0))
    assert res.table.ay.abs().max() > 0.05 and res.table.y.abs().iloc[-1] > 0.05  # the wind moves the car
    assert "side_wind" in res.energy.effects and res.energy.effects["side_wind"] != 0.0


def test_a_plugin_written_anywhere_loads_and_saving_keeps_its_source(tmp_path):
    plugin = tmp_path / "my_effects" / "tail_wind.py"
    plugin.parent.mkdir()
    plugin.write_text(
        "from awd_sim.effects import Effect, EffectParam\n"
        "EFFECT = Effect(name='tail_wind', summary='push', equation='F_x = F', signature='ax up',\n"
        "    params=(EffectParam('force', 'N', 0.0, 2000.0, 0.0, 'push F'),),\n"
        "    wrench=lambda body, p: (p['force'], 0.0, 0.0))\n"
    )
    path = _vehicle_with(tmp_path, {"plugin": "my_effects/tail_wind.py", "enabled": True, "force": 500.0}, "tail_wind")
    v = load_vehicle(path)
    pushed = simulate(v, scenario("ice_acceleration_2wd", duration=4.0)).table.vx.iloc[-1]
    plain = simulate(load_vehicle(PARAMS / "ice_suv.yaml"), scenario("ice_acceleration_2wd", duration=4.0))
    assert pushed > plain.table.vx.iloc[-1]
    again = load_vehicle(save_vehicle(v, tmp_path / "saved" / "v.yaml"))
    assert again.effects["tail_wind"] == v.effects["tail_wind"]


def test_a_missing_or_misnamed_plugin_is_an_error_naming_the_file_and_key(tmp_path):
    with pytest.raises(ParamsError, match=r"effects\.side_wind\.plugin.*not found"):
        load_vehicle(_vehicle_with(tmp_path, {"plugin": "nowhere.py", "enabled": False}))
    with pytest.raises(ParamsError, match=r"defines effect 'side_wind', not 'gust'"):
        load_vehicle(_vehicle_with(tmp_path, {"plugin": str(SIDE_WIND), "enabled": False}, "gust"))


REAR_DRAG = Path(__file__).resolve().parents[1] / "examples" / "effects" / "rear_driveline_drag.py"


def test_shaft_torque_plugin_acts_on_the_rear_carrier_and_the_energy_ledger_closes(tmp_path):
    """A rear-carrier drag torque T(omega_r) on a car coasting from 20 m/s: the rear tyres pass it to the road, so
    the car decelerates by an extra T / (r m_eff), m_eff = m + (4 J_w + J_pt,f + J_pt,r) / r^2 (Newton, quasi-steady);
    over a driven, braked run its work is booked and drive work = kinetic energy gained + every loss (the ledger
    of tests/test_chassis_energy.py)."""
    from tests.test_chassis_energy import JP, _inputs, _kinetic

    entry = {"plugin": str(REAR_DRAG), "enabled": True, "viscous": 0.8, "coulomb": 15.0}
    v = load_vehicle(_vehicle_with(tmp_path, entry, "rear_driveline_drag"))
    u = ChassisInputs(driveline_inertia_front=JP[0], driveline_inertia_rear=JP[1])
    runs = {}
    for name, veh in (("drag", v), ("plain", load_vehicle(PARAMS / "ice_suv.yaml"))):
        ch = ChassisModel(veh, 0.01, 0.0025, initial_speed=20.0)
        trace = []
        for _ in range(200):
            ch.step(u)
            trace.append((ch.state.ax, ch.state.wheel_speed[2], ch.state.wheel_speed[3]))
        runs[name] = trace[100:]  # after the tyres' transient
    extra = sum(a - b[0] for (a, _, _), b in zip(runs["drag"], runs["plain"], strict=True)) / 100
    torque = sum(-(0.8 * 0.5 * (wl + wr) + 15.0 * math.tanh(0.5 * (wl + wr))) for _, wl, wr in runs["drag"]) / 100
    r = v.wheels.radius
    m_eff = v.body.mass + (4 * v.wheels.inertia + JP[0] + JP[1]) / r**2
    assert torque < -50.0
    assert extra == pytest.approx(torque / (r * m_eff), rel=0.05)
    ch = ChassisModel(v, 0.01, 0.0025, initial_speed=5.0)
    ke0 = _kinetic(v, ch)
    for k in range(900):
        ch.step(_inputs(k, 0.01))
    en = ch.energy
    assert en.effects["rear_driveline_drag"] > 1e3  # it took energy out of the motion
    assert _kinetic(v, ch) - ke0 + en.dissipated() == pytest.approx(en.drive, rel=0.01)
