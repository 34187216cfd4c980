"""Fast, exact reading of whitespace-separated numeric text: ``time v1 ... vN`` per line.

Every regular file goes first to the compiled scanner (``_scan``: exact ns times, correctly rounded
values, several threads), which takes the plain DataLogger layout and declines anything else: its C
kernel for every size, or, where no C compiler works, its numba kernel for files from ``SCAN_MIN_BYTES``.
The next path hands the file to pyarrow's multi-threaded CSV reader (single-space separator, the time
column read as an exact decimal whose unscaled integers are the ns, values parsed as float64 with
correct rounding). A pandas-based variant was measured and dropped: pandas 3's reader is as fast, but
the exact time column then needs a second pass over the bytes.
Only when that fails (a bad line, irregular spacing) does a careful line-by-line pass run, which names
the first bad line, or with ``lenient`` skips and counts every bad line.
"""

from __future__ import annotations

import bisect
import math
import os
from collections import Counter
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import BinaryIO

import numpy as np
from impactlog.parsers._common import is_float, parse_error, parse_time_ns
from impactlog.parsers._scan import Kernel, c_kernel, numba_kernel, scan

from impactlog.errors import ParseError, check_not_lfs_pointer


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
#: without the C kernel, files from this size go to the numba kernel (about 1.5 GB/s on 2 cores, against
#: about 0.4 GB/s for pyarrow here); loading numba costs about 1 CPU-s once per process, which a smaller
#: file would not repay. The C kernel (nothing to load) takes every size.
SCAN_MIN_BYTES = 32 << 20


def skipped_notes(name: str, skipped: list[tuple[int, str]]) -> list[str]:
    """Trial notes for skipped lines: the first ``MAX_LISTED`` one by one, then a count of the rest."""
    out = [f"skipped {name}:{lineno}: {reason}" for lineno, reason in skipped[:MAX_LISTED]]
    if len(skipped) > MAX_LISTED:
        out.append(f"skipped {len(skipped) - MAX_LISTED} more line(s) of {name} (last: line {skipped[-1][0]})")
    return out


#: a text line longer than this is an error (a DataLogger line of 100 joints is under 3 kB); it is found
#: by a bounded ``readline`` and never held whole
MAX_LINE_BYTES = 1 << 20
#: more values than this on one line is an error (before any reader sizes a table by it)
MAX_FIELDS = 100_000
#: lines looked at to choose the width (the most common value count wins)
SURVEY_LINES = 200
BOM = b"\xef\xbb\xbf"
TOO_LONG = f"line longer than {MAX_LINE_BYTES} bytes (the limit for one line of a text log)"


def bounded_lines(f: BinaryIO, *, limit: int = MAX_LINE_BYTES) -> Iterator[tuple[int, bytes | None]]:
    """(line number, line with its end of line) of a binary file, at most ``limit`` + 1 bytes read per
    step; a longer line is read past in blocks (never held whole) and yields ``None``."""
    lineno = 0
    while True:
        line = f.readline(limit + 1)
        if not line:
            return
        lineno += 1
        if len(line) > limit and not line.endswith(b"\n"):
            while True:
                rest = f.readline(1 << 20)
                if not rest or rest.endswith(b"\n"):
                    break
            yield lineno, None
            continue
        yield lineno, line


def shown(text: bytes | str, limit: int = 40) -> str:
    """A token or line as quoted in a message: at most ``limit`` characters (never a whole long line)."""
    t = text.decode(errors="replace") if isinstance(text, bytes) else text
    return t if len(t) <= limit else t[:limit] + f"... ({len(t)} characters)"


@dataclass
class CarefulRows:
    """What the line-by-line pass kept: ``values`` (n, width), the time tokens (when a time column is
    given), the 1-based line number of each row, and every line left out with its reason."""

    values: np.ndarray
    times: list[str]
    lines: np.ndarray
    skipped: list[tuple[int, str]]


def careful_rows(
    path: Path,
    lines: Iterable[tuple[int, bytes | None]],
    *,
    width: int,
    tcol: int | None,
    lenient: bool,
    count_reason: Callable[[int], str],
    time_reason: Callable[[str, bool], str],
    skipped: list[tuple[int, str]] | None = None,
    comment: bytes | None = None,
) -> CarefulRows:
    """The one careful line reader: every line of ``width`` numbers kept, the first bad line an error
    (or, with ``lenient``, each skipped with its reason). Runs only for damaged or irregular files.

    Args:
        path: the file, for messages.
        lines: (line number, line) pairs; ``None`` for a line over ``MAX_LINE_BYTES``.
        width: numbers per line (the time column included).
        tcol: index of the time column (must be a finite number; its token is kept exactly), or None.
        lenient: skip bad lines instead of failing.
        count_reason: the message for a line of ``k`` tokens.
        time_reason: the message for time token ``tok``; second argument: True when it is a number
            but not finite.
        skipped: lines already left out (appended to).
        comment: lines starting with this are skipped silently (``%`` headers).
    """
    skipped = [] if skipped is None else skipped
    rows: list[list[float]] = []
    times: list[str] = []
    kept: list[int] = []
    for lineno, line in lines:
        reason = None
        if line is None:
            reason = TOO_LONG
        else:
            toks = line.split()
            if not toks or (comment is not None and toks[0].startswith(comment)):
                continue
            if len(toks) != width:
                reason = count_reason(len(toks))
            else:
                try:
                    row = [float(x) for x in toks]
                except ValueError:
                    j = next(j for j, x in enumerate(toks) if not is_float(x))
                    reason = (
                        time_reason(shown(toks[j]), False)
                        if j == tcol
                        else f"column {j + 1}: '{shown(toks[j])}' is not a number"
                    )
                else:
                    if tcol is not None and not math.isfinite(row[tcol]):
                        reason = time_reason(shown(toks[tcol]), True)
        if reason is not None:
            if not lenient:
                raise parse_error(path, lineno, reason + " (use --lenient to skip bad lines)")
            skipped.append((lineno, reason))
            continue
        rows.append(row)
        kept.append(lineno)
        if tcol is not None:
            times.append(toks[tcol].decode())
    values = np.asarray(rows, dtype=np.float64).reshape(len(rows), width)
    return CarefulRows(values, times, np.asarray(kept, dtype=np.int64), skipped)


def careful_times(path: Path, got: CarefulRows, *, scale: int, lenient: bool) -> tuple[CarefulRows, np.ndarray]:
    """The kept rows' time tokens as int64 [ns]; a time beyond the int64 range is an error naming its
    line, or (lenient) that row is skipped too."""
    rows = got
    while True:
        try:
            t = parse_time_ns(rows.times, scale_ns=scale) if rows.times else np.zeros(0, np.int64)
            return rows, t
        except ValueError as exc:
            i = int(exc.args[1])
            lineno = int(rows.lines[i])
            if not lenient:
                raise parse_error(path, lineno, f"time {exc.args[0]} (use --lenient to skip bad lines)") from None
            keep = np.ones(len(rows.times), dtype=bool)
            keep[i] = False
            rows = CarefulRows(
                rows.values[keep],
                [x for j, x in enumerate(rows.times) if j != i],
                rows.lines[keep],
                sorted([*rows.skipped, (lineno, f"time {exc.args[0]}")]),
            )


def increasing_rows(t: np.ndarray) -> np.ndarray:
    """Which rows to keep so that ``t`` increases strictly, keeping as many as possible: the longest
    strictly increasing subsequence (an isolated spike or dip costs its own row only; a clock that
    jumps back keeps the longer run). Rows already in order cost one vectorised pass."""
    keep = np.ones(t.size, dtype=bool)
    bad = np.flatnonzero(t[1:] <= t[:-1])
    if not bad.size:
        return keep
    # patience sorting (O(n log n)), only for a file whose clock is out of order; run from the end on
    # the negated times, so that of equally long runs the one with the earlier rows is kept
    vals = (-t[::-1]).tolist()
    tails: list[int] = []  # tails[k]: index of the smallest last value of a run of length k + 1
    tail_vals: list[int] = []
    prev = [-1] * len(vals)
    for i, v in enumerate(vals):
        k = bisect.bisect_left(tail_vals, v)
        prev[i] = tails[k - 1] if k else -1
        if k == len(tails):
            tails.append(i)
            tail_vals.append(v)
        else:
            tails[k] = i
            tail_vals[k] = v
    keep[:] = False
    i = tails[-1]
    while i >= 0:
        keep[t.size - 1 - i] = True
        i = prev[i]
    return keep


def _ends_with_newline(path: Path) -> tuple[bool, int]:
    size = path.stat().st_size
    if size == 0:
        return True, 0
    with open(path, "rb") as f:
        f.seek(size - 1)
        return f.read(1) == b"\n", size


def _survey(path: Path, width: int | None, lenient: bool) -> tuple[bytes, int, bool]:
    """The first data line, the width (``width``, else the most common value count of the first
    ``SURVEY_LINES`` lines, so that one odd line 1 does not set it) and whether the width is the
    first line's."""
    first = b""
    counts: Counter[int] = Counter()
    with open(path, "rb") as f:
        for lineno, line in bounded_lines(f):
            if line is None:
                if not lenient:
                    raise parse_error(path, lineno, TOO_LONG + " (use --lenient to skip bad lines)")
                continue
            toks = line.split()
            if not toks:
                continue
            if not first:
                first = line
            if len(toks) > MAX_FIELDS + 1:
                if not lenient:
                    raise parse_error(
                        path, lineno, f"{len(toks)} values on one line (the limit is {MAX_FIELDS}; use --lenient)"
                    )
                continue
            counts[len(toks) - 1] += 1
            if sum(counts.values()) >= SURVEY_LINES:
                break
    if not first:
        return b"", 0, True
    if width is not None:
        return first, width, len(first.split()) == width + 1
    if not counts:
        return first, 0, False
    ncols = counts.most_common(1)[0][0]
    return first, ncols, len(first.split()) == ncols + 1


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
    check_not_lfs_pointer(path)  # every file of a set, not only the one given
    first, ncols, first_fits = _survey(path, width, lenient)
    if not first.strip():
        raise ParseError(f"empty file (no samples): {path}")
    if ncols <= 0 and width is None:
        raise ParseError(f"no line with a time and {what} among the first {SURVEY_LINES} lines: {path}")
    origin = " (as on most lines)" if width is None else ""
    complete, size = _ends_with_newline(path)
    text_line = first.rstrip(b"\r\n")
    regular = first_fits and b"  " not in text_line and b"\t" not in text_line and not text_line.startswith(b" ")
    trailing = text_line.endswith(b" ")
    result = None
    if regular and time_scale_ns == 1_000_000_000:
        kernel = c_kernel() or (numba_kernel() if size >= SCAN_MIN_BYTES else None)
        if kernel is not None:
            result = _compiled(path, ncols, complete, size, kernel)
    if result is None and regular:
        result = _fast(path, ncols, trailing, complete, time_scale_ns)
    if result is None:
        result = _careful(path, ncols, lenient, time_scale_ns, what, origin)
    return _check_time(path, result, lenient)


def _compiled(path: Path, ncols: int, complete: bool, size: int, kernel: Kernel) -> NumericText | None:
    """The compiled scanner (``_scan``) on every complete line; None when it does not take the file."""
    stop = size if complete else _rfind_newline(path) + 1
    got = scan(path, ncols, stop, kernel=kernel)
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
    # here: only a file the compiled scanner does not take comes this way (pyarrow's import: 0.05 s)
    import pyarrow as pa
    import pyarrow.csv as pcsv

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
    """Line by line, each line read with a bounded ``readline`` (only for damaged or irregular files)."""

    def time_reason(tok: str, number: bool) -> str:
        return f"column 1: time '{tok}' is not a {'finite ' if number else ''}number"

    skipped: list[tuple[int, str]] = []
    with open(path, "rb") as f:
        lines = list_complete(path, bounded_lines(f), skipped)
        got = careful_rows(
            path,
            lines,
            width=ncols + 1,
            tcol=0,
            lenient=lenient,
            count_reason=lambda k: f"expected a time and {ncols} {what}{origin}, found a time and {k - 1}",
            time_reason=time_reason,
            skipped=skipped,
        )
    got, t = careful_times(path, got, scale=scale, lenient=lenient)
    return _WithLines(t, got.values[:, 1:], sorted(got.skipped), got.lines)


def list_complete(
    path: Path, lines: Iterator[tuple[int, bytes | None]], skipped: list[tuple[int, str]]
) -> Iterator[tuple[int, bytes | None]]:
    """``lines`` without the last one when it has no end of line (a writer that stopped mid-line: it
    is reported in ``skipped``, never trusted)."""
    held: tuple[int, bytes | None] | None = None
    for item in lines:
        if held is not None:
            yield held
        held = item
    if held is not None:
        lineno, line = held
        if line is not None and not line.endswith(b"\n"):
            if line.strip():
                skipped.append((lineno, "truncated last line (no end of line)"))
            return
        yield held


@dataclass(frozen=True)
class _WithLines(NumericText):
    lines: np.ndarray | None = None


def _check_time(path: Path, r: NumericText, lenient: bool) -> NumericText:
    """Times must increase strictly; with ``lenient`` the fewest rows are dropped (``increasing_rows``)."""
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
    keep = increasing_rows(t)
    skipped = list(r.skipped) + [
        (int(lines[i]), "time out of order (not after the rows kept)") for i in np.flatnonzero(~keep)
    ]
    skipped.sort()
    return NumericText(t[keep], r.values[keep], skipped)


def _fmt(t_ns: int) -> str:
    s, f = divmod(abs(int(t_ns)), 1_000_000_000)
    return ("-" if t_ns < 0 else "") + f"{s}.{f:09d}".rstrip("0").rstrip(".")


BLOCK_BYTES = 8 << 20
"""Bytes of a file ``NumericBlocks`` parses at a time, at most (about 25 s of a 30-joint port at 1 kHz): a
5-min set in 30-s windows peaked at 922 MB with 32 MB blocks (each file held up to 450 s of numbers), and
stays at about 600 MB with 4 MB ones."""
BLOCK_PIECE_BYTES = 2 << 20
"""A block is parsed in pieces of this size by the compiled scanner's threads."""


class NumericBlocks:
    """A ``time v1 ... vN`` file read in blocks of whole lines, in order (a long log read in windows).

    Each block goes to the compiled scanner (``_scan``); a file it does not take (irregular spacing, a bad
    line, times out of order, no kernel here) is read whole by ``read_numeric_text`` at that point, which
    names the bad line or, with ``lenient``, skips it, and its rows after those already given are given
    next. So the values and errors are ``read_numeric_text``'s; only the memory is a block's.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        lenient: bool = False,
        what: str = "values",
        block_bytes: int | None = None,
    ) -> None:
        self.path = Path(path)
        self.lenient, self.what = lenient, what
        self.block_bytes = int(BLOCK_BYTES if block_bytes is None else block_bytes)
        first, ncols, first_fits = _survey(self.path, None, lenient)
        if not first.strip():
            raise ParseError(f"empty file (no samples): {self.path}")
        if ncols <= 0:
            raise ParseError(f"no line with a time and {what} among the first {SURVEY_LINES} lines: {self.path}")
        self.ncols = ncols
        complete, size = _ends_with_newline(self.path)
        text_line = first.rstrip(b"\r\n")
        regular = first_fits and b"  " not in text_line and b"\t" not in text_line and not text_line.startswith(b" ")
        self.truncated = not complete
        self.stop = size if complete else _rfind_newline(self.path) + 1
        self.pos = 0
        self.rows = 0
        self.last_t: int | None = None
        self.skipped: list[tuple[int, str]] = []
        self._whole: NumericText | None = None
        self._done = False
        if not regular:
            self._read_whole()

    def _read_whole(self) -> None:
        r = read_numeric_text(self.path, lenient=self.lenient, what=self.what)
        after = 0 if self.last_t is None else int(np.searchsorted(r.t_ns, self.last_t, side="right"))
        keep = slice(after, None)
        self._whole = NumericText(r.t_ns[keep], r.values[keep], r.skipped)
        self.skipped = list(r.skipped)

    def next(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The next block's times [ns] (strictly increasing, after the previous block's) and values; None at the end."""
        if self._done:
            return None
        if self._whole is not None:
            whole = self._whole
            self._whole, self._done = None, True
            return (whole.t_ns, whole.values) if whole.t_ns.shape[0] else None
        if self.pos >= self.stop:
            self._done = True
            if self.truncated:
                self.skipped.append((self.rows + 1, "truncated last line (no end of line)"))
            return None
        end = self._line_end(min(self.stop, self.pos + self.block_bytes))
        got = None
        if end is not None:  # None also without a kernel (no C compiler, no numba): read whole
            got = scan(self.path, self.ncols, end, start=self.pos, piece_bytes=BLOCK_PIECE_BYTES)
        if got is not None:
            t = got[0]
            if (t.shape[0] > 1 and not bool(np.all(t[1:] > t[:-1]))) or (
                self.last_t is not None and t.shape[0] and int(t[0]) <= self.last_t
            ):
                got = None
        if got is None:
            self._read_whole()
            return self.next()
        assert end is not None  # a block was scanned up to it
        self.pos = end
        self.rows += int(got[0].shape[0])
        if got[0].shape[0]:
            self.last_t = int(got[0][-1])
        return got

    def _line_end(self, at: int) -> int | None:
        """Just after the first line end at or after byte ``at - 1`` (None: none within ``MAX_LINE_BYTES``)."""
        if at >= self.stop:
            return self.stop
        with open(self.path, "rb") as f:
            f.seek(at - 1)
            chunk = f.read(MAX_LINE_BYTES + 1)
        i = chunk.find(b"\n")
        return None if i < 0 else at + i
