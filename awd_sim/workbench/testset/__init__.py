"""A diagnosis test set without the inverse crime: the truth differs from the model in ways no hypothesis covers.

Every case has a *model* (what the user has: a reference vehicle with something missing or wrong) and a *truth*
(what the proving ground measured). The truth is built from the model's reference vehicle by

1. the hidden change the case is about (an effect the model lacks, a base parameter the model has wrong, two
   of those, or a change outside every hypothesis);
2. a **truth-model variant** that no hypothesis can express (drawn per case from ``numpy.random.default_rng``
   of the case seed): another lateral tyre curve (``Tire.shape_factor_lateral`` U(1.25, 1.45),
   ``curvature_factor_lateral`` U(-0.3, 0.5)), degressive cornering stiffness
   (``cornering_stiffness_load_sensitivity`` U(0.15, 0.25)), pitch and roll lags of the load transfer
   (``Body.pitch_time_constant``, ``roll_time_constant`` U(0.05, 0.1) s), and the mass off by U(-3, +3) %;
   these tyre/body parameters are excluded from the hypotheses (:mod:`awd_sim.workbench.estimators.hypotheses`);
3. a finer solver: the truth runs at the scenario's steps / :data:`REFINE` (1 ms / 0.25 ms for the ICE
   scenarios), the diagnosed model at the defaults (10 ms / 2.5 ms);
4. imperfect sensors (:class:`awd_sim.workbench.generator.SensorModel`): noise, mixed rates, a per-signal scale
   error N(0, 1.5 %), biases (noise-ratio and absolute per unit), a log time offset U(10, 40) ms, dropouts.

Manoeuvres: acceleration (4WD, 2WD), roll-away (throttle step after 3 s released), slalom (normal, limit,
low-speed), AWD pressure steps (2WD run, bench command sequence), and replays of generated input tables:
tip-in at a rolling start, step steer at 20 m/s, coast-down from 30 m/s, and a front-drive run that brakes, drives
and brakes again (the CG height's manoeuvre).

Which cases can be found at all is decided by an oracle that knows the change (:func:`signature`: the true model
fits the log significantly better than the starting model); a case whose change the log does not carry is right
when nothing is claimed. Physics that one log cannot separate (``Case.alike``, with the reason) makes an ambiguous
verdict naming both right as well.

:func:`cases` lists the cases (``short=True``: shorter logs for CI); :func:`make_case` generates one
(truth table, measurement, generator record). Expected answers are in :class:`Expected` (hypothesis name as
in :mod:`awd_sim.workbench.estimators.hypotheses`, the fitted parameter's path, the true value in SI).

Modules: :mod:`.case_table` (the cases), :mod:`.truth` (truth variant, sensors, model edits), :mod:`.manoeuvres`,
:mod:`.generation` (:func:`make_case`, :func:`campaign_logs`), :mod:`.scoring` (:func:`signature`, :func:`score`).
"""

from awd_sim.workbench.testset.case_table import Case, Expected, by_name, cases
from awd_sim.workbench.testset.generation import MadeCase, campaign_logs, make_case, true_model
from awd_sim.workbench.testset.manoeuvres import accelerate_brake, coast_down, pressure_steps, step_steer, tip_in
from awd_sim.workbench.testset.scoring import Score, score, signature
from awd_sim.workbench.testset.truth import REFINE, sensors_for, truth_variant

__all__ = [
    "REFINE",
    "Expected",
    "Case",
    "cases",
    "make_case",
    "truth_variant",
    "step_steer",
    "tip_in",
    "coast_down",
    "accelerate_brake",
    "campaign_logs",
    "by_name",
    "MadeCase",
    "sensors_for",
    "pressure_steps",
    "true_model",
    "Score",
    "score",
    "signature",
]
