"""Objects resident on an executor's workers: state that stays where it is computed (issue 18).

A campaign's log carries an evaluator (its measured signals filtered, its floor, its starting model's runs) and
every run of the search. Shipping that state with every job costs more than the job; keeping it in the process
that made it lets the per-log work of a campaign (the start fit, the runs, their evaluation, the time-offset and
floor updates, the part table) run where the log lives, each worker on its own logs.

:meth:`awd_sim.executor.Executor.host` makes them: ``hosts = ex.host(make, [args_0, args_1, ...])`` builds object
i = ``make(*args_i)`` on a worker and keeps it there (:func:`spread`: by the ``costs`` a caller gives, the
costliest first to the least loaded of the W workers; without costs object i on worker i mod W);
``hosts.call(method, {i: args})`` runs ``getattr(object_i, method)(*args)`` for every i given, each worker its own
objects one after the other and the workers in parallel, and returns ``{i: result}``. An exception is raised
here, the one of the lowest i. Back ends:

* :class:`InProcess`: the objects in this process (the serial back end, and any executor without its own).
* :class:`ProcessHosts`: W single-process pools forked from this process (the local back end): a forked worker
  has the compiled kernels already, so it starts in milliseconds.
* :class:`DaskHosts`: the objects on the workers of a ``dask.distributed.Client``, called through a Dask actor
  on each worker (calls go to the worker directly, not through the scheduler).

``make``, its arguments, the methods' arguments and results must pickle for the last two; the objects themselves
never travel. Every back end runs the same code on the same inputs, so the results are identical bit for bit:
the objects are made and called with one BLAS thread (:func:`one_blas_thread`), since a BLAS product's last bits
depend on how many threads split it and a Dask worker starts with one (OPENBLAS_NUM_THREADS=1), this process
with one per core.
"""

from __future__ import annotations

import multiprocessing as mp
import uuid
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from contextlib import AbstractContextManager
from typing import Any

__all__ = ["Hosted", "InProcess", "ProcessHosts", "DaskHosts", "forked_pool", "one_blas_thread", "spread"]

#: this process' resident objects: (hosting token, index) -> object (a worker's side of ProcessHosts/DaskHosts)
_RESIDENT: dict[tuple[str, int], Any] = {}


def one_blas_thread() -> AbstractContextManager:
    """numpy's and scipy's BLAS on one thread within the block (threadpoolctl)."""
    from threadpoolctl import threadpool_limits

    return threadpool_limits(limits=1, user_api="blas")


class Hosted:
    """Objects made by ``make(*args_i)``, resident on workers (module doc)."""

    def call(self, method: str, args: Mapping[int, tuple]) -> dict[int, Any]:
        """``{i: getattr(object_i, method)(*args[i])}`` for every i of ``args``."""
        raise NotImplementedError

    def submit(self, method: str, args: Mapping[int, tuple]) -> Callable[[], dict[int, Any]]:
        """:meth:`call` started, its answer when the returned function is called. The calls made meanwhile queue
        behind it on each worker, so a worker that ends its share early goes on with theirs instead of waiting for
        the others. For a method whose answer no later call changes (this back end computes it at once)."""
        out = self.call(method, args)
        return lambda: out

    def call_all(self, method: str, *args: Any) -> list[Any]:
        """``[getattr(object_i, method)(*args) for every i]``: the same arguments for every object."""
        out = self.call(method, {i: args for i in range(len(self))})
        return [out[i] for i in range(len(self))]

    def __len__(self) -> int:
        raise NotImplementedError

    def close(self) -> None:
        """Drop the objects (and stop the workers this hosting started)."""

    def __enter__(self) -> Hosted:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class InProcess(Hosted):
    """The objects in this process, called in index order."""

    def __init__(self, make: Callable[..., Any], args: Sequence[tuple]):
        with one_blas_thread():
            self.objects = [make(*a) for a in args]

    def call(self, method: str, args: Mapping[int, tuple]) -> dict[int, Any]:
        with one_blas_thread():
            return {i: getattr(self.objects[i], method)(*args[i]) for i in sorted(args)}

    def __len__(self) -> int:
        return len(self.objects)

    def close(self) -> None:
        self.objects = []


def _make_resident(token: str, items: Sequence[tuple[int, Callable[..., Any], tuple]]) -> list[tuple[int, Any]]:
    """On a worker: object i = make(*args) for every (i, make, args) of ``items``, kept under (token, i);
    [(i, the exception or None)]."""
    out = []
    with one_blas_thread():
        for i, make, args in items:
            try:
                _RESIDENT[(token, i)] = make(*args)
                out.append((i, None))
            except Exception as e:  # raised on the caller's side, lowest index first
                out.append((i, e))
    return out


def _call_resident(token: str, method: str, items: Sequence[tuple[int, tuple]]) -> list[tuple[int, Any, Any]]:
    """On a worker: [(i, result, exception)] of ``getattr(object_i, method)(*args)`` for every (i, args)."""
    out = []
    with one_blas_thread():
        for i, args in items:
            try:
                out.append((i, getattr(_RESIDENT[(token, i)], method)(*args), None))
            except Exception as e:
                out.append((i, None, e))
    return out


def _drop_resident(token: str) -> int:
    """On a worker: forget the objects of ``token``; how many there were."""
    keys = [k for k in _RESIDENT if k[0] == token]
    for k in keys:
        del _RESIDENT[k]
    return len(keys)


def _first_error(parts: Sequence[Sequence[tuple]]) -> dict[int, Any]:
    """{i: result} of the workers' answers [(i, result, exception)]; the exception of the lowest i raised."""
    rows = sorted((r for part in parts for r in part), key=lambda r: r[0])
    for r in rows:
        if r[-1] is not None:
            raise r[-1]
    return {r[0]: r[1] for r in rows}


def spread(costs: Sequence[float], n_workers: int) -> list[int]:
    """The worker of each object: the costliest first, each to the worker with the least cost so far (longest
    processing time first; equal costs: object i on worker i mod W). A call waits for its slowest worker, so alike
    objects (a campaign's steered logs, which alone run the lateral hypotheses) had better not share one."""
    load, where = [0.0] * max(1, n_workers), [0] * len(costs)
    for i in sorted(range(len(costs)), key=lambda i: -costs[i]):
        w = min(range(len(load)), key=lambda w: load[w])
        where[i], load[w] = w, load[w] + costs[i]
    return where


class _PinnedHosts(Hosted):
    """Object i on the worker :func:`spread` gives it; one task per worker and call, its objects in index order."""

    def __init__(
        self, make: Callable[..., Any], args: Sequence[tuple], n_workers: int, costs: Sequence[float] | None = None
    ):
        self.token = uuid.uuid4().hex
        self.n = len(args)
        self.where = spread([1.0] * self.n if costs is None else list(costs), n_workers)
        per: dict[int, list] = {}
        for i, a in enumerate(args):
            per.setdefault(self.where[i], []).append((i, make, tuple(a)))
        parts = [self._result(f) for f in [self._submit(w, _make_resident, self.token, items) for w, items in
                                          per.items()]]  # fmt: skip
        _first_error([[(i, None, e) for i, e in part] for part in parts])

    def _submit(self, worker: int, fn: Callable[..., Any], *args: Any) -> Any:
        raise NotImplementedError

    def _result(self, future: Any) -> Any:
        return future.result()

    def call(self, method: str, args: Mapping[int, tuple]) -> dict[int, Any]:
        return self.submit(method, args)()

    def submit(self, method: str, args: Mapping[int, tuple]) -> Callable[[], dict[int, Any]]:
        """(Hosted.submit) Each worker's task queued now."""
        per: dict[int, list] = {}
        for i in sorted(args):
            per.setdefault(self.where[i], []).append((i, tuple(args[i])))
        futures = [self._submit(w, _call_resident, self.token, method, items) for w, items in per.items()]
        return lambda: _first_error([self._result(f) for f in futures])

    def __len__(self) -> int:
        return self.n


def forked_pool(workers: int) -> ProcessPoolExecutor:
    """A pool of ``workers`` processes forked from this one (spawned where fork is not available): a forked worker
    has this process' imports and compiled kernels already, so it starts in milliseconds."""
    import sys

    return ProcessPoolExecutor(workers, mp_context=mp.get_context("fork" if sys.platform != "win32" else "spawn"))


class ProcessHosts(_PinnedHosts):
    """``workers`` single-process pools forked from this process (spawned where fork is not available)."""

    def __init__(
        self, make: Callable[..., Any], args: Sequence[tuple], workers: int, costs: Sequence[float] | None = None
    ):
        self.pools = [forked_pool(1) for _ in range(max(1, min(workers, len(args))))]
        try:
            super().__init__(make, args, len(self.pools), costs)
        except BaseException:
            self.close()
            raise

    def _submit(self, worker: int, fn: Callable[..., Any], *args: Any) -> Future:
        return self.pools[worker].submit(fn, *args)

    def close(self) -> None:
        """Stop the pools without waiting for their processes to exit (they hold nothing the caller needs; an
        exit takes ~40 ms, the command's JSON and report are written meanwhile)."""
        for p in self.pools:
            p.shutdown(wait=False, cancel_futures=True)
        self.pools = []


class _WorkerDesk:
    """A Dask actor, one per worker: the worker's side of :class:`DaskHosts`. Its methods run on the worker's actor
    thread and are called directly from the caller (no scheduler round trip per call: 16 ms per call of the hosts
    as pinned tasks, bench/bench_campaign.py's machine under load)."""

    def make(self, token: str, items: Sequence[tuple[int, Callable[..., Any], tuple]]) -> list[tuple[int, Any]]:
        return _make_resident(token, items)

    def call(self, token: str, method: str, items: Sequence[tuple[int, tuple]]) -> list[tuple[int, Any, Any]]:
        return _call_resident(token, method, items)

    def drop(self, token: str) -> int:
        return _drop_resident(token)


class DaskHosts(_PinnedHosts):
    """The objects on the workers of ``client`` (placed by :func:`spread` over the workers sorted by address),
    called through one actor per worker (:class:`_WorkerDesk`)."""

    def __init__(
        self, client: Any, make: Callable[..., Any], args: Sequence[tuple], costs: Sequence[float] | None = None
    ):
        self.client = client
        self.addresses = sorted(client.scheduler_info().get("workers", {}))
        if not self.addresses:
            raise RuntimeError(f"the Dask scheduler {client.scheduler.address} has no worker to host objects on")
        desks = [client.submit(_WorkerDesk, actor=True, workers=[a], allow_other_workers=False, pure=False)
                 for a in self.addresses]  # fmt: skip
        self.desks = [d.result() for d in desks]
        super().__init__(make, args, len(self.addresses), costs)

    def _submit(self, worker: int, fn: Callable[..., Any], *args: Any) -> Any:
        """``fn(*args)`` on the worker, through its actor (an ActorFuture)."""
        desk = self.desks[worker]
        return desk.make(*args) if fn is _make_resident else desk.call(*args)

    def close(self) -> None:
        if self.addresses and self.client.status == "running":
            for f in [d.drop(self.token) for d in self.desks]:
                f.result()
        self.addresses, self.desks = [], []
