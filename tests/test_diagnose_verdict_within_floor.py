"""A clear hit is not discarded because the starting model is within its floor (issue 17, 5): the best hypothesis
is claimed when it leads both the starting model and the runner-up by DELTA_SIGNIFICANT in the criterion."""

from __future__ import annotations

from awd_sim.workbench import verdict as V
from awd_sim.workbench.diagnosis import HypothesisResult
from awd_sim.workbench.diagnosis.rules import _leads_within_floor
from awd_sim.workbench.estimators.hypotheses import hypotheses


def _result(ice, name: str, value: float, bic: float, half: float = 0.01) -> HypothesisResult:
    h = next(h for h in hypotheses(ice) if h.name == name)
    k = h.params[0].short
    return HypothesisResult(hypothesis=h, values={k: value}, bic=bic, interval={k: (value - half, value + half)})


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


def test_a_change_whose_interval_holds_the_starting_value_is_not_claimed(ice):
    """The starting drag coefficient inside the 95 % interval: the data do not show a change, however far ahead."""
    start = next(h for h in hypotheses(ice) if h.name == "aero_drag.drag_coefficient").params[0].nominal
    drag = _result(ice, "aero_drag.drag_coefficient", start * 1.01, bic=-60.0, half=0.03 * start)
    rr = _result(ice, "rolling_resistance.coefficient", 0.013, bic=0.0)
    assert drag.was_enabled
    assert not _leads_within_floor([drag, rr], [drag, rr], drag)


def test_a_change_within_twice_its_model_form_bound_is_not_claimed(ice):
    """A start within its floor leaves a residual at the model-form level: a change no larger than what a
    model-form error at the floor can cause (twice its bound) is not claimed, however far ahead it is."""
    start = next(h for h in hypotheses(ice) if h.name == "aero_drag.drag_coefficient").params[0].nominal
    drag = _result(ice, "aero_drag.drag_coefficient", start * 1.3, bic=-60.0, half=0.01 * start)
    rr = _result(ice, "rolling_resistance.coefficient", 0.013, bic=0.0)
    drag.interval_parts = {"drag_coefficient": {"model_form_bound": 0.2 * start}}
    assert not _leads_within_floor([drag, rr], [drag, rr], drag)
    drag.interval_parts = {"drag_coefficient": {"model_form_bound": 0.1 * start}}
    assert _leads_within_floor([drag, rr], [drag, rr], drag)
