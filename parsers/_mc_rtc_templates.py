"""mc_rtc records decoded together: the records that share one key list (``_Epoch``) and the byte
templates that decode a run of ``[nil, values]`` records of one layout with numpy (a strided view of
the file), the rest left to MessagePack (``parsers/mc_rtc.py`` reads the file)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass
class _Epoch:
    """Records that share one key list: ``rows[i]`` is record i's values, aligned with ``keys``."""

    keys: list[tuple[int, str]]
    rows: list[list[Any]] = field(default_factory=list)
    records: list[int] = field(default_factory=list)
    #: key index -> (record indices, (m, k) values) decoded with numpy from a byte template
    blocks: dict[int, list[tuple[np.ndarray, np.ndarray]]] = field(default_factory=dict)
    templates: dict[int, list[_Template]] = field(default_factory=dict)  # by record size


# --- byte templates: records of one layout decoded together -------------------------------------
_INT_TYPES = {0xCC: ">u1", 0xCD: ">u2", 0xCE: ">u4", 0xCF: ">u8", 0xD0: ">i1", 0xD1: ">i2", 0xD2: ">i4", 0xD3: ">i8"}
MAX_TEMPLATES = 8  # layouts tried per record size before the rest goes one by one through msgpack


class _NoTemplate(Exception):
    """A record that the template walker does not take (maps, bin, ext): msgpack decodes it."""


@dataclass
class _Template:
    """One record layout: ``fixed`` byte positions whose values ``ref`` every record of the layout has;
    ``leaves`` (offset, kind, value index) of every number in order; ``spans[j]`` value j's leaves."""

    size: int
    fixed: np.ndarray
    ref: np.ndarray
    leaves: list[tuple[int, str, int]]
    spans: dict[int, tuple[int, int]]


def _walk(b: bytes, p: int, j: int, leaves: list[tuple[int, str, int]], fixed: list[tuple[int, int]]) -> int:
    """One MessagePack value at ``p`` (of value index ``j``): its numbers go to ``leaves``, its framing
    bytes to ``fixed``; returns the offset after it."""
    c = b[p]
    if c == 0xCB or c == 0xCA:
        fixed.append((p, p + 1))
        leaves.append((p + 1, ">f8" if c == 0xCB else ">f4", j))
        return p + (9 if c == 0xCB else 5)
    if c in (0xC2, 0xC3):
        leaves.append((p, "bool", j))
        return p + 1
    if c <= 0x7F or c >= 0xE0:
        leaves.append((p, "fixint", j))
        return p + 1
    if c in _INT_TYPES:
        fixed.append((p, p + 1))
        leaves.append((p + 1, _INT_TYPES[c], j))
        return p + 1 + int(_INT_TYPES[c][-1])
    if 0x90 <= c <= 0x9F or c in (0xDC, 0xDD):
        n, hdr = (
            (c & 0x0F, 1)
            if c <= 0x9F
            else (int.from_bytes(b[p + 1 : p + (3 if c == 0xDC else 5)], "big"), 3 if c == 0xDC else 5)
        )
        fixed.append((p, p + hdr))
        p += hdr
        for _ in range(n):
            p = _walk(b, p, j, leaves, fixed)
        return p
    if c == 0xC0:
        fixed.append((p, p + 1))
        return p + 1
    if 0xA0 <= c <= 0xBF or c in (0xD9, 0xDA, 0xDB):  # strings: the same bytes in every record of the layout
        n, hdr = (
            (c & 0x1F, 1)
            if c <= 0xBF
            else (int.from_bytes(b[p + 1 : p + {0xD9: 2, 0xDA: 3, 0xDB: 5}[c]], "big"), {0xD9: 2, 0xDA: 3, 0xDB: 5}[c])
        )
        fixed.append((p, p + hdr + n))
        return p + hdr + n
    raise _NoTemplate


def _template(body: bytes, nvals: int, version: int) -> _Template:
    """The layout of one ``[nil, values]`` record body with ``nvals`` values.

    Raises:
        _NoTemplate: another shape (then msgpack decodes the record and says what is wrong).
    """
    if len(body) < 3 or body[0] != 0x92 or body[1] != 0xC0:
        raise _NoTemplate
    c = body[2]
    if 0x90 <= c <= 0x9F:
        n, p = c & 0x0F, 3
    elif c in (0xDC, 0xDD):
        w = 2 if c == 0xDC else 4
        n, p = int.from_bytes(body[3 : 3 + w], "big"), 3 + w
    else:
        raise _NoTemplate
    if n != nvals:
        raise _NoTemplate
    fixed: list[tuple[int, int]] = [(0, p)]
    leaves: list[tuple[int, str, int]] = []
    try:
        for e in range(n):
            if version == 0 and e % 2 == 0:  # the type id: part of the layout
                q = _walk(body, p, -1, [], [])
                fixed.append((p, q))
                p = q
            else:
                p = _walk(body, p, e // 2 if version == 0 else e, leaves, fixed)
    except IndexError:
        raise _NoTemplate from None
    if p != len(body):
        raise _NoTemplate
    mask = np.zeros(len(body), dtype=bool)
    for s0, s1 in fixed:
        mask[s0:s1] = True
    spans: dict[int, tuple[int, int]] = {}
    for i, (_, _, j) in enumerate(leaves):
        s0, _ = spans.get(j, (i, i))
        spans[j] = (s0, i + 1)
    pos = np.flatnonzero(mask)
    return _Template(len(body), pos, np.frombuffer(body, dtype=np.uint8)[pos], leaves, spans)


def _matches(v: np.ndarray, t: _Template) -> np.ndarray:
    """Rows of ``v`` (m, size) with the template's layout: its framing bytes, valid bool / fixint bytes."""
    ok = np.all(v[:, t.fixed] == t.ref, axis=1)
    for off, kind, _ in t.leaves:
        if kind == "bool":
            ok &= (v[:, off] | 1) == 0xC3
        elif kind == "fixint":
            ok &= (v[:, off] <= 0x7F) | (v[:, off] >= 0xE0)
    return ok


def _extract(v: np.ndarray, t: _Template) -> np.ndarray:
    """(m, leaves) float64: every number of the matching rows ``v``, one vectorised gather per kind."""
    out = np.empty((v.shape[0], len(t.leaves)))
    kinds: dict[str, list[tuple[int, int]]] = {}
    for i, (off, kind, _) in enumerate(t.leaves):
        kinds.setdefault(kind, []).append((i, off))
    for kind, items in kinds.items():
        idx = np.array([i for i, _ in items])
        offs = np.array([o for _, o in items])
        if kind == "bool":
            out[:, idx] = v[:, offs] == 0xC3
        elif kind == "fixint":
            b = v[:, offs].astype(np.int16)
            out[:, idx] = np.where(b >= 0xE0, b - 256, b)
        else:
            w = np.dtype(kind).itemsize
            # runs of evenly spaced numbers (an array of doubles: marker + 8 bytes each) are strided
            # views of the rows, copied in one pass; no byte index array
            brk = np.flatnonzero((np.diff(offs) != w + 1) | (np.diff(idx) != 1)) + 1
            for s0, s1 in zip([0, *brk.tolist()], [*brk.tolist(), len(items)], strict=True):
                run = np.lib.stride_tricks.as_strided(
                    v[:, int(offs[s0]) :], shape=(v.shape[0], s1 - s0, w), strides=(v.strides[0], w + 1, 1)
                )
                out[:, idx[s0] : idx[s0] + (s1 - s0)] = np.ascontiguousarray(run).view(kind)[:, :, 0]
    return out


def _decode_steady(
    a: np.ndarray,
    buf: bytes,
    starts: np.ndarray,
    sizes: np.ndarray,
    lo: int,
    hi: int,
    nvals: int,
    version: int,
    epoch: _Epoch,
) -> np.ndarray:
    """Records ``lo..hi-1`` (all ``[nil, values]``) into ``epoch.blocks``, run by run of one size (a
    strided view of the file, no copy), layout by layout; returns the records left for msgpack."""
    left: list[np.ndarray] = []
    cut = np.flatnonzero(np.diff(sizes[lo:hi])) + 1 + lo
    for r0, r1 in zip([lo, *cut.tolist()], [*cut.tolist(), hi], strict=True):
        size = int(sizes[r0])
        v = np.lib.stride_tricks.as_strided(a[int(starts[r0]) :], shape=(r1 - r0, size), strides=(size + 8, 1))
        todo = np.arange(r1 - r0)
        cached = epoch.templates.setdefault(size, [])
        tried: list[_Template] = list(cached)
        while todo.size:
            t = tried.pop(0) if tried else None
            if t is None:
                if len(cached) >= MAX_TEMPLATES:
                    break
                r = r0 + int(todo[0])
                try:
                    t = _template(buf[int(starts[r]) : int(starts[r]) + size], nvals, version)
                except _NoTemplate:
                    left.append(np.array([r]))
                    todo = todo[1:]
                    continue
                cached.append(t)
            sub = v if todo.size == v.shape[0] else v[todo]  # the first pass works on the view itself
            ok = _matches(sub, t)
            if ok.any():
                rows = todo[ok]
                vals = _extract(sub[ok], t)
                recs = rows + r0
                for j in range(nvals // 2 if version == 0 else nvals):
                    s0, s1 = t.spans.get(j, (0, 0))
                    epoch.blocks.setdefault(j, []).append((recs, vals[:, s0:s1]))
                todo = todo[~ok]
        if todo.size:
            left.append(todo + r0)
    return np.concatenate(left) if left else np.zeros(0, dtype=np.int64)
