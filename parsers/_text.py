"""Fast, exact reading of whitespace-separated numeric text: ``time v1 ... vN`` per line.

Files from ``SCAN_MIN_BYTES`` go first to a compiled scanner (``_scan``: exact ns times, correctly rounded
values, several threads), which takes the plain DataLogger layout and declines anything else.
The fast path hands the file to pyarrow's multi-threaded CSV reader (single-space separator, the time
column read as an exact decimal whose unscaled integers are the ns, values parsed as float64 with
correct rounding). A pandas-based variant was measured and dropped: pandas 3's reader is as fast, but
the exact time column then needs a second pass over the bytes.
Only when that fails (a bad line, irregular spacing) does a careful line-by-line pass run, which names
the first bad line, or with ``lenient`` skips and counts every bad line.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.csv as pcsv
from impactlog.parsers._common import is_float, parse_error, parse_time_ns

from impactlog.errors import ParseError


@dataclass(frozen=True)
class NumericText:
    """What one text file held.

    Args:
        t_ns: times [ns] as written (absolute clock of the file), strictly increasing.
        values: (n, m) float64.
        skipped: (line number, reason) of every line left out (lenient mode, truncated last line).
    """

    t_ns: np.ndarray
    values: np.ndarray
    skipped: list[tuple[int, str]] = field(default_factory=list)


MAX_LISTED = 20
#: files from this size go to the compiled scanner (about 1.5 GB/s on 2 cores, against about 0.4 GB/s for
#: pyarrow here); loading numba costs about 0.5 s once per process, which a smaller file would not repay
SCAN_MIN_BYTES = 32 << 20


def skipped_notes(name: str, skipped: list[tuple[int, str]]) -> list[str]:
    """Trial notes for skipped lines: the first ``MAX_LISTED`` one by one, then a count of the rest."""
    out = [f"skipped {name}:{lineno}: {reason}" for lineno, reason in skipped[:MAX_LISTED]]
    if len(skipped) > MAX_LISTED:
        out.append(f"skipped {len(skipped) - MAX_LISTED} more line(s) of {name} (last: line {skipped[-1][0]})")
    return out


def _first_line(path: Path) -> bytes:
    with open(path, "rb") as f:
        for line in f:
            if line.strip():
                return line
    return b""


def _ends_with_newline(path: Path) -> tuple[bool, int]:
    size = path.stat().st_size
    if size == 0:
        return True, 0
    with open(path, "rb") as f:
        f.seek(size - 1)
        return f.read(1) == b"\n", size


def read_numeric_text(
    path: str | os.PathLike[str],
    *,
    lenient: bool = False,
    width: int | None = None,
    time_scale_ns: int = 1_000_000_000,
    what: str = "values",
) -> NumericText:
    """Read ``time v1 ... vN`` lines.

    Args:
        path: the file.
        lenient: skip (and count) lines with a wrong number of values, non-numeric tokens or a time
            not after the previous line's, instead of failing.
        width: number of values after the time; None takes it from the first line.
        time_scale_ns: ns per unit of the time column (1e9 for seconds).
        what: what the values are, for messages ("joint angles"...).

    Returns:
        The parsed times, values and the skipped lines. A last line without an end of line (a
        writer that stopped mid-save) is always skipped and reported, even when not lenient.

    Raises:
        ParseError: empty file, or (not lenient) the first bad line with its number.
    """
    path = Path(path)
    first = _first_line(path)
    if not first.strip():
        raise ParseError(f"empty file (no samples): {path}")
    tokens = first.split()
    ncols = len(tokens) - 1 if width is None else width
    if ncols < 0 or not tokens:
        raise parse_error(path, 1, f"expected a time and {what}, found an empty line")
    origin = " (as on the first line)" if width is None else ""
    complete, size = _ends_with_newline(path)
    text_line = first.rstrip(b"\r\n")
    regular = b"  " not in text_line and b"\t" not in text_line and not text_line.startswith(b" ")
    trailing = text_line.endswith(b" ")
    result = None
    if regular and len(tokens) == ncols + 1 and time_scale_ns == 1_000_000_000 and size >= SCAN_MIN_BYTES:
        result = _compiled(path, ncols, complete, size)
    if result is None and regular and len(tokens) == ncols + 1:
        result = _fast(path, ncols, trailing, complete, time_scale_ns)
    if result is None:
        result = _careful(path, ncols, lenient, time_scale_ns, what, origin)
    return _check_time(path, result, lenient)


def _compiled(path: Path, ncols: int, complete: bool, size: int) -> NumericText | None:
    """The compiled scanner (``_scan``) on every complete line; None when it does not take the file."""
    try:  # numba loads only for files big enough to repay it
        from impactlog.parsers._scan import scan
    except (ImportError, RuntimeError):  # numba missing, or unable to compile or cache here: pyarrow reads
        return None

    stop = size if complete else _rfind_newline(path) + 1
    got = scan(path, ncols, stop)
    if got is None:
        return None
    t, values = got
    skipped = [] if complete else [(t.shape[0] + 1, "truncated last line (no end of line)")]
    return NumericText(t, values, skipped)


def _fast(path: Path, ncols: int, trailing: bool, complete: bool, scale: int) -> NumericText | None:
    """pyarrow's reader on the whole file; None when anything is off (the careful pass then explains).

    The time column is read as an exact decimal (``decimal128(19, d)``, d = 9 for seconds): Arrow keeps
    it as the integer ``time * 10^d``, i.e. integer ns, parsed from the digits, never through a float.
    A time with more than d decimals or beyond 10^10 s does not fit and the careful path runs.
    """
    digits = {1_000_000_000: 9, 1_000_000: 6, 1_000: 3, 1: 0}.get(scale)
    names = ["t", *[f"c{j}" for j in range(ncols)]] + (["_"] if trailing else [])
    ttype = pa.decimal128(19, digits) if digits is not None else pa.string()
    types = {"t": ttype, **{f"c{j}": pa.float64() for j in range(ncols)}}
    source: pa.NativeFile
    skipped: list[tuple[int, str]] = []
    if not complete:
        buf = pa.memory_map(str(path)).read_buffer()
        cut = buf.to_pybytes().rfind(b"\n") if buf.size < (1 << 20) else _rfind_newline(path)
        source = pa.BufferReader(buf.slice(0, cut + 1))
    else:
        source = pa.OSFile(str(path))
    try:
        table = pcsv.read_csv(
            source,
            read_options=pcsv.ReadOptions(column_names=names, block_size=1 << 20),
            parse_options=pcsv.ParseOptions(delimiter=" ", quote_char=False, double_quote=False),
            convert_options=pcsv.ConvertOptions(
                column_types=types, null_values=[], strings_can_be_null=False, include_columns=names[: ncols + 1]
            ),
        )
    except (pa.ArrowInvalid, pa.ArrowTypeError):
        return None
    n = table.num_rows
    t = np.empty(n, dtype=np.int64)
    # Fortran order: every value column is one contiguous run, so each Arrow chunk is a plain memcpy
    # (a C-order (n, m) block would need a strided scatter of every value); Signal keeps it as is
    values = np.empty((ncols, n), dtype=np.float64).T
    r0 = 0
    for chunk in table.column(0).chunks:
        r1 = r0 + len(chunk)
        if digits is None:
            try:
                t[r0:r1] = parse_time_ns(chunk, scale_ns=scale)
            except ValueError:
                return None
        else:  # the unscaled 128-bit integers, little-endian: low word = ns, high word = its sign
            words = np.frombuffer(chunk.buffers()[1], dtype="<i8", count=2 * (chunk.offset + len(chunk)))
            words = words[2 * chunk.offset :].reshape(-1, 2)
            if np.any(words[:, 1] != (words[:, 0] >> 63)):
                return None
            t[r0:r1] = words[:, 0]
        r0 = r1
    for j in range(ncols):
        col = table.column(j + 1)
        if col.null_count:
            return None
        parts = [
            np.frombuffer(c.buffers()[1], dtype=np.float64, count=c.offset + len(c))[c.offset :] for c in col.chunks
        ]
        if parts:
            np.concatenate(parts, out=values[:, j])  # one C loop of memcpy per column
    del table
    if not complete:
        skipped.append((n + 1, "truncated last line (no end of line)"))
    return NumericText(t, values, skipped)


def _rfind_newline(path: Path) -> int:
    size = path.stat().st_size
    with open(path, "rb") as f:
        pos = size
        while pos > 0:
            start = max(0, pos - (1 << 16))
            f.seek(start)
            chunk = f.read(pos - start)
            i = chunk.rfind(b"\n")
            if i >= 0:
                return start + i
            pos = start
    return -1


def _careful(path: Path, ncols: int, lenient: bool, scale: int, what: str, origin: str) -> NumericText:
    """Line by line: every bad line is found with its number (only for damaged or irregular files)."""
    raw = path.read_bytes()
    complete = raw.endswith(b"\n")
    lines = raw.split(b"\n")
    if lines and lines[-1] == b"":
        lines.pop()
    skipped: list[tuple[int, str]] = []
    if not complete and lines:
        skipped.append((len(lines), "truncated last line (no end of line)"))
        lines.pop()
    times: list[str] = []
    rows: list[list[float]] = []
    for lineno, line in enumerate(lines, start=1):
        toks = line.split()
        if not toks:
            continue
        reason = None
        if len(toks) != ncols + 1:
            reason = f"expected a time and {ncols} {what}{origin}, found a time and {len(toks) - 1}"
        else:
            try:
                row = [float(x) for x in toks[1:]]
            except ValueError:
                bad = next(i for i, x in enumerate(toks[1:]) if not is_float(x))
                reason = f"column {bad + 2}: '{toks[bad + 1].decode(errors='replace')}' is not a number"
            else:
                tt = toks[0].decode(errors="replace")
                if not is_float(toks[0]):
                    reason = f"column 1: time '{tt}' is not a number"
                elif not math.isfinite(float(toks[0])):
                    reason = f"column 1: time '{tt}' is not a finite number"
        if reason is not None:
            if not lenient:
                raise parse_error(path, lineno, reason + " (use --lenient to skip bad lines)")
            skipped.append((lineno, reason))
            continue
        times.append(tt)
        rows.append(row)
    t = parse_time_ns(times, scale_ns=scale) if times else np.zeros(0, np.int64)
    values = np.asarray(rows, dtype=np.float64).reshape(len(rows), ncols)
    lineno_arr = np.array([i for i, ln in enumerate(lines, start=1) if ln.split()], dtype=np.int64)
    kept = np.setdiff1d(lineno_arr, np.array([s[0] for s in skipped], dtype=np.int64))
    return _WithLines(t, values, skipped, kept)


@dataclass(frozen=True)
class _WithLines(NumericText):
    lines: np.ndarray | None = None


def _check_time(path: Path, r: NumericText, lenient: bool) -> NumericText:
    """Times must increase strictly; with ``lenient`` every row not after all earlier rows is dropped."""
    t = r.t_ns
    if t.shape[0] < 2:
        if t.shape[0] == 0:
            raise ParseError(f"no readable samples ({len(r.skipped)} bad lines): {path}")
        return NumericText(r.t_ns, r.values, r.skipped)
    lines = getattr(r, "lines", None)
    if lines is None:
        lines = np.arange(1, t.shape[0] + 1)
    bad = np.flatnonzero(t[1:] <= t[:-1])
    if not bad.size:
        return NumericText(r.t_ns, r.values, r.skipped)
    if not lenient:
        i = int(bad[0]) + 1
        raise parse_error(
            path,
            int(lines[i]),
            f"time {_fmt(t[i])} s is not after the previous line's {_fmt(t[i - 1])} s "
            "(time must increase; use --lenient to skip such lines)",
        )
    prev_max = np.maximum.accumulate(t)
    keep = np.ones(t.shape[0], dtype=bool)
    keep[1:] = t[1:] > prev_max[:-1]
    skipped = list(r.skipped) + [(int(lines[i]), "time not after the previous line's") for i in np.flatnonzero(~keep)]
    skipped.sort()
    return NumericText(t[keep], r.values[keep], skipped)


def _fmt(t_ns: int) -> str:
    s, f = divmod(abs(int(t_ns)), 1_000_000_000)
    return ("-" if t_ns < 0 else "") + f"{s}.{f:09d}".rstrip("0").rstrip(".")
