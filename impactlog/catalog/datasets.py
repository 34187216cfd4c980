"""The catalog's datasets on disk: schemas, partitioned Parquet writing, the manifest.

Three datasets, each a directory of Parquet files that DuckDB, Polars, pandas or Spark read as they
are (hive partitioning: ``role=<role>/`` directories; the ``role`` column comes from the path)::

    CATALOG/catalog.json                        manifest: version, roots, counts, options, when
    CATALOG/trials/role=simulated/part-0.parquet   one row per trial
    CATALOG/impacts/role=measured/part-0.parquet   one row per impact (every key of `analyze --json`)
    CATALOG/errors/part-0.parquet               sources that failed (file, stage, kind, message)

``impacts`` holds every per-impact key of ``impactlog analyze --json`` under the same name (ZMP
positions (x, y) as a list of two doubles) plus ``trial_id``, ``blow`` (the 1-based ``index``),
``source`` and the report's ``robot sensor force_frame tool tool_mass_kg speed_source zmp_source``.
Writing is atomic per dataset (written beside, then renamed over the old one).
"""

from __future__ import annotations

import json
import os
import shutil
import uuid
from collections.abc import Sequence
from dataclasses import fields
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from impactlog.analysis.report import Impact
from impactlog.catalog.sources import CATALOG_MANIFEST
from impactlog.errors import CatalogError

CATALOG_FORMAT = "impactlog-catalog"
CATALOG_VERSION = 1
DATASETS = ("trials", "impacts", "errors")
PARTITION = "role"

_F = pa.float64()
_POINT = pa.list_(pa.float64())


def _impact_type(type_text: str) -> pa.DataType:
    if type_text == "int":
        return pa.int64()
    return _POINT if "tuple" in type_text else _F


#: per-impact metrics, in the order of ``Impact`` (``analyze --json``'s ``impacts[]`` keys)
IMPACT_METRICS: tuple[pa.Field, ...] = tuple(pa.field(f.name, _impact_type(str(f.type))) for f in fields(Impact))

#: report-level keys of ``analyze --json`` copied onto each impact row
REPORT_KEYS: tuple[pa.Field, ...] = (
    pa.field("robot", pa.string()),
    pa.field("sensor", pa.string()),
    pa.field("force_frame", pa.string()),
    pa.field("tool", pa.string()),
    pa.field("tool_mass_kg", _F),
    pa.field("speed_source", pa.string()),
    pa.field("zmp_source", pa.string()),
)

IMPACTS = pa.schema(
    [
        pa.field("trial_id", pa.string()),
        pa.field("blow", pa.int64()),
        pa.field("source", pa.string()),
        *REPORT_KEYS,
        *IMPACT_METRICS,
        pa.field(PARTITION, pa.string()),
    ]
)

TRIALS = pa.schema(
    [
        pa.field("trial_id", pa.string()),
        pa.field("source", pa.string()),
        pa.field("format", pa.string()),
        pa.field("robot", pa.string()),
        pa.field("start_time", pa.timestamp("ns", tz="UTC")),
        pa.field("duration_s", _F),
        pa.field("signals", pa.list_(pa.string())),
        pa.field("notes", pa.list_(pa.string())),
        pa.field("n_impacts", pa.int64()),
        pa.field("n_rejected", pa.int64()),
        pa.field("sensor", pa.string()),
        pa.field("analysis_notes", pa.list_(pa.string())),
        pa.field("trial_path", pa.string()),
        pa.field("files", pa.list_(pa.string())),
        pa.field("bytes", pa.int64()),
        pa.field(PARTITION, pa.string()),
    ]
)

ERRORS = pa.schema(
    [
        pa.field("source", pa.string()),
        pa.field("format", pa.string()),
        pa.field("stage", pa.string()),
        pa.field("kind", pa.string()),
        pa.field("message", pa.string()),
    ]
)

SCHEMAS: dict[str, pa.Schema] = {"trials": TRIALS, "impacts": IMPACTS, "errors": ERRORS}


def table(name: str, rows: Sequence[dict[str, Any]]) -> pa.Table:
    """Rows (dicts with the schema's keys) as a table of dataset ``name``'s schema."""
    schema = SCHEMAS[name]
    return pa.Table.from_pylist([{f.name: r.get(f.name) for f in schema} for r in rows], schema=schema)


def _write_dataset(tab: pa.Table, out: Path, *, partition: bool) -> None:
    out.mkdir(parents=True)
    if not partition:
        pq.write_table(tab, out / "part-0.parquet")
        return
    values = sorted({v for v in tab.column(PARTITION).to_pylist() if v is not None})
    data = tab.drop_columns([PARTITION])
    for v in values:
        part = out / f"{PARTITION}={v}"
        part.mkdir()
        mask = pa.compute.equal(tab.column(PARTITION), v)
        pq.write_table(data.filter(mask), part / "part-0.parquet")


def write_datasets(catalog: Path, tables: dict[str, pa.Table], manifest: dict[str, Any]) -> None:
    """Write the datasets and the manifest into ``catalog``, each replacing its old copy atomically."""
    import pyarrow.compute  # noqa: F401  (pa.compute)

    catalog.mkdir(parents=True, exist_ok=True)
    tag = uuid.uuid4().hex[:8]
    for name in DATASETS:
        tmp = catalog / f".{name}.{tag}.tmp"
        old = catalog / f".{name}.{tag}.old"
        try:
            _write_dataset(tables[name], tmp, partition=name != "errors")
            final = catalog / name
            if final.exists():
                os.replace(final, old)
            os.replace(tmp, final)
        except OSError as exc:
            shutil.rmtree(tmp, ignore_errors=True)
            raise CatalogError(f"cannot write the {name} dataset ({exc}): {catalog / name}") from exc
        finally:
            shutil.rmtree(old, ignore_errors=True)
    data = {"format": CATALOG_FORMAT, "version": CATALOG_VERSION, **manifest}
    tmp_m = catalog / f".{CATALOG_MANIFEST}.{tag}.tmp"
    tmp_m.write_text(json.dumps(data, indent=2, allow_nan=False) + "\n", encoding="utf-8")
    os.replace(tmp_m, catalog / CATALOG_MANIFEST)
