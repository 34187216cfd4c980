"""Tests of impactlog.cluster: the Dask client, the local pool and their errors."""

from __future__ import annotations

import os

import pytest

from impactlog.cluster import cluster_client, get_client, map_unordered
from impactlog.errors import ClusterError


def _pid_square(x: int) -> tuple[int, int]:
    return x * x, os.getpid()


def test_local_cluster_runs_every_item_in_worker_processes() -> None:
    """A LocalCluster of 2 workers returns each item's result under its index, computed outside this process."""
    with cluster_client(None, n_workers=2) as client:
        out = dict(map_unordered(_pid_square, range(6), client=client))
        cluster = client.cluster
    assert {i: r[0] for i, r in out.items()} == {i: i * i for i in range(6)}
    assert os.getpid() not in {r[1] for r in out.values()}
    assert cluster.status.name == "closed"


def test_process_pool_and_serial_paths_agree() -> None:
    """jobs=2 (spawned processes) and jobs=1 (this process) give the same results."""
    pool = dict(map_unordered(_pid_square, range(5), jobs=2))
    serial = dict(map_unordered(_pid_square, range(5), jobs=1))
    assert {i: r[0] for i, r in pool.items()} == {i: r[0] for i, r in serial.items()}
    assert {r[1] for r in serial.values()} == {os.getpid()}
    assert os.getpid() not in {r[1] for r in pool.values()}


def test_unreachable_scheduler_is_one_line_error() -> None:
    """An address with no scheduler: a ClusterError naming it and how to start one."""
    with pytest.raises(
        ClusterError, match=r"no Dask scheduler answered within 1 s at tcp://127\.0\.0\.1:9 .*dask scheduler"
    ):
        get_client("tcp://127.0.0.1:9", timeout_s=1)


def test_zero_workers_refused() -> None:
    """A local cluster of no worker is refused before anything starts."""
    with pytest.raises(ClusterError, match="at least one worker, got n_workers=0"):
        get_client(None, n_workers=0)
