"""The reference scenarios of the main job and the seeds' published results they are held against."""

from __future__ import annotations

__all__ = [
    "REFERENCE_RUNS",
    "SEED_001_TABLE2",
    "SEED_001_SPLIT_SCENARIO",
    "seed_001_crossval",
    "seed_001_table2_report",
]

# (vehicle file, scenario file), relative to params/
REFERENCE_RUNS: tuple[tuple[str, str], ...] = (
    ("ice_suv.yaml", "scenarios/ice_acceleration_2wd.yaml"),
    ("ice_suv.yaml", "scenarios/ice_acceleration_4wd.yaml"),
    ("ice_suv.yaml", "scenarios/ice_slalom_2wd.yaml"),
    ("ice_suv.yaml", "scenarios/ice_slalom_4wd.yaml"),
    ("vf8.yaml", "scenarios/vf8_0_100_0_100.yaml"),
    ("vf8.yaml", "scenarios/vf8_0_100_50_50.yaml"),
    ("vf8.yaml", "scenarios/vf8_0_100_100_0.yaml"),
)

# seed 001 Table 2, per front:rear torque split: time to 100 km/h [s], maximum acceleration [m/s^2], distance [m]
SEED_001_TABLE2: dict[str, tuple[float, float, float]] = {
    "0_100": (8.85, 3.67, 106.0),
    "50_50": (6.61, 5.97, 81.0),
    "100_0": (11.31, 2.88, 140.0),
}
SEED_001_SPLIT_SCENARIO = {split: f"vf8_0_100_{split}" for split in SEED_001_TABLE2}

# Leave-one-split-out cross-validation of the Table 2 calibration, produced by
# `python examples/calibrate_vf8.py --crossval` (the file records the commit and command).
SEED_001_CROSSVAL_FILE = "vf8_crossval/table2_folds.json"  # relative to params/


def _cell(model: float, seed: float, digits: int) -> str:
    return f"{model:.{digits}f} / {seed:g} ({100 * (model / seed - 1):+.1f} %)"


def seed_001_crossval() -> dict | None:
    """The committed fold results (see SEED_001_CROSSVAL_FILE), or None if the file is absent."""
    import json

    from awd_sim.conventions import data_dir

    path = data_dir("params") / SEED_001_CROSSVAL_FILE
    return json.loads(path.read_text()) if path.is_file() else None


def seed_001_table2_report(rows: list[dict]) -> list[str]:
    """Markdown lines of the report's Table 2 part: the calibration fit (this run) and the cross-validation.

    ``rows``: the report rows (scenario name + summary keys) of this run. The calibration-fit table compares the
    runs of params/vf8.yaml, whose values were fitted to these same nine numbers, so it shows a fit, not a
    prediction. The cross-validation table is read from the committed fold results (not re-run by ``make run``).
    """
    by_name = {r["scenario"]: r for r in rows}
    lines = ["## Seed 001 Table 2: calibration fit (VF8, time from t = 0)", "",
             "params/vf8.yaml was fitted to these nine numbers (8 parameters; examples/calibrate_vf8.py --fit): "
             "in-sample agreement, not a validation.", "",
             "| split | time [s] model / seed | peak a_x [m/s^2] model / seed | distance [m] model / seed |",
             "|---|---|---|---|"]  # fmt: skip
    for split, seed in SEED_001_TABLE2.items():
        r = by_name.get(SEED_001_SPLIT_SCENARIO[split])
        if r is None or r.get("time_0_100_from_start_s") is None:
            continue
        model = (r["time_0_100_from_start_s"], r["peak_ax_mps2"], r["distance_0_100_m"])
        lines.append(
            f"| {split.replace('_', ':')} | "
            + " | ".join(_cell(m, s, d) for m, s, d in zip(model, seed, (2, 2, 1), strict=True))
            + " |"
        )
    cv = seed_001_crossval()
    lines += ["", "## Seed 001 Table 2 cross-validation (leave one split out)", ""]
    if cv is None:
        return [*lines, f"(no fold results: params/{SEED_001_CROSSVAL_FILE} is missing)"]
    lines += [f"Each fold fits {', '.join(cv['folds'][0]['fitted'])} to the two other splits (6 numbers) and "
              "predicts the held-out split; the other values stay at a Table-2-independent prior. "
              f"Produced by `{cv['command']}` at commit {cv['commit'][:10]}; not re-run by this report.", "",
              "| held out | fitted on | time [s] predicted / seed | peak a_x [m/s^2] | distance [m] "
              "| in-sample errors [%] (time, peak, distance) |", "|---|---|---|---|---|---|"]  # fmt: skip
    for f in cv["folds"]:
        s = f["held_out"]
        cells = " | ".join(
            _cell(m, t, d) for m, t, d in zip(f["figures"][s], SEED_001_TABLE2[s], (2, 2, 1), strict=True)
        )
        ins = "; ".join(
            f"{t.replace('_', ':')}: " + ", ".join(f"{e:+.1f}" for e in f["error_percent"][t]) for t in f["fitted_on"]
        )
        lines.append(
            f"| {s.replace('_', ':')} | {' + '.join(t.replace('_', ':') for t in f['fitted_on'])} | {cells} | {ins} |"
        )
    return lines
