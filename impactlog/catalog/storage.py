"""Where a catalog lives: a local directory or any URI that pyarrow or fsspec opens (``s3://``,
``gs://``, ``hdfs://``, ``file://``, ``memory://``...), and publishing a built catalog there.

A catalog is built on a local (or mounted) directory, where its cache and stored trials are; its
datasets and manifest are plain files, so ``publish`` copies them to object storage and ``query``
reads them back from there through the same filesystem layer (pyarrow's S3/GCS/HDFS filesystems, or
an fsspec filesystem wrapped with ``pyarrow.fs.FSSpecHandler``; credentials from the environment as
those libraries read them).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.dataset as ds
import pyarrow.fs as pafs

from impactlog.catalog.datasets import CATALOG_FORMAT, CATALOG_VERSION, DATASETS, SCHEMAS
from impactlog.catalog.sources import CATALOG_MANIFEST
from impactlog.errors import CatalogError


def is_uri(location: str | os.PathLike[str]) -> bool:
    """True for ``scheme://...`` (not a local path)."""
    return "://" in os.fspath(location)


def filesystem(location: str | os.PathLike[str]) -> tuple[pafs.FileSystem, str]:
    """The filesystem and the path in it of a catalog location.

    Raises:
        CatalogError: a scheme neither pyarrow nor fsspec knows, or a store that cannot be reached.
    """
    loc = os.fspath(location)
    if not is_uri(loc):
        return pafs.LocalFileSystem(), str(Path(loc).resolve())
    try:
        return pafs.FileSystem.from_uri(loc)
    except pa.ArrowInvalid:
        pass  # not one of pyarrow's own schemes: try fsspec's
    except OSError as exc:
        raise CatalogError(f"cannot reach the storage of {loc}: {exc}") from exc
    try:
        import fsspec  # here: 0.12 s after impactlog.catalog (load 7), only for a scheme pyarrow lacks

        fs, path = fsspec.core.url_to_fs(loc)
    except (ImportError, ValueError) as exc:
        raise CatalogError(
            f"unknown storage scheme in {loc} ({exc}); pyarrow knows file, s3, gs, hdfs; others need fsspec and "
            "its package for that scheme"
        ) from exc
    return pafs.PyFileSystem(pafs.FSSpecHandler(fs)), path


def read_text(location: str | os.PathLike[str], name: str) -> str | None:
    """The text of file ``name`` of a catalog location (None: no such file)."""
    fs, root = filesystem(location)
    path = f"{root.rstrip('/')}/{name}"
    if fs.get_file_info(path).type != pafs.FileType.File:
        return None
    with fs.open_input_stream(path) as fh:
        return bytes(fh.read()).decode("utf-8")


def publish(catalog: str | os.PathLike[str], destination: str) -> list[str]:
    """Copy a built catalog's datasets and manifest (not its cache nor stored trials) to ``destination``.

    The datasets are copied first and the manifest last, so a reader never sees a manifest before the
    data it counts. Returns the paths written (in the destination's filesystem).

    Raises:
        CatalogError: ``catalog`` is not a built catalog, or the destination cannot be written.
    """
    src = Path(catalog)
    if not (src / CATALOG_MANIFEST).is_file():
        raise CatalogError(f"not a catalog (no {CATALOG_MANIFEST}): {src}")
    fs, root = filesystem(destination)
    root = root.rstrip("/")
    written: list[str] = []
    try:
        for name in DATASETS:
            fs.delete_dir_contents(f"{root}/{name}", missing_dir_ok=True)
            for f in sorted((src / name).rglob("*.parquet")):
                rel = f.relative_to(src).as_posix()
                fs.create_dir(f"{root}/{Path(rel).parent.as_posix()}", recursive=True)
                pafs.copy_files(str(f), f"{root}/{rel}", destination_filesystem=fs)
                written.append(f"{root}/{rel}")
        with fs.open_output_stream(f"{root}/{CATALOG_MANIFEST}") as out:
            out.write((src / CATALOG_MANIFEST).read_bytes())
        written.append(f"{root}/{CATALOG_MANIFEST}")
    except (OSError, pa.ArrowException) as exc:
        raise CatalogError(f"cannot publish {src} to {destination}: {exc}") from exc
    return written


def read_manifest(catalog: str | os.PathLike[str]) -> dict[str, Any]:
    """The manifest of a built catalog (a directory or a URI).

    Raises:
        CatalogError: not a catalog, a damaged manifest, or another catalog version.
    """
    text = read_text(catalog, CATALOG_MANIFEST)
    where = f"{os.fspath(catalog).rstrip('/')}/{CATALOG_MANIFEST}"
    if text is None:
        raise CatalogError(f"not a catalog (no {CATALOG_MANIFEST}; make one with `impactlog catalog build`): {catalog}")
    try:
        data = json.loads(text)
    except ValueError as exc:
        raise CatalogError(f"damaged catalog manifest ({exc}): {where}") from exc
    if not isinstance(data, dict) or data.get("format") != CATALOG_FORMAT:
        raise CatalogError(f"not an impactlog catalog manifest (expected format '{CATALOG_FORMAT}'): {where}")
    if data.get("version") != CATALOG_VERSION:
        raise CatalogError(f"catalog version {data.get('version')} (this impactlog reads {CATALOG_VERSION}): {where}")
    return data


def open_dataset(catalog: str | os.PathLike[str], name: str) -> Any:
    """Dataset ``name`` of a catalog as a ``pyarrow.dataset.Dataset`` (hive partitions as columns), or an
    empty table of its schema when it has no file."""
    fs, root = filesystem(catalog)
    path = f"{root.rstrip('/')}/{name}"
    if fs.get_file_info(path).type != pafs.FileType.Directory:
        return SCHEMAS[name].empty_table()
    sel = pafs.FileSelector(path, recursive=True)
    files = sorted(
        i.path for i in fs.get_file_info(sel) if i.type == pafs.FileType.File and i.path.endswith(".parquet")
    )
    if not files:
        return SCHEMAS[name].empty_table()
    part = ds.HivePartitioning.discover() if name != "errors" else None
    try:
        return ds.dataset(files, filesystem=fs, format="parquet", partitioning=part, partition_base_dir=path)
    except (OSError, pa.ArrowException) as exc:
        raise CatalogError(f"damaged {name} dataset ({exc}): {path}") from exc
