"""The bounded Gauss-Newton step (diagnosis.steps.bounded_step): the least-squares step inside its box, the same
on the QR-reduced problem a campaign solves."""

from __future__ import annotations

import numpy as np

from awd_sim.workbench.diagnosis.steps import bounded_step


def _problem(seed: int, rows: int = 20_000, cols: int = 3):
    rng = np.random.default_rng(seed)
    jac = rng.standard_normal((rows, cols)) * np.array([1.0, 10.0, 0.1])[:cols]
    d_true = np.array([0.05, -0.02, 0.1])[:cols]
    r0 = -jac @ d_true + 0.01 * rng.standard_normal(rows)
    return jac, r0, d_true


def test_an_interior_step_is_the_least_squares_solution_reduced_or_not():
    jac, r0, d_true = _problem(1)
    u = np.full(3, 0.5)
    want = np.linalg.lstsq(jac, -r0, rcond=None)[0]
    for reduce in (False, True):
        d = bounded_step(jac, r0, u, radius=0.5, reduce=reduce)
        np.testing.assert_allclose(d, want, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(want, d_true, atol=1e-3)  # (the noise is small: the step recovers d)


def test_a_step_held_by_its_box_is_the_same_on_the_reduced_problem():
    jac, r0, _ = _problem(2)
    u = np.array([0.97, 0.5, 0.5])  # the first coordinate can move +0.03 only; the radius holds the third at 0.04
    full = bounded_step(jac, r0, u, radius=0.04)
    red = bounded_step(jac, r0, u, radius=0.04, reduce=True)
    np.testing.assert_allclose(red, full, rtol=1e-7, atol=1e-9)
    assert abs(full[0] - 0.03) < 1e-9 and abs(full[2] - 0.04) < 1e-9
    assert np.sum((r0 + jac @ red) ** 2) <= np.sum((r0 + jac @ np.array([0.03, -0.02, 0.04])) ** 2) * (1 + 1e-12)
