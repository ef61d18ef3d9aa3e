"""The diagnosis' tunables: search steps, offset and mass rounds, nuisance claims, bounds."""

from __future__ import annotations

from awd_sim.workbench.nuisance import SCALE_PRIOR

EXPLAINED_THRESHOLD = 0.5
COLLINEAR_COS = 0.95
WEAK_COLUMN = 0.2
SCREEN_ITERS = 3
#: refinement starts of every non-primary parameter, in normalised units u = (x - low) / (high - low)
REFINE_STARTS = (0.25, 0.75)
#: Gauss-Newton steps of a joint refinement (they stop early when a step gains < 0.1 %): a valley that is curved
#: in the parameters (a force and its lever arm, whose product is the moment) takes more than a few
REFINE_ITERS = 8
#: smallest finite-difference step in normalised units (the step adapts to the Gauss-Newton step, up to fd_step)
FD_MIN = 0.01
OFFSET_ROUNDS = 2
OFFSET_MOVE_S = 0.0015  # [s] a re-estimated offset that moved less than this is kept
JOINT_OFFSET_ITERS = 6  # Gauss-Newton steps of _HypothesisSearch.joint_offset
JOINT_TOP = 3  # hypotheses fitted with their own time offset (_HypothesisSearch.joint_offsets) ...
JOINT_DELTA = 30.0  # ... if within this of the best criterion
STEER_EXCITED_RAD = 0.005  # a log whose |steer| never exceeds this tests no lateral-only hypothesis, unless the
#: starting model misses its lateral signals (ay, yaw_rate, vy, y, yaw) by more than their floor (a side wind)
LATERAL_SIGNALS = frozenset({"ay", "yaw_rate", "vy", "yaw", "y"})
PAIR_TOP = 4  # pairs of the PAIR_TOP best significant hypotheses are fitted together when no single one suffices
DEBUG = False
MASS_PATHS = frozenset({"body.mass"})  # hypotheses on these paths replace the mass nuisance
INTERVAL_OFFSET_STEP_S = 0.005  # [s] central-difference step of the residual's derivative by the time offset
#: [s] the model-form level of a sample is the largest |residual| within +- this (nuisance.DISCRETISATION_WINDOW_S)
MODEL_FORM_WINDOW_S = 0.15
#: a per-signal lag is reported only if it is >= 2 samples AND shifting by it removes >= this share of the
#: signal's residual sum of squares (a control run, model vs its own noisy output, gives no significant lag)
LAG_MIN_GAIN = 0.1
#: the mass nuisance's non-linear part: relative steps of the mass factor searched around the current one, for the
#: starting model and the MASS_TOP best hypotheses, MASS_ROUNDS times (each hypothesis re-fitted at its new mass)
MASS_SEARCH = (-0.03, -0.015, 0.015, 0.03)
#: the same for a hypothesis on the mass itself (its bounds are wider: a mass 8 % off is a parameter error)
MASS_SEARCH_OWN = (-0.08, -0.04, 0.04, 0.08)
MASS_TOP = 2
MASS_TOP_NEAR = 4  # at most this many hypotheses in a mass stage (MASS_TOP and the near ties)
MASS_ROUNDS = 3
MASS_MOVE = 0.001  # a searched mass factor that moved less than this is kept
#: the mass factor is the last coordinate of every hypothesis' normalised vector u: f = low + u (high - low)
MASS_RANGE = (0.88, 1.12)
#: a hypothesis on one of these base parameters is a finding only beyond +- this share of the file's value [-]:
#: within it a nuisance covers it, and if it alone brings the starting model within its floor the verdict is
#: consistent (the change reported as the nuisance's). The mass: a car loaded 3 % heavier than its file is not a
#: wrong parameter. The rolling radius: one change of every wheel speed within the sensors' scale prior is a
#: calibration matter (and a tyre's radius moves 1-2 % with its pressure, load and speed). An axle's cornering
#: stiffness: a datasheet's value (flat-track rig, nominal pressure and load) holds on the car to about +-10 %
#: (inflation +-0.3 bar, temperature, wear, camber and toe move it that much), so a smaller change is the tyre's
#: tolerance, not a finding (CommonRoad's step-steer control, its tyre translated into the datasheet: C_f +4.8 %).
CORNERING_TOLERANCE = 0.10
NUISANCE_CLAIM = {
    "body.mass": 0.05,
    "wheels.radius": SCALE_PRIOR,
    "tire.cornering_stiffness_front": CORNERING_TOLERANCE,
    "tire.cornering_stiffness_rear": CORNERING_TOLERANCE,
}
BOUND_MARGIN = 1e-3  # a normalised parameter this close to 0 or 1 is at its bound (_at_bound)
#: the pair stages are skipped when every pair's linearised bound of its worst signal's mean e^2 exceeds this many
#: times the reach limit (COMPLETE_FACTOR floor limits) [-] (diagnosis.stopping): the linear model is not exact; on
#: the benches a fitted pair's worst signal ended 0.83-2.7 times the bound, and a wrong skip needs below 1 / this
PAIR_REACH_MARGIN = 2.0
