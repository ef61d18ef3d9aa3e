#!/usr/bin/env bash
# The validation loop of docs/VALIDATION.md on a case of the diagnosis test set (awd_sim.workbench.testset):
# step 0 calibrate on a reference run, compare, diagnose + apply, compare again.
# Usage: examples/validation_loop.sh [OUT_DIR]   (run from the project root; SHORT=1 for the CI lengths)
set -uo pipefail
OUT=${1:-out/validation}
PY=${PY:-.venv/bin/python}
CASE=${CASE:-"cornering_stiffness_rear+25%/step-steer"}
mkdir -p "$OUT"
rm -rf "$OUT/measured_bag"  # the bag writer never overwrites a bag: start this example afresh
$PY examples/make_testset_case.py "$CASE" "$OUT" ${SHORT:+--short} || exit 2
$PY -m awd_sim.cli calibrate "$OUT/reference.csv" --vehicle "$OUT/model.yaml" --params body.mass \
    --json "$OUT/calibration.json" --apply "$OUT/model_calibrated.yaml" || exit 2
$PY -m awd_sim.cli compare "$OUT/measured.csv" --vehicle "$OUT/model_calibrated.yaml" --fit-initial-speed \
    --json "$OUT/before.json" --report "$OUT/before"
echo "compare (before) exit code: $?"
$PY -m awd_sim.cli diagnose "$OUT/measured.csv" --vehicle "$OUT/model_calibrated.yaml" \
    --json "$OUT/diagnosis.json" --report "$OUT/diagnosis" --apply "$OUT/model_fixed.yaml" || exit 1
$PY -m awd_sim.cli compare "$OUT/measured_bag" --vehicle "$OUT/model_fixed.yaml" --fit-initial-speed \
    --json "$OUT/after.json"
echo "compare (after) exit code: $?"
