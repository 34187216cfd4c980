"""The distributed engine: a Dask ``distributed`` client for a scheduler address or a local cluster.

One place for the cluster code of every command that spreads work over processes or machines
(``impactlog catalog build --cluster``, ``impactlog optimize``)::

    from impactlog.cluster import cluster_client, map_unordered

    with cluster_client("tcp://10.0.0.5:8786") as client:      # an existing scheduler
        for i, result in map_unordered(work, items, client=client):
            ...
    with cluster_client(None, n_workers=2) as client:          # a LocalCluster, closed on exit
        ...
    for i, result in map_unordered(work, items, jobs=2):       # no Dask: a local process pool
        ...

``work`` must be a module-level function (it is pickled to the workers) and the workers must have
impactlog installed (the same version: the tasks are impactlog's functions). Dask is imported only
when a client is asked for, so ``impactlog --help`` does not pay for it.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from contextlib import contextmanager
from typing import Any, TypeVar

from impactlog.errors import ClusterError

T = TypeVar("T")
R = TypeVar("R")

INSTALL = "pip install 'dask[distributed]>=2026.8,<2027'"
CONNECT_TIMEOUT_S = 10.0


def _distributed() -> Any:
    try:
        # optional engine (~1.9 s): only for --cluster
        import distributed
    except ImportError as exc:  # an optional engine: say how to get it
        missing = exc.name or "distributed"
        msg = f"the distributed engine needs Dask ({missing} is missing); install it with: {INSTALL}"
        raise ClusterError(msg) from exc
    return distributed


def get_client(
    address: str | None = None,
    *,
    n_workers: int | None = None,
    threads_per_worker: int = 1,
    timeout_s: float = CONNECT_TIMEOUT_S,
) -> Any:
    """A ``distributed.Client``: connected to the scheduler at ``address``, or to a new LocalCluster.

    Args:
        address: scheduler address (``tcp://host:8786``, or ``host:8786``); None starts a local cluster
            of ``n_workers`` processes (closed with the client: ``client.close()`` then
            ``client.cluster.close()``, or use :func:`cluster_client`).
        n_workers: local worker processes (None: the CPU count, at most 4); ignored with ``address``.
        threads_per_worker: threads per local worker (1: the tasks are CPU-bound Python).
        timeout_s: how long to wait for the scheduler [s].

    Raises:
        ClusterError: Dask is not installed, or the scheduler does not answer within ``timeout_s``.
    """
    distributed = _distributed()
    if address:
        try:
            return distributed.Client(address, timeout=timeout_s)
        except (OSError, TimeoutError) as exc:
            raise ClusterError(
                f"no Dask scheduler answered within {timeout_s:g} s at {address} ({exc}); start one with "
                f"`dask scheduler` and workers with `dask worker {address}`, or leave out the address for a "
                "local cluster"
            ) from exc
    n = n_workers if n_workers is not None else min(os.cpu_count() or 1, 4)
    if n < 1:
        raise ClusterError(f"a local cluster needs at least one worker, got n_workers={n}")
    cluster = distributed.LocalCluster(
        n_workers=n,
        threads_per_worker=threads_per_worker,
        processes=True,
        dashboard_address=None,
        silence_logs=40,  # logging.ERROR: the scheduler's INFO lines are not the user's business
    )
    return distributed.Client(cluster)


@contextmanager
def cluster_client(
    address: str | None = None, *, n_workers: int | None = None, threads_per_worker: int = 1
) -> Iterator[Any]:
    """:func:`get_client` as a context manager: a local cluster is shut down on exit, a remote one is left running."""
    client = get_client(address, n_workers=n_workers, threads_per_worker=threads_per_worker)
    try:
        yield client
    finally:
        cluster = None if address else client.cluster
        client.close()
        if cluster is not None:
            cluster.close()


def map_unordered(
    fn: Callable[[T], R], items: Iterable[T], *, client: Any = None, jobs: int = 1
) -> Iterator[tuple[int, R]]:
    """``fn(item)`` for every item, yielded as ``(index, result)`` in the order they finish.

    Args:
        fn: a module-level function (pickled to the workers); it should return its failures as
            values, an exception it raises propagates (after the other tasks are cancelled).
        items: the inputs (picklable).
        client: a ``distributed.Client`` to run on; None runs locally.
        jobs: local worker processes when ``client`` is None (1: in this process, no pool).
    """
    work = list(items)
    if client is not None:
        distributed = _distributed()
        futures = client.map(fn, work, pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        try:
            for fut in distributed.as_completed(futures):
                yield index[fut.key], fut.result()
        finally:
            client.cancel(futures)
        return
    if jobs <= 1 or len(work) <= 1:
        for i, item in enumerate(work):
            yield i, fn(item)
        return
    # spawn, not fork: the parent may hold pyarrow/OpenMP threads, which a forked child inherits locked
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=min(jobs, len(work)), mp_context=ctx) as pool:
        pending: dict[Future[R], int] = {pool.submit(fn, item): i for i, item in enumerate(work)}
        try:
            while pending:
                done, _ = wait(pending, return_when=FIRST_COMPLETED)
                for fut in done:
                    yield pending.pop(fut), fut.result()
        finally:
            for fut in pending:
                fut.cancel()
