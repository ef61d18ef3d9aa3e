"""Full-factorial parameter sweeps: ``awd-sim sweep --vehicle V --scenario S --grid SPEC --out OUT`` (issue 18).

A grid spec is comma-separated items ``PATH=LOW:HIGH:N`` (N >= 1 equally spaced values from LOW to HIGH, both
included; ``PATH=VALUE`` is one value). PATH is a dotted vehicle parameter path as the fit understands it
(awd_sim.workbench.estimators.knobs.knob: ``body.mass``, ``tire.peak_friction``, ``effects.aero_drag.drag_coefficient``)
or ``scenario.<field>`` for a float field of the scenario (``scenario.target_speed``, ``scenario.torque_split_front``;
a slalom given by cone spacing keeps its spacing: its steering period follows the swept speed). The sweep
simulates every combination (the first item varies slowest) on an executor (awd_sim.executor) and returns one row
per point: the parameter values, then the scenario's summary figures (awd_sim.simulation.summary; NaN where a
figure is undefined) and ``error`` (empty, or why the run failed). An effect whose parameter is swept is switched
on for the sweep. Deterministic: the rows equal single ``simulate()`` runs of the same vehicles and scenarios.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from awd_sim.executor import DaskExecutor, Executor, as_executor
from awd_sim.params import Scenario, Vehicle

__all__ = ["GridError", "GridAxis", "parse_grid", "grid_jobs", "sweep", "write_table"]


class GridError(ValueError):
    """A bad grid spec or parameter path (the message names the item)."""


@dataclasses.dataclass(frozen=True)
class GridAxis:
    """One swept parameter: its dotted path and its values."""

    path: str
    values: tuple[float, ...]


def _number(text: str, item: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise GridError(f"grid item {item!r}: {text!r} is not a number") from None
    if not math.isfinite(x):
        raise GridError(f"grid item {item!r}: {text!r} is not a finite number")
    return x


def _axis(item: str) -> GridAxis:
    path, eq, rng = item.partition("=")
    path = path.strip()
    if not eq or not path or not rng.strip():
        raise GridError(f"grid item {item!r}: expected PATH=LOW:HIGH:N or PATH=VALUE")
    parts = rng.split(":")
    if len(parts) == 1:
        return GridAxis(path, (_number(parts[0], item),))
    if len(parts) != 3:
        raise GridError(f"grid item {item!r}: expected PATH=LOW:HIGH:N (three fields after '=')")
    lo, hi = _number(parts[0], item), _number(parts[1], item)
    if not parts[2].strip().isdigit() or int(parts[2]) < 1:
        raise GridError(f"grid item {item!r}: N = {parts[2]!r}, expected an integer >= 1")
    n = int(parts[2])
    return GridAxis(path, tuple(float(x) for x in np.linspace(lo, hi, n)) if n > 1 else (lo,))


def _scenario_field(path: str, scenario: Scenario) -> str:
    """The Scenario field ``scenario.<field>`` names; GridError unless it is a float field."""
    name = path.partition(".")[2]
    fields = {f.name for f in dataclasses.fields(scenario)}
    if name not in fields:
        raise GridError(f"grid: parameter {path!r}: the scenario has no field {name!r}")
    value = getattr(scenario, name)
    if isinstance(value, bool) or not isinstance(value, float):
        raise GridError(f"grid: parameter {path!r}: expected a float field, got {type(value).__name__} {value!r}")
    return name


def _check_path(path: str, vehicle: Vehicle, scenario: Scenario | None) -> None:
    from awd_sim.workbench.estimators.knobs import knob

    if path.startswith("scenario."):
        if scenario is not None:
            _scenario_field(path, scenario)
        return
    try:
        knob(path, vehicle, bounds=(0.0, 1.0))  # the path only: a sweep may leave the plausible range
    except ValueError as e:
        raise GridError(f"grid: {e}") from None


def parse_grid(spec: str, vehicle: Vehicle, scenario: Scenario | None = None) -> list[GridAxis]:
    """The axes of ``spec`` (module doc), each path checked on ``vehicle`` (and ``scenario.*`` paths on
    ``scenario`` if given); GridError names the bad item."""
    items = [s for s in (x.strip() for x in spec.split(",")) if s]
    if not items:
        raise GridError(f"grid {spec!r}: expected PATH=LOW:HIGH:N[,PATH=LOW:HIGH:N...]")
    axes = [_axis(item) for item in items]
    seen = set()
    for ax in axes:
        if ax.path in seen:
            raise GridError(f"grid: parameter {ax.path!r} appears twice")
        seen.add(ax.path)
        _check_path(ax.path, vehicle, scenario)
    return axes


def _scenario_at(scenario: Scenario, values: dict[str, float]) -> Scenario:
    """``scenario`` with its swept fields at ``values`` (a slalom by cone spacing: period from the speed)."""
    if not values:
        return scenario
    sc = dataclasses.replace(scenario, **values)
    if sc.kind == "slalom" and sc.cone_spacing > 0.0 and ({"target_speed", "cone_spacing"} & set(values)):
        if sc.target_speed <= 0.0:
            raise GridError(f"grid: scenario.target_speed = {sc.target_speed:g}: must be > 0 with cone_spacing")
        sc = dataclasses.replace(sc, steer_period=2.0 * sc.cone_spacing / sc.target_speed)
    return sc


def grid_jobs(
    vehicle: Vehicle, scenario: Scenario, axes: Sequence[GridAxis]
) -> tuple[list[dict[str, float]], list[tuple[Vehicle, Scenario]]]:
    """(the parameter values of every point, its (vehicle, scenario)) over the full factorial of ``axes``, first
    axis slowest."""
    from awd_sim.workbench.estimators.knobs import knob

    setters = [None if ax.path.startswith("scenario.") else knob(ax.path, vehicle, bounds=(0.0, 1.0)) for ax in axes]
    fields = [_scenario_field(ax.path, scenario) if k is None else "" for ax, k in zip(axes, setters, strict=True)]
    points, jobs = [], []
    for combo in itertools.product(*(ax.values for ax in axes)):
        v, sc_values = vehicle, {}
        for k, name, x in zip(setters, fields, combo, strict=True):
            if k is None:
                sc_values[name] = x
                continue
            try:
                v = k.set(v, x, enable=True if k.path.startswith("effects.") else None)
            except (ValueError, TypeError) as e:
                raise GridError(f"grid: {k.path} = {x:g}: {e}") from None
        points.append(dict(zip((ax.path for ax in axes), combo, strict=True)))
        jobs.append((v, _scenario_at(scenario, sc_values)))
    return points, jobs


def _point(job: tuple[Vehicle, Scenario]) -> dict[str, Any]:
    """The summary figures of one sweep point."""
    from awd_sim.simulation import SimulationError, simulate, summary

    v, sc = job
    try:
        figures = summary(simulate(v, sc).table, sc)
    except (SimulationError, ArithmeticError, ValueError) as e:
        return {"error": str(e).splitlines()[0]}
    return {**{k: (math.nan if x is None else x) for k, x in figures.items()}, "error": ""}


def _points(jobs: Sequence[tuple[Vehicle, Scenario]]) -> list[dict[str, Any]]:
    """The rows of a few points: one task of the executor (module level, so it runs on any back end)."""
    return [_point(j) for j in jobs]


def _task_size(n_points: int, workers: int) -> int:
    """Points per task: one point on a small grid, up to 16 on a large one (a Dask task costs ~1 ms to hand out,
    a 12 s run ~3 ms), so that each worker still gets >= 8 tasks to balance the load."""
    return max(1, min(16, n_points // (8 * workers)))


def sweep(
    vehicle: Vehicle,
    scenario: Scenario,
    axes: Sequence[GridAxis],
    executor: int | Executor | None = None,
    progress: Callable[[int], None] | None = None,
) -> pd.DataFrame:
    """One row per grid point (module doc) in grid order; ``executor``: an awd_sim.executor back end or a core
    count (None: all cores); ``progress(n)`` is called after every n points done."""
    ex = as_executor(executor)
    points, jobs = grid_jobs(vehicle, scenario, axes)
    if isinstance(ex, DaskExecutor):
        ex.warm(vehicle, scenario)  # every worker loads (or compiles) the kernels before the first point
    size = _task_size(len(jobs), ex.workers)
    tasks = [jobs[i : i + size] for i in range(0, len(jobs), size)]
    per_call = 4 * ex.workers  # tasks per map call: a progress update after each
    rows: list[dict[str, Any]] = []
    for i in range(0, len(tasks), per_call):
        batch = tasks[i : i + per_call]
        for task_rows in ex.map(_points, batch):
            rows += task_rows
        if progress is not None:
            progress(sum(len(t) for t in batch))
    table = pd.DataFrame([{**p, **r} for p, r in zip(points, rows, strict=True)])
    return table[[c for c in table.columns if c != "error"] + ["error"]]


def write_table(table: pd.DataFrame, out: str | Path) -> Path:
    """Write ``table`` as Parquet (``.parquet``, pyarrow) or CSV (``.csv``); GridError for another suffix."""
    path = Path(out)
    if path.suffix == ".parquet":
        table.to_parquet(path, index=False)
    elif path.suffix == ".csv":
        table.to_csv(path, index=False)
    else:
        raise GridError(f"{path}: expected an output file ending in .parquet or .csv")
    return path
