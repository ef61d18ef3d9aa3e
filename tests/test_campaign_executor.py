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
from awd_sim.workbench.campaign_host import BASE_KEY, Column, LogHost, Reduction, Run
from awd_sim.workbench.diagnosis.steps import bounded_step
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
    first, n1, _ = host.run([Run(("a",), as_driven, False, 0.0), Run(("b",), heavy, False, 0.0)])
    ra = host.residuals([("a",)])[0].copy()
    again, n2, _ = host.run([Run(("a",), None, False, 0.0)])  # the key's kept run, nothing to build
    assert (n1 - n0, n2 - n1) == (2, 0)
    assert again[("a",)] == first[("a",)] and np.array_equal(host.residuals([("a",)])[0], ra)
    assert first[("a",)] != first[("b",)]  # the heavier car's run is its own
    assert host.build(*heavy).body.mass == pytest.approx(1.05 * host.vehicle.body.mass)
    base, _, _ = host.run([Run(BASE_KEY, None, False, 0.0)])  # the starting model's run, made by the start fit
    assert base[BASE_KEY] == first[("a",)] and host.simulations() == n2
    with pytest.raises(ValueError, match="nothing to build|without what to build"):
        host.run([Run(("c",), None, False, 0.0)])


def test_the_hosts_reduced_blocks_give_the_gauss_newton_step_of_the_stacked_residual(campaign):
    """Two logs' Jacobian blocks reduced on their hosts (J_l = Q_l R_l) and stacked give the step of the whole
    stacked problem min |r + J s|^2 (bounded_step on the full J, interior and bound-held)."""
    measurements, vehicle = campaign
    hosts = [LogHost(n, m, vehicle, c) for n, m, c in measurements[:2]]
    specs = {("a",): (0, None, 1.0), ("b",): (0, None, 1.05), ("c",): (0, None, 0.97)}
    cols = [Column(("b",), ("a",), 0.05), Column(("c",), ("b",), -0.08)]
    full_j, full_r, red_j, red_r = [], [], [], []
    for h in hosts:
        _, _, reduced = h.run([Run(k, v, False, v[2] - 1.0) for k, v in specs.items()], [Reduction(7, cols, [("a",)])])
        rr, (qr,) = reduced[7]
        red_j.append(rr)
        red_r.append(qr)
        a, b, c = h.residuals([("a",), ("b",), ("c",)])
        full_j.append(np.column_stack([(b - a) / 0.05, (c - b) / -0.08]))
        full_r.append(a)
    jf, rf, jr, rrd = np.vstack(full_j), np.concatenate(full_r), np.vstack(red_j), np.concatenate(red_r)
    assert jr.shape == (4, 2)
    u = np.array([0.5, 0.5])
    for radius in (1.0, 1e-3):  # the unconstrained step, then one held at the trust radius
        full = bounded_step(jf, rf, u, radius)
        assert np.allclose(bounded_step(jr, rrd, u, radius, reduce=True), full, rtol=1e-6, atol=1e-9 * radius)
