"""The stopping rule of the pair stages: pairs are not fitted when no pair of the candidates can reach the floor.

A pair changes the verdict only by reaching the floor (every signal within ``verdict.COMPLETE_FACTOR`` times its
limit, rules._judge): the pair with the lowest SSR is taken, and if it does not reach, the verdict is unexplained
(the single fits' pairs) or the best alone stays confident (the anchored pairs). When none of the candidate pairs
can reach, the fits (up to 16 simulations per ordered pair, twelve ordered pairs of PAIR_TOP singles) cannot
change the verdict nor the best hypothesis, and are skipped.

The bound, without a simulation: linearised, a pair's residual is the starting model's r0 plus a combination of
the directions in which its two members' own runs moved it. Each member contributes two: its start run (a
switched-on effect at its start values) and its fit; the pair's own start (one member at its fit, the other at its
start) is their sum. Per signal, the least-squares combination of those four directions for that signal alone
(more freedom than one combination for every signal) leaves at least mean e^2 = ms_s; its limit uses the smallest
N_eff of the starting model's and the two fits' residuals (the largest limit: a fitted residual is whiter). The
pair's bound is the worst signal's ms_s / (COMPLETE_FACTOR limit_s): under the linear model a pair reaches the
floor only if that is <= 1. The model is not exact (a missing effect's response is not linear in its
parameters: the fitted pair can end below the bound), so the stage is skipped only if every pair's bound exceeds
PAIR_REACH_MARGIN (constants). Measured on both benches (2026-12-24), the fitted pair's worst signal over the
smallest bound of its stage: 0.83 (a hydraulic lag with a return spring, which reaches) to 2.7; a skip needs 0.5.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np

from awd_sim.workbench import verdict as V
from awd_sim.workbench.diagnosis.constants import PAIR_REACH_MARGIN


def _directions(s, i: int) -> list[np.ndarray]:
    """How hypothesis i's start run and its fit moved the starting model's residual (no simulation)."""
    f, r0 = s.fits[i], s.ev.base.r
    out = [s.final(i).r - r0]
    k0 = next(iter(f.sims), None)  # the first run of the hypothesis: its start values
    if k0 is not None and f.sims[k0] is not None:
        out.append(s.evl(i, f.sims[k0], k0).r - r0)
    return out


def pair_reach_bound(s, i: int, j: int) -> float:
    """The linearised lower bound of the worst signal's mean e^2 / (COMPLETE_FACTOR limit) that hypotheses i and
    j fitted together can reach (module doc); <= 1 where the linear model lets the pair reach the floor."""
    ev = s.ev
    d0 = ev.data_part(ev.base.r)
    cols = np.column_stack([ev.data_part(d) for d in _directions(s, i) + _directions(s, j)])
    floors = [ev.per_signal_floor(r) for r in (ev.base.r, s.final(i).r, s.final(j).r)]
    worst = 0.0
    for k, c in enumerate(ev.signals):
        rows = slice(k * ev.n, (k + 1) * ev.n)
        ok = ev.obj.valid[c]
        e, a = d0[rows][ok], cols[rows][ok]
        if not e.size:
            continue
        coef = np.linalg.lstsq(a, -e, rcond=None)[0]
        ms = float(np.mean((e + a @ coef) ** 2))
        ne = min(fl[c][1] for fl in floors if c in fl)
        limit = V.COMPLETE_FACTOR * (1.0 + V.Z_FLOOR * math.sqrt(2.0 / max(ne, 1.0)))
        worst = max(worst, ms / limit)
    return worst


def pairs_out_of_reach(s, idx: Sequence[int], anchored: bool = False) -> float | None:
    """The smallest pair_reach_bound of the pairs of hypotheses ``idx`` (``anchored``: the first with each other
    one, as rules._anchored_pair fits them) if it exceeds PAIR_REACH_MARGIN (no pair can change the verdict: the
    stage is skipped), else None (fit them). None as well when the rule is off (``s.stop_early``)."""
    if not getattr(s, "stop_early", True) or len(idx) < 2:
        return None
    combos = [(idx[0], j) for j in idx[1:]] if anchored else list(itertools.combinations(idx, 2))
    bound = min(pair_reach_bound(s, i, j) for i, j in combos)
    return bound if bound > PAIR_REACH_MARGIN else None
