"""Compiled ``%.6f`` printing of float64 rows (numba): the fast path of :mod:`impactlog.parsers._printf`.

``"%.6f" % v`` (and glibc's printf) prints the exact binary value of ``v`` rounded to 6 decimals, ties
to even. :func:`format_block` gives the same bytes for every value it is given, by exact arithmetic:

- ``x = |v| * 10^6`` is split into the rounded product ``p`` and its exact error ``e`` (Dekker's
  two-product: ``10^6`` has 14 significant bits, the Veltkamp halves of ``|v|`` 26, so every partial
  product is exact; numba compiles without fastmath, so nothing is fused or reassociated);
- ``floor(p)`` and ``d = p - floor(p)`` are exact while ``p < 2^52``; the fraction of ``x`` is ``d + e``,
  compared with 1/2 exactly (``d - 1/2`` is exact for ``d >= 1/4`` by Sterbenz's lemma, and
  ``|e| <= ulp(p) / 2 <= 1/4``);
- the integer ``N = round(x)`` is printed as ``N // 10^6 "." N % 10^6`` (unsigned arithmetic: numba's
  signed ``//`` pays for Python's floor semantics) with the sign bit of ``v`` in front, so ``-0.0`` and
  ``-1e-9`` print ``-0.000000`` as C and Python do.

Callers pass only finite values with ``|v| < FAST_LIMIT`` (the caller checks; nan, inf and larger
magnitudes go to Python's ``%``).
"""

from __future__ import annotations

import numba as nb
import numpy as np

#: largest magnitude printed here (exclusive): 10^6 |v| < 2^52 keeps floor and fraction exact
FAST_LIMIT = 2.0**52 / 1e6
#: bytes one value takes at most: sign, 10 integer digits, ".", 6 decimals, space
MAX_FIELD = 19
#: "00" "01" ... "99": two digits per lookup
_PAIRS = np.frombuffer("".join(f"{i:02d}" for i in range(100)).encode(), dtype=np.uint8).copy()
_U = np.uint64


@nb.njit(nogil=True, cache=True, inline="always")
def _scaled(a: float) -> np.uint64:  # pragma: no cover - compiled
    """``round(a * 10^6)`` (ties to even) of the exact value of ``0 <= a < FAST_LIMIT``."""
    p = a * 1e6
    c = 134217729.0 * a  # 2^27 + 1: Veltkamp split of a
    hi = c - (c - a)
    lo = a - hi
    e = (hi * 1e6 - p) + lo * 1e6  # a * 10^6 == p + e exactly
    f = np.floor(p)
    d = p - f
    n = _U(f)
    if d < 0.25:
        return n
    g = d - 0.5
    if e > -g:
        return n + _U(1)
    if e < -g:
        return n
    return n + (n & _U(1))  # an exact tie: to even


@nb.njit(nogil=True, cache=True)
def _format(t: np.ndarray, v: np.ndarray, out: np.ndarray, pairs: np.ndarray) -> int:  # pragma: no cover
    pos = 0
    mega = _U(1000000)
    hundred = _U(100)
    ten = _U(10)
    myriad = _U(10000)
    m = v.shape[1]
    for i in range(v.shape[0]):
        for j in range(-1, m):
            x = t[i] if j < 0 else v[i, j]
            if np.signbit(x):
                out[pos] = 45  # "-"
                pos += 1
            n = _scaled(abs(x))
            ip = n // mega
            fp = n - ip * mega
            k = 1
            w = ip
            while w >= ten:
                w //= ten
                k += 1
            end = pos + k
            q = end
            while ip >= hundred:  # integer digits from the right, two at a time
                r = ip % hundred
                ip //= hundred
                q -= 2
                out[q] = pairs[2 * r]
                out[q + 1] = pairs[2 * r + 1]
            if ip >= ten:
                out[q - 2] = pairs[2 * ip]
                out[q - 1] = pairs[2 * ip + 1]
            else:
                out[q - 1] = 48 + ip
            out[end] = 46  # "."
            a = fp // myriad
            r = fp - a * myriad
            b = r // hundred
            c = r - b * hundred
            out[end + 1] = pairs[2 * a]
            out[end + 2] = pairs[2 * a + 1]
            out[end + 3] = pairs[2 * b]
            out[end + 4] = pairs[2 * b + 1]
            out[end + 5] = pairs[2 * c]
            out[end + 6] = pairs[2 * c + 1]
            out[end + 7] = 32  # " "
            pos = end + 8
        out[pos] = 10  # "\n"
        pos += 1
    return pos


def format_block(t: np.ndarray, v: np.ndarray, out: np.ndarray) -> int:
    """Print rows ``t[i] v[i, 0] ... v[i, m-1]`` as ``"%.6f "`` each and ``"\\n"`` into ``out``.

    Args:
        t: (n,) float64, the first field of every row.
        v: (n, m) float64, C-contiguous, the other fields.
        out: uint8 buffer of at least ``n * ((m + 1) * MAX_FIELD + 1)`` bytes.

    Returns:
        The number of bytes written at the start of ``out``.
    """
    return int(_format(t, v, out, _PAIRS))
