"""A replay too long for the simulated table's memory is refused before it starts, saying how to split the log."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from awd_sim.workbench.replay.openloop import MAX_REPLAY_STEPS, simulate_open_loop
from awd_sim.workbench.residual.measurement import MeasurementError


def test_replay_longer_than_the_step_limit_is_refused_with_what_to_do(ice):
    span = 1.2 * MAX_REPLAY_STEPS * 0.01  # 20 % over the limit at the default 10 ms step
    t = np.linspace(0.0, span, 200)
    log = pd.DataFrame({"t": t, "throttle": 0.2 + 0 * t, "brake": 0 * t, "steer": 0 * t, "vx": 20.0 + 0 * t})
    with pytest.raises(MeasurementError, match=r"GB.*Split the log into pieces of at most 6000 s"):
        simulate_open_loop(log, ice)
