"""A saved trial's files: the ``trial.json`` manifest (its one schema) and the Parquet signal files
(plain encoding, page checksums; read from the Arrow buffers, without pandas)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from impactlog.errors import StoreError, check_not_lfs_pointer
from impactlog.store.signal import TIME_COLUMN, Signal

if TYPE_CHECKING:
    import pyarrow as pa

MANIFEST = "trial.json"
FORMAT_VERSION = 1


def is_trial_dir(path: str | os.PathLike[str]) -> bool:
    """True when ``path`` is a directory written by ``Trial.save``."""
    return (Path(path) / MANIFEST).is_file()


def _file_name(name: str, used: set[str]) -> str:
    stem = "".join(c if c.isalnum() or c in "-_." else "__" if c == "/" else "_" for c in name) or "signal"
    fname, k = f"{stem}.parquet", 1
    while fname.lower() in used:
        k += 1
        fname = f"{stem}.{k}.parquet"
    used.add(fname.lower())
    return fname


#: the manifest's schema: key -> (accepted types, what a message calls them); every key is required
_TOP: dict[str, tuple[tuple[type, ...], str]] = {
    "format": ((str,), "a string"),
    "version": ((int,), "an integer"),
    "role": ((str,), "a string"),
    "robot": ((str,), "a string"),
    "sources": ((list,), "a list of strings"),
    "start_ns": ((int, type(None)), "an integer or null"),
    "notes": ((list,), "a list of strings"),
    "meta": ((dict,), "an object"),
    "signals": ((list,), "a list of signal entries"),
}
_ENTRY: dict[str, tuple[tuple[type, ...], str]] = {
    "name": ((str,), "a string"),
    "file": ((str,), "a string"),
    "rows": ((int,), "an integer"),
    "columns": ((list,), "a list of strings"),
    "unit": ((str,), "a string"),
    "frame": ((str,), "a string"),
    "kind": ((str,), "a string"),
}


def _check_manifest(m: Any, mpath: Path) -> None:
    """The one schema of ``trial.json``: types, required keys, unique names and files, and every
    ``file`` a plain name inside the trial directory (no absolute path, no ``..``, no subfolder)."""

    def bad(where: str, what: str) -> StoreError:
        return StoreError(f"damaged trial manifest: {where} {what}: {mpath}")

    def kind(v: Any) -> str:
        return (
            "null"
            if v is None
            else {dict: "an object", list: "a list", str: "a string", bool: "a boolean"}.get(type(v), type(v).__name__)
        )

    def check(obj: dict, schema: dict, prefix: str) -> None:
        for key, (types, what) in schema.items():
            if key not in obj:
                raise bad(f"{prefix}'{key}'", "is missing")
            v = obj[key]
            if isinstance(v, bool) or not isinstance(v, types):
                raise bad(f"{prefix}'{key}'", f"must be {what}, found {kind(v)}")

    if not isinstance(m, dict):
        raise bad("the top level", f"must be an object, found {kind(m)}")
    if m.get("format") != "impactlog-trial" or m.get("version") != FORMAT_VERSION:
        raise StoreError(
            f"unsupported manifest: expected format 'impactlog-trial' version {FORMAT_VERSION}, "
            f"found {m.get('format')!r} version {m.get('version')!r}: {mpath}"
        )
    check(m, _TOP, "")
    for key in ("sources", "notes"):
        if not all(isinstance(x, str) for x in m[key]):
            raise bad(f"'{key}'", "must be a list of strings")
    names_seen: set[str] = set()
    files_seen: set[str] = set()
    for i, e in enumerate(m["signals"]):
        where = f"signals[{i}]"
        if not isinstance(e, dict):
            raise bad(where, f"must be an object, found {kind(e)}")
        check(e, _ENTRY, f"{where}.")
        if "attrs" in e and not isinstance(e["attrs"], dict):
            raise bad(f"{where}.'attrs'", f"must be an object, found {kind(e['attrs'])}")
        if not all(isinstance(c, str) for c in e["columns"]):
            raise bad(f"{where}.'columns'", "must be a list of strings")
        if e["rows"] < 0:
            raise bad(f"{where}.'rows'", f"must not be negative, found {e['rows']}")
        if e["name"] in names_seen:
            raise bad(f"{where}.'name'", f"'{e['name']}' is given twice")
        f = e["file"]
        if f in ("", ".", "..") or "/" in f or "\\" in f or "\0" in f or Path(f).is_absolute():
            raise bad(f"{where}.'file'", f"'{f}' is not a file name inside the trial directory")
        if f.lower() in files_seen:
            raise bad(f"{where}.'file'", f"'{f}' is given twice")
        names_seen.add(e["name"])
        files_seen.add(f.lower())


def arrow_column(a: np.ndarray) -> pa.Array:
    """A 1-D int64 or float64 array as an Arrow array over the same bytes (copied only when strided).

    Not ``pa.array``: for a NumPy argument it imports pandas (to test for a pandas Series), ~0.4 CPU-s
    that a ``convert -o trial`` paid for nothing (session 6, -X importtime). The bytes are the same, NaN
    payloads and -0.0 included, with no nulls.
    """
    # pyarrow here and in the functions below, not at the top: its import is 0.05 s of every command
    # (-X importtime) and a read of a raw log (a DataLogger set through the compiled scanner) never needs it
    import pyarrow as pa

    a = np.ascontiguousarray(a)
    kind = {np.dtype(np.int64): pa.int64(), np.dtype(np.float64): pa.float64()}[a.dtype]
    return pa.Array.from_buffers(kind, a.shape[0], [None, pa.py_buffer(a)])


def _write_parquet(sig: Signal, path: Path) -> None:
    # Dictionary encoding would hash floats (merging NaN payloads and -0.0/0.0); plain keeps bits.
    # Page CRCs (pyarrow >= 15) so that a damaged page is found on load (``page_checksum_verification``).
    import pyarrow as pa  # here, not at the top: see arrow_column
    import pyarrow.parquet as pq  # here, not at the top: a read of a raw log never needs it (~0.02 CPU-s)

    arrays = [arrow_column(sig.t_ns)] + [arrow_column(sig.values[:, j]) for j in range(sig.values.shape[1])]
    table = pa.Table.from_arrays(arrays, names=[TIME_COLUMN, *sig.columns])
    pq.write_table(
        table, path, use_dictionary=False, compression="snappy", write_statistics=False, write_page_checksum=True
    )


def _column_numpy(col: pa.ChunkedArray) -> np.ndarray:
    """A numeric column without nulls as numpy from its Arrow buffers (``to_numpy`` imports pandas)."""
    import pyarrow as pa  # here, not at the top: see arrow_column

    if col.null_count or not (pa.types.is_integer(col.type) or pa.types.is_floating(col.type)):
        return col.to_numpy()
    # the dtype from the type's kind and width (DataType.to_pandas_dtype imports pandas on pyarrow < 19)
    kind = "f" if pa.types.is_floating(col.type) else "i" if pa.types.is_signed_integer(col.type) else "u"
    dt = np.dtype(f"{kind}{col.type.bit_width // 8}")
    parts = [np.frombuffer(c.buffers()[1], dt, len(c), c.offset * dt.itemsize) for c in col.chunks if len(c)]
    return parts[0] if len(parts) == 1 else np.concatenate([np.empty(0, dt), *parts])


def _read_parquet(path: Path, columns: list[str]) -> tuple[np.ndarray, np.ndarray]:
    import pyarrow as pa  # here, not at the top: see arrow_column
    import pyarrow.parquet as pq  # here, not at the top (see _write_parquet)

    check_not_lfs_pointer(path, error=StoreError)
    try:
        # ParquetFile, not read_table: the same table without importing pyarrow.dataset (~0.35 s)
        with pq.ParquetFile(path, page_checksum_verification=True) as pf:
            table = pf.read(use_threads=True)
    except (OSError, pa.ArrowException) as exc:
        raise StoreError(f"damaged or missing signal file ({exc}): {path}") from exc
    if table.column_names != [TIME_COLUMN, *columns]:
        raise StoreError(
            f"damaged signal file: expected columns {[TIME_COLUMN, *columns]}, found {table.column_names}: {path}"
        )
    for j, name in enumerate(columns):
        col = table.column(j + 1)
        if col.type != pa.float64() or col.null_count:
            raise StoreError(
                f"damaged signal file: column '{name}' is {col.type} with {col.null_count} "
                f"nulls, expected float64 without nulls: {path}"
            )
    t = _column_numpy(table.column(0))  # (n, m) Fortran-order values, from the Arrow buffers (no pandas)
    v = np.array([_column_numpy(table.column(j + 1)) for j in range(len(columns))]).reshape(len(columns), len(t)).T
    return t, v


def signal_entry(sig: Signal, fname: str, rows: int) -> dict[str, Any]:
    """The manifest entry of ``sig`` stored in ``fname`` with ``rows`` rows."""
    return {
        "name": sig.name,
        "file": fname,
        "rows": rows,
        "columns": list(sig.columns),
        "unit": sig.unit,
        "frame": sig.frame,
        "kind": sig.kind,
        "attrs": dict(sig.attrs),
    }
