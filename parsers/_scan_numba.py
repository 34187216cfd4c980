"""The numba kernel of the compiled scanner (``_scan``): used where the C kernel (``_scan.c``) cannot be built.

Loops over a file's bytes (memory-mapped by ``_scan.scan``, split at line ends into pieces parsed by
several threads without the GIL), the same parser as ``_scan.c`` line for line. Loading numba costs
about 1 CPU-s per process (its import and first dispatch) and compiling this file once after an
install or an edit 9-15 CPU-s, which is why the C kernel comes first. It parses exactly what hrpsys
writes and nothing else:

- the time as an exact decimal: integer digit arithmetic straight to int64 ns (up to 9 decimals);
- values as plain decimals (``-12.345678``, optional exponent, ``nan``/``inf``) by Clinger's fast path:
  with a mantissa of at most 2^53 (15-16 significant digits) ``m`` and ``10^k`` (k <= 22) are exact doubles, so
  one IEEE division ``m / 10^k`` (or product) is the correctly rounded value, the same bits as any
  correct parser (pyarrow, ``float()``);
- fields separated by spaces or tabs, a trailing space, ``\\r\\n`` line ends.

Anything else (more digits, blank lines, a wrong field count, a non-number) makes ``_scan.scan`` return
None without explaining: the general reader then parses the file and names the first bad line. So this
module only ever makes a correct file faster; it never decides what an error says.
"""

from __future__ import annotations

import numba as nb
import numpy as np

#: exact powers of ten as doubles (10^22 is the largest exactly representable)
_POW10 = np.array([10.0**k for k in range(23)], dtype=np.float64)


@nb.njit(nogil=True, cache=True)
def _count_lines(buf: np.ndarray, start: int, stop: int) -> int:  # pragma: no cover - compiled
    n = 0
    for i in range(nb.uint64(start), nb.uint64(stop)):
        n += buf[i] == 10
    return n


@nb.njit(nogil=True, cache=True)
def _parse_piece(
    buf: np.ndarray,
    start: int,
    stop: int,
    ncols: int,
    t_out: np.ndarray,
    v_out: np.ndarray,
    row: int,
    pow10: np.ndarray,
) -> int:  # pragma: no cover - compiled
    """Parse the lines of ``buf[start:stop]`` (``buf[stop - 1]`` is a line end) into rows ``row...``.

    Returns the number of rows, or -1 at the first line this scanner does not take. Every loop stops
    at the line end, so no read goes past ``stop - 1`` and the indices need no checks (unsigned: numba
    then emits no wrap-around test either).
    """
    one = nb.uint64(1)
    pos = nb.uint64(start)
    end = nb.uint64(stop)
    first_row = row
    while pos < end:
        # --- time: [-+]digits[.digits] -> exact int64 ns
        c = buf[pos]
        neg = c == 45  # '-'
        if c == 45 or c == 43:
            pos += one
            c = buf[pos]
        sec = 0
        nint = 0
        while 48 <= c <= 57:
            sec = sec * 10 + (c - 48)
            nint += 1
            pos += one
            c = buf[pos]
        frac = 0
        nfrac = 0
        if c == 46:  # '.'
            pos += one
            c = buf[pos]
            while 48 <= c <= 57:
                if nfrac == 9:
                    return -1  # sub-ns digits: the general reader rounds and says so
                frac = frac * 10 + (c - 48)
                nfrac += 1
                pos += one
                c = buf[pos]
        if nint + nfrac == 0 or nint > 10 or sec > 9_000_000_000:
            return -1  # no digits, or beyond int64 ns (year 2255)
        for _ in range(9 - nfrac):
            frac *= 10
        t = sec * 1_000_000_000 + frac
        t_out[row] = -t if neg else t
        # --- values
        for j in range(ncols):
            if c != 32 and c != 9:
                return -1  # no separator: a short line or a glued token
            while c == 32 or c == 9:
                pos += one
                c = buf[pos]
            neg = c == 45
            if c == 45 or c == 43:
                pos += one
                c = buf[pos]
            m = 0
            ndig = 0
            nfrac = 0
            dot = False
            while 48 <= c <= 57:
                m = m * 10 + (c - 48)
                ndig += 1
                pos += one
                c = buf[pos]
            if c == 46:
                dot = True
                pos += one
                c = buf[pos]
                while 48 <= c <= 57:
                    m = m * 10 + (c - 48)
                    ndig += 1
                    nfrac += 1
                    pos += one
                    c = buf[pos]
            if ndig == 0:  # nan / inf in any case, as printf writes them
                if dot:
                    return -1  # ".nan" is no number
                c1 = buf[pos + one] | 32 if (c | 32) in (110, 105) else 0
                if (c | 32) == 110 and c1 == 97 and (buf[pos + nb.uint64(2)] | 32) == 110:
                    v_out[row, j] = np.nan
                elif (c | 32) == 105 and c1 == 110 and (buf[pos + nb.uint64(2)] | 32) == 102:
                    v_out[row, j] = -np.inf if neg else np.inf
                else:
                    return -1
                pos += nb.uint64(3)
                c = buf[pos]
                continue
            if ndig > 18 or m > 9007199254740992:
                return -1  # the mantissa is not an exact double (> 2^53)
            exp10 = -nfrac
            if (c | 32) == 101:  # 'e'
                pos += one
                c = buf[pos]
                eneg = c == 45
                if c == 45 or c == 43:
                    pos += one
                    c = buf[pos]
                e = 0
                ne = 0
                while 48 <= c <= 57:
                    e = e * 10 + (c - 48)
                    ne += 1
                    pos += one
                    c = buf[pos]
                if ne == 0 or ne > 4:
                    return -1
                exp10 += -e if eneg else e
            if m == 0:
                v = 0.0
            elif exp10 < 0:
                if exp10 < -22:
                    return -1
                v = m / pow10[-exp10]
            else:
                if exp10 > 22:
                    return -1
                v = m * pow10[exp10]
            v_out[row, j] = -v if neg else v
        # --- end of line: trailing blanks, optional \r, then \n
        while c == 32 or c == 9 or c == 13:
            pos += one
            c = buf[pos]
        if c != 10:
            return -1
        pos += one
        row += 1
    return row - first_row
