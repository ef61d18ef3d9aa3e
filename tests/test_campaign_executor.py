"""A campaign's search on the project's executor (issue 18): each log resident on a worker, results as serial."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
import pytest

from awd_sim.executor import DaskExecutor, Executor, LocalExecutor
from awd_sim.params import load_vehicle
from awd_sim.resident import Hosted, InProcess
from awd_sim.workbench.campaign import diagnose_campaign
from awd_sim.workbench.campaign_cli import load_campaign
from awd_sim.workbench.campaign_host import BASE_KEY, LogHost, Run
from awd_sim.workbench.testset import campaign_logs


class _Recording(Executor):
    """Hosts in this process, recording per call of the hosts its method and the logs it asks."""

    def __init__(self) -> None:
        self.calls: list[tuple[str, set[int]]] = []

    def host(self, make: Callable[..., Any], args: Sequence[tuple], costs: Sequence[float] | None = None) -> Hosted:
        rec, inner = self.calls, InProcess(make, args)

        class _Recorded(Hosted):
            def call(self, method: str, a: Mapping[int, tuple]) -> dict[int, Any]:
                rec.append((method, set(a)))
                return inner.call(method, a)

            def __len__(self) -> int:
                return len(inner)

        return _Recorded()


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


def test_a_campaign_on_local_processes_equals_the_serial_one_exactly(campaign):
    logs, vehicle = campaign
    assert _doc(logs, vehicle, LocalExecutor(2)) == _doc(logs, vehicle, 1)


def test_a_campaign_step_asks_every_log_for_its_runs_in_one_call(campaign):
    logs, vehicle = campaign
    rec = _Recording()
    assert _doc(logs, vehicle, rec) == _doc(logs, vehicle, 1)
    runs = [asked for method, asked in rec.calls if method == "run"]
    assert runs and max(len(a) for a in runs) == 3  # the search's steps: all three logs in one call
    assert sum(len(a) for a in runs) < 3 * len(runs)  # a log with nothing new to run is not asked


def test_a_log_host_simulates_only_the_runs_it_has_not_kept_and_counts_them(campaign):
    measurements, vehicle = campaign
    name, meas, cond = measurements[0]
    host = LogHost(name, meas, vehicle, cond)
    as_driven, heavy = (0, None, 1.0), (0, None, 1.05)  # the car as driven on the log, and 5 % heavier
    n0 = host.simulations()
    first, n1 = host.run([Run(("a",), as_driven, False, 0.0), Run(("b",), heavy, False, 0.0)])
    again, n2 = host.run([Run(("a",), None, False, 0.0)])  # the key's kept run, nothing to build
    assert (n1 - n0, n2 - n1) == (2, 0)
    assert np.array_equal(again[("a",)].r, first[("a",)].r)
    assert not np.array_equal(first[("a",)].r, first[("b",)].r)  # the heavier car's run is its own
    assert host.build(*heavy).body.mass == pytest.approx(1.05 * host.vehicle.body.mass)
    base, _ = host.run([Run(BASE_KEY, None, False, 0.0)])  # the starting model's run, made by the start fit
    assert np.array_equal(base[BASE_KEY].r, first[("a",)].r) and host.simulations() == n2
    with pytest.raises(ValueError, match="nothing to build|without what to build"):
        host.run([Run(("c",), None, False, 0.0)])
