"""Where the runs execute: a local process pool, an embedded Dask LocalCluster, or a cluster.

:func:`execute` hands every pending (index, law) to :func:`harness.campaign.single_run.fly_run` and
yields the rows as they finish, in completion order. Three back ends, one interface:

* ``"process"`` (default): :class:`concurrent.futures.ProcessPoolExecutor`, one process per
  core, no set-up and nothing to install;
* ``"dask"``: a :class:`distributed.LocalCluster` started here (one single-threaded worker
  process per core, no dashboard) and stopped at the end;
* a scheduler address (``tcp://HOST:PORT``): an existing Dask cluster; its workers need this
  package installed (the spec travels with the tasks, the mission files do not).

At most ``2 x workers`` runs are in flight at a time, so an interrupted campaign loses little.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from typing import Any

from harness.campaign.single_run import fly_run
from harness.campaign.spec import CampaignSpec

EXECUTORS = ("process", "dask")
CONNECT_TIMEOUT_S = 10.0  # s to reach a Dask scheduler
Task = tuple[int, str]  # (run index, law)


def default_workers() -> int:
    """Worker processes by default: the cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def execute(spec: CampaignSpec, tasks: Iterable[Task], *, workers: int | None = None,
            executor: str = "process", scheduler: str | None = None,
            ) -> Iterator[dict[str, Any]]:
    """Fly ``tasks`` and yield their rows as they finish.

    Parameters
    ----------
    spec : CampaignSpec
    tasks : iterable of (index, law)
    workers : int, optional
        Local worker processes (default: :func:`default_workers`); ignored with a scheduler.
    executor : {"process", "dask"}
        The local back end.
    scheduler : str, optional
        Address of a running Dask scheduler, e.g. ``tcp://127.0.0.1:8786``.
    """
    n = workers or default_workers()
    if scheduler is not None:
        yield from _dask(spec, tasks, scheduler, None)
    elif executor == "dask":
        yield from _dask(spec, tasks, None, n)
    elif executor == "process":
        yield from _pool(spec, tasks, n)
    else:
        raise ValueError(f"executor must be one of {', '.join(EXECUTORS)}, got {executor!r}")


def _pool(spec: CampaignSpec, tasks: Iterable[Task], n: int) -> Iterator[dict[str, Any]]:
    pending: set[Future] = set()
    todo = iter(tasks)
    with ProcessPoolExecutor(max_workers=n) as pool:
        try:
            while True:
                for index, law in todo:
                    pending.add(pool.submit(fly_run, spec, index, law))
                    if len(pending) >= 2 * n:
                        break
                if not pending:
                    return
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for future in done:
                    yield future.result()
        finally:
            for future in pending:
                future.cancel()


def _dask(spec: CampaignSpec, tasks: Iterable[Task], scheduler: str | None,
          n: int | None) -> Iterator[dict[str, Any]]:
    from distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler is None:
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               dashboard_address=None, host="127.0.0.1")
    client = Client(cluster if cluster is not None else scheduler, timeout=CONNECT_TIMEOUT_S)
    try:
        width = 2 * max(1, sum(client.nthreads().values()))
        shared = client.scatter(spec, broadcast=True)
        todo = iter(tasks)
        first = [client.submit(fly_run, shared, i, law, pure=False)
                 for i, law in _take(todo, width)]
        if not first:
            return
        flow = as_completed(first)
        for future in flow:
            yield future.result()
            for i, law in _take(todo, 1):
                flow.add(client.submit(fly_run, shared, i, law, pure=False))
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _take(it: Iterator[Task], k: int) -> list[Task]:
    out = []
    for task in it:
        out.append(task)
        if len(out) >= k:
            break
    return out
