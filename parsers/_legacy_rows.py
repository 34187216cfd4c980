"""Legacy HRP-2 log text to rows of numbers: the ``%`` header, the width, the fast pyarrow pass over
single-spaced text and, for a damaged file, the shared careful line reader (``_text.careful_rows``);
the ``clockv2`` column checked to increase. What the columns mean is ``hrp2_legacy``'s business."""

from __future__ import annotations

import io
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.csv as pcsv
from impactlog.parsers._common import (
    NS_PER_S,
    format_time_s,
    parse_error,
    parse_time_ns,
)
from impactlog.parsers._text import (
    MAX_LINE_BYTES,
    SURVEY_LINES,
    careful_rows,
    careful_times,
    increasing_rows,
)

from impactlog.errors import ParseError, check_not_lfs_pointer


@dataclass(frozen=True)
class _Rows:
    """One file's numbers: ``values`` (n, m) float64 (the time column as read, too), ``t_ns`` (n,) or
    None (no clock column), ``lines`` the 1-based line number of each row, ``skipped`` lines left out."""

    values: np.ndarray
    t_ns: np.ndarray | None
    lines: np.ndarray
    skipped: list[tuple[int, str]]


def _header(raw: bytes) -> tuple[list[str] | None, int, int, int]:
    """Labels of the first ``%`` line with any (None if none), its line number, the most common token
    count of the first ``SURVEY_LINES`` data lines (0 if there is none; one odd first line does not set
    it) and the line number of the first data line."""
    labels: list[str] | None = None
    header_line = 0
    first = 0
    counts: Counter[int] = Counter()
    for lineno, line in enumerate(io.BytesIO(raw), start=1):
        s = line.strip()
        if not s:
            continue
        if s.startswith(b"%"):
            toks = s[1:].split()
            if labels is None and toks:
                labels, header_line = [t.decode(errors="replace") for t in toks], lineno
            continue
        first = first or lineno
        counts[len(s.split())] += 1
        if sum(counts.values()) >= SURVEY_LINES:
            break
    width = counts.most_common(1)[0][0] if counts else 0
    return labels, header_line, width, first


def _longest_line(raw: bytes) -> tuple[int, int]:
    """(length [bytes], 1-based line number) of the longest line of ``raw``: one vectorised pass."""
    nl = np.flatnonzero(np.frombuffer(raw, dtype=np.uint8) == 10)
    ends = np.append(nl, len(raw))
    lengths = np.diff(np.concatenate([[-1], ends])) - 1
    i = int(np.argmax(lengths))
    return int(lengths[i]), i + 1


def _single_spaced(raw: bytes) -> bytes:
    """Tabs, CRs and runs of spaces made one space, none at line ends: the one separator pyarrow takes.
    A vectorised test over 8 MB pieces finds out whether the text needs it (a file already
    single-spaced is returned as is); the rewrite is bytes methods, C loops over the whole text."""
    if raw.startswith(b" ") or not all(map(_regular, _pieces(raw))):
        data = raw.translate(_WS)
        while b"  " in data:
            data = data.replace(b"    ", b" ").replace(b"  ", b" ")
        return data.replace(b" \n", b"\n").replace(b"\n ", b"\n").removeprefix(b" ")
    return raw


def _pieces(raw: bytes, size: int = 8 << 20) -> list[np.ndarray]:
    """``raw`` as uint8 views of ``size`` bytes overlapping by one (a pair across a cut is seen)."""
    a = np.frombuffer(raw, dtype=np.uint8)
    return [a[i : i + size + 1] for i in range(0, a.size, size)]


def _regular(a: np.ndarray) -> bool:
    """No tab, no CR, no two spaces in a row, no space next to an end of line."""
    if np.any(a == 9) or np.any(a == 13):
        return False
    sp = a == 32
    return not (np.any(sp[1:] & (sp[:-1] | (a[:-1] == 10))) or np.any(sp[:-1] & (a[1:] == 10)))


_WS = bytes.maketrans(b"\t\r", b"  ")


def _comment_and_blank_lines(data: bytes) -> list[tuple[int, int]]:
    """(start, end) byte spans of the ``%`` lines and empty lines of single-spaced text, in order (a
    log has a few: each ``%`` and each ``\\n\\n`` is found by ``bytes.find``)."""
    spans: list[tuple[int, int]] = []
    i = data.find(b"%")
    while i >= 0:
        s = data.rfind(b"\n", 0, i) + 1
        e = data.find(b"\n", i)
        e = len(data) if e < 0 else e + 1
        if data[s:i].strip() == b"":  # a '%' inside a data line is a bad token: the careful pass names it
            spans.append((s, e))
        i = data.find(b"%", e)
    if data.startswith(b"\n"):
        spans.append((0, 1))
    i = data.find(b"\n\n")
    while i >= 0:
        spans.append((i + 1, i + 2))
        i = data.find(b"\n\n", i + 1)
    return sorted(set(spans))


def _read_rows(path: Path, raw: bytes, width: int, tcol: int | None, what: str, lenient: bool) -> _Rows:
    """Every data line of ``raw`` as ``width`` numbers; the column ``tcol`` parsed to exact ns too."""
    check_not_lfs_pointer(path, raw[:64])  # both files of the pair
    skipped: list[tuple[int, str]] = []
    if not raw.endswith(b"\n"):  # a writer that stopped mid-line: the last line is never trusted
        cut = raw.rfind(b"\n") + 1
        if raw[cut:].strip() and not raw[cut:].lstrip().startswith(b"%"):
            skipped.append((raw.count(b"\n") + 1, "truncated last line (no end of line)"))
        raw = raw[:cut]
    data = _single_spaced(raw)
    nlines = data.count(b"\n")
    removed = _comment_and_blank_lines(data)
    gone = np.array([data.count(b"\n", 0, s) + 1 for s, _ in removed], dtype=np.int64)
    lines = np.setdiff1d(np.arange(1, nlines + 1, dtype=np.int64), gone)
    top = 0  # comment lines at the top only (the usual case): pyarrow reads after them, no copy
    for s, e in removed:
        top = e if s == top else top
    body: bytes | memoryview = data
    if removed and removed[-1][1] == top:
        body = memoryview(data)[top:]
    elif removed:
        parts, pos = [], 0
        for s, e in removed:
            parts.append(data[pos:s])
            pos = e
        parts.append(data[pos:])
        body = b"".join(parts)
    got = _fast(body, width, tcol) if len(body) else None
    if got is None:
        return _careful(path, raw, width, tcol, what, lenient, skipped)
    values, t = got
    if values.shape[0] != lines.size:  # e.g. a lone '\r' line pyarrow saw differently: explain line by line
        return _careful(path, raw, width, tcol, what, lenient, skipped)
    return _Rows(values, t, lines, skipped)


def _fast(data: bytes | memoryview, width: int, tcol: int | None) -> tuple[np.ndarray, np.ndarray | None] | None:
    """pyarrow's reader on single-spaced data lines; None when anything is off, so that the careful
    pass names the line."""
    cols = [f"c{j}" for j in range(width)]
    types: dict[str, pa.DataType] = {c: pa.float64() for c in cols}
    if tcol is not None:
        types[cols[tcol]] = pa.string()
    try:
        table = pcsv.read_csv(
            pa.BufferReader(pa.py_buffer(data)),
            read_options=pcsv.ReadOptions(column_names=cols, block_size=1 << 23),  # few chunks: cheap columns
            parse_options=pcsv.ParseOptions(delimiter=" ", quote_char=False, double_quote=False),
            convert_options=pcsv.ConvertOptions(column_types=types, null_values=[], strings_can_be_null=False),
        )
    except (pa.ArrowInvalid, pa.ArrowTypeError):
        return None
    t = None
    if tcol is not None:
        try:
            t = parse_time_ns(table.column(tcol))
        except ValueError:
            return None
    values = np.empty((width, table.num_rows), dtype=np.float64).T
    for j, c in enumerate(cols):
        if j == tcol:
            values[:, j] = t / NS_PER_S if t is not None else np.nan
            continue
        col = table.column(c)
        if col.null_count:
            return None
        values[:, j] = col.to_numpy()
    return values, t


def _careful(
    path: Path, raw: bytes, width: int, tcol: int | None, what: str, lenient: bool, skipped: list[tuple[int, str]]
) -> _Rows:
    """Line by line (only for a damaged file): the first bad line is an error, or every one is skipped."""

    def time_reason(tok: str, number: bool) -> str:
        if number:
            return f"column {(tcol or 0) + 1} (clockv2): time '{tok}' is not a finite number"
        return f"column {(tcol or 0) + 1}: '{tok}' is not a number"

    got = careful_rows(
        path,
        ((i, None if len(ln) > MAX_LINE_BYTES else ln) for i, ln in enumerate(raw.split(b"\n"), start=1)),
        width=width,
        tcol=tcol,
        lenient=lenient,
        count_reason=lambda k: f"expected {width} values ({what}), found {k}",
        time_reason=time_reason,
        skipped=skipped,
        comment=b"%",
    )
    t = None
    if tcol is not None:
        got, t = careful_times(path, got, scale=NS_PER_S, lenient=lenient)
    return _Rows(got.values, t, got.lines, got.skipped)


def _check_clock(path: Path, r: _Rows, lenient: bool) -> _Rows:
    """``clockv2`` must increase strictly; with ``lenient`` every row not after all earlier ones goes."""
    if r.values.shape[0] == 0:
        raise ParseError(f"no readable samples ({len(r.skipped)} bad line(s)): {path}")
    if r.t_ns is None or r.t_ns.size < 2:
        return r
    t = r.t_ns
    bad = np.flatnonzero(t[1:] <= t[:-1])
    if not bad.size:
        return r
    if not lenient:
        i = int(bad[0]) + 1
        prev, this = format_time_s(t[i - 1 : i + 1])
        raise parse_error(
            path,
            int(r.lines[i]),
            f"clockv2 {this} s is not after the previous line's {prev} s (time must increase; use --lenient "
            "to skip such lines)",
        )
    keep = increasing_rows(t)
    skipped = sorted(r.skipped + [(int(ln), "clockv2 out of order (not after the rows kept)") for ln in r.lines[~keep]])
    return _Rows(r.values[keep], t[keep], r.lines[keep], skipped)
