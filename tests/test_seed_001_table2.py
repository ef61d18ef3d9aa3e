"""Seed 001 Table 2 CALIBRATION FIT: VF8 0-100 km/h for torque splits 0:100, 50:50, 100:0, ONE parameter set.

This is a calibration regression, not a validation: params/vf8.yaml's road friction, tire shape, CG height,
reduction ratio, rear motor torque, system torque demand and start delay (8 values) were fitted to these same
nine numbers (examples/calibrate_vf8.py --fit). It proves that one parameter set can be fitted to all three
splits and guards that fit against model changes; it does not prove the model predicts a split. The honest
check, predicting each split from a calibration on the two others, is tests/test_seed_001_crossval.py.

The split is the only thing that changes between the three runs, so the ordering comes out of the axle
loads, the motor and traction limits and the shared power limit. Times are taken from t = 0 of the run
(the seed's clock starts before the drive torque; see examples/calibrate_vf8.py).

Eight of the nine numbers are checked within 5 % of the calibration target. The ninth, the 50:50 distance
of 81 m, is below the minimum distance ANY vehicle of the seed's mass, drag, rolling resistance, 260 kW and
5.97 m/s^2 peak can cover to 100 km/h (85.1 m, computed here independently of the model); the model is
checked to lie above that bound (it must) and within 5 % of it.
"""

from __future__ import annotations

import pytest
from scipy.integrate import quad

from awd_sim.reference import SEED_001_TABLE2
from awd_sim.simulation import simulate, summary
from tests.conftest import scenario

TABLE2 = SEED_001_TABLE2  # split: (time to 100 km/h [s], maximum acceleration [m/s^2], distance [m])
CHECKED = [(s, q) for s in TABLE2 for q in range(3) if (s, q) != ("50_50", 2)]


@pytest.fixture(scope="module")
def figures(vf8):
    out = {}
    for split in TABLE2:
        sc = scenario(f"vf8_0_100_{split}")
        sm = summary(simulate(vf8, sc).table, sc)
        out[split] = (sm["time_0_100_from_start_s"], sm["peak_ax_mps2"], sm["distance_0_100_m"])
    return out


@pytest.mark.parametrize(("split", "quantity"), CHECKED, ids=[f"{s}-{('time', 'peak', 'dist')[q]}" for s, q in CHECKED])
def test_calibration_fit_reproduces_table2_number_within_5_percent(figures, split, quantity):
    assert figures[split][quantity] == pytest.approx(TABLE2[split][quantity], rel=0.05)


def minimum_distance_to_100(mass=2700.0, power=260e3, a_peak=5.97, f=0.016, cd_a=0.25 * 2.74, rho=1.2):
    """Least distance [m] to 100 km/h of a lossless point mass with a <= min(a_peak, (P/v - R(v))/m)."""

    def a_max(v):
        resist = f * mass * 9.80665 + 0.5 * rho * cd_a * v * v
        return min(a_peak, (power / max(v, 1e-9) - resist) / mass)

    d, _ = quad(lambda v: v / a_max(v), 0.0, 100 / 3.6, points=[15.0], limit=200)
    return d


def test_calibration_fit_50_50_distance_is_at_most_5_percent_above_the_physical_minimum(figures, vf8):
    bound = minimum_distance_to_100(mass=vf8.body.mass, power=vf8.ev.system_power_max)
    assert TABLE2["50_50"][2] < bound  # the seed's 81 m is not reachable with its own data
    assert bound <= figures["50_50"][2] <= 1.05 * bound


def test_the_three_runs_differ_only_in_the_torque_split():
    scs = [scenario(f"vf8_0_100_{s}") for s in TABLE2]
    fields = {f for sc in scs for f in sc.__dataclass_fields__ if f not in ("name", "torque_split_front", "source")}
    for f in fields:
        assert len({getattr(sc, f) for sc in scs}) == 1, f


def test_calibration_fit_orders_50_50_fastest_then_rear_then_front(figures):
    assert figures["50_50"][0] < figures["0_100"][0] < figures["100_0"][0]
    assert figures["50_50"][1] > figures["0_100"][1] > figures["100_0"][1]
