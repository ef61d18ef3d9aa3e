"""``awd-sim diagnose|loop LOG LOG ... --vehicle V``: the campaign branch of the CLI (awd_sim.workbench.campaign).

Each log is loaded and checked as a single log is (:func:`awd_sim.workbench.cli_io.load_quietly`), against the
vehicle as driven on it (its sidecar's conditions applied). Exit codes as ``diagnose``'s: 0 consistent or
confident, 1 unexplained or ambiguous, 2 bad input (naming the file), 3 a model run diverged.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

import pandas as pd

from awd_sim.executor import Executor, as_executor, executor_of
from awd_sim.params import Vehicle, load_vehicle, save_vehicle
from awd_sim.progress import Progress
from awd_sim.simulation import SimulationError
from awd_sim.workbench.campaign import Campaign, CampaignResult, condition_of, diagnose_campaign, format_campaign
from awd_sim.workbench.cli_io import InputError, Loaded, announce, load_quietly
from awd_sim.workbench.replay.conditions import Conditions, apply_conditions, conditions_for_log
from awd_sim.workbench.residual.measurement import Measurement, MeasurementError

__all__ = [
    "load_campaign", "reading_processes", "diagnose_campaign_cmd", "loop_campaign_cmd", "log_names", "campaign_vehicle",
]  # fmt: skip


def log_names(paths: Sequence[Path]) -> list[str]:
    """A short unique name per log: its stem, or its parent folder and stem when stems repeat."""
    stems = [p.stem if p.suffix else p.name for p in paths]
    return [f"{p.parent.name}/{s}" if stems.count(s) > 1 else s for p, s in zip(paths, stems, strict=True)]


def load_campaign(
    paths: Sequence[Path], vehicle: Vehicle, channels: str | None = None, dbc: Sequence[str] | None = (),
    sensors: str | None = None, processes: int | Executor | None = 1,
) -> list[tuple[str, Measurement, Conditions | None]]:  # fmt: skip
    """(name, checked measurement, conditions) of every log: its sidecar read, the logger's sensors file applied
    (``sensors`` or ``sensors.yaml`` in the log's folder, awd_sim.workbench.residual.sensors), the log checked
    against the vehicle as driven on it; read on the back end ``processes`` (Executor.map_reading: the local one
    reads the logs in forked processes), the warnings and notes printed here in the logs' order."""
    from awd_sim.workbench.residual.sensors import sensors_for_log

    conds = [conditions_for_log(p) for p in paths]
    jobs = [(p, apply_conditions(vehicle, c), channels, dbc, sensors_for_log(p, sensors)) for p, c in
            zip(paths, conds, strict=True)]  # fmt: skip
    read = as_executor(processes).map_reading(_load_job, jobs)
    return [(name, announce(got), c) for name, got, c in zip(log_names(paths), read, conds, strict=True)]


def reading_processes(args: argparse.Namespace) -> int:
    """The processes of this machine that read a campaign's logs (its files): ``--processes``, or every core with a
    Dask back end (whose workers may be elsewhere). Called before the Dask client exists, so that the reading
    processes are forked from a process without the client's threads."""
    import os

    if getattr(args, "scheduler", None) or getattr(args, "dask_local", None):
        return os.cpu_count() or 1
    n = getattr(args, "processes", 2)
    return (os.cpu_count() or 1) if n is None else n


def _load_job(job: tuple) -> Loaded:
    """One log of :func:`load_campaign` (module level: a forked worker unpickles it by name)."""
    return load_quietly(*job)


def _refuse_single_log_options(args: argparse.Namespace) -> None:
    """InputError for an option that only has a meaning on one log."""
    for opt, why in (("by_part", "the part table is in the campaign's output"), ("rank", "no forced candidate"),
                     ("conditions", "each log's sidecar <log>.conditions.yaml gives its conditions")):  # fmt: skip
        if getattr(args, opt, None):
            raise InputError(f"--{opt.replace('_', '-')}: not with several logs ({why})")


def diagnose_campaign_cmd(args: argparse.Namespace, paths: Sequence[Path]) -> int:
    """``diagnose`` on several logs: the campaign, its table and verdict; --json, --apply (a confident finding
    about the car: the vehicle file with it; a test condition is the log's, nothing written), --report."""
    from awd_sim.workbench.cli_io import _parse_offset

    _refuse_single_log_options(args)
    veh = load_vehicle(args.vehicle)
    logs = load_campaign(paths, veh, getattr(args, "channels", None), getattr(args, "dbc", None),
                         getattr(args, "sensors", None), reading_processes(args))  # fmt: skip
    effects = [e.strip() for e in args.effects.split(",") if e.strip()] if args.effects else None
    bar = Progress("diagnose", args.quiet)
    try:
        cp = diagnose_campaign(logs, veh, effects=effects, processes=executor_of(args), floor=args.floor,
                               time_offset=_parse_offset(args.time_offset), progress=bar)  # fmt: skip
    except KeyError as e:  # unknown effect name
        raise InputError(f"--effects: {e.args[0]}") from e
    except ValueError as e:  # a log without an excited output signal
        raise MeasurementError(f"campaign of {len(paths)} logs: {e}") from e
    except RuntimeError as e:  # the starting vehicle diverges on a log's inputs
        raise SimulationError(str(e), pd.DataFrame()) from e
    finally:
        bar.close()
    print(f"campaign diagnosis of {veh.name} on {len(logs)} logs")
    print(format_campaign(cp, args.top))
    if args.json:
        p = Path(args.json)
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(cp.to_json() + "\n")
        print(f"json: {p}")
    if args.apply:
        _apply(cp, veh, args.apply)
    if args.report:
        from awd_sim.workbench.campaign_report import write_campaign_report

        print(f"report: {write_campaign_report(cp, logs, veh, args.report)}")
    print(f"wall time: diagnose {cp.wall_time_s:.2f} s", file=sys.stderr)
    return 0 if cp.verdict in ("consistent", "confident") else 1


def campaign_vehicle(cp: Campaign, vehicle: Vehicle) -> Vehicle | None:
    """The vehicle file with the campaign's confident finding about the car, None when there is none (or it is a
    test condition, which belongs to its logs' sidecars)."""
    b = cp.best
    if cp.verdict != "confident" or b is None or b.scope != "shared":
        return None
    return b.hypothesis.vehicle(vehicle, [b.values[b.hypothesis.params[0].short]])


def _apply(cp: Campaign, vehicle: Vehicle, out: str) -> None:
    """--apply: the vehicle with a confident finding about the car; a condition or no finding writes nothing."""
    new = campaign_vehicle(cp, vehicle)
    b = cp.best
    if new is not None:
        print(f"applied {b.name}: {save_vehicle(new, out)}")
    elif cp.verdict == "confident" and b is not None:
        print(f"{b.name} is a condition of the test ({b.statement()}): it belongs in those logs' sidecars; "
              f"nothing written to {out}")  # fmt: skip
    else:
        print(f"{cp.verdict}: nothing to apply; nothing written to {out}")


def _with_found_conditions(
    logs: list[tuple[str, Measurement, Conditions | None]], best: CampaignResult, out: Path
) -> list[tuple[str, Measurement, Conditions | None]]:
    """The logs with a found test condition (best, per log) as their stated condition from now on; each changed
    log's sidecar written to ``out`` as ``<log>.conditions.yaml`` (to copy beside the log)."""
    import dataclasses

    import yaml

    key, p = condition_of(best.hypothesis), best.hypothesis.params[0]
    new = []
    for name, meas, cond in logs:
        if name in best.per_log:
            base = cond if cond is not None else Conditions(source=str(out / f"{name}.conditions.yaml"))
            cond = dataclasses.replace(base, **{key: float(best.per_log[name][p.short])})
            stated = {f.name: getattr(cond, f.name) for f in dataclasses.fields(cond) if f.name != "source"}
            side = out / f"{Path(name).name}.conditions.yaml"
            side.write_text(yaml.safe_dump({"conditions": {k: v for k, v in stated.items() if v is not None}}))
            print(f"  {name}: {key} = {stated[key]:.5g} found; its sidecar: {side}")
        new.append((name, meas, cond))
    return new


def loop_campaign_cmd(args: argparse.Namespace, paths: Sequence[Path]) -> int:
    """``loop`` on several logs: campaign diagnosis and apply, repeated. A finding about the car goes into the
    vehicle (``vehicle_round_K.yaml``), a test condition into its logs' conditions (sidecars written to --out);
    stops at the first round that is not confident. Exit 0 when something was applied, 1 otherwise."""
    from awd_sim.workbench.campaign_report import write_campaign_report
    from awd_sim.workbench.cli_io import _parse_offset, _write_json

    _refuse_single_log_options(args)
    veh = load_vehicle(args.vehicle)
    logs = load_campaign(paths, veh, getattr(args, "channels", None), getattr(args, "dbc", None),
                         getattr(args, "sensors", None), reading_processes(args))  # fmt: skip
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    history, bar, cp = [], Progress("loop", args.quiet), None
    for k in range(1, args.rounds + 1):

        def tick(stage: str, n: int, k: int = k) -> None:
            bar(f"round {k}/{args.rounds} {stage}", n)

        try:
            cp = diagnose_campaign(logs, veh, processes=executor_of(args), floor=args.floor,
                                   time_offset=_parse_offset(args.time_offset), progress=tick)  # fmt: skip
        finally:
            bar.close()
        (out / f"campaign_{k}.json").write_text(cp.to_json() + "\n")
        print(f"round {k}:\n{format_campaign(cp, args.top)}")
        if cp.verdict != "confident":
            print(f"round {k}: {cp.verdict}; stopping")
            break
        b = cp.best
        if b.scope == "shared":
            veh = campaign_vehicle(cp, veh)
            print(f"round {k}: applied {b.name}: {save_vehicle(veh, out / f'vehicle_round_{k}.yaml')}")
        else:
            logs = _with_found_conditions(logs, b, out)
        history.append({"round": k, "hypothesis": b.name, "scope": b.scope, "values": b.values,
                        "per_log": b.per_log, "evidence_in": b.evidence()})  # fmt: skip
    _write_json({"logs": [n for n, _, _ in logs], "rounds": history}, str(out / "loop.json"))
    if cp is not None:
        print(f"report: {write_campaign_report(cp, logs, veh, out / 'report')}")
    print(f"loop: {len(history)} finding(s) applied")
    return 0 if history else 1
