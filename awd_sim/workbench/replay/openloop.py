"""Drive the model open loop with the inputs of a measured log (replay scenario, awd_mode 'pressure').

The measured driver inputs (``INPUT_SIGNALS``: throttle, brake, steer, awd_pressure_cmd) become a replay table
whose time starts at 0; missing samples are bridged by linear interpolation (ends held), an absent
``awd_pressure_cmd`` is taken as 0 Pa. The initial speed is the median of the finite measured ``vx`` samples
in the first ``v0_window_s`` seconds, taken as 0 (standstill) below ``STANDSTILL_SPEED`` (a noisy zero would
start the wheels slipping). That logged ``vx`` carries its sensor's scale error and bias (1.5 % and 0.03 m/s
are 0.15 m/s at 8 m/s, and a car that starts 2 % slow shifts late all log long), so a rolling start's initial
speed can be **fitted** (:func:`fit_initial_speed`, ``initial_speed="fit"``; the diagnosis always does, where each
sensor's scale and bias are nuisance terms; compare keeps the logged one unless asked): every measured speed
signal votes over the first :data:`V0_WINDOW_S` with the ratio of its mean to the simulated one, and the replay
restarts from the logged speed times the mean vote (votes far from the median left out). The simulated table is
shifted back onto the measured time base, so ``t`` [s] of the result equals ``t`` of the log.

Longitudinal mode (``longitudinal=``): ``inputs`` replays throttle and brake; ``follow_speed`` replays steer
(and the AWD command) while the speed-following driver of :mod:`awd_sim.models.driver` makes throttle and brake
so that the model tracks the measured ``vx``; ``auto`` (default) picks ``follow_speed`` when the log's
longitudinal inputs are missing or incomplete (:func:`longitudinal_mode`: no throttle or no brake channel, or the
car accelerates with both pedals released, e.g. adaptive cruise control). Which mode ran, and why, is in the
simulated table's ``attrs["replay_notes"]``; with ``follow_speed`` vx is an input, so its agreement only shows
that the driver tracked it, and throttle/brake are not compared.

Length limit: :func:`awd_sim.simulation.simulate` keeps every step's row in memory (about 1.7 kB per step,
measured), so a replay longer than :data:`MAX_REPLAY_STEPS` co-simulation steps (6000 s at the default 10 ms,
about 1 GB) is refused before it starts with a :class:`MeasurementError` that says how to split the log.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np
import pandas as pd

from awd_sim.conventions import INPUT_SIGNALS
from awd_sim.executor import LOCAL_MIN_STEPS, Executor, SerialExecutor, as_executor
from awd_sim.params import Scenario, Vehicle
from awd_sim.simulation import SimulationError, logged_start, simulate
from awd_sim.workbench.residual.measurement import Measurement, MeasurementError

STANDSTILL_SPEED = 0.2  # [m/s]
MAX_INITIAL_SPEED = 60.0  # m/s, the scenario's initial_speed range (awd_sim.params.Scenario)
MAX_REPLAY_STEPS = 600_000  # co-simulation steps of one replay (~1.7 kB each in simulate's table: ~1 GB)
#: auto mode: a smoothed (1 s) acceleration above FREE_ACCEL [m/s^2] for at least FREE_ACCEL_TIME [s] with both
#: pedals below PEDAL_OFF means the logged pedals do not drive the car (a 3 % downhill grade gives ~0.3 m/s^2)
FREE_ACCEL, FREE_ACCEL_TIME, PEDAL_OFF = 0.5, 2.0, 0.02
STEP_BYTES = 1700  # [B] memory per simulated step, measured on the ICE SUV (29 columns as Python floats)
#: [s] after the log's start: the window in which the speed signals vote on the initial speed (fit_initial_speed);
#: it starts after the sensors' first samples and ends before the physics the model lacks has had time to act
V0_WINDOW_S = (0.1, 1.5)
#: the signals that vote (each proportional to the car's speed at a rolling start; each with its own sensor)
V0_SIGNALS = (
    "vx", "wheel_speed_fl", "wheel_speed_fr", "wheel_speed_rl", "wheel_speed_rr", "engine_speed",
    "motor_speed_front", "motor_speed_rear",
)  # fmt: skip
V0_MAX_CHANGE = 0.1  # a vote beyond +-10 % of the logged speed is not a sensor error: the logged speed is kept
V0_OUTLIER = 0.05  # a vote more than 5 % from the votes' median (a wheel spinning, a dead sensor) is left out

__all__ = [
    "STANDSTILL_SPEED",
    "MAX_REPLAY_STEPS",
    "check_replay_length",
    "replay_table",
    "longitudinal_mode",
    "replay_scenario",
    "fit_initial_speed",
    "initial_speed",
    "simulate_open_loop",
    "open_loop_batch",
    "open_loop_jobs",
    "run_open_loop_jobs",
]


#: how a run with extreme parameters fails (non-finite state, overflow in a model equation)
_RUN_FAILURES = (SimulationError, ArithmeticError, ValueError)


def _table(measured: pd.DataFrame | Measurement) -> pd.DataFrame:
    return measured.table if isinstance(measured, Measurement) else measured


def _filled(t: np.ndarray, y: np.ndarray, name: str) -> np.ndarray:
    ok = np.isfinite(y)
    if not ok.any():
        raise ValueError(f"open loop: measured input {name!r} has no finite sample")
    return np.interp(t, t[ok], y[ok])


def _has(tab: pd.DataFrame, c: str) -> bool:
    return c in tab.columns and bool(np.isfinite(tab[c].to_numpy(dtype=float)).any())


def longitudinal_mode(measured: pd.DataFrame | Measurement, requested: str = "auto") -> tuple[str, str]:
    """(``"inputs"`` or ``"follow_speed"``, the reason) for a replay of ``measured`` (module doc).

    ``requested``: ``auto``, ``inputs`` or ``follow_speed``; an explicit mode is returned as is (ValueError if
    follow_speed is asked for a log without vx)."""
    if requested not in ("auto", "inputs", "follow_speed"):
        raise ValueError(f"longitudinal mode: expected auto, inputs or follow_speed, got {requested!r}")
    tab = _table(measured)
    if requested == "follow_speed":
        if not _has(tab, "vx"):
            raise ValueError("open loop: following the measured speed needs a 'vx' signal; the log has none")
        return "follow_speed", "requested"
    if requested == "inputs":
        return "inputs", "requested"
    if not _has(tab, "vx"):
        return "inputs", "no measured vx to follow"
    absent = [c for c in ("throttle", "brake") if not _has(tab, c)]
    if absent:
        return "follow_speed", f"the log has no {' and no '.join(absent)} channel"
    t = tab["t"].to_numpy(dtype=float)
    dt = float(np.median(np.diff(t))) if t.size > 1 else 1.0
    vx = _filled(t, tab["vx"].to_numpy(dtype=float), "vx")
    n = max(1, int(round(1.0 / dt)))
    a = np.convolve(np.gradient(vx, t), np.ones(n) / n, mode="same") if t.size > n else np.gradient(vx, t)
    # a pedal not sampled at a row (a 50 Hz channel on a 200 Hz grid, a dropout) is bridged, as the replay does,
    # not read as released
    thr, brk = (_filled(t, tab[c].to_numpy(dtype=float), c) for c in ("throttle", "brake"))
    free = (a > FREE_ACCEL) & (thr <= PEDAL_OFF) & (brk <= PEDAL_OFF)
    t_free = float(free.sum()) * dt
    if t_free >= FREE_ACCEL_TIME:
        return "follow_speed", (
            f"the car accelerates (up to {float(a[free].max()):.2f} m/s^2, {t_free:.1f} s in all) with throttle and "
            "brake released: the logged pedals do not drive it (cruise control or an unlogged input)"
        )
    return "inputs", "throttle and brake logged"


def replay_table(measured: pd.DataFrame | Measurement, follow_speed: bool = False) -> pd.DataFrame:
    """The measured inputs as a replay table (``t`` from 0 s, no NaN); KeyError names missing inputs.

    An absent ``awd_pressure_cmd`` is 0 Pa; an absent ``brake`` is 0 (no braking; say so to the user). With
    ``follow_speed`` the table carries ``vx`` (the target) and only the inputs the log has besides steer."""
    tab = _table(measured)
    t = tab["t"].to_numpy(dtype=float)
    required = ["steer", "vx"] if follow_speed else ["throttle", "steer"]
    missing = [c for c in required if not _has(tab, c)]
    if missing:
        what = "a speed-following replay needs" if follow_speed else "the open loop needs"
        raise KeyError(f"open loop: {what} the signals {missing}, which the log lacks (canonical names, SI units)")
    cols = {"t": t - t[0]}
    for c in INPUT_SIGNALS:
        if follow_speed and c in ("throttle", "brake"):
            continue
        cols[c] = _filled(t, tab[c].to_numpy(dtype=float), c) if _has(tab, c) else np.zeros_like(t)
    if follow_speed:
        cols["vx"] = _filled(t, tab["vx"].to_numpy(dtype=float), "vx")
    return pd.DataFrame(cols)


def replay_notes(measured: pd.DataFrame | Measurement, scenario: Scenario) -> list[str]:
    """What the replay did about the longitudinal inputs and missing channels (for the compare output)."""
    tab = _table(measured)
    follow = scenario.replay_longitudinal == "follow_speed"
    _, why = longitudinal_mode(tab, "auto")
    notes = []
    if follow:
        reason = why if why.startswith(("the car", "the log")) else "requested"
        notes.append(
            f"longitudinal: following measured vx ({reason}); throttle/brake not compared, vx agreement shows "
            "only the speed tracking"
        )
    else:
        notes.append("longitudinal: measured throttle and brake replayed (open loop)")
        if not _has(tab, "brake"):
            notes.append("brake: not in the log, replayed as 0 (no braking)")
    if not _has(tab, "awd_pressure_cmd"):
        notes.append("awd_pressure_cmd: not in the log, replayed as 0 Pa")
    if not _has(tab, "gear"):
        notes.append("gear: not in the log, not compared")
    notes.append(start_note(scenario))
    return notes


def start_note(scenario: Scenario) -> str:
    """What the replay starts from: the logged gear, engine speed and coupling pressure, or what stands in."""
    sc = scenario
    if sc.initial_speed <= STANDSTILL_SPEED:
        parts = ["standstill"]
    else:
        gear = f"gear {sc.initial_gear} (logged)" if sc.initial_gear else "gear from the engine speed or schedule"
        parts = [f"vx {sc.initial_speed:.2f} m/s", gear]
    if sc.initial_engine_speed:
        parts.append(f"engine speed {sc.initial_engine_speed:.1f} rad/s (logged)")
    parts.append(
        f"coupling pressure {sc.initial_awd_pressure:.0f} Pa" + (" (logged)" if sc.initial_awd_pressure else "")
    )
    return "start: " + ", ".join(parts)


def initial_speed(measured: pd.DataFrame | Measurement, v0_window_s: float = 0.1) -> float:
    """Median of the finite ``vx`` [m/s] samples in the first ``v0_window_s`` [s] (first finite one if none);
    0 below ``STANDSTILL_SPEED``."""
    tab = _table(measured)
    if "vx" not in tab.columns:
        return 0.0
    t, vx = tab["t"].to_numpy(dtype=float), tab["vx"].to_numpy(dtype=float)
    ok = np.isfinite(vx)
    if not ok.any():
        return 0.0
    win = ok & (t <= t[0] + v0_window_s)
    v0 = float(np.median(vx[win])) if win.any() else float(vx[ok][0])
    if v0 > MAX_INITIAL_SPEED:  # never clipped: a replay from a speed the log does not have is no result
        src = measured.source if isinstance(measured, Measurement) else "the log"
        raise MeasurementError(
            f"{src}: signal 'vx' starts at {v0:.6g} m/s, above the {MAX_INITIAL_SPEED:g} m/s a replay can start "
            "from; expected vx in m/s (a unit error?)"
        )
    return 0.0 if v0 < STANDSTILL_SPEED else v0


def initial_speed_votes(measured: pd.DataFrame, simulated: pd.DataFrame) -> dict[str, float]:
    """Per :data:`V0_SIGNALS` signal in both tables: mean measured / mean simulated over :data:`V0_WINDOW_S` after
    the log's start (``simulated`` on the measured time base, at least 5 finite samples each, simulated mean above
    0.5 in the signal's unit)."""
    t0 = float(measured["t"].iloc[0])
    lo, hi = t0 + V0_WINDOW_S[0], t0 + V0_WINDOW_S[1]
    tm, ts = measured["t"].to_numpy(dtype=float), simulated["t"].to_numpy(dtype=float)
    votes = {}
    for c in V0_SIGNALS:
        if c not in measured.columns or c not in simulated.columns:
            continue
        ym = measured[c].to_numpy(dtype=float)[(tm >= lo) & (tm <= hi)]
        ys = simulated[c].to_numpy(dtype=float)[(ts >= lo) & (ts <= hi)]
        ym, ys = ym[np.isfinite(ym)], ys[np.isfinite(ys)]
        if ym.size >= 5 and ys.size >= 5 and abs(float(ys.mean())) > 0.5:
            votes[c] = float(ym.mean() / ys.mean())
    return votes


def fit_initial_speed(
    measured: pd.DataFrame | Measurement,
    vehicle: Vehicle,
    scenario: Scenario,
    replay: pd.DataFrame | None = None,
    first: pd.DataFrame | None = None,
) -> tuple[Scenario, pd.DataFrame | None]:
    """(``scenario`` with the fitted initial speed [m/s], the simulated table from it or None if unchanged) for a
    rolling start (module doc): v0 = v_logged * the mean of :func:`initial_speed_votes` of ``vehicle``'s replay from
    v_logged, over the votes within :data:`V0_OUTLIER` of their median (each sensor's scale error averages out).
    A first-order step: every speed signal scales with v0 at a rolling start. Unchanged at standstill,
    when the replay follows the logged vx, without votes, or when the mean vote is more than
    :data:`V0_MAX_CHANGE` off. ``first``: that replay from v_logged (on the measured time base) if the caller has
    run it already; else it is run here."""
    tab = _table(measured)
    v_log = scenario.initial_speed
    if v_log <= STANDSTILL_SPEED or _follow(scenario):  # following the logged vx, the replay starts on it
        return scenario, None
    rep = replay_table(tab, _follow(scenario)) if replay is None else replay
    t0 = float(tab["t"].iloc[0])
    if first is None:
        first = _safe_table((vehicle, scenario, rep, t0))
    votes = np.array(list((initial_speed_votes(tab, first) if first is not None else {}).values()))
    q = 1.0
    if votes.size:  # the mean of the votes near their median: a wheel spinning at the start does not pull it
        near = votes[np.abs(votes - np.median(votes)) <= V0_OUTLIER]
        q = float(near.mean())
    if abs(q - 1.0) > V0_MAX_CHANGE or q == 1.0:
        return scenario, None
    fitted = dataclasses.replace(scenario, initial_speed=v_log * q)
    return fitted, _safe_table((vehicle, fitted, rep, t0))


def replay_scenario(
    measured: pd.DataFrame | Measurement,
    *,
    cosim_step: float | None = None,
    internal_step: float | None = None,
    longitudinal: str = "auto",
) -> Scenario:
    """Replay scenario over the log's duration, awd_mode 'pressure', initial speed from the log, the log's start
    state (gear, engine speed, coupling pressure: :func:`awd_sim.simulation.logged_start`), longitudinal mode
    resolved by :func:`longitudinal_mode` (``replay_longitudinal`` is inputs or follow_speed).

    ``cosim_step``/``internal_step`` [s]: None = the :class:`awd_sim.params.Scenario` defaults.
    """
    tab = _table(measured)
    mode, _ = longitudinal_mode(tab, longitudinal)
    t = tab["t"].to_numpy(dtype=float)
    steps = {k: v for k, v in (("cosim_step", cosim_step), ("internal_step", internal_step)) if v is not None}
    return Scenario(
        name="open_loop_replay",
        kind="replay",
        duration=float(t[-1] - t[0]),
        awd_mode="pressure",
        **steps,
        initial_speed=initial_speed(tab),
        **logged_start(tab),
        replay_longitudinal=mode,
        source="<measured log>",
    )


def check_replay_length(scenario: Scenario, source: str = "<measured log>") -> None:
    """MeasurementError if the replay has more than :data:`MAX_REPLAY_STEPS` steps (memory, module doc)."""
    n = int(round(scenario.duration / scenario.cosim_step))
    if n > MAX_REPLAY_STEPS:
        gb = n * STEP_BYTES / 1e9
        piece = MAX_REPLAY_STEPS * scenario.cosim_step
        raise MeasurementError(
            f"{source}: the log spans {scenario.duration:.0f} s = {n} simulation steps of {scenario.cosim_step:g} s; "
            f"the simulated table would need about {gb:.1f} GB (limit {MAX_REPLAY_STEPS} steps, {piece:.0f} s). "
            f"Split the log into pieces of at most {piece:.0f} s (rows with t in [t0, t0 + {piece:.0f}) s) and "
            "compare each piece"
        )


def _follow(sc: Scenario) -> bool:
    return sc.replay_longitudinal == "follow_speed"


def simulate_open_loop(
    measured: pd.DataFrame | Measurement,
    vehicle: Vehicle,
    scenario: Scenario | None = None,
    *,
    longitudinal: str = "auto",
    initial_speed: str = "logged",
) -> pd.DataFrame:
    """Simulated table of ``vehicle`` driven by the measured inputs, on the measured time base [s].

    ``longitudinal``: module doc (ignored when ``scenario`` is given); ``initial_speed``: ``"logged"`` (the first vx
    samples, module doc) or ``"fit"`` (a rolling start's v0 fitted to the speed signals, :func:`fit_initial_speed`;
    what the diagnosis does); ``attrs["replay_notes"]`` says what ran."""
    if initial_speed not in ("fit", "logged"):
        raise ValueError(f"initial_speed: expected 'fit' or 'logged', got {initial_speed!r}")
    tab = _table(measured)
    sc = scenario or replay_scenario(tab, longitudinal=longitudinal)
    check_replay_length(sc, measured.source if isinstance(measured, Measurement) else "<measured log>")
    rep = replay_table(tab, _follow(sc))
    out = simulate(vehicle, sc, replay=rep, t_start=float(tab["t"].iloc[0])).table
    fitted, refit = fit_initial_speed(tab, vehicle, sc, rep, first=out) if initial_speed == "fit" else (sc, None)
    notes = replay_notes(tab, sc)
    if refit is not None:
        out = refit
        notes.append(
            f"initial speed {fitted.initial_speed:.3f} m/s, fitted to the speed signals (logged vx "
            f"{sc.initial_speed:.3f} m/s)"
        )
    out.attrs["replay_notes"] = notes
    return out


#: below this many steps in all (variants x log rows) a batch runs serially on the local back end: spreading it
#: over cores costs more than it saves (awd_sim.executor.LOCAL_MIN_STEPS, measured by bench/bench_pool.py)
POOL_MIN_STEPS = LOCAL_MIN_STEPS


#: one open-loop run: (vehicle, scenario, replay table, t0 [s] of the log), run by :func:`run_open_loop_jobs`
OpenLoopJob = tuple[Vehicle, Scenario, pd.DataFrame, float]


def open_loop_jobs(
    measured: pd.DataFrame | Measurement,
    vehicles: Sequence[Vehicle],
    *,
    scenario: Scenario | None = None,
    replay: pd.DataFrame | None = None,
) -> list[OpenLoopJob]:
    """The jobs of :func:`open_loop_batch` (one per vehicle), to run with other logs' jobs in one
    :func:`run_open_loop_jobs` (a campaign's batch over all its logs)."""
    tab = _table(measured)
    sc = scenario or replay_scenario(tab)
    rep = replay_table(tab, _follow(sc)) if replay is None else replay
    t0 = float(tab["t"].iloc[0])
    return [(v, sc, rep, t0) for v in vehicles]


def run_open_loop_jobs(jobs: Sequence[OpenLoopJob], processes: int | Executor | None = 2) -> list[pd.DataFrame | None]:
    """The shifted open-loop table of every job (None where a run failed), in input order, on ``processes`` cores
    or an executor; serial below the executor's ``min_steps`` (the jobs' log rows in all)."""
    ex = as_executor(processes)
    steps = sum(len(j[2]) for j in jobs)
    if isinstance(ex, SerialExecutor) or len(jobs) < 2 or steps < ex.min_steps:
        return [_safe_table(j) for j in jobs]
    # each job catches its own failure: a failed run comes back as None from any back end
    return ex.map(_safe_table, jobs)


def open_loop_batch(
    measured: pd.DataFrame | Measurement,
    vehicles: Sequence[Vehicle],
    *,
    processes: int | Executor | None = 2,
    scenario: Scenario | None = None,
    replay: pd.DataFrame | None = None,
) -> list[pd.DataFrame | None]:
    """Open-loop tables of many vehicle variants on ``processes`` cores or on an executor (awd_sim.executor; results
    in input order, equal to serial runs; serial for batches below the executor's ``min_steps``); None for a
    variant whose run failed (non-finite state, overflow). ``replay``: :func:`replay_table` of ``measured`` for
    ``scenario`` if the caller has it already (a fit simulates hundreds of batches of one log)."""
    return run_open_loop_jobs(open_loop_jobs(measured, vehicles, scenario=scenario, replay=replay), processes)


def _safe_table(job: tuple[Vehicle, Scenario, pd.DataFrame, float]) -> pd.DataFrame | None:
    """The shifted open-loop table of one open_loop_batch job (vehicle, scenario, replay, t0 [s]); None if it failed."""
    v, sc, rep, t0 = job
    try:
        return simulate(v, sc, replay=rep, t_start=t0).table
    except _RUN_FAILURES:
        return None
