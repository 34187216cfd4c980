"""Where evaluations run: this process, local worker processes (``--jobs``), a Dask cluster (``--cluster``).

Every executor takes a batch of candidates (one CMA-ES generation) and yields each result as it
finishes, tagged with its key; the optimiser sorts them back into candidate order, so the run does
not depend on where or in which order they were evaluated. A worker process keeps its ``Evaluator``
(robot, MuJoCo model, recent designs: ``evaluation.evaluator_for``); local workers are forked from
this process with it built (``ProcessExecutor``), Dask workers build it on their first candidate.
"""

from __future__ import annotations

import importlib
from collections.abc import Iterator, Sequence
from concurrent.futures import as_completed
from functools import partial
from typing import Any

from impactlog.errors import OptimizeError
from impactlog.optimize.evaluation import Evaluation, evaluate_point, evaluator_for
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


PRELOAD = (
    "impactlog.optimize.evaluation",
    "impactlog.design.motion",
    "impactlog.simulate",
    "impactlog.analysis",
)
"""Modules a worker needs: imported in this process before the workers fork from it (or by the fork
server: each spawned worker took 2-4 CPU-seconds to import them). Not ``scipy.signal`` (1.0 CPU-s): the
analysis no longer imports it (``impactlog.analysis.filters``; only a low-pass span of ``filters.LOOP_MAX``
samples or more, or ``--no-contact``'s correlation, imports it when it runs)."""


def _warm(problem: Problem) -> None:
    """Make this process ready to evaluate ``problem`` at no further cost: the modules, the Evaluator
    (robot, MuJoCo scene), the designer's per-robot tables (one design)."""

    for m in PRELOAD:
        importlib.import_module(m)
    ev = evaluator_for(problem)
    if not ev.warmed:
        ev.evaluate(ev.initial_values())


class ProcessExecutor(Executor):
    """``jobs`` local worker processes.

    With the ``fork`` start method (the default where the platform has it) the workers are forked from
    this process once it is ready for the problem (``_warm``: modules imported, the Evaluator and the
    designer's tables built; the optimiser has just evaluated the initial design here), so a worker
    evaluates its first candidate as fast as its hundredth: no interpreter start, no imports, no model
    build. They are forked on the first ``run`` (before any Rerun recording or report exists here).
    With ``forkserver`` they are forked from a fresh server process that imported ``PRELOAD``: nothing
    of this process is copied, and each worker builds its Evaluator on its first candidate.

    Args:
        jobs: number of processes (>= 2; 1 is the plain ``Executor``).
        start_method: ``fork`` or ``forkserver`` (default: ``fork`` where available).
    """

    def __init__(self, jobs: int, *, start_method: str | None = None) -> None:
        # multiprocessing: ~0.03 CPU-s after this module (load 10), only for --jobs > 1
        import multiprocessing

        if jobs < 1:
            raise OptimizeError(f"--jobs must be >= 1, found {jobs}")
        methods = multiprocessing.get_all_start_methods()
        self.start_method = start_method or ("fork" if "fork" in methods else "forkserver")
        if self.start_method not in ("fork", "forkserver", "spawn") or self.start_method not in methods:
            raise OptimizeError(f"start method {self.start_method!r} is not available here ({', '.join(methods)})")
        self.jobs = jobs
        self.name = f"{jobs} local processes"
        self.pool: Any = None

    def _start(self, problem: Problem) -> Any:
        # multiprocessing: ~0.03 CPU-s after this module (load 10), only for --jobs > 1
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        ctx = multiprocessing.get_context(self.start_method)
        if self.start_method == "fork":
            _warm(problem)  # what the workers inherit
        elif self.start_method == "forkserver":
            ctx.set_forkserver_preload(list(PRELOAD))  # no effect once this process' fork server runs
        self.pool = ProcessPoolExecutor(max_workers=self.jobs, mp_context=ctx)
        return self.pool

    def run(self, problem: Problem, batch: Batch) -> Iterator[tuple[int, Evaluation]]:

        pool = self.pool or self._start(problem)
        futures = {pool.submit(evaluate_point, problem, values): key for key, values in batch}
        try:
            for f in as_completed(futures):
                yield futures[f], f.result()
        finally:
            for f in futures:
                f.cancel()

    def close(self) -> None:
        if self.pool is not None:
            self.pool.shutdown(wait=True, cancel_futures=True)
            self.pool = None


class DaskExecutor(Executor):
    """The workers of a Dask cluster (``impactlog.cluster``: ``get_client`` and ``map_unordered``).

    Args:
        address: the scheduler address (``tcp://host:8786``); None: a LocalCluster on this machine
            (closed with the executor).
        client: an existing ``distributed.Client`` to use instead (left open by ``close``).
        n_workers: workers of the local cluster (``address`` None).
    """

    def __init__(self, address: str | None = None, *, client: Any = None, n_workers: int | None = None) -> None:
        # impactlog.cluster: ~0.02 CPU-s here, distributed (~1.9 s) in it: only for --cluster
        from impactlog.cluster import get_client

        self._own = client is None
        self._local = client is None and not address
        self.client = get_client(address, n_workers=n_workers) if client is None else client
        self.name = f"Dask cluster {self.client.scheduler.address}"

    def run(self, problem: Problem, batch: Batch) -> Iterator[tuple[int, Evaluation]]:
        # impactlog.cluster: ~0.03 CPU-s here, distributed (~1.9 s) in it: only for --cluster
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
