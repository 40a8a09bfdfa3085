"""Worker processes for the navigation graph's build.

The geodesic fields are scipy's Dijkstra, which holds the GIL, so threads would not run them
side by side: a build spreads its rooms (:func:`~.navgraph.build_navgraph`) or a building its
floors (:func:`~.navgraph.build_navgraphs`) over processes, one per core, forked for the build
and ended after it (a fork needs no ``if __name__ == "__main__"`` guard in the caller's
script). A process that runs other Python threads (the live service's server) is not forked
-- a fork copies locks other threads may hold -- and builds in itself. The work done in a
worker is the work done in the process: the answers are the same.
"""

from __future__ import annotations

import multiprocessing
import os
import threading
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor
from typing import Any, TypeVar

T = TypeVar("T")
R = TypeVar("R")

#: Work (field entries: sources x walkable cells) below which a build stays in the process:
#: under it a worker's start and the copies to and from it cost more than they save.
MIN_PARALLEL_WORK = 8_000_000
#: Environment variable that caps the workers (``1``: none; default: the cores).
WORKERS_ENV = "INTELLIMOVE_WORKERS"


def default_workers() -> int:
    """Worker processes a build may use: ``INTELLIMOVE_WORKERS`` if set, else the cores this
    process may run on."""
    env = os.environ.get(WORKERS_ENV, "").strip()
    if env.isdigit() and int(env) >= 1:
        return int(env)
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def can_fork() -> bool:
    """Whether worker processes may be forked now: on a platform with ``fork`` and with no
    other Python thread running."""
    return "fork" in multiprocessing.get_all_start_methods() and threading.active_count() == 1


def pmap(fn: Callable[[T], R], items: Iterable[T], *, workers: int) -> Iterator[R]:
    """``map(fn, items)`` in order, over ``workers`` forked processes when more than one and
    :func:`can_fork` (``fn`` and the items must pickle); in this process otherwise."""
    todo = list(items)
    if workers <= 1 or len(todo) <= 1 or not can_fork():
        yield from map(fn, todo)
        return
    with ProcessPoolExecutor(max_workers=min(workers, len(todo)),
                             mp_context=multiprocessing.get_context("fork")) as pool:
        yield from pool.map(fn, todo)


def run_many(calls: list[tuple[Callable[..., Any], tuple]], *, workers: int) -> list[Any]:
    """``[fn(*args) for fn, args in calls]``, over ``workers`` processes when more than one."""
    return list(pmap(_call, calls, workers=workers))


def _call(call: tuple[Callable[..., Any], tuple]) -> Any:
    fn, args = call
    return fn(*args)
