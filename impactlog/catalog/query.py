"""SQL over a catalog with DuckDB: the views ``trials``, ``impacts`` and ``errors``.

>>> from impactlog.catalog import query
>>> query("catalog", "SELECT role, count(*) AS n, avg(peak_force_n) FROM impacts GROUP BY role").to_pylist()

The views read the Parquet datasets in place (``read_parquet(..., hive_partitioning = true)``); a
dataset with no rows is an empty table of its schema, so every query sees all three views.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import pyarrow as pa

from impactlog.catalog.datasets import DATASETS, SCHEMAS, dataset_files, read_manifest
from impactlog.errors import CatalogError

DUCKDB_INSTALL = "pip install 'duckdb>=2.0,<3'"


def _duckdb() -> Any:
    try:
        import duckdb
    except ImportError as exc:
        raise CatalogError(f"catalog queries need DuckDB; install it with: {DUCKDB_INSTALL}") from exc
    return duckdb


def _quote(path: Path) -> str:
    return "'" + str(path).replace("'", "''") + "'"


def connect(catalog: str | os.PathLike[str]) -> Any:
    """An in-memory DuckDB connection with the catalog's views ``trials``, ``impacts`` and ``errors``.

    Raises:
        CatalogError: not a catalog (no manifest) or DuckDB missing.
    """
    duckdb = _duckdb()
    read_manifest(catalog)
    con = duckdb.connect(":memory:")
    for name in DATASETS:
        files = dataset_files(catalog, name)
        if not files:
            con.register(f"_{name}_empty", SCHEMAS[name].empty_table())
            con.execute(f"CREATE VIEW {name} AS SELECT * FROM _{name}_empty")
            continue
        hive = "true" if name != "errors" else "false"
        root = Path(catalog).resolve() / name
        glob = root / ("**/*.parquet" if name != "errors" else "*.parquet")
        con.execute(
            f"CREATE VIEW {name} AS SELECT * FROM read_parquet({_quote(glob)}, hive_partitioning = {hive}, "
            "union_by_name = true)"
        )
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
