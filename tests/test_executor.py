"""One executor interface for batches (awd_sim.executor): every back end returns the serial results bit for bit."""

from __future__ import annotations

import dataclasses
import os

import numpy as np
import pytest

from awd_sim.executor import DaskExecutor, LocalExecutor, SerialExecutor, as_executor
from awd_sim.simulation import simulate, simulate_batch
from awd_sim.workbench.replay.openloop import open_loop_batch
from tests.conftest import scenario


def _variants(v, n: int = 3):
    return [
        dataclasses.replace(v, body=dataclasses.replace(v.body, mass=v.body.mass * (1 + 0.05 * i))) for i in range(n)
    ]


@pytest.fixture(scope="module")
def dask_executor():
    pytest.importorskip("dask.distributed")
    ex = DaskExecutor(local_workers=2)  # a LocalCluster of 2 worker processes (processes=True), one thread each
    yield ex
    ex.close()


def test_simulate_batch_is_bitwise_equal_on_serial_local_and_dask_back_ends(ice, dask_executor):
    sc = scenario("ice_slalom_4wd", duration=1.5)
    vehicles = _variants(ice)
    tables = {
        name: [r.table.to_numpy() for r in simulate_batch(vehicles, sc, processes=ex)]
        for name, ex in (("serial", SerialExecutor()), ("local", LocalExecutor(2)), ("dask", dask_executor))
    }
    direct = [simulate(v, sc).table.to_numpy() for v in vehicles]
    for name, got in tables.items():
        assert len(got) == len(direct), name
        assert all(np.array_equal(a, b, equal_nan=True) for a, b in zip(got, direct, strict=True)), name


def test_open_loop_batch_is_bitwise_equal_on_every_back_end(ice, dask_executor):
    log = simulate(ice, scenario("ice_acceleration_4wd", duration=4.0)).table  # 3 x 401 rows > LOCAL_MIN_STEPS
    vehicles = _variants(ice)
    serial = open_loop_batch(log, vehicles, processes=1)
    for ex in (LocalExecutor(2), dask_executor):
        got = open_loop_batch(log, vehicles, processes=ex)
        assert all(np.array_equal(a.to_numpy(), b.to_numpy(), equal_nan=True) for a, b in zip(got, serial, strict=True))


def test_a_dask_map_of_many_jobs_comes_back_whole_and_in_input_order(dask_executor):
    # 37 jobs on 2 workers: 8 chunks of 5 consecutive jobs (the last of 2), flattened back in order
    jobs = list(range(-20, 17))
    assert dask_executor.map(abs, jobs) == [abs(j) for j in jobs]
    assert dask_executor.map(abs, jobs[:3]) == [20, 19, 18] and dask_executor.map(abs, []) == []


def test_processes_count_maps_to_serial_or_local_back_end():
    assert isinstance(as_executor(1), SerialExecutor) and isinstance(as_executor(0), SerialExecutor)
    assert isinstance(as_executor(2), LocalExecutor) and isinstance(as_executor(None), LocalExecutor)
    ex = SerialExecutor()
    assert as_executor(ex) is ex


def test_dask_workers_load_the_kernels_from_the_on_disk_cache_and_compile_none(ice, dask_executor):
    from awd_sim.simulation import compile_kernels

    sc = scenario("ice_acceleration_2wd", duration=1.0)
    compile_kernels(ice, sc)  # this process: the cache exists on disk
    counts = dask_executor.warm(ice, sc)
    assert len(counts) == 2
    assert all(hits > 0 and compiled == 0 for hits, compiled in counts.values()), counts


def _read_or_refuse(job: tuple[str, int]) -> tuple[int, int]:
    """A job of map_reading: (its number, the pid that ran it); a BagError (which does not survive pickling: its
    constructor takes two arguments) for a name starting with 'bad'."""
    from awd_sim.bag.errors import BagError

    name, n = job
    if name.startswith("bad"):
        raise BagError(name, "refused as expected")
    return n, os.getpid()


def test_local_map_reading_runs_in_other_processes_in_input_order_and_raises_a_jobs_own_error_here():
    jobs = [(f"log{i}", i) for i in range(6)]
    got = LocalExecutor(2).map_reading(_read_or_refuse, jobs)
    assert [n for n, _ in got] == list(range(6))
    assert os.getpid() not in {p for _, p in got}
    assert SerialExecutor().map_reading(_read_or_refuse, jobs)[0] == (0, os.getpid())
    from awd_sim.bag.errors import BagError

    with pytest.raises(BagError, match="bad3: refused as expected"):
        LocalExecutor(2).map_reading(_read_or_refuse, [*jobs[:3], ("bad3", 3), *jobs[4:]])


def _event_loop_duties(dask_worker) -> tuple[bool, float]:
    """On a Dask worker: (whether its statistical profiler runs, its event loop's tick interval in ms)."""
    return "profile" in dask_worker.periodic_callbacks, dask_worker.periodic_callbacks["tick"].callback_time


def test_the_local_cluster_workers_run_without_the_profiler_and_with_a_slow_tick(dask_executor):
    # DASK_WORKER_CONFIG: the profiler and the tick interrupt a campaign's calls (executor module doc)
    import dask

    assert dask.config.get("distributed.worker.profile.enabled") is True  # this process' default: not what we test
    duties = dask_executor.client.run(_event_loop_duties)
    assert len(duties) == 2 and all(d == (False, 1000.0) for d in duties.values()), duties
