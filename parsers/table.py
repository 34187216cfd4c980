"""Generic CSV / TSV tables (simulator exports, spreadsheets) with a column mapping.

One header row, one time column, numeric columns. Without a mapping, a column ``signal:column``
(what ``write_table`` writes, e.g. ``wrench/rfsensor:fz``) goes to that signal and column, any other
column becomes a one-column signal of its own. A mapping (dict or TOML) groups columns::

    time = "time"              # the time column (default: t_ns, time_ns, time, t, time_s, timestamp)
    time_unit = "s"            # s | ms | us | ns (default: from the name, _ns/_ms/_us, else s)
    delimiter = ","
    [signals]
    q = ["RLEG_JOINT0.angle", "RLEG_JOINT1.angle"]            # columns named from the robot
    "wrench/rfsensor" = { columns = ["rf_fx", "rf_fy", "rf_fz", "rf_tx", "rf_ty", "rf_tz"],
                          names = ["fx", "fy", "fz", "tx", "ty", "tz"], frame = "rfsensor" }

Times are parsed from the text to int64 ns exactly; values with correct rounding (pyarrow). Rows in
which every column of a signal is empty are not samples of that signal (a wide table holds signals
of several clocks).
"""

from __future__ import annotations

import csv
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.csv as pcsv
from impactlog.parsers._common import NS_PER_S, AtomicOutput, JointNaming, parse_time_ns, read_mapping, warn

from impactlog import names
from impactlog.errors import FormatError, ParseError
from impactlog.store import Signal, Trial

TIME_NAMES = {
    "t_ns": 1,
    "time_ns": 1,
    "timestamp_ns": 1,
    "time": NS_PER_S,
    "t": NS_PER_S,
    "time_s": NS_PER_S,
    "timestamp": NS_PER_S,
    "t_s": NS_PER_S,
    "time_ms": 1_000_000,
    "time_us": 1_000,
}
UNITS = {"s": NS_PER_S, "ms": 1_000_000, "us": 1_000, "ns": 1}
_MAP_KEYS = {"time", "time_unit", "delimiter", "signals"}


def _load_mapping(mapping: str | os.PathLike[str] | Mapping[str, Any] | None) -> tuple[dict[str, Any], str]:
    return read_mapping(mapping, sorted(_MAP_KEYS), "column mapping")


def read_table(
    path: str | os.PathLike[str],
    *,
    naming: JointNaming,
    lenient: bool = False,
    mapping: str | os.PathLike[str] | Mapping[str, Any] | None = None,
) -> Trial:
    """Read a CSV / TSV table into a Trial.

    Args:
        path: the file (``.tsv`` is tab-separated; ``.csv`` comma, or ``;`` when the header uses it).
        naming: joint names for a ``q``/``dq``/``tau``/``q_ref`` signal mapped by a plain column list.
        lenient: skip (and count) rows whose time is not after the previous row's.
        mapping: column mapping (see the module docstring).

    Raises:
        ParseError: no header, no time column (lists the columns), a mapped column that is missing, a
            non-numeric cell (with its line), time going backwards (with its line).
    """
    path = Path(path)
    cfg, src = _load_mapping(mapping)
    with open(path, newline="") as f:
        header_line = f.readline()
    if not header_line.strip():
        raise ParseError(f"empty file (expected a header row): {path}")
    delim = cfg.get("delimiter") or (
        "\t" if path.suffix.lower() == ".tsv" else (";" if header_line.count(";") > header_line.count(",") else ",")
    )
    header = next(csv.reader([header_line], delimiter=delim))
    header = [h.strip() for h in header]
    tcol = cfg.get("time") or next((h for h in header if h.lower() in TIME_NAMES), None)
    if tcol is None or tcol not in header:
        raise ParseError(
            f"no time column {'named ' + repr(tcol) if tcol else '(t_ns, time_ns, time, t, time_s, '}"
            f"{'' if tcol else 'timestamp)'}; the columns are: {', '.join(header)}: {path}"
        )
    unit = cfg.get("time_unit")
    if unit is not None and unit not in UNITS:
        raise ParseError(f"unknown time_unit '{unit}'; valid: {', '.join(UNITS)}: {src}")
    scale = (
        UNITS[unit]
        if unit
        else TIME_NAMES.get(
            tcol.lower(),
            next(
                (v for k, v in (("_ns", 1), ("_ms", 1_000_000), ("_us", 1_000)) if tcol.lower().endswith(k)), NS_PER_S
            ),
        )
    )
    types = {h: (pa.string() if h == tcol else pa.float64()) for h in header}
    try:
        table = pcsv.read_csv(
            path,
            read_options=pcsv.ReadOptions(skip_rows=1, column_names=header),
            parse_options=pcsv.ParseOptions(delimiter=delim),
            convert_options=pcsv.ConvertOptions(column_types=types),
        )
    except pa.ArrowInvalid as exc:
        raise _diagnose(path, header, delim, tcol, str(exc)) from exc
    if table.num_rows == 0:
        raise ParseError(f"no rows after the header: {path}")
    try:
        t = parse_time_ns(table.column(tcol).fill_null("?"), scale_ns=scale)
    except ValueError as exc:
        raise ParseError(f"column '{tcol}': {exc.args[0]} (time must be a number): {path}:{exc.args[1] + 2}") from exc
    notes: list[str] = []
    bad = np.flatnonzero(np.diff(t) <= 0)
    keep = np.ones(t.size, dtype=bool)
    if bad.size:
        if not lenient:
            i = int(bad[0]) + 1
            raise ParseError(
                f"time {t[i]} ns is not after the previous row's {t[i - 1]} ns (time must increase; use "
                f"--lenient to skip such rows): {path}:{i + 2}"
            )
        prev = np.maximum.accumulate(t)
        keep[1:] = t[1:] > prev[:-1]
        warn(notes, f"{int((~keep).sum())} row(s) with a time not after the previous one skipped: {path}")
    t = t[keep]
    t0 = int(t[0])
    groups = _groups(cfg, header, tcol, naming, path, src)
    trial = Trial(role=names.ROLE_MEASURED, robot=naming.robot, sources=[str(path)], notes=notes)
    trial.meta.update({"format": "table", "skipped_rows": int((~keep).sum())})
    for sig, (cols, colnames, frame) in groups.items():
        v = np.column_stack([table.column(c).to_numpy(zero_copy_only=False).astype(np.float64) for c in cols])[keep]
        present = ~np.all(np.isnan(v), axis=1)
        trial.add(
            Signal.canonical(sig, t[present] - np.int64(t0), v[present], colnames, frame=frame, attrs={"columns": cols})
        )
    if t0 >= 946_684_800 * NS_PER_S:
        trial.start_ns = t0
    else:
        trial.meta["time_origin_ns"] = t0
    return trial


def _groups(
    cfg: Mapping[str, Any], header: list[str], tcol: str, naming: JointNaming, path: Path, src: str
) -> dict[str, tuple[list[str], tuple[str, ...], str]]:
    out: dict[str, tuple[list[str], tuple[str, ...], str]] = {}
    spec = cfg.get("signals")
    if spec:
        for sig, val in spec.items():
            if isinstance(val, Mapping):
                cols = list(val.get("columns", []))
                colnames = tuple(val.get("names", cols))
                frame = str(val.get("frame", ""))
            else:
                cols, frame = list(val), ""
                colnames = tuple(cols)
                if (
                    sig in (names.Q, names.DQ, names.TAU, names.Q_REF)
                    and naming.names
                    and len(naming.names) == len(cols)
                ):
                    colnames = naming.names
            missing = [c for c in cols if c not in header]
            if missing:
                raise ParseError(
                    f"signal '{sig}' maps column(s) {', '.join(missing)} that the table does not have; it "
                    f"has: {', '.join(header)}: {path}"
                )
            if len(colnames) != len(cols):
                raise ParseError(f"signal '{sig}': {len(colnames)} names for {len(cols)} columns: {src}")
            out[sig] = (cols, colnames, frame)
        return out
    for h in header:
        if h == tcol:
            continue
        sig, sep, col = h.rpartition(":")
        if not sep:
            sig, col = h, "value"
        cols, colnames, frame = out.get(sig, ([], (), ""))
        out[sig] = ([*cols, h], (*colnames, col), frame)
    return out


def _diagnose(path: Path, header: list[str], delim: str, tcol: str, arrow_msg: str) -> ParseError:
    """The first bad cell or row, with its line number (only runs after the fast reader failed)."""
    with open(path, newline="") as f:
        rows = csv.reader(f, delimiter=delim)
        next(rows)
        for lineno, row in enumerate(rows, start=2):
            if len(row) != len(header):
                return ParseError(f"expected {len(header)} cells (as in the header), found {len(row)}: {path}:{lineno}")
            for name, cell in zip(header, row, strict=True):
                if name == tcol or not cell.strip():
                    continue
                try:
                    float(cell)
                except ValueError:
                    return ParseError(f"column '{name}': '{cell}' is not a number: {path}:{lineno}")
    return ParseError(f"cannot read the table ({arrow_msg}): {path}")


def write_table(trial: Trial, out: str | os.PathLike[str]) -> list[Path]:
    """Write every signal into one wide table: ``t_ns`` (exact int64, absolute: ``start_ns`` or
    ``meta["time_origin_ns"]`` + t) then ``signal:column`` columns. A read takes the first row as t = 0.

    Signals on different clocks share the union of their times; a signal's cells are empty where it
    has no sample. Values use Python's shortest round-trip repr, so a read gives the same float64.
    ``.tsv`` is tab-separated, anything else comma-separated.
    """
    out = Path(out)
    if not len(trial):
        raise FormatError("nothing to write: the trial has no signals")
    delim = "\t" if out.suffix.lower() == ".tsv" else ","
    origin = trial.start_ns if trial.start_ns is not None else int(trial.meta.get("time_origin_ns", 0))
    t_all = np.unique(np.concatenate([s.t_ns for s in trial]))
    header = ["t_ns"]
    blocks = []
    for s in trial:
        header += [f"{s.name}:{c}" for c in s.columns]
        block = np.full((t_all.size, len(s.columns)), np.nan)
        block[np.searchsorted(t_all, s.t_ns)] = s.values
        blocks.append(block)
    allv = np.hstack(blocks).tolist()
    with AtomicOutput() as atomic:
        with open(atomic.path(out), "w", newline="") as f:
            w = csv.writer(f, delimiter=delim, lineterminator="\n")
            w.writerow(header)
            for t, row in zip((t_all + np.int64(origin)).tolist(), allv, strict=True):
                w.writerow([t, *("" if v != v else repr(v) for v in row)])
    return atomic.finals
