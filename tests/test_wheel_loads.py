"""Wheel loads against statics: force, pitch-moment and roll-moment balance (issue 7 item 3)."""

from __future__ import annotations

import pytest

from awd_sim.models.chassis import ChassisModel, G


@pytest.mark.parametrize("ax, ay", [(0.0, 5.0), (0.0, -4.0), (0.0, 8.0), (3.0, 0.0), (-6.0, 2.0)])
@pytest.mark.parametrize("name", ["ice", "vf8"])
def test_wheel_loads_balance_weight_pitch_and_roll_moments(request, name, ax, ay):
    v = request.getfixturevalue(name)
    b = v.body
    ch = ChassisModel(v, 0.01, 0.0025)
    fz = ch.wheel_loads(ax, ay)
    lf, lr = b.cg_to_front_axle, b.wheelbase - b.cg_to_front_axle
    x = (lf, lf, -lr, -lr)
    y = (0.5 * b.track_front, -0.5 * b.track_front, 0.5 * b.track_rear, -0.5 * b.track_rear)
    m, h = b.mass, b.cg_height
    assert sum(fz) == pytest.approx(m * G, rel=1e-12)
    # moments about the CG's ground projection: the wheel loads balance the inertial force's moment m a h
    assert sum(xi * f for xi, f in zip(x, fz, strict=True)) == pytest.approx(-m * ax * h, rel=0.02, abs=1e-6)
    assert sum(yi * f for yi, f in zip(y, fz, strict=True)) == pytest.approx(-m * ay * h, rel=0.02, abs=1e-6)
    # each axle carries its roll-stiffness share of the roll moment
    share = b.roll_stiffness_share_front
    roll_f = y[0] * fz[0] + y[1] * fz[1]
    assert roll_f == pytest.approx(-m * ay * h * share, rel=0.02, abs=1e-6)
