"""Speed-following replay: a log whose longitudinal inputs are missing or do not drive the car is replayed by a
driver that tracks the log's measured vx; which mode ran is said, and missing channels import with a note."""

from __future__ import annotations

import dataclasses

import numpy as np
import pandas as pd

from awd_sim.models.driver import Driver, replay_inputs
from awd_sim.params import Scenario
from awd_sim.simulation import simulate
from awd_sim.workbench.cli_io import load_any_measurement
from awd_sim.workbench.replay.openloop import longitudinal_mode, simulate_open_loop
from tests.conftest import scenario


def _source_run(ice):
    """A rolling part-throttle acceleration from 14 m/s: pedal ramped 0 -> 0.5 over 2 s, held for 8 s."""
    sc = scenario("ice_acceleration_2wd", duration=10.0, initial_speed=14.0, step_time=0.0, throttle=0.5)
    return simulate(ice, dataclasses.replace(sc, throttle_ramp_time=2.0)).table


def test_log_without_pedal_channels_is_replayed_following_its_speed(ice, tmp_path):
    run = _source_run(ice)
    log = run[["t", "steer", "vx", "ax", "ay", "yaw_rate"]]
    path = tmp_path / "no_pedals.csv"
    log.to_csv(path, index=False)
    meas = load_any_measurement(path)  # no throttle, brake, gear: imports cleanly
    sim = simulate_open_loop(meas, ice)
    notes = " | ".join(sim.attrs["replay_notes"])
    assert "following measured vx" in notes and "no throttle and no brake channel" in notes
    assert "gear: not in the log" in notes
    vm = np.interp(sim["t"], run["t"], run["vx"])
    err = sim["vx"].to_numpy() - vm
    assert np.ptp(vm) > 5.0  # the source run gains more than 5 m/s
    # the speed-following driver stays within 0.6 m/s of it (transient at the gear shifts), RMS within 3 % of the
    # speed change (the tracking target of docs/REAL_LOG.md)
    assert np.abs(err).max() < 0.6 and np.sqrt(np.mean(err**2)) < 0.03 * np.ptp(vm)


def test_acceleration_with_released_pedals_selects_speed_following():
    t = np.arange(0.0, 20.0, 0.02)
    vx = 10.0 + np.clip(t - 5.0, 0.0, 8.0)  # +1 m/s^2 for 8 s with both pedals at 0: cruise control drives
    base = {"t": t, "throttle": np.zeros_like(t), "brake": np.zeros_like(t), "steer": np.zeros_like(t), "vx": vx}
    mode, why = longitudinal_mode(pd.DataFrame(base))
    assert mode == "follow_speed" and "throttle and brake released" in why
    coasting = dict(base, vx=20.0 - 0.3 * t)  # slowing with the pedals released: the logged inputs explain it
    assert longitudinal_mode(pd.DataFrame(coasting))[0] == "inputs"
    pedal = dict(base, throttle=np.where((t > 5) & (t < 13), 0.4, 0.0))  # the pedal drives the acceleration
    assert longitudinal_mode(pd.DataFrame(pedal))[0] == "inputs"
    assert longitudinal_mode(pd.DataFrame(base), "inputs")[0] == "inputs"  # an explicit mode wins


def test_a_pedal_sampled_slower_than_the_log_is_not_read_as_released():
    t = np.arange(0.0, 20.0, 0.005)  # a 200 Hz grid; the pedals are a 50 Hz channel (NaN at 3 rows of 4)
    vx = 10.0 + np.clip(t - 5.0, 0.0, 8.0)
    every4 = np.where(np.arange(t.size) % 4 == 0, 1.0, np.nan)
    throttle = np.where((t > 5) & (t < 13), 0.4, 0.0) * every4
    log = {"t": t, "throttle": throttle, "brake": 0.0 * every4, "steer": np.zeros_like(t), "vx": vx}
    assert longitudinal_mode(pd.DataFrame(log)) == ("inputs", "throttle and brake logged")


def test_explicit_inputs_mode_replays_a_missing_brake_as_zero_with_a_note(ice):
    run = _source_run(ice)
    log = run[["t", "throttle", "steer", "vx", "ay"]]
    sim = simulate_open_loop(log, ice, longitudinal="inputs")
    assert sim["brake"].abs().max() == 0.0
    assert any(n.startswith("brake: not in the log") for n in sim.attrs["replay_notes"])


def test_speed_following_driver_brakes_when_the_target_falls_faster_than_coasting():
    t = np.arange(0.0, 4.0, 0.01)
    table = pd.DataFrame({"t": t, "steer": 0 * t, "vx": 20.0 - 3.0 * t})  # -3 m/s^2: more than drag + engine
    sc = Scenario(name="f", kind="replay", duration=3.0, awd_mode="2wd", replay_file="x")
    drv = Driver(dataclasses.replace(sc, replay_longitudinal="follow_speed"), 0.01, replay_inputs(table, "f", True))
    y = drv.outputs(1.0, 17.0)  # on target at t = 1 s
    assert y["throttle"] == 0.0 and y["brake"] > 0.0
    y_fast = drv.outputs(1.0, 18.0)  # 1 m/s too fast: brakes harder
    assert y_fast["brake"] > y["brake"]
    y_slow = drv.outputs(1.0, 14.0)  # 3 m/s too slow: throttle, no brake
    assert y_slow["throttle"] > 0.0 and y_slow["brake"] == 0.0
