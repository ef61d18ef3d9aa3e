"""The search over every testable hypothesis of one log (:class:`_HypothesisSearch`, its stages from the
mixins of fits, stages, offsets and intervals) and the evaluator it uses."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from awd_sim.params import Vehicle
from awd_sim.workbench import verdict as V
from awd_sim.workbench.diagnosis.constants import (
    LATERAL_SIGNALS,
    STEER_EXCITED_RAD,
)
from awd_sim.workbench.diagnosis.fits import _Fit, _SearchCore
from awd_sim.workbench.diagnosis.intervals import _IntervalStages
from awd_sim.workbench.diagnosis.offsets import _OffsetStages
from awd_sim.workbench.diagnosis.stages import _Stages
from awd_sim.workbench.diagnosis.steps import (
    _mass_u,
    _owns_mass,
)
from awd_sim.workbench.estimators.hypotheses import Hypothesis, hypotheses
from awd_sim.workbench.nuisance import FLOOR_FRACTION, Evaluator
from awd_sim.workbench.residual.measurement import Measurement


def evaluator_for(
    meas: Measurement, vehicle: Vehicle, *, lowpass_hz: float = 5.0, time_offset: float | str | None = "auto",
    processes: int | None = 2, floor_fraction: float | None = None, floor: str = "model-form",
) -> Evaluator:  # fmt: skip
    """The :class:`Evaluator` a diagnosis of ``meas`` uses (module doc, step 1): ``floor`` "model-form" or "noise"."""
    ff = FLOOR_FRACTION if floor_fraction is None else floor_fraction
    return Evaluator(
        meas, vehicle, lowpass_hz=lowpass_hz, time_offset=time_offset, processes=processes, floor_fraction=ff,
        noise_only=floor == "noise",
    )  # fmt: skip


def is_steered(meas: Measurement) -> bool:
    """Whether the log's |steer| exceeds STEER_EXCITED_RAD somewhere (it tests the lateral-only hypotheses)."""
    steer = meas.table["steer"].to_numpy(dtype=float) if "steer" in meas.table.columns else np.zeros(1)
    return bool(np.nanmax(np.abs(steer)) > STEER_EXCITED_RAD) if np.isfinite(steer).any() else False


def _testable_on(ev: Evaluator, meas: Measurement) -> Callable[[Hypothesis], bool]:
    """Whether a hypothesis is testable on this log: it has an observable in the log; a lateral-only one needs
    steering."""
    steered = is_steered(meas)
    # lateral motion the starting model misses counts as excitation too: a side force on a straight run moves
    # ay, yaw_rate, vy, y and yaw without any steering, and a lateral-only hypothesis is what can explain it
    lateral_floor = {c: v for c, v in ev.per_signal_floor(ev.base.r).items() if c in LATERAL_SIGNALS}
    steered = steered or not V.signals_within(lateral_floor)[0]

    def testable(h: Hypothesis) -> bool:
        obs = set(h.observables) & set(ev.signals)
        if h.observables and not obs:
            return False
        return steered or not obs or not obs <= LATERAL_SIGNALS

    return testable


class _HypothesisSearch(_Stages, _OffsetStages, _IntervalStages, _SearchCore):
    """The fits of every testable hypothesis on one log, stage by stage (module doc, steps 1-3): each one's
    :class:`_Fit`, the starting model's searched mass (``base_factor``, its run ``base_sim``), the stage reported
    to ``progress`` and the starting model's N_eff (``n_eff0``, the information criterion's while searching)."""

    def __init__(
        self,
        ev: Evaluator,
        meas: Measurement,
        vehicle: Vehicle,
        effects: Sequence[str] | None,
        *,
        fd_step: float,
        auto_offset: bool,
        progress: Callable[[str, int], None] | None,
        stop_early: bool = True,
    ) -> None:
        self.ev, self.vehicle, self.fd_step = ev, vehicle, fd_step
        self.auto_offset, self.progress = auto_offset, progress
        #: the stopping rule (diagnosis.stopping) on; ``stopped``: each skipped stage and its bound
        self.stop_early, self.stopped = stop_early, {}
        self.stage = "starting model"
        all_hyps = hypotheses(vehicle, effects)
        testable = _testable_on(ev, meas)
        self.hyps = [h for h in all_hyps if testable(h)]
        self.untestable = [h.name for h in all_hyps if h not in self.hyps]
        self.fits = [
            _Fit(h, np.array([p.to_u(p.nominal) for p in h.params] + [_mass_u(1.0)]), [0] if h.params else [],
                 fd_step, _owns_mass(h))
            for h in self.hyps
        ]  # fmt: skip
        # the mass nuisance's searched part (mass_search): the starting model's factor here, each hypothesis' in u
        self.base_factor, self.base_sim = 1.0, ev.obj.base_table
        self.nv = ev.n_valid
        self.n_eff0 = ev.n_eff(ev.base.r)
        self.refined: set[int] = set()
        self.top: list[int] = []
