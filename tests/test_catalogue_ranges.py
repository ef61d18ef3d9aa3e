"""Every value inside an effect's catalogue range simulates, stably, at the default steps (issue 7 item 5).

For each reference vehicle, each effect that applies to it and each of its parameters, the effect is
switched on with that parameter at the low and at the high end of its plausible range (the others at
the vehicle's value or the catalogue default) and driven through a launch and a slalom.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from awd_sim.effects import CATALOGUE
from awd_sim.params import with_effect
from awd_sim.simulation import simulate
from tests.conftest import scenario

SCENARIOS = {"ice": ("ice_acceleration_4wd", "ice_slalom_4wd"), "ev": ("vf8_0_100_50_50",)}


def _cases():
    for vname, ptype in (("ice", "ice"), ("vf8", "ev")):
        for eff in CATALOGUE.values():
            if ptype not in eff.applies_to:
                continue
            for p in eff.params:
                for end in ("low", "high"):
                    yield pytest.param(vname, ptype, eff.name, p.name, end, id=f"{vname}-{eff.name}-{p.name}-{end}")


@pytest.mark.parametrize("vname, ptype, effect_name, param, end", list(_cases()))
def test_effect_parameter_at_the_end_of_its_range_simulates_stably(request, vname, ptype, effect_name, param, end):
    v = request.getfixturevalue(vname)
    eff = CATALOGUE[effect_name]
    values = {p.name: v.value(effect_name, p.name) for p in eff.params}
    values[param] = getattr(eff.param(param), end)
    variant = with_effect(v, effect_name, True, **values)
    for name in SCENARIOS[ptype]:
        sc = scenario(name)
        sc = dataclasses.replace(sc, duration=min(sc.duration, 8.0))
        t = simulate(variant, sc).table  # raises SimulationError on a non-finite or runaway state
        assert np.isfinite(t.drop(columns=["gear"]).to_numpy()).all()
        assert t["vx"].between(-1.0, 80.0).all()
        # no step-to-step alternation of the wheel speeds (the signature of an unstable exchange)
        w = t["wheel_speed_fl"].to_numpy()
        d = np.diff(w)
        flips = np.sum(d[1:] * d[:-1] < 0) / max(len(d) - 1, 1)
        assert flips < 0.35, f"{flips:.0%} of the steps reverse the wheel acceleration"
