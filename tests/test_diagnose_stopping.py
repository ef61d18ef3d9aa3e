"""The diagnosis does not spend simulations that cannot change its verdict (awd_sim.workbench.diagnosis.stopping):
the pair stages are skipped on an unexplained log whose candidate pairs cannot reach the floor, and a vehicle
already run on the log is not run again (nuisance.Evaluator.simulate)."""

from __future__ import annotations

import functools
import warnings
from dataclasses import replace

import pytest

from awd_sim.workbench.diagnosis import diagnose
from awd_sim.workbench.generator import SensorModel, generate
from awd_sim.workbench.nuisance import Evaluator
from awd_sim.workbench.residual.measurement import measurement_from_table
from awd_sim.workbench.testset import by_name, make_case
from tests.conftest import scenario


@functools.cache
def _foreign():
    """The test set's change outside every hypothesis: a steering non-linearity on a limit slalom, at the bench
    length (on the short CI log, its pairs' bound is within PAIR_REACH_MARGIN: they are fitted)."""
    return make_case(by_name("steering-nonlinearity/limit-slalom", short=False))


def test_an_unexplained_log_skips_the_pairs_that_cannot_reach_the_floor_and_keeps_its_verdict_and_ranking():
    m = _foreign()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        full = diagnose(m.measurement, m.case.model, stop_early=False)
        short = diagnose(m.measurement, m.case.model)
    assert full.verdict == "unexplained" and full.pair, (full.verdict, full.pair)  # the pairs were fitted, in vain
    assert "pairs" in short.stopped and not full.stopped, (short.stopped, full.stopped)
    assert short.verdict == full.verdict
    assert [r.name for r in short.effects] == [r.name for r in full.effects]
    assert short.best.values == pytest.approx(full.best.values)
    assert short.n_simulations < 0.75 * full.n_simulations, (short.n_simulations, full.n_simulations)


def test_a_vehicle_already_run_on_the_log_is_not_simulated_again(ice):
    g = generate(ice, scenario("ice_acceleration_4wd", duration=3.0), SensorModel(seed=3))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ev = Evaluator(measurement_from_table(g.measured), ice, processes=1, discretisation_floor=False)
    heavy = replace(ice, body=replace(ice.body, mass=1.05 * ice.body.mass))
    light = replace(ice, body=replace(ice.body, mass=0.95 * ice.body.mass))
    n0 = ev.n_sims
    a, b, a2 = ev.simulate([heavy, light, replace(ice, body=replace(ice.body, mass=1.05 * ice.body.mass))])
    assert ev.n_sims == n0 + 2 and a2 is a and b is not a
    assert ev.simulate([light])[0] is b and ev.n_sims == n0 + 2
    assert float(a["vx"].iloc[-1]) != float(b["vx"].iloc[-1])  # a different vehicle is a different run
    ev.set_initial_speed(1.0, ev.obj.base_table)  # another scenario: the same vehicle is run again
    n1 = ev.n_sims
    assert ev.simulate([heavy])[0] is not a and ev.n_sims == n1 + 1
