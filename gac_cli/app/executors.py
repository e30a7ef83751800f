"""Where the runs of a study run: in this process, a local process pool, or a Dask cluster.

Every executor takes plain, self-contained jobs (``gac_cli.app.study.RunSpec``)
and yields ``(job, result)`` pairs as they finish, in any order. Results do
not depend on the executor: each run is a deterministic function of its job.

* :class:`SerialExecutor` (``--jobs 1``);
* :class:`PoolExecutor`: ``concurrent.futures.ProcessPoolExecutor`` (the default, all cores);
* :class:`DaskExecutor`: ``dask.distributed``, either a ``LocalCluster`` started
  here (``--scheduler local``) or a running scheduler (``--scheduler
  tcp://host:8786``) whose workers have ``pip install gac[cluster]``. Dask is
  an optional dependency (the ``cluster`` extra), imported only here.

Jobs given as a :class:`LongestFirst` queue are started longest expected first,
so that no core idles at the end of a batch while one long run finishes: the
pool decides which job to start only when a worker is free, from the wall
times of the jobs already finished (Dask gets them in that order at once).
"""

from __future__ import annotations

import math
import os
import time
from collections import deque
from collections.abc import Callable, Hashable, Iterable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from typing import Any, Generic, TypeVar

from gac_cli.errors import GacError

J = TypeVar("J")
R = TypeVar("R")

CLUSTER_EXTRA = "pip install 'gac[cluster]'"


class LongestFirst(Generic[J]):
    """A batch's jobs, handed out longest expected wall time first (longest-processing-time scheduling).

    A job's expected time is the mean wall time of the finished jobs of its
    ``group`` (e.g. the same cell, controller and backend: runs that differ
    only by subject), or, before any of them has finished, its ``prior``
    (a relative cost, e.g. 3 for the Python controller against 1 for C)
    times the mean wall time per unit of prior of all the finished jobs.
    A group none of whose jobs has started goes first (in the order of its
    prior): one run of each tells what the group costs before the batch's
    end depends on it. Ties keep the given order, so a batch with nothing to
    tell its jobs apart runs in its canonical order.
    """

    def __init__(self, jobs: Sequence[J], group: Callable[[J], Hashable], prior: Callable[[J], float]):
        self._group, self._prior = group, prior
        #: the remaining jobs by group, each group's in the given order, with their positions in it
        self._left: dict[Hashable, deque[tuple[int, J]]] = {}
        for i, job in enumerate(jobs):
            self._left.setdefault(group(job), deque()).append((i, job))
        self._n = len(jobs)
        self._sum: dict[Hashable, float] = {}
        self._count: dict[Hashable, int] = {}
        self._started: set[Hashable] = set()
        self._wall = self._prior_done = 0.0

    def __len__(self) -> int:
        return self._n

    def __iter__(self) -> Iterator[J]:
        """The remaining jobs in the current order (what an executor that takes them all at once gets)."""
        while self._n:
            yield self.pop()

    def expected_s(self, job: J) -> float:
        """The job's expected wall time, s (relative units before any job has finished)."""
        key = self._group(job)
        if key not in self._started:
            return math.inf
        if self._count.get(key):
            return self._sum[key] / self._count[key]
        per_unit = self._wall / self._prior_done if self._prior_done > 0.0 else 1.0
        return self._prior(job) * per_unit

    def pop(self) -> J:
        """The remaining job with the longest expected time (the first such one); IndexError when none is left.

        Jobs of one group are expected to take alike, so the choice is among the groups (their first jobs).
        """
        if not self._n:
            raise IndexError("pop from an empty LongestFirst queue")

        def rank(k: Hashable) -> tuple[bool, float, int]:
            index, first = self._left[k][0]
            return (
                k not in self._started,
                self._prior(first) if k not in self._started else self.expected_s(first),
                -index,
            )

        key = max(self._left, key=rank)
        self._started.add(key)
        _, job = self._left[key].popleft()
        if not self._left[key]:
            del self._left[key]
        self._n -= 1
        return job

    def finished(self, job: J, wall_s: float) -> None:
        """Record that ``job`` took ``wall_s`` seconds."""
        key = self._group(job)
        self._sum[key] = self._sum.get(key, 0.0) + wall_s
        self._count[key] = self._count.get(key, 0) + 1
        self._wall += wall_s
        self._prior_done += self._prior(job)


class SerialExecutor:
    """Runs the jobs one after the other in this process."""

    name = "serial"

    def map_unordered(self, fn: Callable[[J], R], jobs: Iterable[J]) -> Iterator[tuple[J, R]]:
        for job in jobs:
            yield job, fn(job)

    def close(self) -> None:
        """Nothing to release."""


class PoolExecutor:
    """A local process pool of ``workers`` processes; at most ``2 x workers`` jobs are in flight."""

    name = "pool"

    def __init__(self, workers: int):
        self.workers = max(1, int(workers))
        self._pool = ProcessPoolExecutor(max_workers=self.workers)

    def map_unordered(self, fn: Callable[[J], R], jobs: Iterable[J]) -> Iterator[tuple[J, R]]:
        if isinstance(jobs, LongestFirst):
            yield from self._longest_first(fn, jobs)
            return
        pending: dict[Any, J] = {}
        it = iter(jobs)
        for job in it:
            pending[self._pool.submit(fn, job)] = job
            if len(pending) >= 2 * self.workers:
                break
        while pending:
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for fut in done:
                job = pending.pop(fut)
                nxt = next(it, None)
                if nxt is not None:
                    pending[self._pool.submit(fn, nxt)] = nxt
                yield job, fut.result()

    def _longest_first(self, fn: Callable[[J], R], queue: LongestFirst[J]) -> Iterator[tuple[J, R]]:
        """One job per worker in flight, the next chosen when a worker is free (its wall time: submit to done)."""
        pending: dict[Any, tuple[J, float]] = {}
        while queue and len(pending) < self.workers:
            job = queue.pop()
            pending[self._pool.submit(fn, job)] = (job, time.perf_counter())
        while pending:
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            now = time.perf_counter()
            for fut in done:
                job, t0 = pending.pop(fut)
                queue.finished(job, now - t0)
                if queue:
                    nxt = queue.pop()
                    pending[self._pool.submit(fn, nxt)] = (nxt, time.perf_counter())
                yield job, fut.result()

    def close(self) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)


class DaskExecutor:
    """Jobs on a Dask cluster: a ``LocalCluster`` of ``workers`` processes (``address='local'``) or a running one."""

    name = "dask"

    def __init__(self, address: str, workers: int | None = None):
        try:
            from dask.distributed import Client, LocalCluster
        except ImportError:
            raise GacError(f"--scheduler needs Dask: {CLUSTER_EXTRA}") from None
        self._cluster = None
        if address == "local":
            n = workers or os.cpu_count() or 1
            self._cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None)
            self.client = Client(self._cluster)
        else:
            try:
                self.client = Client(address, timeout="10s")
            except (OSError, TimeoutError) as exc:
                raise GacError(f"cannot reach the Dask scheduler at {address}: {exc}") from None
        self.address = address

    def map_unordered(self, fn: Callable[[J], R], jobs: Iterable[J]) -> Iterator[tuple[J, R]]:
        from dask.distributed import as_completed

        futures = {self.client.submit(fn, job, pure=False): job for job in jobs}
        for fut in as_completed(futures):
            yield futures[fut], fut.result()

    def close(self) -> None:
        self.client.close()
        if self._cluster is not None:
            self._cluster.close()


def make_executor(jobs: int | None, scheduler: str | None) -> SerialExecutor | PoolExecutor | DaskExecutor:
    """The executor of ``--jobs`` and ``--scheduler`` (None: a local pool of ``jobs`` or all cores)."""
    if scheduler:
        return DaskExecutor(scheduler, jobs)
    n = jobs or os.cpu_count() or 1
    return SerialExecutor() if n == 1 else PoolExecutor(n)


__all__ = ["CLUSTER_EXTRA", "DaskExecutor", "LongestFirst", "PoolExecutor", "SerialExecutor", "make_executor"]
