"""In-process co-simulation of the five components, in the exchange order the node graph uses.

Each co-simulation step k (t_k = k * cosim_step):

1. ``chassis`` and ``awd_module`` publish their state-only outputs at t_k;
2. ``driver`` reads the chassis state -> throttle, brake, steer (and a replayed awd_pressure_cmd);
3. ``awd_controller`` reads wheel speeds (and the replayed command) -> awd_pressure_cmd;
4. ``powertrain`` reads throttle and wheel speeds -> carrier torques and reflected inertias;
5. every component advances to t_{k+1} with those inputs held (zero-order hold).

A signal-filter plug-in on throttle, steer, brake or awd_pressure_cmd is applied by the component that consumes
the command (awd_sim.models.signal_filters); the table records the command as published.

This order is derived from the components' declarations (awd_sim.models.interconnect.schedule); the ROS nodes
(awd_sim.nodes) and the Python scheduler (interconnect.run) step the blocks of :func:`component_blocks`, the
compiled loop the same kernels in the same order, so the three agree bit for bit (tests). Deterministic: no
randomness, no wall clock.
"""

from __future__ import annotations

import dataclasses
import multiprocessing as mp
import sys
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING

import numba
import numpy as np

from awd_sim.conventions import TABLE_COLUMNS
from awd_sim.executor import Executor, as_executor
from awd_sim.models.awd_controller import AwdController
from awd_sim.models.blocks import AwdControllerBlock, AwdModuleBlock, ChassisBlock, DriverBlock, PowertrainBlock
from awd_sim.models.chassis import ChassisModel, Energy, NonFiniteStateError
from awd_sim.models.compiled import record, records
from awd_sim.models.cosim_loop import TABLE, ChassisArgs, CouplingArgs, DriverArgs, EvArgs, ice_args, run_ev, run_ice
from awd_sim.models.coupling import COUPLING_PARAMS, COUPLING_STATE, AwdModule
from awd_sim.models.driver import Driver, follows_speed, replay_inputs
from awd_sim.models.interconnect import Block
from awd_sim.models.powertrain_ev import EvPowertrainModel
from awd_sim.models.powertrain_ice import IcePowertrainModel
from awd_sim.models.signal_filters import InputFilters, SignalFilters, input_filters
from awd_sim.params import Scenario, Vehicle

if TYPE_CHECKING:  # pandas is imported where a table is made: a node process builds its block without it
    import pandas as pd

__all__ = [
    "Components", "build_components", "SimulationError", "SimResult", "simulate", "simulate_batch", "summary",
    "compile_kernels", "parallel_map", "logged_start", "component_blocks",
]  # fmt: skip


class SimulationError(RuntimeError):
    """A run failed; ``partial`` holds the table computed until then."""

    def __init__(self, message: str, partial: pd.DataFrame):
        super().__init__(message)
        self.partial = partial

    def __reduce__(self):  # picklable, so a failing variant in simulate_batch's worker pool reports back
        return (SimulationError, (str(self), self.partial))


@dataclass
class Components:
    """The five component models of one vehicle + scenario, and the signal filters their consumers apply
    (``filters[signal]``, awd_sim.models.signal_filters: throttle in the powertrain, steer and brake in the
    chassis, awd_pressure_cmd in the coupling)."""

    driver: Driver
    controller: AwdController
    awd: AwdModule | None
    powertrain: IcePowertrainModel | EvPowertrainModel
    chassis: ChassisModel
    n_steps: int
    dt: float
    filters: dict[str, SignalFilters]


def _load_replay(path: str) -> pd.DataFrame:
    """Replay inputs from a canonical CSV or from a rosbag2 bag directory (recorded by the graph or a test rig)."""
    if Path(path).is_dir():
        from awd_sim.bag.importer import bag_to_table

        return bag_to_table(path)
    from awd_sim.table import load_csv

    return load_csv(path)


#: [s] after a log's first row: the window in which the first finite sample of a start-state signal is taken (a
#: signal on a slower raster, e.g. a 10 Hz gear on a 100 Hz grid, has no sample in the first row)
START_WINDOW_S = 0.2


def logged_start(table: pd.DataFrame) -> dict:
    """The state a replay starts from, read off a log's first finite samples (within :data:`START_WINDOW_S`):
    ``gear`` (>= 1, rounded), ``engine_speed`` [rad/s] (> 0), ``awd_pressure`` [Pa] (>= 0) where logged.

    The keys are those of :class:`awd_sim.params.Scenario`'s ``initial_gear``, ``initial_engine_speed`` and
    ``initial_awd_pressure`` (what :func:`awd_sim.workbench.replay.openloop.replay_scenario` stores from a log)."""
    t = table["t"].to_numpy(dtype=float)
    near = t <= t[0] + START_WINDOW_S

    def first(name: str) -> float | None:
        if name not in table.columns:
            return None
        y = table[name].to_numpy(dtype=float)[near]
        ok = np.isfinite(y)
        return float(y[ok][0]) if ok.any() else None

    out: dict = {}
    if (gear := first("gear")) is not None and gear >= 1:
        out["initial_gear"] = int(round(gear))
    if (we := first("engine_speed")) is not None and we > 0:
        out["initial_engine_speed"] = we
    if (p := first("awd_pressure")) is not None and p >= 0:
        out["initial_awd_pressure"] = p
    return out


def _start(scenario: Scenario, table: pd.DataFrame | None) -> dict:
    """The scenario's start state (its ``initial_*`` fields), filled from ``table``'s :func:`logged_start` where
    the scenario leaves them at 0 (a replay scenario file names its log, not the log's state)."""
    out = {k: getattr(scenario, k) for k in ("initial_gear", "initial_engine_speed", "initial_awd_pressure")}
    for k, v in (logged_start(table) if table is not None else {}).items():
        if not out[k]:
            out[k] = v
    return out


def _first_throttle(table: pd.DataFrame, default: float) -> float:
    thr = table["throttle"].iloc[0] if "throttle" in table.columns else np.nan
    return default if not np.isfinite(thr) else min(max(float(thr), 0.0), 1.0)


def build_components(vehicle: Vehicle, scenario: Scenario, replay: pd.DataFrame | None = None) -> Components:
    """Instantiate the component models (what each node does at start-up)."""
    dt, h = scenario.cosim_step, scenario.internal_step
    if scenario.torque_split_front >= 0.0 and vehicle.ev is not None:
        ev = dataclasses.replace(vehicle.ev, torque_split_front=scenario.torque_split_front)
        vehicle = dataclasses.replace(vehicle, ev=ev)
    rep = None
    v0 = scenario.initial_speed
    throttle, table = scenario.initial_throttle, None
    if scenario.kind == "replay":
        table = replay if replay is not None else _load_replay(scenario.replay_file)
        rep = replay_inputs(table, scenario.replay_file or "<replay table>", follows_speed(scenario, table))
        if "vx" in table.columns and np.isfinite(table["vx"].iloc[0]):
            v0 = float(table["vx"].iloc[0])
        throttle = _first_throttle(table, throttle)
    start = _start(scenario, table)
    chassis = ChassisModel(vehicle, dt, h, initial_speed=v0)
    if vehicle.powertrain_type == "ice":
        pt = IcePowertrainModel(vehicle, dt, h)
        pt.start_logged(v0, throttle, start)
    else:
        pt = EvPowertrainModel(vehicle, dt, h)
    awd = AwdModule(vehicle, dt) if vehicle.coupling is not None else None
    if awd is not None and start["initial_awd_pressure"] > 0:
        awd.start(start["initial_awd_pressure"])
    n_steps = int(round(scenario.duration / dt))
    controller = AwdController(vehicle, scenario)
    return Components(Driver(scenario, dt, rep), controller, awd, pt, chassis, n_steps, dt, input_filters(vehicle))


def component_blocks(c: Components, replay: bool) -> dict[str, Block]:
    """The five components of ``c`` as the blocks of awd_sim.models.interconnect, by node name (each with the
    signal filter its node applies); ``replay``: the scenario replays a log (the controller passes on a logged
    awd_pressure_cmd)."""
    return {
        "chassis": ChassisBlock(c.chassis, c.filters["steer"], c.filters["brake"], c.dt),
        "awd_module": AwdModuleBlock(c.awd, c.filters["awd_pressure_cmd"], c.dt),
        "driver": DriverBlock(c.driver),
        "awd_controller": AwdControllerBlock(c.controller, c.driver, replay),
        "powertrain": PowertrainBlock(c.powertrain, c.filters["throttle"], c.dt),
    }


@dataclass
class SimResult:
    table: pd.DataFrame
    energy: Energy
    wall_time: float
    vehicle: str = ""
    scenario: str = ""
    extra: dict = field(default_factory=dict)


def loop_arguments(c: Components) -> tuple:
    """(loop kernel, its component arguments) of awd_sim.models.cosim_loop for components ``c``: the record arrays
    the components' Python faces hold, so the compiled loop and the faces (and the nodes) share one state."""
    ch, drv, pt = c.chassis, c.driver, c.powertrain
    awd = CouplingArgs(True, c.awd._p, c.awd._s) if c.awd else CouplingArgs(False, *_NO_COUPLING_RECORDS)
    chassis = ChassisArgs(*ch._args, ch._y)
    driver = DriverArgs(drv.params, drv._state, drv.grid, drv._y, drv.replays_pressure)
    filters = InputFilters(**{s: f.args for s, f in c.filters.items()})
    if isinstance(pt, IcePowertrainModel):
        return run_ice, (chassis, driver, c.controller._p, awd, ice_args(pt), filters)
    ev = pt.ev
    powertrain = EvArgs(pt._p, float(pt.inertia_front), float(pt.inertia_rear),
                        float(ev.motor_front.reduction_ratio), float(ev.motor_rear.reduction_ratio))  # fmt: skip
    return run_ev, (chassis, driver, c.controller._p, awd, powertrain, filters)


_NO_COUPLING_RECORDS = (record(COUPLING_PARAMS), record(COUPLING_STATE))  # typed stand-ins (never read)


def simulate(
    vehicle: Vehicle,
    scenario: Scenario,
    replay: pd.DataFrame | None = None,
    progress: Callable[[float], None] | None = None,
    observer: Callable[[int, Components], None] | None = None,
    t_start: float = 0.0,
) -> SimResult:
    """Run ``scenario`` on ``vehicle`` in-process; returns the canonical table (one row per co-sim step), its ``t``
    starting at ``t_start`` [s] (a replay of a log whose time starts there; the loop's own time starts at 0).

    The loop is compiled (awd_sim.models.cosim_loop): it runs in one kernel call, in chunks of 500 steps when
    ``progress(fraction)`` is given, step by step when ``observer(k, components)`` is (called after every step,
    for tests and diagnostics; the components' states are the loop's).
    """
    c = build_components(vehicle, scenario, replay)
    table = records(c.n_steps + 1, TABLE, np.nan)
    run, args = loop_arguments(c)
    chunk = 1 if observer else (500 if progress else c.n_steps + 1)
    t0 = time.perf_counter()
    k = 0
    while k <= c.n_steps:
        end = run(k, k + chunk, c.n_steps, c.dt, *args, table)
        if end < k + chunk and end < c.n_steps:  # the chassis state failed at step `end`
            partial = _frame(table[: end + 1])
            try:
                c.chassis._check_finite()
                c.chassis._check_bounds()
            except NonFiniteStateError as e:
                raise SimulationError(f"{vehicle.name} / {scenario.name}: {e}", partial) from e
            raise SimulationError(f"{vehicle.name} / {scenario.name}: the chassis state failed", partial)
        if observer and k < c.n_steps:
            observer(k, c)
        if progress:
            progress(min(k * c.dt / scenario.duration, 1.0))
        k += chunk
    if t_start:
        table["t"] += t_start  # on the records: a column set on the table's frame would copy all the others
    return SimResult(_frame(table), c.chassis.energy, time.perf_counter() - t0, vehicle.name, scenario.name)


assert TABLE.names == tuple(TABLE_COLUMNS) and TABLE.itemsize == 8 * len(TABLE_COLUMNS)  # rows are plain f8


@cache
def _columns() -> pd.Index:
    """The table's column index: immutable, shared by every table."""
    import pandas as pd

    return pd.Index(TABLE_COLUMNS)


def _frame(table: np.ndarray) -> pd.DataFrame:
    """The canonical table (TABLE_COLUMNS) of loop records: the rows viewed as a float matrix, not copied (the
    caller hands ``table`` over and writes it no more)."""
    import pandas as pd

    values = np.asarray(table).view(np.float64).reshape(len(table), len(TABLE_COLUMNS))
    return pd.DataFrame(values, columns=_columns(), copy=False)


def compile_kernels(vehicle: Vehicle, scenario: Scenario) -> float:
    """Compile (or load from the on-disk cache) every kernel a run of ``vehicle`` on ``scenario`` uses, by
    simulating two steps in-process; returns the wall time [s]. The launcher calls it before it starts the nodes,
    so they load the cache instead of compiling at once, each on its own (awd_sim.models.compiled)."""
    t0 = time.perf_counter()
    short = dataclasses.replace(scenario, kind="acceleration", duration=2 * scenario.cosim_step, replay_file="")
    simulate(vehicle, short)
    return time.perf_counter() - t0


def _run_one(args: tuple[Vehicle, Scenario, pd.DataFrame | None]) -> SimResult:
    return simulate(*args)


def parallel_map(fn: Callable, jobs: Sequence, processes: int | None = None) -> list:
    """``[fn(job) for job in jobs]`` on ``processes`` cores (default: all), in input order.

    Threads of this process: the compiled loop releases the GIL (awd_sim.models.compiled.kernel), so the loops
    run in parallel while one thread builds its components or its table. Under NUMBA_DISABLE_JIT the loops are
    Python, so ``fn`` runs in worker processes instead (``fn`` and the jobs must then pickle). An exception of ``fn``
    is raised here (the first in input order)."""
    import os

    n = min(processes or os.cpu_count() or 1, len(jobs))
    if n <= 1:
        return [fn(j) for j in jobs]
    if not numba.config.DISABLE_JIT:
        with ThreadPoolExecutor(n) as pool:
            return list(pool.map(fn, jobs))
    ctx = mp.get_context("fork" if sys.platform != "win32" else "spawn")
    with ctx.Pool(n) as pool:
        return pool.map(fn, jobs, chunksize=max(1, len(jobs) // (4 * n)))


def simulate_batch(
    vehicles: Sequence[Vehicle],
    scenario: Scenario,
    replay: pd.DataFrame | None = None,
    processes: int | Executor | None = None,
) -> list[SimResult]:
    """Run N vehicle variants on one scenario on ``processes`` cores (default: all, :func:`parallel_map`) or on an
    executor (awd_sim.executor: serial, local, Dask); results come back in input order and equal the serial runs
    exactly; a failed variant raises its SimulationError (the first in input order)."""
    return as_executor(processes).map(_run_one, [(v, scenario, replay) for v in vehicles])


def _crossing(t: np.ndarray, y: np.ndarray, level: float) -> float | None:
    idx = np.nonzero(y >= level)[0]
    if len(idx) == 0:
        return None
    i = idx[0]
    if i == 0:
        return float(t[0])
    return float(t[i - 1] + (level - y[i - 1]) * (t[i] - t[i - 1]) / (y[i] - y[i - 1]))


def summary(table: pd.DataFrame, scenario: Scenario) -> dict[str, float | None]:
    """Key figures: 0-100 km/h time [s] from the throttle step and from t = 0, distance [m], peak a_x; slalom peaks."""
    t, vx, x = table["t"].to_numpy(), table["vx"].to_numpy(), table["x"].to_numpy()
    out: dict[str, float | None] = {"duration_s": float(t[-1]), "final_speed_mps": float(vx[-1])}
    if scenario.kind == "acceleration":
        t_start = scenario.step_time
        t100 = _crossing(t, vx, 100 / 3.6)
        out["time_0_100_s"] = None if t100 is None else t100 - t_start
        out["time_0_100_from_start_s"] = t100
        out["peak_ax_mps2"] = float(table["ax"].max())
        out["distance_0_100_m"] = None if t100 is None else float(np.interp(t100, t, x) - np.interp(t_start, t, x))
    else:
        out["peak_ay_mps2"] = float(table["ay"].abs().max())
        out["peak_yaw_rate_radps"] = float(table["yaw_rate"].abs().max())
        out["mean_speed_mps"] = float(vx.mean())
    return out
