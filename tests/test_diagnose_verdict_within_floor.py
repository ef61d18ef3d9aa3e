"""A clear hit is not discarded because the starting model is within its floor (issue 17, 5): the best hypothesis
is claimed when it leads both the starting model and the runner-up by DELTA_SIGNIFICANT in the criterion."""

from __future__ import annotations

from types import SimpleNamespace

from awd_sim.workbench import verdict as V
from awd_sim.workbench.diagnose import _leads_within_floor
from awd_sim.workbench.hypotheses import hypotheses


def _result(ice, name: str, value: float, bic: float):
    h = next(h for h in hypotheses(ice) if h.name == name)
    return SimpleNamespace(name=name, hypothesis=h, values={h.params[0].short: value}, bic=bic)


def test_a_drag_coefficient_far_ahead_of_start_and_runner_up_is_claimed(ice):
    drag = _result(ice, "aero_drag.drag_coefficient", 0.4496, bic=-30.0)
    rr = _result(ice, "rolling_resistance.coefficient", 0.013, bic=-30.0 + V.DELTA_SIGNIFICANT + 1)
    assert _leads_within_floor([drag, rr], [drag, rr], drag)


def test_a_hit_the_runner_up_nearly_matches_is_not_claimed(ice):
    drag = _result(ice, "aero_drag.drag_coefficient", 0.4496, bic=-30.0)
    rr = _result(ice, "rolling_resistance.coefficient", 0.013, bic=-30.0 + V.DELTA_SIGNIFICANT - 1)
    assert not _leads_within_floor([drag, rr], [drag, rr], drag)


def test_a_hit_pinned_at_its_bound_or_not_significant_is_not_claimed(ice):
    h = next(h for h in hypotheses(ice) if h.name == "aero_drag.drag_coefficient")
    at_bound = _result(ice, "aero_drag.drag_coefficient", h.params[0].high, bic=-50.0)
    assert not _leads_within_floor([at_bound], [at_bound], at_bound)
    drag = _result(ice, "aero_drag.drag_coefficient", 0.4496, bic=-30.0)
    assert not _leads_within_floor([drag], [], drag)
