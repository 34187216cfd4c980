"""Rows of float64 printed as C's ``printf("%.6f ", v)``: the text DataLogger's ``LoggerPort::dumpLog`` writes.

:func:`write_rows` prints ``t[i] v[i, 0] ... v[i, m-1]``, every field ``%.6f`` and one space, a line per
row, byte for byte what Python's ``"%.6f " % x`` gives for every float64 (the reference: Python and
glibc both round the exact binary value, ties to even; nan, inf, -0.0 included). Large blocks go to
the compiled printer (:mod:`impactlog.parsers._printf_kernel`, in threads without the GIL); rows it
does not take (nan, inf, ``|v| >= 4.5e9``) and small writes use Python's ``%``.
"""

from __future__ import annotations

import os
from collections import deque
from collections.abc import Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from io import BytesIO
from typing import BinaryIO

import numpy as np

#: from this many values a write uses the compiled printer (loading numba costs ~0.5 s once per process,
#: what Python's ``%`` takes for ~2 M values)
COMPILED_MIN_VALUES = 1_000_000
#: rows per block: bounded memory (a few MB of text per block and thread), enough work per call
BLOCK_ROWS = 16384
#: same magnitude limit as the kernel's FAST_LIMIT (not imported: that would load numba)
_FAST_LIMIT = 2.0**52 / 1e6


def percent_lines(t: np.ndarray, v: np.ndarray, fmt: str = "%.6f ") -> bytes:
    """Rows ``t[i] v[i]`` printed with Python's ``%``: ``"%.6f "`` for ``t``, ``fmt`` for every value,
    ``"\\n"`` after each row.

    Args:
        t: (n,) float64, the first field (DataLogger's time, always ``%.6f``).
        v: (n, m) float64, the other fields.
        fmt: the format of one value (DataLogger: ``"%.6f "``, or ``"%.{p}e "`` for ``log_precision`` p).
    """
    if t.shape[0] == 0:
        return b""
    line = "%.6f " + fmt * v.shape[1]
    rows = np.column_stack([t, v]).tolist()
    return ("\n".join(map(line.__mod__, map(tuple, rows))) + "\n").encode("ascii")


def _fast_rows(t: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Bool (n,): rows whose every field the compiled printer takes (finite, below the limit)."""
    return (np.abs(t) < _FAST_LIMIT) & (np.abs(v) < _FAST_LIMIT).all(axis=1)


def _compiled_block(t: np.ndarray, v: np.ndarray, buf: np.ndarray) -> list[memoryview | bytes]:
    """The text of rows ``t, v`` as pieces: views of ``buf`` from the kernel, Python's ``%`` for the rest."""
    # the numba kernel only when the compiled printer runs (its import compiles or loads the cache)
    from impactlog.parsers._printf_kernel import format_block

    v = np.ascontiguousarray(v, dtype=np.float64)
    t = np.ascontiguousarray(t, dtype=np.float64)
    ok = _fast_rows(t, v)
    if ok.all():
        return [buf.data[: format_block(t, v, buf)]]
    pieces: list[memoryview | bytes] = []
    pos = 0
    start = 0
    mv = buf.data
    for i in [*np.flatnonzero(~ok).tolist(), t.shape[0]]:  # a Python step only at the rows it does not take
        if i > start:
            used = format_block(t[start:i], v[start:i], buf[pos:])
            pieces.append(mv[pos : pos + used])
            pos += used
        if i < t.shape[0]:
            pieces.append(percent_lines(t[i : i + 1], v[i : i + 1]))
        start = i + 1
    return pieces


def format_rows(t: np.ndarray, v: np.ndarray, *, compiled: bool | None = None) -> bytes:
    """The text of rows ``t[i] v[i]``, each field ``"%.6f "``, a ``"\\n"`` after every row.

    Args:
        t: (n,) float64 first field (DataLogger: the time [s]).
        v: (n, m) float64 other fields.
        compiled: force (True) or avoid (False) the compiled printer; None: by size.
    """
    out = BytesIO()
    write_rows(out, t, v, compiled=compiled)
    return out.getvalue()


def write_rows(f: BinaryIO, t: np.ndarray, v: np.ndarray, *, fmt: str = "%.6f ", compiled: bool | None = None) -> None:
    """Write rows ``t[i] v[i]`` to the binary file ``f``, a ``"\\n"`` after every row.

    Args:
        f: an open binary file.
        t: (n,) float64 first field.
        v: (n, m) float64 other fields.
        fmt: the format of the values (``t`` is always ``"%.6f "``); only ``"%.6f "`` has a compiled
            printer, any other is Python's ``%``.
        compiled: force (True) or avoid (False) the compiled printer for ``"%.6f "``; None: from
            ``COMPILED_MIN_VALUES`` values on.
    """
    n = t.shape[0]
    m = v.shape[1]
    blocks = [(lo, min(lo + BLOCK_ROWS, n)) for lo in range(0, n, BLOCK_ROWS)]
    if compiled is None:
        compiled = n * (m + 1) >= COMPILED_MIN_VALUES
    if fmt == "%.6f " and compiled:
        try:
            # the numba kernel only when the compiled printer runs
            from impactlog.parsers._printf_kernel import MAX_FIELD
        except (ImportError, RuntimeError):  # numba missing, or unable to compile or cache here
            compiled = False
    if fmt != "%.6f " or not compiled:
        for lo, hi in blocks:
            f.write(percent_lines(t[lo:hi], v[lo:hi], fmt))
        return

    workers = max(1, min(4, os.cpu_count() or 1))
    cap = BLOCK_ROWS * ((m + 1) * MAX_FIELD + 1)
    bufs = [np.empty(cap, dtype=np.uint8) for _ in range(min(len(blocks), workers + 1))]
    with ThreadPoolExecutor(workers, thread_name_prefix="printf") as pool:
        for pieces in _in_order(pool, blocks, bufs, t, v):
            for p in pieces:
                f.write(p)


def _in_order(
    pool: ThreadPoolExecutor,
    blocks: list[tuple[int, int]],
    bufs: list[np.ndarray],
    t: np.ndarray,
    v: np.ndarray,
) -> Iterator[list[memoryview | bytes]]:
    """Each block's text in file order, ``len(bufs)`` blocks in flight (block k prints into bufs[k % len])."""
    pending: deque[Future[list[memoryview | bytes]]] = deque()
    for k, (lo, hi) in enumerate(blocks):
        if len(pending) == len(bufs):  # the block that used this buffer is written before it is reused
            yield pending.popleft().result()
        pending.append(pool.submit(_compiled_block, t[lo:hi], v[lo:hi], bufs[k % len(bufs)]))
    while pending:
        yield pending.popleft().result()
