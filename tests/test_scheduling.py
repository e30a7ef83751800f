"""Batch scheduling (``gac compare``, ``gac sweep``): the longest expected runs first, so both cores stay busy.

A two-worker pool is simulated with known run durations (no processes, no clocks): every free worker takes
``LongestFirst.pop()`` and reports the run's duration when it ends.
"""

from __future__ import annotations

import heapq

from hypothesis import given, settings
from hypothesis import strategies as st

from gac_cli.app.executors import LongestFirst


def schedule(jobs, duration, group, workers=2, prior=lambda j: 1.0):
    """(makespan, [(start, job)]) of a pool that takes ``LongestFirst`` jobs as workers free up."""
    queue = LongestFirst(jobs, group=group, prior=prior)
    running: list[tuple[float, int, object]] = []
    starts, t, n = [], 0.0, 0
    while queue or running:
        while queue and len(running) < workers:
            job = queue.pop()
            starts.append((t, job))
            heapq.heappush(running, (t + duration(job), n, job))
            n += 1
        t, _, job = heapq.heappop(running)
        queue.finished(job, duration(job))
    return t, starts


def in_order(jobs, duration, workers=2):
    """The makespan of the same pool taking the jobs in their given order."""
    free = [0.0] * workers
    for job in jobs:
        heapq.heapreplace(free, free[0] + duration(job))
    return max(free)


def test_a_long_run_at_the_end_of_the_order_starts_early():
    jobs = [("short", i) for i in range(21)] + [("long", 0)]
    duration = {"short": 1.0, "long": 5.0}

    def dur(j):
        return duration[j[0]]

    makespan, starts = schedule(jobs, dur, group=lambda j: j[0])
    assert in_order(jobs, dur) == 15.0  # the long run starts when the shorts are done
    assert makespan == 13.0 == sum(map(dur, jobs)) / 2  # no core idles
    assert starts[1] == (0.0, ("long", 0))  # each group is tried once first


def test_nothing_to_tell_apart_keeps_the_given_order():
    jobs = list(range(10))
    _, starts = schedule(jobs, lambda j: 1.0, group=lambda j: "same")
    assert [j for _, j in starts] == jobs


def test_prior_orders_the_groups_not_yet_run_and_scales_the_unknown():
    q = LongestFirst(["c1", "py1", "c2", "py2"], group=lambda j: j[:-1], prior=lambda j: 3.0 if "py" in j else 1.0)
    assert q.pop() == "py1" and q.pop() == "c1"  # groups not yet started first, the costlier first
    q.finished("c1", 2.0)
    assert q.expected_s("c2") == 2.0
    assert q.expected_s("py2") == 3.0 * 2.0  # started, not finished: its prior times the measured cost per unit
    assert q.pop() == "py2" and q.pop() == "c2" and not q


@settings(max_examples=150, deadline=None, derandomize=True)
@given(
    st.lists(st.floats(0.1, 10.0), min_size=1, max_size=6),
    st.lists(st.integers(0, 5), min_size=1, max_size=40),
    st.integers(1, 3),
)
def test_once_every_group_has_run_the_longer_start_first(group_s, order, workers):
    """The defining property of longest-processing-time scheduling, with the groups' durations exact."""
    jobs = [(g % len(group_s), i) for i, g in enumerate(order)]

    def dur(j):
        return group_s[j[0]]

    makespan, starts = schedule(jobs, dur, group=lambda j: j[0], workers=workers)
    ends = sorted((s + dur(j), j[0]) for s, j in starts)
    later = []
    for s, j in starts:
        known = {g for e, g in ends if e < s}  # groups with a run that ended before this start
        if known >= {g for g, _ in jobs}:
            later.append(dur(j))
    assert later == sorted(later, reverse=True)
    total = sum(map(dur, jobs))
    assert makespan <= total / workers + max(map(dur, jobs)) + 1e-9  # list scheduling's bound, never worse
