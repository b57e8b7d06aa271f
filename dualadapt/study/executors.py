"""Where a Monte Carlo run's units of work execute: in this process, a
process pool or a Dask cluster.

Every executor has the same two methods: ``map(fn, items)`` yields
``(index, result)`` as units finish (so the caller checkpoints each at
once), and ``shutdown()``. A unit's result never depends on which one ran
it (:mod:`dualadapt.study.montecarlo`).
"""

from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor, as_completed

from .._validation import parameter_error

__all__ = ["SCHEDULER_SCHEMES", "check_scheduler", "default_jobs", "make_executor"]

#: Address schemes of a remote Dask scheduler.
SCHEDULER_SCHEMES = ("tcp://", "tls://", "ucx://", "inproc://", "ws://", "wss://")


def check_scheduler(scheduler: str | None) -> str | None:
    """``scheduler`` if it is None, ``"local-dask"`` or a Dask address.

    Parameters
    ----------
    scheduler : str or None

    Returns
    -------
    str or None

    Raises
    ------
    ValueError
        Naming the accepted forms.
    """
    if scheduler is None or scheduler == "local-dask":
        return scheduler
    if isinstance(scheduler, str) and scheduler.startswith(SCHEDULER_SCHEMES):
        return scheduler
    raise parameter_error(
        "scheduler",
        "run_table1",
        "be 'local-dask' or a Dask scheduler address such as tcp://host:8786",
        scheduler,
    )


def default_jobs() -> int:
    """The CPUs this process may use (affinity where the OS reports it)."""
    if hasattr(os, "process_cpu_count"):  # Python >= 3.13
        return os.process_cpu_count() or 1
    if hasattr(os, "sched_getaffinity"):  # Linux
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1  # macOS, Windows


def _init_worker():
    from threadpoolctl import threadpool_limits

    threadpool_limits(1)  # one BLAS thread per worker process


def make_executor(scheduler: str | None, jobs: int):
    """The executor for ``scheduler`` with ``jobs`` workers.

    Parameters
    ----------
    scheduler : str or None
        None: this process (``jobs`` = 1) or a local process pool (forked
        where the OS can); ``"local-dask"``: a Dask ``LocalCluster`` of
        ``jobs`` single-threaded worker processes; else the address of a
        running Dask scheduler (``jobs`` unused).
    jobs : int
        Worker processes, >= 1.

    Returns
    -------
    object
        With ``map(fn, items)``, which yields ``(index, result)`` as units
        finish, and ``shutdown()``.

    Raises
    ------
    RuntimeError
        If a Dask scheduler is asked for and dask.distributed is missing.
    """
    if scheduler is None:
        if jobs == 1:
            return _SerialMap()
        import multiprocessing as mp

        ctx = mp.get_context(
            "fork" if "fork" in mp.get_all_start_methods() else "spawn"
        )
        return _PoolMap(
            ProcessPoolExecutor(jobs, mp_context=ctx, initializer=_init_worker)
        )
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise RuntimeError(
            "The 'scheduler' parameter needs dask.distributed: "
            "pip install 'dualadapt[dask]'"
        ) from exc
    if scheduler == "local-dask":
        cluster = LocalCluster(
            n_workers=jobs, threads_per_worker=1, processes=True, dashboard_address=None
        )
        return _DaskMap(Client(cluster), cluster)
    return _DaskMap(Client(scheduler), None)


class _SerialMap:
    def map(self, fn, items):
        for i, item in enumerate(items):
            yield i, fn(item)

    def shutdown(self):
        pass


class _PoolMap:
    def __init__(self, pool):
        self.pool = pool

    def map(self, fn, items):
        futures = {self.pool.submit(fn, item): i for i, item in enumerate(items)}
        for fut in as_completed(futures):
            yield futures[fut], fut.result()

    def shutdown(self):
        self.pool.shutdown(cancel_futures=True)


class _DaskMap:
    def __init__(self, client, cluster):
        self.client, self.cluster = client, cluster

    def map(self, fn, items):
        from dask.distributed import as_completed

        items = list(items)
        futures = self.client.map(fn, items, pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        for fut in as_completed(futures):
            yield index[fut.key], fut.result()

    def shutdown(self):
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()
