"""Compiled scanner for ``time v1 ... vN`` text lines: the fast path of the DataLogger reader.

The file is memory-mapped, cut at line ends into pieces, and each piece parsed by a compiled kernel
on several threads without the GIL, straight into the arrays the signals keep (no copy). The kernel
parses exactly what hrpsys writes and nothing else (exact int64 ns times, correctly rounded values by
Clinger's fast path: see ``_scan.c``); any other line makes :func:`scan` return None and the general
reader (``_text``) parses the file and names the first bad line. So the scanner only ever makes a
correct file faster; it never decides what an error says.

Two kernels, the same parser line for line (``tests/test_parsers_scan.py`` checks them bit for bit):

- ``_scan.c``, compiled once with the C compiler into the cache (``_native.shared_library``:
  ``caches.cache_dir("scan")``, keyed by the source and the command) and loaded with ``ctypes``: about
  0.1 CPU-s to build once after an install or an edit, then nothing to load (a ``dlopen``), so it pays
  off for the smallest file; checked on a line of awkward values against ``float()`` when loaded;
- ``_scan_numba.py``, where no C compiler works: numba's import and first dispatch cost about 1 CPU-s
  per process (and the first run after an install compiles it, 9-15 CPU-s), so ``_text`` sends only
  files from ``SCAN_MIN_BYTES`` to it.

``IMPACTLOG_SCANNER=numba`` skips the C kernel, ``=none`` both (pyarrow then reads every file): for
benchmarks and for a C kernel that ever misbehaves.
"""

from __future__ import annotations

import ctypes
import importlib
import os
import threading
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from impactlog._native import shared_library

#: a piece per thread and then some, so that a slow thread does not hold up the rest
_PIECE_BYTES = 8 << 20
_SOURCE = Path(__file__).with_name("_scan.c")


@dataclass(frozen=True)
class Kernel:
    """A compiled kernel: ``count(buf, start, stop)`` line ends, ``parse(buf, start, stop, ncols, t,
    values, row)`` rows parsed into ``t[row:]``, ``values[row:]`` (-1: a line it does not take)."""

    name: str
    count: Callable[[np.ndarray, int, int], int]
    parse: Callable[[np.ndarray, int, int, int, np.ndarray, np.ndarray, int], int]


_lock = threading.Lock()
_kernels: dict[str, Kernel | None] = {}


def _choice() -> str:
    return os.environ.get("IMPACTLOG_SCANNER", "auto").strip().lower() or "auto"


def c_kernel() -> Kernel | None:
    """The C kernel, built into the cache on first use; None when no compiler works here (or
    ``IMPACTLOG_SCANNER`` is ``numba``/``none``)."""
    if _choice() in ("numba", "none"):
        return None
    with _lock:
        if "c" not in _kernels:
            _kernels["c"] = _load_c()
        return _kernels["c"]


def numba_kernel() -> Kernel | None:
    """The numba kernel; None when numba cannot load (not installed, no cache to compile into) or
    ``IMPACTLOG_SCANNER=none``."""
    if _choice() == "none":
        return None
    with _lock:
        if "numba" not in _kernels:
            try:
                k = importlib.import_module("impactlog.parsers._scan_numba")
            except (ImportError, RuntimeError):
                _kernels["numba"] = None
            else:
                pow10 = k._POW10
                _kernels["numba"] = Kernel(
                    "numba",
                    k._count_lines,
                    lambda buf, a, b, ncols, t, v, row: k._parse_piece(buf, a, b, ncols, t, v, row, pow10),
                )
        return _kernels["numba"]


def best_kernel() -> Kernel | None:
    """The kernel :func:`scan` uses by default: C, else numba, else None."""
    return c_kernel() or numba_kernel()


def _load_c() -> Kernel | None:
    lib = shared_library(_SOURCE, "scan")
    if lib is None:
        return None
    i64, ptr = ctypes.c_int64, ctypes.c_void_p
    count_fn = lib.il_count_lines
    count_fn.argtypes, count_fn.restype = [ptr, i64, i64], i64
    parse_fn = lib.il_parse_piece
    parse_fn.argtypes, parse_fn.restype = [ptr, i64, i64, i64, ptr, ptr, i64, i64, i64], i64

    def count(buf: np.ndarray, start: int, stop: int) -> int:
        return int(count_fn(buf.ctypes.data, start, stop))

    def parse(buf: np.ndarray, start: int, stop: int, ncols: int, t: np.ndarray, v: np.ndarray, row: int) -> int:
        if t.dtype != np.int64 or v.dtype != np.float64 or v.ndim != 2 or v.shape[1] != ncols:
            raise ValueError("scan: t must be int64 (n,), values float64 (n, ncols)")
        rs, cs = v.strides[0] // 8, v.strides[1] // 8
        return int(parse_fn(buf.ctypes.data, start, stop, ncols, t.ctypes.data, v.ctypes.data, rs, cs, row))

    k = Kernel("c", count, parse)
    return k if _self_check(k) else None


#: values a miscompiled kernel (fast math, contracted operations, a wrong table) would get wrong
_CHECK = b"1403256789.123457 0.1 -2.5e-7 9007199254740992 1.7976931348623157e308 -0.000000 nan -INF 7e22 \n"


def _self_check(k: Kernel) -> bool:
    """The kernel gives Python's ``float()`` bits and the exact ns on a line of awkward values."""
    buf = np.frombuffer(_CHECK, dtype=np.uint8)
    toks = _CHECK.split()
    n = len(toks) - 1
    t = np.zeros(1, dtype=np.int64)
    v = np.zeros((1, n), dtype=np.float64, order="F")
    if k.count(buf, 0, buf.size) != 1 or k.parse(buf, 0, buf.size, n, t, v, 0) != -1:
        return False  # 1.79e308 has 17 digits: declined
    short = _CHECK.replace(b" 1.7976931348623157e308", b"")
    buf = np.frombuffer(short, dtype=np.uint8)
    toks = short.split()
    v = np.zeros((1, len(toks) - 1), dtype=np.float64, order="F")
    if k.parse(buf, 0, buf.size, len(toks) - 1, t, v, 0) != 1:
        return False
    want = np.array([float(x) for x in toks[1:]])
    return int(t[0]) == 1403256789_123457000 and v[0].view(np.int64).tolist() == want.view(np.int64).tolist()


def _pieces(buf: np.ndarray, size: int, stop: int) -> list[tuple[int, int]]:
    """``[0, stop)`` cut into pieces of about ``size`` bytes, each ending just after a line end."""
    bounds = [0]
    while stop - bounds[-1] > size:
        window = buf[bounds[-1] + size : min(stop, bounds[-1] + size + (1 << 20))]
        cut = int(np.argmax(window == 10))  # the first line end after the cut
        if window[cut] != 10:
            break  # a line longer than 1 MB: one piece for the rest
        bounds.append(bounds[-1] + size + cut + 1)
    if bounds[-1] != stop:
        bounds.append(stop)
    return list(zip(bounds[:-1], bounds[1:], strict=True))


def scan(
    path: str | os.PathLike[str],
    ncols: int,
    stop: int,
    *,
    start: int = 0,
    threads: int | None = None,
    piece_bytes: int | None = None,
    kernel: Kernel | None = None,
) -> tuple[np.ndarray, np.ndarray] | None:
    """Times [ns] and values of the complete lines in bytes ``[start, stop)`` of ``path``.

    Args:
        path: the file.
        ncols: values per line after the time.
        stop: end of the bytes to parse; ``buf[stop - 1]`` must be the line end of the last line taken.
        start: where to begin: 0 or just after a line end (a block of a file read in windows).
        threads: parallel pieces at a time (default: the CPUs this process may use).
        piece_bytes: about how many bytes one thread parses at a time.
        kernel: the kernel (default :func:`best_kernel`: C, else numba).

    Returns:
        ``(t_ns (n,) int64, values (n, ncols) float64 in Fortran order)``, or None when any line is
        outside what the scanner parses, or no kernel loads here (the caller falls back to the general
        reader).
    """
    if stop <= start:
        return None
    k = kernel if kernel is not None else best_kernel()
    if k is None:
        return None
    buf = np.memmap(Path(path), dtype=np.uint8, mode="r", offset=start, shape=(stop - start,))
    if buf[stop - start - 1] != 10:
        raise ValueError(f"scan: byte {stop - 1} of {path} is not a line end")
    try:
        pieces = _pieces(buf, piece_bytes or _PIECE_BYTES, stop - start)
        return _scan(k, buf, ncols, pieces, threads or len(os.sched_getaffinity(0)))
    finally:
        del buf


def _scan(
    k: Kernel, buf: np.ndarray, ncols: int, pieces: list[tuple[int, int]], threads: int
) -> tuple[np.ndarray, np.ndarray] | None:
    def run(fn: Callable[[int], int]) -> list[int]:
        if len(pieces) == 1 or threads < 2:
            return [fn(i) for i in range(len(pieces))]
        with ThreadPoolExecutor(max_workers=min(threads, len(pieces))) as pool:
            return list(pool.map(fn, range(len(pieces))))

    counts = run(lambda i: k.count(buf, pieces[i][0], pieces[i][1]))
    n = int(sum(counts))
    t = np.empty(n, dtype=np.int64)
    # Fortran order: each value column one contiguous run, as the store writes it and pyarrow's route gives
    values = np.empty((ncols, n), dtype=np.float64).T
    first = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
    got = run(lambda i: k.parse(buf, pieces[i][0], pieces[i][1], ncols, t, values, int(first[i])))
    if any(g != c for g, c in zip(got, counts, strict=True)):
        return None
    return t, values
