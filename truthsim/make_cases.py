"""python -m truthsim.make_cases OUT_DIR [--short] [--only NAME ...]

Writes <case>.csv (100 Hz log), <case>.vehicle.yaml (vehicle file under test) and cases.yaml.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import pandas as pd
import yaml

from .cases import Case, all_cases
from .params import REPO, TruthExtras, apply_edits, from_raw, load_raw, set_dotted
from .run import simulate
from .sensors import apply_sensors
from .vehicle import TruthSim

SIGNALS = REPO / "msg_conventions" / "signals.yaml"


def table_columns() -> list[str]:
    with open(SIGNALS) as fh:
        sig = yaml.safe_load(fh)["signals"]
    return [k for k, v in sig.items() if v["kind"] in ("time", "input", "output")]


def _plain(v):
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if isinstance(v, float):
        return float(v)
    return v


def run_case(case: Case, short: bool = False, dt: float = 1e-3) -> tuple[dict, dict]:
    """Simulate one case; return (true 100 Hz arrays, logged 100 Hz arrays with sensor errors)."""
    ts = 0.6 if short else 1.0
    if case.truth == "commonroad":
        from .commonroad import run_case as run_commonroad  # imports vehiclemodels (requirements-dev.txt)

        return run_commonroad(case, short)
    raw_truth = apply_edits(load_raw(), case.truth_edits)
    extras = dict(case.extras)
    extras.setdefault("road_friction", case.mu)
    p = from_raw(raw_truth, extras)
    sim = TruthSim(p, dt=dt)
    true = simulate(
        sim, case.program(ts), case.duration * ts, t_pre=case.t_pre, v0=case.v0, gear0=case.gear0, p0=case.p0
    )
    logged = apply_sensors(true, seed=case.seed, enabled=p.extras.sensor_noise)
    for k in ("t", "throttle", "brake", "steer", "awd_pressure_cmd", "gear", "motor_speed_front", "motor_speed_rear"):
        logged[k] = true[k]
    return true, logged


def manifest_entry(case: Case, short: bool) -> dict:
    ts = 0.6 if short else 1.0
    entry = {
        "name": case.name,
        "category": case.category,
        "manoeuvre": case.manoeuvre,
        "start": case.start,
        "mu": case.mu,
        "text": case.text,
        "duration": round(case.duration * ts, 3),
        "log": f"{case.name}.csv",
        "vehicle": f"{case.name}.vehicle.yaml",
        "expected": _plain(case.expected),
        "verdict": case.verdict,
        "alike": list(case.alike),
        "truth": {
            "datasheet_edits": _plain(case.truth_edits),
            "extras": _plain(case.extras),
            "model_file_edits": _plain(case.model_edits),
            "start_speed": case.v0,
            "start_gear_of_preroll": case.gear0,
            "preroll": case.t_pre,
            "sensor_seed": case.seed,
        },
    }
    if case.truth != "truthsim":
        entry["truth"]["simulator"] = case.truth
        entry["truth"]["model_file_base"] = "truthsim/commonroad_bmw320i.yaml"
    cond = ({"road_friction": case.mu} if case.mu != 1.0 else {}) | dict(case.conditions)
    if cond:
        entry["conditions"] = cond
    return entry


def _tcu_conventions(raw: dict) -> None:
    """What this truth's TCU and converter documentation says, in the vehicle file under test (a translation of the
    datasheet by the integrating developer, like the converter case's K): the logged gear is the target gear from a
    shift's start, the engine torque is cut on upshifts only, a shift has a torque phase of torque_phase_time
    (README: "80 ms torque phase") and a cosine speed blend through its inertia phase, and the converter's overrun
    (coasting) K factor is the drive one times converter_reverse_k (README: "coasting mirrored ... K x 1.3")."""
    set_dotted(raw, "vehicle.ice.transmission.gear_signal", "target")
    effects = raw["/**"]["ros__parameters"]["effects"]
    sd = effects.get("shift_dynamics")
    if isinstance(sd, dict):
        sd["downshift_dip"] = 0.0
        sd["torque_phase_time"] = TruthExtras().torque_phase_time
        sd["speed_blend"] = 1.0
    tc = effects.get("torque_converter")
    if isinstance(tc, dict):
        tc["coast_capacity_scale"] = TruthExtras().converter_reverse_k


def _commonroad_raw() -> dict:
    """The translated CommonRoad BMW 320i (the model-file base of the commonroad cases)."""
    return load_raw(Path(__file__).resolve().parent / "commonroad_bmw320i.yaml")


def write_case(case: Case, out: Path, short: bool) -> dict:
    _, logged = run_case(case, short)
    cols = [c for c in table_columns() if c in logged]
    pd.DataFrame({c: logged[c] for c in cols}).to_csv(out / f"{case.name}.csv", index=False, float_format="%.7g")
    base, base_name = (
        (load_raw(), "datasheet") if case.truth == "truthsim" else (_commonroad_raw(), "commonroad_bmw320i")
    )
    model_raw = apply_edits(base, case.model_edits)
    _tcu_conventions(model_raw)
    with open(out / f"{case.name}.vehicle.yaml", "w") as fh:
        fh.write(f"# vehicle file under test for truth case {case.name} ({base_name} + {list(case.model_edits)})\n")
        yaml.safe_dump(_plain(model_raw), fh, sort_keys=False, default_flow_style=None, width=110)
    entry = manifest_entry(case, short)
    if "conditions" in entry:  # the log's test conditions, in the sidecar the workbench reads beside a log
        with open(out / f"{case.name}.conditions.yaml", "w") as fh:
            yaml.safe_dump({"conditions": entry["conditions"]}, fh, sort_keys=False)
    return entry


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("out_dir")
    ap.add_argument("--short", action="store_true", help="about 60 % of the nominal durations")
    ap.add_argument("--only", nargs="*", default=None)
    a = ap.parse_args(argv)
    out = Path(a.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    entries = []
    t0 = time.time()
    for case in all_cases():
        if a.only and case.name not in a.only:
            continue
        tc = time.time()
        entries.append(write_case(case, out, a.short))
        print(f"{case.name:32s} {time.time() - tc:6.1f} s", flush=True)
    with open(out / "cases.yaml", "w") as fh:
        yaml.safe_dump({"generator": "truthsim", "short": a.short, "cases": entries}, fh, sort_keys=False, width=110)
    print(f"{len(entries)} cases in {time.time() - t0:.1f} s -> {out}")


if __name__ == "__main__":
    main()
