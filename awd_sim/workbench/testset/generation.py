"""A case generated (:func:`make_case`: the truth at refined steps seen by its sensors), the true model, and a
campaign of one car's logs (:func:`campaign_logs`)."""

from __future__ import annotations

import dataclasses
import warnings
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import pandas as pd

from awd_sim.conventions import data_dir
from awd_sim.params import Scenario, Vehicle, load_vehicle
from awd_sim.workbench.generator import Generated, generate
from awd_sim.workbench.residual.measurement import Measurement, measurement_from_table
from awd_sim.workbench.testset.case_table import Case, Expected
from awd_sim.workbench.testset.manoeuvres import (
    coast_down,
    step_steer,
    tip_in,
)
from awd_sim.workbench.testset.truth import (
    REFINE,
    _off,
    sensors_for,
    truth_variant,
)


@dataclass
class MadeCase:
    """A generated case: the truth vehicle as run (variant applied), its table, the measurement."""

    case: Case
    truth_vehicle: Vehicle
    variant: dict[str, float]
    generated: Generated
    measurement: Measurement
    expected: tuple[Expected, ...]


def make_case(case: Case, refine: int = REFINE) -> MadeCase:
    """Generate ``case`` (module doc): truth vehicle with its variant at refined steps, seen by its sensors."""
    truth, variant = truth_variant(case.truth, case.seed)
    expected = tuple(
        dataclasses.replace(e, value=truth.body.mass) if e.parameter == "body.mass" else e for e in case.expected
    )
    g = generate(truth, case.scenario, sensors_for(case.seed), refine=refine, inputs=case.inputs, **case.gen_kwargs)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        meas = measurement_from_table(g.measured, case.name)
    return MadeCase(case, truth, variant, g, meas, expected)


Maker = Callable[[Case], MadeCase]


def true_model(made: MadeCase) -> Vehicle:
    """The model with the hidden change at its true values (what 'the true parameters achieve'): the case's truth
    vehicle before the truth-model variant, with the variant's mass only where the mass is the hidden change."""
    v = made.case.truth
    if any(e.parameter == "body.mass" for e in made.expected):
        v = replace(v, body=replace(v.body, mass=made.truth_vehicle.body.mass))
    return v


#: the campaign car's truth-model variant seed (campaign_logs); its logs' sensors are seeded from it + 1 on
CAMPAIGN_SEED = 100


def _campaign_replay(k: int, duration: float) -> tuple[Scenario, pd.DataFrame]:
    """The k-th replay of :func:`campaign_logs`, ``duration`` [s] long."""
    if k % 4 == 0:
        return tip_in(duration=duration, v0=8.0)
    if k % 4 == 1:
        return step_steer(duration=duration)
    if k % 4 == 2:
        return coast_down(duration=duration)
    return tip_in(duration=duration, v0=14.0, t_step=2.0)


def campaign_logs(out: str | Path, n: int, duration: float = 6.0) -> tuple[list[Path], Path]:
    """A campaign of one car (bench/bench_campaign.py, tests): ``n`` logs of ``duration`` [s] as ``<out>/log_KK.csv``,
    each with a sidecar stating a flat track (grade_angle 0); (the logs, the model's vehicle file). The car: the ICE
    SUV with the truth-model variant of :data:`CAMPAIGN_SEED` at :data:`REFINE`; each log its own sensors
    (:func:`sensors_for`); the model lacks its aero drag. The replays cycle through tip-in at 8 m/s, step steer
    at 20 m/s, coast-down from 30 m/s and tip-in at 14 m/s."""
    from awd_sim.params import save_vehicle
    from awd_sim.table import save_csv

    ice = load_vehicle(data_dir("params") / "ice_suv.yaml")
    truth, _ = truth_variant(ice, CAMPAIGN_SEED)
    model = _off(ice, "aero_drag")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for k in range(n):
        sc, inputs = _campaign_replay(k, duration)
        sc = dataclasses.replace(sc, name=f"log_{k:02d}")
        g = generate(truth, sc, sensors_for(CAMPAIGN_SEED + 1 + k), refine=REFINE, inputs=inputs)
        p = save_csv(g.measured, out / f"log_{k:02d}.csv")
        (out / f"log_{k:02d}.conditions.yaml").write_text("conditions:\n  grade_angle: 0.0\n")
        paths.append(p)
    return paths, save_vehicle(model, out / "model.vehicle.yaml")
