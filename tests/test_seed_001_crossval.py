"""Seed 001 Table 2, leave-one-split-out cross-validation: a calibration on two torque splits PREDICTS the third.

tests/test_seed_001_table2.py checks a calibration fit (vf8.yaml was fitted to all nine numbers). Here each of
the three folds of params/vf8_crossval/table2_folds.json (written by `python examples/calibrate_vf8.py
--crossval`, about 1-2 min per fold, so not re-fitted here) was fitted on two splits only; the test re-simulates
the held-out split with that fold's values and compares it with the seed.

Tolerances (relative to the seed) come from the committed results, rounded up, and say how well the model
predicts, not how well it was fitted: see TOLERANCE. They are looser than the 5 % of the calibration fit where
the held-out predictions are worse.
"""

from __future__ import annotations

import dataclasses
import json

import pytest

from awd_sim.reference import SEED_001_TABLE2
from awd_sim.simulation import simulate, summary
from tests.conftest import PARAMS, scenario

CV = json.loads((PARAMS / "vf8_crossval" / "table2_folds.json").read_text())
FOLDS = {f["held_out"]: f for f in CV["folds"]}
QUANTITY = ("time", "peak", "dist")
# |held-out error| allowed per quantity [%]: the largest committed held-out error (time 3.6 %, peak a_x 4.5 %,
# distance 7.9 %; README "Reference vehicles") plus the 1 % model drift STALE allows, rounded up.
TOLERANCE = {"time": 5.0, "peak": 6.0, "dist": 9.0}
# The committed predictions must be what the current model gives with the committed values (else rerun the
# script): 1 % covers solver-level model changes, not a re-tuned physics.
STALE = 0.01


def fold_vehicle(base, p):
    """vf8.yaml with a fold's values; system torque None = tied to the motors, (250 N*m + T_rear) x G."""
    g, t_rear = p["reduction_ratio"], p["rear_motor_torque_max"]
    t_sys = (
        p["system_torque_max"] if p["system_torque_max"] is not None else (base.ev.motor_front.torque_max + t_rear) * g
    )
    tire = dataclasses.replace(
        base.tire, peak_friction=p["peak_friction"], slip_at_peak=p["slip_at_peak"], shape_factor=p["shape_factor"]
    )
    ev = dataclasses.replace(
        base.ev,
        motor_front=dataclasses.replace(base.ev.motor_front, reduction_ratio=g),
        motor_rear=dataclasses.replace(base.ev.motor_rear, reduction_ratio=g, torque_max=t_rear),
        system_torque_max=t_sys,
    )
    return dataclasses.replace(base, tire=tire, body=dataclasses.replace(base.body, cg_height=p["cg_height"]), ev=ev)


@pytest.fixture(scope="module")
def predictions(vf8):
    out = {}
    for held, fold in FOLDS.items():
        sc = scenario(f"vf8_0_100_{held}", step_time=fold["params"]["start_delay"])
        sm = summary(simulate(fold_vehicle(vf8, fold["params"]), sc).table, sc)
        out[held] = (sm["time_0_100_from_start_s"], sm["peak_ax_mps2"], sm["distance_0_100_m"])
    return out


def test_every_split_is_held_out_once_and_its_fold_never_fitted_on_it():
    assert sorted(FOLDS) == sorted(SEED_001_TABLE2)
    for held, fold in FOLDS.items():
        assert sorted(fold["fitted_on"]) == sorted(s for s in SEED_001_TABLE2 if s != held)


def test_values_a_fold_did_not_fit_are_the_table2_independent_prior(vf8):
    """Not vf8.yaml's values (fitted to all nine numbers, the held-out split included): no leak through them."""
    for fold in FOLDS.values():
        for name, value in fold["params"].items():
            if name not in fold["fitted"]:
                assert value == CV["prior"][name], name
    assert CV["prior"]["peak_friction"] != vf8.tire.peak_friction
    assert CV["prior"]["cg_height"] != vf8.body.cg_height
    assert CV["prior"]["system_torque_max"] is None  # tied to the motors, not vf8.yaml's fitted 6719 N*m


@pytest.mark.parametrize("held", list(SEED_001_TABLE2))
def test_committed_fold_predictions_are_what_the_model_gives_now(predictions, held):
    assert predictions[held] == pytest.approx(FOLDS[held]["figures"][held], rel=STALE), (
        "model changed since the fold results were written: rerun python examples/calibrate_vf8.py --crossval"
    )


@pytest.mark.parametrize("held", list(SEED_001_TABLE2))
@pytest.mark.parametrize("q", range(3), ids=QUANTITY)
def test_held_out_split_is_predicted_within_the_cross_validation_tolerance(predictions, held, q):
    seed = SEED_001_TABLE2[held][q]
    assert abs(predictions[held][q] / seed - 1) <= TOLERANCE[QUANTITY[q]] / 100
