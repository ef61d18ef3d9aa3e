"""Write one case of the diagnosis test set (awd_sim.workbench.testset) as files, for the validation loop of
docs/VALIDATION.md:

    python examples/make_testset_case.py [CASE] [OUT_DIR] [--short]

* OUT_DIR/model.yaml       -- the model the user has (the case's model vehicle);
* OUT_DIR/reference.csv    -- a reference run for step 0 (calibration): the same truth vehicle (variant, finer
                              steps, its own sensors) on a straight full-throttle acceleration;
* OUT_DIR/measured.csv and OUT_DIR/measured_bag/ -- the case's proving-ground log;
* OUT_DIR/truth.json       -- what is hidden (expected answer, truth-model variant, sensor offset), for checking.

Default CASE: ``cornering_stiffness_rear+25%/step-steer`` (the model's rear cornering stiffness is 25 % too high).
"""

from __future__ import annotations

import json
import sys
from dataclasses import replace
from pathlib import Path

from awd_sim.conventions import data_dir
from awd_sim.params import load_scenario, save_vehicle
from awd_sim.workbench.generator import generate, write_measurement
from awd_sim.workbench.testset import REFINE, by_name, make_case, sensors_for

DEFAULT_CASE = "cornering_stiffness_rear+25%/step-steer"


def main(argv: list[str]) -> int:
    short = "--short" in argv
    args = [a for a in argv if a != "--short"]
    name = args[0] if args else DEFAULT_CASE
    out = Path(args[1] if len(args) > 1 else "out/validation")
    out.mkdir(parents=True, exist_ok=True)
    made = make_case(by_name(name, short=short))
    print(f"model: {save_vehicle(made.case.model, out / 'model.yaml')}")
    for kind, path in write_measurement(made.generated.measured, out).items():
        print(f"{kind}: {path}")
    acc = load_scenario(data_dir("params") / "scenarios" / "ice_acceleration_4wd.yaml")
    acc = replace(acc, duration=12.0 if short else 20.0)
    ref = generate(made.truth_vehicle, acc, replace(sensors_for(made.case.seed + 1000)), refine=REFINE)
    print(f"reference: {write_measurement(ref.measured, out, name='reference', bag=False)['csv']}")
    truth = {
        "case": name,
        "truth": made.case.truth_text,
        "expected": [e.__dict__ for e in made.expected],
        "variant": made.variant,
        "truth_mass": made.truth_vehicle.body.mass,
        "time_offset": made.generated.sensors.time_offset,
    }
    (out / "truth.json").write_text(json.dumps(truth, indent=2) + "\n")
    print(f"truth: {out / 'truth.json'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
