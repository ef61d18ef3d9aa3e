"""What is missing or wrong in the model? Hypotheses tested against a measured log, with a verdict.

:func:`diagnose`:

1. Open-loop replay of ``vehicle`` with the measured inputs; residual, nuisance terms and model-form floor as in
   :class:`awd_sim.workbench.nuisance.Evaluator` (every output signal that is not discrete or a torque, including
   x, y, yaw and signals with a small range; per-signal sensor bias and scale and a small mass change profiled out
   with their priors; normalised by noise and the floor). A rolling start's initial speed is fitted to the speed
   sensors (:func:`awd_sim.workbench.replay.openloop.fit_initial_speed`). The log's time offset (``time_offset="auto"``)
   is estimated by cross-correlation of the motion signals on the starting model (and the profiled SSR's minimum
   over the whole range tried after the first screening step, kept if the hypotheses fit better there), kept
   FIXED while the hypotheses are fitted (a per-variant offset would absorb lag-type effects) and re-estimated on
   the best model (at most ``OFFSET_ROUNDS`` times; every kept hypothesis is then re-fitted).
2. Hypotheses: :func:`awd_sim.workbench.estimators.hypotheses.hypotheses` -- every missing (OFF) effect switched on,
   every parameter of an ON effect, and the base vehicle parameters nobody knows exactly (mass, yaw inertia, CG position
   and height, cornering stiffnesses, rolling radius, road friction, engine and rear driveline inertia, shift
   schedule). Start at the vehicle's values.
3. Screening, all hypotheses batched: one bounded Gauss-Newton step on the primary parameter (forward-difference
   Jacobian of step ``fd_step`` in normalised units u = (x - low) / (high - low), ``scipy.optimize.lsq_linear``
   with a trust radius); the ``keep_top`` best by the information criterion get ``screen_iters - 1`` more steps;
   the ``refine_top`` best missing effects with more parameters also fit those (jointly, from the primary-only fit
   and from :data:`REFINE_STARTS` of each other parameter), kept only if the criterion improves by
   ``verdict.DELTA_SIGNIFICANT`` (else the others stay at the file's values: a straight run pins a side force's
   moment, not the force and its lever arm apart).
4. Statistics and verdict: :mod:`awd_sim.workbench.verdict` (effective sample size from the residual's
   autocorrelation; consistent / confident / ambiguous / unexplained, the starting model judged against its own
   floor, a mass or radius change within :data:`NUISANCE_CLAIM` kept as the nuisance, a fit pinned at a bound
   never leading a pair nor standing alone; 95 % intervals = a statistical part inflated by N / N_eff, never
   narrower than the floor, with the time offset profiled, plus the largest shift a model-form error at the floor
   can cause). ``explained_fraction`` = 1 - SSR_h / SSR_0 is reported, not decided on.
5. ``unexplained`` (kept for the CLI's exit code) is true unless the verdict is ``confident``; the residual's
   signature (correlation of each signal's residual with vx, vx^2, ax, ay, |slip|, awd_pressure; a per-signal lag
   test, reported only if the lag is at least two samples and removes at least :data:`LAG_MIN_GAIN` of that
   signal's residual) is always computed.

Every SSR reported comes from a simulation at the reported values (never a linear prediction).

Modules: :mod:`.constants` (tunables), :mod:`.results` (what a diagnosis returns), :mod:`.signature` (the
residual's signature), :mod:`.steps` (finite differences, trust-region steps, the mass factor), :mod:`.search`
with :mod:`.fits`, :mod:`.stages`, :mod:`.offsets` and :mod:`.intervals` (the search, stage by stage),
:mod:`.pairs` (two hypotheses together), :mod:`.stopping` (the pair stages skipped when no pair can reach the
floor: they cannot change the verdict), :mod:`.rules` (the verdict rules), :mod:`.api` (the public functions,
re-exported here).
"""

from awd_sim.workbench.diagnosis.api import apply, diagnose, write_diagnosis
from awd_sim.workbench.diagnosis.constants import EXPLAINED_THRESHOLD
from awd_sim.workbench.diagnosis.results import Candidate, Diagnosis, HypothesisResult, candidates
from awd_sim.workbench.diagnosis.search import evaluator_for
from awd_sim.workbench.diagnosis.signature import residual_signature
from awd_sim.workbench.diagnosis.steps import bounded_step, mass_search, trust_update

__all__ = [
    "EXPLAINED_THRESHOLD",
    "Candidate",
    "HypothesisResult",
    "Diagnosis",
    "candidates",
    "diagnose",
    "apply",
    "write_diagnosis",
    "evaluator_for",
    "residual_signature",
    "bounded_step",
    "mass_search",
    "trust_update",
]
