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
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.csv as pcsv
from impactlog.parsers._common import (
    NS_PER_S,
    AtomicOutput,
    JointNaming,
    MappingSource,
    parse_error,
    parse_time_ns,
    read_mapping,
    warn,
)
from impactlog.parsers._text import (
    BOM,
    MAX_LINE_BYTES,
    TOO_LONG,
    _rfind_newline,
    bounded_lines,
    increasing_rows,
    list_complete,
    shown,
    skipped_notes,
)

from impactlog import names
from impactlog.errors import FormatError, ParseError, check_not_lfs_pointer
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


def _load_mapping(mapping: MappingSource) -> tuple[dict[str, Any], str]:
    return read_mapping(mapping, sorted(_MAP_KEYS), "column mapping")


def read_table(
    path: str | os.PathLike[str], *, naming: JointNaming, lenient: bool = False, mapping: MappingSource = None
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
    check_not_lfs_pointer(path)
    cfg, src = _load_mapping(mapping)
    header_line, complete, nlines = _text_survey(path)
    if not header_line.strip():
        raise ParseError(f"empty file (expected a header row): {path}")
    delim = cfg.get("delimiter") or (
        "\t" if path.suffix.lower() == ".tsv" else (";" if header_line.count(";") > header_line.count(",") else ",")
    )
    try:
        header = next(csv.reader([header_line], delimiter=delim))
    except csv.Error as exc:
        raise ParseError(f"unreadable header row ({exc}): {path}:1") from None
    header = [h.strip() for h in header]
    tcol = cfg.get("time") or next((h for h in header if h.lower() in TIME_NAMES), None)
    if tcol is None or tcol not in header:
        raise ParseError(
            f"no time column {'named ' + repr(tcol) if tcol else '(t_ns, time_ns, time, t, time_s, '}"
            f"{'' if tcol else 'timestamp)'}; the columns are: {shown(', '.join(header), 200)}: {path}"
        )
    if len(set(header)) != len(header):
        dup = sorted({h for h in header if header.count(h) > 1})
        raise ParseError(f"the header names column(s) {', '.join(dup)} more than once: {path}:1")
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
    notes: list[str] = []
    skipped: list[tuple[int, str]] = []
    if not complete:
        reason = "truncated last line (no end of line: the file may have been cut while written)"
        if not lenient:
            raise ParseError(f"{reason}; use --lenient to skip it: {path}:{nlines}")
        skipped.append((nlines, reason))
    types = {h: (pa.string() if h == tcol else pa.float64()) for h in header}
    try:
        table = pcsv.read_csv(
            _source(path, complete),
            read_options=pcsv.ReadOptions(skip_rows=1, column_names=header),
            parse_options=pcsv.ParseOptions(delimiter=delim),
            convert_options=pcsv.ConvertOptions(column_types=types),
        )
        t = parse_time_ns(table.column(tcol).fill_null("?"), scale_ns=scale) if table.num_rows else None
    except (pa.ArrowInvalid, ValueError) as exc:
        if not lenient:
            raise _diagnose(path, header, delim, tcol, scale, str(exc)) from None
        table, t, bad = _careful_table(path, header, delim, tcol, scale, complete)
        skipped += bad
    skipped.sort()
    if skipped:
        warn(notes, f"{len(skipped)} line(s) skipped: {path}")
        notes.extend(skipped_notes(path.name, skipped))
    if table.num_rows == 0 or t is None:
        raise ParseError(f"no rows after the header{' (all skipped)' if skipped else ''}: {path}")
    steps_back = np.flatnonzero(np.diff(t) <= 0)
    keep = np.ones(t.size, dtype=bool)
    if steps_back.size:
        if not lenient:
            i = int(steps_back[0]) + 1
            raise ParseError(
                f"time {t[i]} ns is not after the previous row's {t[i - 1]} ns (time must increase; use "
                f"--lenient to skip such rows): {path}:{i + 2}"
            )
        keep = increasing_rows(t)
        warn(notes, f"{int((~keep).sum())} row(s) with a time not after the previous one skipped: {path}")
    t = t[keep]
    t0 = int(t[0])
    groups = _groups(cfg, header, tcol, naming, path, src)
    trial = Trial(role=names.ROLE_MEASURED, robot=naming.robot, sources=[str(path)], notes=notes)
    trial.meta.update({"format": "table", "skipped_rows": int((~keep).sum()) + len(skipped)})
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


def _text_survey(path: Path) -> tuple[str, bool, int]:
    """The header row (a BOM dropped), whether the file ends with an end of line, and its line count;
    bounded work: the header is read with a bounded ``readline``, lines are counted in 1 MiB blocks."""
    with open(path, "rb") as f:
        head = f.readline(MAX_LINE_BYTES + 1)
        if len(head) > MAX_LINE_BYTES:
            raise parse_error(path, 1, TOO_LONG)
        head = head.removeprefix(BOM)
        if b"\x00" in head:
            raise ParseError(f"not a text table (line 1 holds NUL bytes: a binary file?): {path}")
        try:
            text = head.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise ParseError(
                f"not a text table (line 1, byte {exc.start + 1}: not UTF-8 text; a binary file?): {path}"
            ) from None
        n, last = head.count(b"\n"), head[-1:] if head else b"\n"
        while block := f.read(1 << 20):
            n += block.count(b"\n")
            last = block[-1:]
    complete = last == b"\n"
    return text, complete, n + (0 if complete else 1)


def _source(path: Path, complete: bool) -> pa.NativeFile | Path:
    """The file for pyarrow: whole, or up to its last end of line (a cut last line left out)."""
    if complete:
        return path
    buf = pa.memory_map(str(path)).read_buffer()
    return pa.BufferReader(buf.slice(0, _rfind_newline(path) + 1))


def _rows(path: Path, delim: str, complete: bool) -> Iterator[tuple[int, list[str] | str]]:
    """(line number, cells) of every data line, or (line number, why it cannot be read); each line read
    with a bounded ``readline`` and decoded on its own."""
    with open(path, "rb") as f:
        lines = list_complete(path, bounded_lines(f), []) if not complete else bounded_lines(f)
        for lineno, line in lines:
            if lineno == 1:
                continue
            if line is None:
                yield lineno, TOO_LONG
                continue
            try:
                text = line.decode("utf-8")
            except UnicodeDecodeError as exc:
                yield lineno, f"byte {exc.start + 1} is not UTF-8 text"
                continue
            if not text.strip():
                continue
            try:
                yield lineno, next(csv.reader([text], delimiter=delim))
            except csv.Error as exc:
                yield lineno, f"unreadable row ({exc})"


def _cell_problem(cells: list[str] | str, header: list[str], tcol: str) -> str | None:
    if isinstance(cells, str):
        return cells
    if len(cells) != len(header):
        return f"expected {len(header)} cells (as in the header), found {len(cells)}"
    for name, cell in zip(header, cells, strict=True):
        if not cell.strip():
            continue
        try:
            float(cell)
        except ValueError:
            what = "time" if name == tcol else "number"
            return f"column '{name}': '{shown(cell)}' is not a {what}"
    return None


def _diagnose(path: Path, header: list[str], delim: str, tcol: str, scale: int, arrow_msg: str) -> ParseError:
    """The first bad cell or row, with its line number (only runs after the fast reader failed)."""
    for lineno, cells in _rows(path, delim, True):
        why = _cell_problem(cells, header, tcol)
        if why is None and not isinstance(cells, str):
            try:
                parse_time_ns([cells[header.index(tcol)]], scale_ns=scale)
            except ValueError as exc:
                why = f"column '{tcol}': {exc.args[0]} (time must be a number)"
        if why is not None:
            return ParseError(f"{why} (use --lenient to skip bad rows): {path}:{lineno}")
    return ParseError(f"cannot read the table ({shown(arrow_msg, 200)}): {path}")


def _careful_table(
    path: Path, header: list[str], delim: str, tcol: str, scale: int, complete: bool
) -> tuple[pa.Table, np.ndarray | None, list[tuple[int, str]]]:
    """Lenient: every readable row kept, every other one skipped with its reason (a Python step per
    row: only for a damaged table)."""
    skipped: list[tuple[int, str]] = []
    times: list[str] = []
    cols: list[list[float]] = [[] for _ in header]
    ti = header.index(tcol)
    for lineno, cells in _rows(path, delim, complete):
        why = _cell_problem(cells, header, tcol)
        if why is None and not isinstance(cells, str):
            try:
                parse_time_ns([cells[ti]], scale_ns=scale)
            except ValueError as exc:
                why = f"column '{tcol}': {exc.args[0]} (time must be a number)"
        if why is not None or isinstance(cells, str):
            skipped.append((lineno, why or "unreadable"))
            continue
        times.append(cells[ti])
        for j, cell in enumerate(cells):
            if j != ti:
                cols[j].append(float(cell) if cell.strip() else np.nan)
    arrays = {
        h: (pa.array(times, pa.string()) if j == ti else pa.array(cols[j], pa.float64())) for j, h in enumerate(header)
    }
    table = pa.table(arrays)
    t = parse_time_ns(times, scale_ns=scale) if times else None
    return table, t, skipped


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
