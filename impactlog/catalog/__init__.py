"""A lab's archive: every trial and every impact of a directory tree of logs in one queryable table.

- ``sources``: finding the logs under a tree (:func:`discover`), one :class:`Source` per trial.
- ``cache``: fingerprints (size, mtime, SHA-256) and the per-source cached rows.
- ``build``: :func:`build_catalog` (convert, analyse, locally, in a pool or on a Dask cluster).
- ``datasets``: the Parquet datasets ``trials``, ``impacts``, ``errors`` (partitioned by role), the manifest.
- ``query``: DuckDB SQL over the datasets (:func:`query`, :func:`connect`).
- ``plot``: a PNG scatter of two impact metrics by group (:func:`scatter`).

>>> from impactlog.catalog import build_catalog, query
>>> build_catalog(["logs/"], "catalog")
>>> query("catalog", "SELECT count(*) FROM impacts WHERE tool_speed_before_mps > 1").to_pylist()
"""

from __future__ import annotations

from impactlog.catalog.build import BuildOptions, BuildResult, build_catalog, process_source, source_id
from impactlog.catalog.datasets import DATASETS, IMPACTS, TRIALS
from impactlog.catalog.plot import ScatterResult, scatter
from impactlog.catalog.query import connect, query
from impactlog.catalog.sources import Source, discover
from impactlog.catalog.storage import publish, read_manifest

__all__ = [
    "DATASETS",
    "IMPACTS",
    "TRIALS",
    "BuildOptions",
    "BuildResult",
    "ScatterResult",
    "Source",
    "build_catalog",
    "connect",
    "discover",
    "process_source",
    "publish",
    "query",
    "read_manifest",
    "scatter",
    "source_id",
]
