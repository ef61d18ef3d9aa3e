"""Objects resident on an executor's workers (awd_sim.resident): state stays where it was made, every back end
answers as this process does, errors come back as the caller's."""

from __future__ import annotations

import os

import numpy as np
import pytest

from awd_sim.executor import DaskExecutor, LocalExecutor, SerialExecutor
from awd_sim.resident import InProcess, ProcessHosts


class Counter:
    """A resident object with state: a running sum, the process it lives in, a BLAS product of its own."""

    def __init__(self, start: float, fail_on: float | None = None) -> None:
        self.total, self.fail_on = start, fail_on

    def add(self, x: float) -> float:
        if x == self.fail_on:
            raise ValueError(f"refused {x}")
        self.total += x
        return self.total

    def pid(self) -> int:
        return os.getpid()

    def product(self, n: int) -> float:
        rng = np.random.default_rng(n)
        a = rng.standard_normal((n, n))
        return float(np.sum(a @ a.T @ a))


def _exercise(hosts) -> list:
    out = [hosts.call("add", {0: (1.0,), 2: (3.0,)}), hosts.call_all("add", 10.0), hosts.call_all("product", 300)]
    return out


def test_resident_objects_keep_their_state_and_answer_as_in_process_on_local_processes():
    args = [(0.0,), (100.0,), (200.0,)]
    with InProcess(Counter, args) as here, LocalExecutor(2).host(Counter, args) as there:
        assert isinstance(there, ProcessHosts) and len(there) == 3
        want, got = _exercise(here), _exercise(there)
        assert got == want  # the BLAS product too, bit for bit (one BLAS thread everywhere)
        assert got[1] == [11.0, 110.0, 213.0]  # each object's own running sum: 0+1+10, 100+10, 200+3+10
        pids = there.call_all("pid")
        assert os.getpid() not in pids and pids[0] == pids[2] != pids[1]  # object i on worker i mod 2


def test_a_resident_objects_error_is_raised_here_the_lowest_index_first():
    args = [(0.0, 5.0), (0.0, 5.0), (0.0,)]
    with LocalExecutor(2).host(Counter, args) as hosts:
        with pytest.raises(ValueError, match="refused 5.0"):
            hosts.call_all("add", 5.0)
        assert hosts.call_all("add", 1.0) == [1.0, 1.0, 6.0]  # the objects outlive a failed call; object 2 took 5


def test_the_serial_back_end_hosts_in_this_process():
    with SerialExecutor().host(Counter, [(1.0,), (2.0,)]) as hosts:
        assert isinstance(hosts, InProcess) and hosts.call_all("pid") == [os.getpid()] * 2


def test_dask_workers_host_the_objects_pinned_and_drop_them_on_close():
    pytest.importorskip("dask.distributed")
    args = [(0.0,), (100.0,), (200.0,)]
    with DaskExecutor(local_workers=2) as ex:
        with InProcess(Counter, args) as here:
            want = _exercise(here)
        hosts = ex.host(Counter, args)
        assert _exercise(hosts) == want
        pids = hosts.call_all("pid")
        assert pids[0] == pids[2] != pids[1]
        assert sum(ex.client.run(_resident_count, hosts.token).values()) == 3
        hosts.close()
        assert sum(ex.client.run(_resident_count, hosts.token).values()) == 0  # the objects are gone from them


def _resident_count(token: str) -> int:
    """On a worker: how many objects of the hosting ``token`` it holds."""
    from awd_sim.resident import _RESIDENT

    return sum(1 for k in _RESIDENT if k[0] == token)


def test_spread_puts_the_costliest_objects_on_different_workers_and_balances_the_rest():
    from awd_sim.resident import spread

    assert spread([1.0] * 5, 2) == [0, 1, 0, 1, 0]  # equal costs: object i on worker i mod W
    # a campaign cycling tip-in, step steer, coast-down, tip-in: the steered logs (cost 2) were all on worker 1
    costs = [2.0 if i % 4 == 1 else 1.0 for i in range(20)]
    where = spread(costs, 2)
    steered = [where[i] for i in range(20) if costs[i] == 2.0]
    assert sorted(steered.count(w) for w in (0, 1)) == [2, 3]
    load = [sum(c for c, w in zip(costs, where, strict=True) if w == k) for k in (0, 1)]
    assert abs(load[0] - load[1]) <= 1.0


class Diary(Counter):
    """A Counter that notes every method it ran, in order."""

    def __init__(self, start: float) -> None:
        super().__init__(start)
        self.seen: list[str] = []

    def add(self, x: float) -> float:
        self.seen.append(f"add {x}")
        return super().add(x)

    def diary(self) -> list[str]:
        return list(self.seen)


def test_a_submitted_call_answers_as_a_call_and_the_calls_made_meanwhile_queue_behind_it_on_each_worker():
    args = [(0.0,), (100.0,), (200.0,)]
    with InProcess(Diary, args) as here, LocalExecutor(2).host(Diary, args) as there:
        answers = []
        for hosts in (here, there):
            pending = hosts.submit("add", {0: (1.0,), 1: (2.0,), 2: (3.0,)})
            later = hosts.call_all("add", 10.0)  # made before the submitted call's answer is taken
            answers.append((pending(), later, hosts.call_all("diary")))
        assert answers[1] == answers[0]
        assert answers[0][0] == {0: 1.0, 1: 102.0, 2: 203.0} and answers[0][1] == [11.0, 112.0, 213.0]
        assert answers[1][2] == [["add 1.0", "add 10.0"], ["add 2.0", "add 10.0"], ["add 3.0", "add 10.0"]]
