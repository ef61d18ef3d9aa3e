"""One log of a campaign and one hypothesis' campaign result (:mod:`awd_sim.workbench.campaign`, steps 1-2).

A log: its sidecar's conditions C_l, the vehicle as driven on it V_l = apply_conditions(V, C_l), the starting
model's figures and its part table; its evaluator and runs live in its LogHost (:mod:`awd_sim.workbench.campaign_host`).
A hypothesis about a test condition (:data:`CONDITION_HYPOTHESES`) is fitted per log.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from awd_sim.workbench import verdict as V
from awd_sim.workbench.estimators.hypotheses import Hypothesis
from awd_sim.workbench.replay.conditions import Conditions

__all__ = ["CONDITION_HYPOTHESES", "condition_of", "CampaignLog", "CampaignResult"]


#: hypotheses about a test condition (fitted per log) -> the condition key that, stated in a sidecar, holds them
CONDITION_HYPOTHESES = {"road_grade": "grade_angle", "tire.peak_friction": "road_friction"}


def condition_of(h: Hypothesis) -> str | None:
    """The condition key of a per-log hypothesis (:data:`CONDITION_HYPOTHESES`), None for one about the car."""
    return CONDITION_HYPOTHESES.get(h.name, CONDITION_HYPOTHESES.get(h.name.split(".")[0]))


@dataclass
class CampaignLog:
    """One log of a campaign as the joint search sees it: its name, conditions, sizes and the starting model's
    figures. The vehicle as driven on it V_l = apply_conditions(V, C_l), its evaluator, start fit and runs stay in
    its :class:`~awd_sim.workbench.campaign_host.LogHost`, resident on a worker of the campaign's back
    end; ``base_within``, ``q0`` and ``n_sims`` are updated from there."""

    name: str
    source: str
    conditions: Conditions | None
    n: int  # samples of the log's grid
    n_signals: int
    dt: float  # [s] the grid's step
    n_valid: int  # valid samples over all signals
    n_eff0: float  # the starting model's N_eff
    q0: float  # the starting model's profiled SSR
    base_within: tuple = (False, "", 0.0)  # verdict.signals_within of the starting model
    n_sims: int = 0  # simulations run on the log so far
    parts: list = field(default_factory=list)  # hierarchy.SubsystemResult per part
    #: the log holds the manoeuvre that separates the pairs alike by physics (verdict.holds_separating_manoeuvre:
    #: a roll-away or a run driven both ways, for rolling resistance and grade)
    separates_alike: bool = True

    def data_part(self, r: Any) -> Any:
        """The data rows of a profiled residual (Evaluator.data_part): the first n x signals entries."""
        return r[: self.n * self.n_signals]

    def states(self, key: str) -> bool:
        """Whether the log's sidecar states condition ``key``."""
        return self.conditions is not None and getattr(self.conditions, key, None) is not None


@dataclass
class CampaignResult:
    """One hypothesis fitted over the campaign: ``values`` (shared) or ``per_log`` values (SI), the stacked
    criterion ``ic``, per log its SSR, criterion gain ``gain`` (>= DELTA_SIGNIFICANT: evidence) and whether every
    signal reaches the floor (``reaches``); 95 % ``interval`` per value (key ``param`` or ``param@log``)."""

    hypothesis: Hypothesis
    scope: str  # "shared" | "per log"
    values: dict[str, float] = field(default_factory=dict)
    per_log: dict[str, dict[str, float]] = field(default_factory=dict)
    ssr: dict[str, float] = field(default_factory=dict)
    gain: dict[str, float] = field(default_factory=dict)
    reaches: dict[str, bool] = field(default_factory=dict)
    worst: dict[str, tuple[str, float]] = field(default_factory=dict)  # per log: signal, mean e^2 / its limit
    mass_factor: dict[str, float] = field(default_factory=dict)
    interval: dict[str, tuple[float, float]] = field(default_factory=dict)
    ic: float = float("inf")
    k: int = 0
    at_bound: bool = False

    @property
    def name(self) -> str:
        """The hypothesis' name."""
        return self.hypothesis.name

    def evidence(self) -> list[str]:
        """The logs whose criterion this hypothesis lowers significantly."""
        return [n for n, g in self.gain.items() if g >= V.DELTA_SIGNIFICANT]

    def contradicted(self) -> list[str]:
        """The logs that this hypothesis, at its campaign values, leaves above their floor."""
        return [n for n, ok in self.reaches.items() if not ok]

    def statement(self) -> str:
        """The finding in words: the fitted value(s), per log for a condition."""
        p = self.hypothesis.params[0]
        unit = "" if p.unit in ("", "1") else f" {p.unit}"
        if self.scope == "shared":
            return f"{self.name}: {p.short} = {self.values[p.short]:.4g}{unit} (file {p.nominal:.4g})"
        vals = ", ".join(f"{v[p.short]:.4g} on {n}" for n, v in self.per_log.items())
        return f"{self.name} (a condition of each test): {p.short} [{p.unit}] = {vals}"

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name, "scope": self.scope, "statement": self.statement(), "values": self.values,
            "per_log": self.per_log, "interval95": {k: list(v) for k, v in self.interval.items()},
            "criterion": self.ic, "k": self.k, "ssr_per_log": self.ssr, "criterion_gain_per_log": self.gain,
            "reaches_floor_per_log": self.reaches, "worst_per_log": self.worst, "evidence_in": self.evidence(),
            "at_bound": self.at_bound,
            "mass_factor_per_log": self.mass_factor, "units": {p.short: p.unit for p in self.hypothesis.params},
        }  # fmt: skip
