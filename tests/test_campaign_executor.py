"""A campaign's search on the project's executor (issue 18): every log's batch in one map, results as serial."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import pandas as pd
import pytest

from awd_sim.executor import DaskExecutor, Executor
from awd_sim.params import load_vehicle
from awd_sim.workbench.campaign import diagnose_campaign
from awd_sim.workbench.campaign_cli import load_campaign
from awd_sim.workbench.campaign_fit import simulate_batches
from awd_sim.workbench.campaign_log import prepare_log
from awd_sim.workbench.diagnosis.steps import _mass_scaled
from awd_sim.workbench.testset import campaign_logs


class _Recording(Executor):
    """Serial in this thread, recording per map call the logs (replay tables) its jobs belong to."""

    def __init__(self) -> None:
        self.calls: list[set[int]] = []

    def map(self, fn: Callable[[Any], Any], jobs: Sequence) -> list:
        self.calls.append({id(j[2]) for j in jobs})
        return [fn(j) for j in jobs]


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    # three logs of one car (tip-in, step steer, coast-down), 4 s each
    paths, veh = campaign_logs(tmp_path_factory.mktemp("campaign"), 3, duration=4.0)
    vehicle = load_vehicle(veh)
    return load_campaign(paths, vehicle), vehicle


def _doc(logs, vehicle, processes) -> dict:
    doc = diagnose_campaign(logs, vehicle, processes=processes).to_dict()
    doc.pop("wall_time_s")
    return doc


def test_a_campaign_on_a_local_dask_cluster_equals_the_serial_one_exactly(campaign):
    logs, vehicle = campaign
    serial = _doc(logs, vehicle, 1)
    with DaskExecutor(local_workers=2) as ex:  # LocalCluster(n_workers=2)
        assert ex.workers == 2
        dask = _doc(logs, vehicle, ex)
    assert dask == serial  # every verdict, fitted value, interval, SSR and the simulation count, bit for bit
    assert serial["verdict"] in ("confident", "ambiguous", "unexplained", "consistent") and serial["results"]


def test_a_campaign_step_submits_every_logs_batch_in_one_map(campaign):
    logs, vehicle = campaign
    rec = _Recording()
    assert _doc(logs, vehicle, rec) == _doc(logs, vehicle, 1)
    assert max(len(c) for c in rec.calls) == 3  # the search's steps: all three logs' jobs in one map
    assert any(len(c) == 1 for c in rec.calls)  # (the logs' own start fits, prepare_log, are one log each)


def test_simulate_batches_splits_the_runs_back_per_log_and_counts_them_on_each_log(campaign):
    measurements, vehicle = campaign
    logs = [prepare_log(n, m, vehicle, c, processes=1, parts=False) for n, m, c in measurements]
    heavy = _mass_scaled(vehicle, 1.05)
    before = [lg.ev.n_sims for lg in logs]
    rec = _Recording()
    out = simulate_batches(logs, {0: [vehicle, heavy], 1: [], 2: [heavy]}, rec)
    assert len(rec.calls) == 1 and len(rec.calls[0]) == 2  # one map over logs 0 and 2
    assert sorted(out) == [0, 2] and [len(out[0]), len(out[2])] == [2, 1]
    assert [lg.ev.n_sims - b for lg, b in zip(logs, before, strict=True)] == [2, 0, 1]
    for l, vehs in ((0, [vehicle, heavy]), (2, [heavy])):
        for got, want in zip(out[l], logs[l].ev.simulate(vehs), strict=True):
            pd.testing.assert_frame_equal(got, want, check_exact=True)
    assert not out[0][0].equals(out[0][1])  # the heavier car's run is its own, not its neighbour's
