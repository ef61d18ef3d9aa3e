"""The third plug-in interface: a filter or delay on an exchanged command signal, applied by its consumer (issue 9).

The plug-ins are loaded from files outside the package (examples/effects/pressure_delay.py, and small ones this
module writes), as a user's would be.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from awd_sim.effects import PluginError, load_plugin
from awd_sim.params import load_scenario, load_vehicle
from awd_sim.simulation import build_components, simulate
from tests.conftest import PARAMS, ROOT, scenario

PRESSURE_DELAY = ROOT / "examples" / "effects" / "pressure_delay.py"
DT = 0.01  # [s] cosim_step of the ice scenarios

pytestmark = pytest.mark.usefixtures("catalogue_restored")  # keep this module's plug-ins out of other tests


def _vehicle_file(tmp_path: Path, entries: dict, hydraulic_lag: bool = False, name: str = "v.yaml") -> Path:
    """ice_suv.yaml with ``entries`` added under effects; the built-in hydraulic lag off unless asked for, so the
    coupling's pressure is its (clipped) input."""
    data = yaml.safe_load((PARAMS / "ice_suv.yaml").read_text())
    effects = data["/**"]["ros__parameters"]["effects"]
    effects["hydraulic_lag"]["enabled"] = hydraulic_lag
    effects.update(entries)
    out = tmp_path / name
    out.write_text(yaml.safe_dump(data, sort_keys=False))
    return out


def _pressure_delay(delay: float, time_constant: float, enabled: bool = True) -> dict:
    entry = {"plugin": str(PRESSURE_DELAY), "enabled": enabled, "delay": delay, "time_constant": time_constant}
    return {"pressure_delay": entry}


def test_a_pure_delay_shifts_the_couplings_pressure_input_by_whole_steps_exactly(tmp_path):
    """Auto mode on a launch: the command varies with the front-rear slip. With T_d = 0.047 s (4.7 steps, rounded
    to n = 5) and no lag, the coupling (hydraulic lag off: pressure = its input, clipped to [0, 1.5 p_max]) holds
    at t_k+1 exactly the command published at t_k-n, 0 Pa before t = 0; the table keeps the command as published."""
    v = load_vehicle(_vehicle_file(tmp_path, _pressure_delay(0.047, 0.0)))
    res = simulate(v, scenario("ice_acceleration_4wd", awd_mode="auto", duration=2.0)).table
    cmd, pressure = res.awd_pressure_cmd.to_numpy(), res.awd_pressure.to_numpy()
    assert len(np.unique(cmd)) > 20 and np.ptp(cmd) > 1e5  # the command moves: the shift is observable
    n = 5
    expected = np.clip(np.concatenate([np.zeros(n), cmd[:-n]]), 0.0, 1.5 * v.coupling.max_pressure)
    assert np.array_equal(pressure[1:], expected[:-1])  # bit for bit, every step
    assert not np.array_equal(pressure[1:], np.clip(cmd[:-1], 0.0, 1.5 * v.coupling.max_pressure))


def test_a_first_order_lag_follows_the_exact_step_response_within_one_step(tmp_path):
    """tau = 0.05 s, no delay, a 4WD step of U = p_max at t = 0. The filter is the exact zero-order-hold solution and
    hands the coupling the lag's value at the end of each step, so filtered_k = U (1 - exp(-(t_k + dt)/tau)) to
    rounding (measured: <= 2e-16 relative), and its distance from the continuous response at t_k,
    U exp(-t_k/tau) (1 - exp(-dt/tau)), is the discretisation error, <= U dt/tau (here 0.18 U at k = 0)."""
    tau = 0.05
    v = load_vehicle(_vehicle_file(tmp_path, _pressure_delay(0.0, tau)))
    res = simulate(v, scenario("ice_acceleration_4wd", duration=0.5)).table
    u = res.awd_pressure_cmd.to_numpy()
    assert np.all(u == v.coupling.max_pressure)  # published: the step, unchanged
    t = res.t.to_numpy()[:-1]
    filtered = res.awd_pressure.to_numpy()[1:]  # the coupling's input over [t_k, t_k+1)
    exact = u[0] * (1.0 - np.exp(-(t + DT) / tau))
    assert np.max(np.abs(filtered - exact)) <= 1e-14 * u[0]
    error = np.abs(filtered - u[0] * (1.0 - np.exp(-t / tau)))
    bound = u[0] * np.exp(-t / tau) * (1.0 - math.exp(-DT / tau))
    assert np.all(error <= bound * (1 + 1e-12) + 1e-14 * u[0])
    assert error.max() <= u[0] * DT / tau and error[0] == pytest.approx(u[0] * (1 - math.exp(-DT / tau)), rel=1e-12)
    assert filtered[-1] == pytest.approx(u[0], rel=1e-3)  # settled after 10 tau


def _filter_plugin(tmp_path: Path, name: str, signal: str, body: str, params: str) -> Path:
    """A one-signal filter plug-in file: ``body`` computes ``out`` from value, state, p; a ``calls`` counter."""
    path = tmp_path / "plugins" / f"{name}.py"
    path.parent.mkdir(exist_ok=True)
    path.write_text(
        "import math\n"
        "from awd_sim.effects import Effect, EffectParam\n\n\n"
        f"def {name}(state, p, t, dt, value):\n"
        "    state.calls += 1\n"
        f"    {body}\n"
        "    return out\n\n\n"
        f"EFFECT = Effect(name={name!r}, summary='test filter', equation='-', signature='-', params=({params},),\n"
        f"    signal={signal!r}, signal_filter={name}, filter_state=(('calls', 'i8'), ('y', 'f8')))\n"
    )
    return path


def _four_filters(tmp_path: Path, enabled: bool) -> dict:
    """One plug-in per filtered signal: pressure delay + lag, a steer lag, a throttle gain, a brake floor."""
    steer = _filter_plugin(tmp_path, "steer_lag", "steer",
                           "state.y = value + (state.y - value) * math.exp(-dt / p['tau']); out = state.y",
                           "EffectParam('tau', 's', 0.01, 1.0, 0.1, 'steer lag')")  # fmt: skip
    throttle = _filter_plugin(tmp_path, "throttle_gain", "throttle", "out = p['gain'] * value",
                              "EffectParam('gain', '1', 0.0, 1.0, 1.0, 'pedal gain')")  # fmt: skip
    brake = _filter_plugin(tmp_path, "brake_floor", "brake", "out = max(value, p['floor'])",
                           "EffectParam('floor', '1', 0.0, 1.0, 0.0, 'least brake')")  # fmt: skip
    return {
        **_pressure_delay(0.03, 0.04, enabled),
        "steer_lag": {"plugin": str(steer), "enabled": enabled, "tau": 0.15},
        "throttle_gain": {"plugin": str(throttle), "enabled": enabled, "gain": 0.6},
        "brake_floor": {"plugin": str(brake), "enabled": enabled, "floor": 0.02},
    }


SLALOM = {"duration": 1.5, "steer_start": 0.2, "steer_period": 1.0}


def test_filters_switched_off_give_the_run_without_plugins_bit_for_bit_and_on_each_acts_once_per_step(tmp_path):
    plain_path = PARAMS / "ice_suv.yaml"
    sc = scenario("ice_slalom_4wd", **SLALOM)
    plain = simulate(load_vehicle(plain_path), sc).table  # the catalogue has no plug-in yet
    off = load_vehicle(_vehicle_file(tmp_path, _four_filters(tmp_path, False), hydraulic_lag=True))
    assert {"pressure_delay", "steer_lag", "throttle_gain", "brake_floor"} <= set(off.effects)
    table_off = simulate(off, sc).table
    for name in plain.columns:
        assert np.array_equal(table_off[name].to_numpy(), plain[name].to_numpy(), equal_nan=True), name
    on = load_vehicle(_vehicle_file(tmp_path, _four_filters(tmp_path, True), hydraulic_lag=True, name="on.yaml"))
    seen = {}
    res = simulate(on, sc, observer=lambda k, c: seen.update(c=c)).table
    # the table keeps the commands as published: the open-loop ones (the slalom's steer sine, the 4WD pressure) as
    # without plug-ins, the brake below the floor the chassis sees (throttle is the driver's speed feedback)
    for name in ("steer", "awd_pressure_cmd"):
        assert np.array_equal(res[name].to_numpy(), plain[name].to_numpy()), name
    assert res.brake.min() < 0.02
    for name in ("yaw_rate", "vx", "engine_speed", "awd_pressure"):  # ... while what the plants see changed
        assert not np.array_equal(res[name].to_numpy(), plain[name].to_numpy()), name
    n = len(res) - 1
    calls = {s: int(f.state(f.names[0]).calls) for s, f in seen["c"].filters.items() if s != "awd_pressure_cmd"}
    assert calls == {"throttle": n + 1, "brake": n, "steer": n}  # the powertrain evaluates step n too
    assert int(seen["c"].filters["awd_pressure_cmd"].state("pressure_delay").head) == n  # its ring advanced n times


def test_graph_with_signal_filter_plugins_equals_inprocess_bitwise(tmp_path):
    """The powertrain, chassis and awd_module nodes apply the plug-ins through the same kernel as simulate()."""
    from awd_sim.bag import bag_to_table
    from awd_sim.launcher import run
    from tests.test_graph_lockstep import assert_graph_equals_inprocess, short_scenario

    veh_path = _vehicle_file(tmp_path, _four_filters(tmp_path, True), hydraulic_lag=True)
    sc_path = short_scenario(tmp_path, "ice_slalom_4wd", **SLALOM)
    info = run(veh_path, sc_path, tmp_path / "bag", timeout=180)  # domain: ROS_DOMAIN_ID, else a free one
    failed = {n: (info.log_dir / f"{n}.log").read_text()[-1500:] for n, rc in info.returncodes.items() if rc != 0}
    assert not failed, (info.returncodes, failed)
    ref = simulate(load_vehicle(veh_path), load_scenario(sc_path)).table
    assert ref.awd_pressure.iloc[3] == 0.0 < ref.awd_pressure_cmd.iloc[0]  # the 3-step delay acted
    assert_graph_equals_inprocess(bag_to_table(info.bag_dir), ref)


def test_the_consumer_faces_apply_the_same_kernel_as_the_loop(tmp_path):
    """A node's SignalFilters call, step by step, gives the pressure the in-process loop handed the coupling."""
    v = load_vehicle(_vehicle_file(tmp_path, _pressure_delay(0.02, 0.03)))
    res = simulate(v, scenario("ice_acceleration_4wd", awd_mode="auto", duration=1.0)).table
    face = build_components(v, scenario("ice_acceleration_4wd", duration=1.0)).filters["awd_pressure_cmd"]
    out = [face(k * DT, DT, cmd) for k, cmd in enumerate(res.awd_pressure_cmd.to_numpy()[:-1])]
    assert np.array_equal(np.clip(out, 0.0, 1.5 * v.coupling.max_pressure), res.awd_pressure.to_numpy()[1:])


def _bad_plugin(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "bad_filter.py"
    path.write_text("from awd_sim.effects import Effect\n" + text)
    return path


_GOOD = "EFFECT = Effect(name='bad_filter', summary='s', equation='e', signature='g', signal_filter={fn}, {rest})\n"
_FN = "def f(state, p, t, dt, value):\n    state.y = value\n    return value\n"


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (_FN + _GOOD.format(fn="f", rest="signal='awd_pressure', filter_state=(('y', 'f8'),)"),
         r"names signal 'awd_pressure'; expected one of the exchanged command signals \['throttle', 'brake', "
         r"'steer', 'awd_pressure_cmd'\]"),
        (_FN + _GOOD.format(fn="f", rest="signal='steer'"), r"declares no state; expected filter_state="),
        (_FN + _GOOD.format(fn="f", rest="signal='steer', filter_state=(('y', float),)"),
         r"filter_state field \('y', <class 'float'>\).*expected \(name, 'f8' \| 'i8' \| 'b1' \[, shape\]\)"),
        ("def f(state, p, t, dt, value):\n    return object()\n"
         + _GOOD.format(fn="f", rest="signal='steer', filter_state=(('y', 'f8'),)"),
         r"the signal_filter f of effect 'bad_filter' cannot be compiled or evaluated: .*\(it must take "
         r"\(state, params, t, dt, value\)"),
        ("def f(state, p, t, dt, value):\n    return value, value\n"
         + _GOOD.format(fn="f", rest="signal='steer', filter_state=(('y', 'f8'),)"),
         r"must return one finite float"),
        (_GOOD.format(fn="None", rest="signal='steer', filter_state=(('y', 'f8'),)"),
         r"gives signal/filter_state but no signal_filter"),
    ],
)  # fmt: skip
def test_a_bad_signal_filter_plugin_is_an_error_naming_the_file_and_what_was_expected(tmp_path, text, message):
    path = _bad_plugin(tmp_path, text)
    with pytest.raises(PluginError, match=message) as err:
        load_plugin(path)
    assert str(err.value).startswith(str(path.resolve()))


def test_the_diagnosis_considers_a_signal_plugin_like_the_other_plugins(tmp_path):
    from awd_sim.workbench.estimators.hypotheses import hypotheses

    v = load_vehicle(_vehicle_file(tmp_path, _pressure_delay(0.0, 0.05, enabled=False), hydraulic_lag=True))
    (h,) = [h for h in hypotheses(v) if h.name == "pressure_delay"]
    assert h.kind == "missing effect" and [p.short for p in h.params] == ["time_constant", "delay"]
    assert "awd_pressure" in h.observables
    switched = h.vehicle(v)
    assert (
        switched.on("pressure_delay")
        and build_components(switched, scenario("ice_acceleration_4wd")).filters["awd_pressure_cmd"].active
    )
