"""Where evaluations run: this process, local worker processes (``--jobs``), a Dask cluster (``--cluster``).

Every executor takes a batch of candidates (one CMA-ES generation) and yields each result as it
finishes, tagged with its key; the optimiser sorts them back into candidate order, so the run does
not depend on where or in which order they were evaluated. A worker process builds its ``Evaluator``
(robot, MuJoCo model) on its first candidate and keeps it (``evaluation.evaluator_for``).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from functools import partial
from typing import Any

from impactlog.errors import OptimizeError
from impactlog.optimize.evaluation import Evaluation, evaluate_point
from impactlog.optimize.spec import Problem

Batch = Sequence[tuple[int, dict[str, float]]]
"""(key, variable values) of the candidates to evaluate."""


class Executor:
    """Runs evaluations; ``with`` closes it."""

    name = "this process"

    def run(self, problem: Problem, batch: Batch) -> Iterator[tuple[int, Evaluation]]:
        """Evaluate every candidate of ``batch``; yields (key, evaluation) as each finishes."""
        for key, values in batch:
            yield key, evaluate_point(problem, values)

    def close(self) -> None:
        """Release the workers."""

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


PRELOAD = ("impactlog.optimize.evaluation", "impactlog.design.motion", "impactlog.simulate.run", "impactlog.analysis")
"""Modules the fork server imports once, so that each worker starts as a fork of an interpreter that has
Pinocchio, MuJoCo and SciPy loaded (spawned workers took 2-4 CPU-seconds each to import them)."""


class ProcessExecutor(Executor):
    """``jobs`` local worker processes, forked from a fresh server process (``forkserver``): no state
    of this process (threads, open files, a Rerun recording) is copied into them.

    Args:
        jobs: number of processes (>= 2; 1 is the plain ``Executor``).
    """

    def __init__(self, jobs: int) -> None:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        if jobs < 1:
            raise OptimizeError(f"--jobs must be >= 1, found {jobs}")
        self.name = f"{jobs} local processes"
        ctx = multiprocessing.get_context("forkserver")
        ctx.set_forkserver_preload(list(PRELOAD))  # no effect once this process' fork server runs
        self.pool = ProcessPoolExecutor(max_workers=jobs, mp_context=ctx)

    def run(self, problem: Problem, batch: Batch) -> Iterator[tuple[int, Evaluation]]:
        from concurrent.futures import as_completed

        futures = {self.pool.submit(evaluate_point, problem, values): key for key, values in batch}
        try:
            for f in as_completed(futures):
                yield futures[f], f.result()
        finally:
            for f in futures:
                f.cancel()

    def close(self) -> None:
        self.pool.shutdown(wait=True, cancel_futures=True)


class DaskExecutor(Executor):
    """The workers of a Dask cluster (``impactlog.cluster``: ``get_client`` and ``map_unordered``).

    Args:
        address: the scheduler address (``tcp://host:8786``); None: a LocalCluster on this machine
            (closed with the executor).
        client: an existing ``distributed.Client`` to use instead (left open by ``close``).
        n_workers: workers of the local cluster (``address`` None).
    """

    def __init__(self, address: str | None = None, *, client: Any = None, n_workers: int | None = None) -> None:
        from impactlog.cluster import get_client

        self._own = client is None
        self._local = client is None and not address
        self.client = get_client(address, n_workers=n_workers) if client is None else client
        self.name = f"Dask cluster {self.client.scheduler.address}"

    def run(self, problem: Problem, batch: Batch) -> Iterator[tuple[int, Evaluation]]:
        from impactlog.cluster import map_unordered

        keys = [k for k, _ in batch]
        work = partial(evaluate_point, problem)
        for i, ev in map_unordered(work, [v for _, v in batch], client=self.client):
            yield keys[i], ev

    def close(self) -> None:
        if self._own:
            cluster = self.client.cluster if self._local else None
            self.client.close()
            if cluster is not None:
                cluster.close()


def make_executor(*, jobs: int = 1, cluster: str | None = None) -> Executor:
    """The executor for ``--jobs J`` / ``--cluster ADDRESS`` (the cluster wins)."""
    if cluster is not None:
        return DaskExecutor(cluster)
    if jobs < 1:
        raise OptimizeError(f"--jobs must be >= 1, found {jobs}")
    return Executor() if jobs == 1 else ProcessExecutor(jobs)
