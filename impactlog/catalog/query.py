"""SQL over a catalog with DuckDB: the views ``trials``, ``impacts`` and ``errors``.

>>> from impactlog.catalog import query
>>> query("catalog", "SELECT role, count(*) AS n, avg(peak_force_n) FROM impacts GROUP BY role").to_pylist()

The views scan the Parquet datasets in place (pyarrow datasets, hive partitions as columns, from a
directory or object storage); a dataset with no rows is an empty table of its schema, so every query
sees all three views.
"""

from __future__ import annotations

import os
from typing import Any

import pyarrow as pa

from impactlog.catalog.datasets import DATASETS, SCHEMAS
from impactlog.catalog.storage import open_dataset, read_manifest
from impactlog.errors import CatalogError

DUCKDB_INSTALL = "pip install 'duckdb>=2.0,<3'"


def _duckdb() -> Any:
    try:
        import duckdb  # here: 0.15 s after impactlog.catalog (load 7) that `catalog build` need not pay
    except ImportError as exc:
        raise CatalogError(f"catalog queries need DuckDB; install it with: {DUCKDB_INSTALL}") from exc
    return duckdb


def connect(catalog: str | os.PathLike[str]) -> Any:
    """An in-memory DuckDB connection with the catalog's views ``trials``, ``impacts`` and ``errors``.

    ``catalog`` is a directory or a URI (``s3://``, ``gs://``, ``file://``, an fsspec scheme: see
    ``impactlog.catalog.storage``); the datasets are scanned in place through pyarrow.

    Raises:
        CatalogError: not a catalog (no manifest), a damaged dataset, or DuckDB missing.
    """
    duckdb = _duckdb()
    read_manifest(catalog)
    con = duckdb.connect(":memory:")
    for name in DATASETS:
        con.register(name, open_dataset(catalog, name))
    return con


def query(catalog: str | os.PathLike[str], sql: str) -> pa.Table:
    """The result of one SQL statement over the catalog's views, as an Arrow table.

    Raises:
        CatalogError: the SQL does not parse or names something that does not exist (DuckDB's
            message, with the views' columns when a column is unknown).
    """
    duckdb = _duckdb()
    con = connect(catalog)
    try:
        rel = con.sql(sql)
        if rel is None:  # a statement without a result (SET, CREATE ...)
            return pa.table({})
        return rel.to_arrow_table() if hasattr(rel, "to_arrow_table") else rel.arrow()
    except duckdb.Error as exc:
        msg = str(exc).splitlines()[0]
        hint = ""
        if "column" in msg.lower() or "table" in msg.lower():
            hint = "; " + "; ".join(f"{name}: {', '.join(SCHEMAS[name].names)}" for name in DATASETS)
        raise CatalogError(f"catalog query failed: {msg} (in: {sql}){hint}") from exc
    finally:
        con.close()
