"""One scheduler from the blocks' declarations (issue 17 item 2): the exchange order, the node graph's waits and
the isolated replays follow from what each block reads and writes; the Python scheduler equals the compiled loop
bit for bit."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from awd_sim.conventions import TABLE_COLUMNS
from awd_sim.models import cosim_loop, interconnect
from awd_sim.models.blocks import PowertrainBlock, PowertrainInGearBlock
from awd_sim.models.interconnect import AlgebraicLoopError, Declaration
from awd_sim.models.powertrain_ice import IcePowertrainModel
from awd_sim.models.signal_filters import SignalFilters
from awd_sim.nodes import graph
from awd_sim.params import load_scenario, load_vehicle
from awd_sim.simulation import build_components, component_blocks, simulate
from awd_sim.workbench.replay.openloop import replay_scenario
from awd_sim.workbench.replay.subsystems import SUBSYSTEMS, replay_chain

ICE, EV = "params/ice_suv.yaml", "params/vf8.yaml"


def test_schedule_runs_state_only_blocks_first_then_each_block_after_what_it_reads():
    assert interconnect.schedule(interconnect.NODE_BLOCKS) == cosim_loop.ORDER
    shuffled = interconnect.schedule(("powertrain", "awd_controller", "driver", "awd_module", "chassis"))
    assert set(shuffled[:2]) == {"chassis", "awd_module"}  # state only: their outputs start the step
    assert shuffled.index("driver") < shuffled.index("powertrain")  # the powertrain reads the driver's throttle


def test_an_algebraic_loop_is_an_error_naming_its_blocks():
    a = Declaration("a", ("y_b",), True, "", declared_outputs=("y_a",))
    b = Declaration("b", ("y_a",), True, "", declared_outputs=("y_b",))
    with pytest.raises(AlgebraicLoopError, match=r"\['a', 'b'\]"):
        interconnect.schedule((a, b))
    c = dataclasses.replace(b, feedthrough=False)  # a state in the loop breaks it
    assert interconnect.schedule((a, c)) == ("b", "a")


def test_two_blocks_writing_one_signal_are_refused():
    with pytest.raises(ValueError, match="awd_torque"):
        interconnect.schedule(("chassis", "clutch_pack"))


def test_the_graph_waits_for_the_topics_its_declarations_read_the_causally_last_first():
    # the wiring of seed 000's co-simulation, written out by hand: who needs whose output at t_k
    assert graph.INPUTS == {
        "chassis": ("/powertrain/axle_torque", "/driver/command", "/awd/capacity"),
        "awd_module": ("/awd/pressure_cmd",),
        "driver": ("/vehicle/twist",),
        "awd_controller": ("/vehicle/wheels",),
        "powertrain": ("/driver/command", "/vehicle/wheels"),
    }
    assert graph.publish_order("chassis")[:2] == ("/vehicle/twist", "/vehicle/wheels")
    assert graph.publish_order("powertrain")[0] == "/powertrain/axle_torque"


def test_a_subsystem_replay_takes_from_the_log_exactly_its_blocks_boundary():
    sub = {s.name: s for s in SUBSYSTEMS}
    assert sub["hydraulics"].inputs == ("awd_pressure_cmd",)
    assert sub["powertrain"].inputs == ("throttle", *interconnect.WHEEL_SPEEDS)
    assert sub["powertrain_in_gear"].inputs == ("throttle", *interconnect.WHEEL_SPEEDS, "gear")
    assert interconnect.boundary(("awd_module", "clutch_pack")) == ("awd_pressure_cmd", *interconnect.WHEEL_SPEEDS)


@pytest.mark.parametrize(
    ("vehicle", "scenario"),
    [(ICE, "params/scenarios/ice_slalom_4wd.yaml"), (ICE, "params/scenarios/ice_acceleration_2wd.yaml"),
     (EV, "params/scenarios/vf8_0_100_50_50.yaml")],
)  # fmt: skip
def test_the_python_scheduler_equals_the_compiled_loop_bit_for_bit(vehicle, scenario):
    v, s = load_vehicle(vehicle), load_scenario(scenario)
    s = dataclasses.replace(s, duration=min(s.duration, 4.0))
    ref = simulate(v, s).table
    c = build_components(v, s)
    out = interconnect.run(list(component_blocks(c, False).values()), c.n_steps, c.dt)
    cols = [col for col in TABLE_COLUMNS if col != "t"]
    assert set(cols) <= set(out)
    for col in cols:
        assert np.array_equal(out[col], ref[col].to_numpy(), equal_nan=True), col


def test_a_replay_through_the_python_scheduler_equals_the_compiled_replay():
    v = load_vehicle(ICE)
    log = simulate(v, dataclasses.replace(load_scenario("params/scenarios/ice_slalom_4wd.yaml"), duration=3.0)).table
    s = replay_scenario(log)
    ref = simulate(v, s, replay=log).table
    c = build_components(v, s, replay=log)
    out = interconnect.run(list(component_blocks(c, True).values()), c.n_steps, c.dt)
    for col in ("vx", "ay", "yaw_rate", "engine_speed", "awd_pressure_cmd", "awd_pressure", "awd_torque"):
        assert np.array_equal(out[col], ref[col].to_numpy(), equal_nan=True), col


def test_a_block_input_nobody_provides_is_named():
    c = build_components(load_vehicle(ICE), load_scenario("params/scenarios/ice_slalom_4wd.yaml"))
    driver = component_blocks(c, False)["driver"]
    with pytest.raises(ValueError, match="'vx'"):
        interconnect.run([driver], 10, c.dt)


def test_the_hydraulics_and_clutch_pack_chain_predicts_the_pack_torque_from_the_command():
    """A slipping pack (friction coefficient 0.01): the chain driven by the logged command and wheel speeds
    gives the car's own pressure exactly and its pack torque (eqs 13-16) where it slips."""
    v = load_vehicle(ICE)
    v = dataclasses.replace(v, coupling=dataclasses.replace(v.coupling, friction_coefficient=0.01))
    log = simulate(v, load_scenario("params/scenarios/ice_acceleration_4wd.yaml")).table
    r = replay_chain(("awd_module", "clutch_pack"), log, v)
    assert np.array_equal(r["awd_pressure"].to_numpy(), log["awd_pressure"].to_numpy())
    torque, logged = r["awd_torque"].to_numpy(), log["awd_torque"].to_numpy()
    slips = np.isfinite(torque)
    assert slips.sum() > 100
    assert np.max(np.abs(torque[slips] - logged[slips])) < 1e-5 * np.max(np.abs(logged))
    with pytest.raises(ValueError, match="awd_pressure_cmd"):
        replay_chain(("awd_module",), log.drop(columns=["awd_pressure_cmd"]), v)


@pytest.mark.parametrize("in_gear", [False, True])
def test_the_compiled_powertrain_replay_equals_the_python_scheduler_bit_for_bit(in_gear):
    """The replays run the powertrain alone in one compiled call (cosim_loop.run_ice_powertrain); on the logged
    throttle, wheel speeds (and gear) it gives what interconnect.run gives for the same block, to the bit."""
    v = load_vehicle(ICE)
    log = simulate(v, dataclasses.replace(load_scenario("params/scenarios/ice_acceleration_4wd.yaml"), duration=9.0))
    tab = log.table
    u = {c: tab[c].to_numpy() for c in ("throttle", *interconnect.WHEEL_SPEEDS, "gear")}
    kind = PowertrainInGearBlock if in_gear else PowertrainBlock

    def block():
        return kind(IcePowertrainModel(v, 0.01, 0.0025), SignalFilters(v, "throttle"), 0.01)

    times = tab["t"].to_numpy()
    record = ("engine_speed",) if in_gear else ("engine_speed", "gear")
    ref = interconnect.run([block()], times.size - 1, 0.01, u, record, times=times)
    got = block().run_compiled(times, u)
    assert np.count_nonzero(np.diff(got["gear"])) == 2  # both upshifts inside
    for k in record:
        assert np.array_equal(got[k], ref[k]), k
