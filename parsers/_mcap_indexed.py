"""MCAP's indexed route for reading (``_mcap_read``): the footer and the summary (CRC checked), then chunk
by chunk, the message indexes giving every message's offset, numpy gathering the payloads.
"""

from __future__ import annotations

import os
import struct
import zlib
from collections import deque
from collections.abc import Iterator, Mapping
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np
from impactlog.parsers._mcap_messages import _Channel
from impactlog.parsers._mcap_records import (
    _CHUNK_FIXED,
    _FOOTER_BYTES,
    _MSG_FIXED,
    CHANNEL,
    CHUNK,
    CHUNK_INDEX,
    FOOTER,
    MAGIC,
    MESSAGE,
    MESSAGE_INDEX,
    SCHEMA,
    STATISTICS,
    McapDamage,
    _chunk_records,
    _frames,
    _parse,
    _Reader,
    _recover_chunk,
)
from mcap.records import Channel, ChunkIndex, Schema, Statistics


# --- the summary -------------------------------------------------------------------------------------
@dataclass
class _Summary:
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    statistics: Statistics | None = None
    chunk_indexes: list[ChunkIndex] = field(default_factory=list)


def _footer(r: _Reader) -> tuple[int, int, int] | None:
    """(summary start, summary offset start, footer offset) from an intact footer; None when the file
    has none (truncated); damage when it is there but inconsistent."""
    if r.size < len(MAGIC) * 2 + _FOOTER_BYTES:
        return None
    tail = r.at(r.size - len(MAGIC) - _FOOTER_BYTES, _FOOTER_BYTES + len(MAGIC))
    at = r.size - len(MAGIC) - _FOOTER_BYTES
    if tail[-len(MAGIC) :] != MAGIC or tail[0] != FOOTER or struct.unpack_from("<Q", tail, 1)[0] != 20:
        return None
    summary_start, offsets_start, crc = struct.unpack_from("<QQI", tail, 9)
    lo = summary_start or at
    if not len(MAGIC) <= lo <= at or (offsets_start and not summary_start <= offsets_start <= at):
        raise McapDamage(f"the footer at byte {at} points the summary at byte {summary_start}, outside the file", at)
    if crc:
        got = zlib.crc32(r.at(lo, at - lo) + tail[: 1 + 8 + 8 + 8])
        if got != crc:
            raise McapDamage(f"summary CRC mismatch (stored {crc:08x}, computed {got:08x}; footer at byte {at})", at)
    return summary_start, offsets_start, at


def _summary(r: _Reader, start: int, end: int) -> _Summary:
    s = _Summary()
    for op, pos, body in _frames(r.at(start, end - start), start, partial=False):
        if op == SCHEMA:
            rec = _parse(Schema, body, op, pos)
            s.schemas[rec.id] = rec
        elif op == CHANNEL:
            rec = _parse(Channel, body, op, pos)
            s.channels[rec.id] = rec
        elif op == STATISTICS:
            s.statistics = _parse(Statistics, body, op, pos)
        elif op == CHUNK_INDEX:
            s.chunk_indexes.append(_parse(ChunkIndex, body, op, pos))
    return s


# --- the indexed route -------------------------------------------------------------------------------
#: a message record's first bytes: opcode, record length, channel, sequence, log time (packed)
_HEAD = np.dtype([("op", "u1"), ("len", "<u8"), ("channel", "<u2"), ("sequence", "<u4"), ("log_time", "<u8")])


def _heads(buf: np.ndarray, offs: np.ndarray) -> np.ndarray:
    """The ``_HEAD`` of the records at ``offs`` (int64, each with ``_HEAD.itemsize`` bytes in ``buf``): one
    strided copy when the records are evenly spaced (a block of same-size messages), else a gather."""
    n = _HEAD.itemsize
    if offs.size > 1 and offs[1] > offs[0] and np.all(np.diff(offs) == offs[1] - offs[0]):
        rows = np.lib.stride_tricks.as_strided(
            buf[int(offs[0]) :], shape=(offs.size, n), strides=(int(offs[1] - offs[0]), 1), writeable=False
        )
        return rows.copy().view(_HEAD).ravel()
    return buf[offs[:, None] + np.arange(n)].view(_HEAD).ravel()


def _index_plan(
    r: _Reader, ci: ChunkIndex, buf: np.ndarray, mi: bytes, ids: list[int]
) -> list[tuple[int, np.ndarray, np.ndarray, np.ndarray]]:
    """Per channel: (id, payload starts, payload lengths, log times), every index entry checked against
    the record it points at."""
    where = ci.chunk_start_offset
    plan = []
    for cid in ids:
        at = ci.message_index_offsets[cid]
        off = at - (ci.chunk_start_offset + ci.chunk_length)
        if off < 0 or off + 15 > len(mi) or mi[off] != MESSAGE_INDEX:
            raise McapDamage(f"chunk at byte {where}: message index of channel {cid} (byte {at}) is damaged", at)
        rlen, icid, nbytes = struct.unpack_from("<QHI", mi, off + 1)
        if icid != cid or rlen != 6 + nbytes or nbytes % 16 or off + 15 + nbytes > len(mi):
            raise McapDamage(f"chunk at byte {where}: message index of channel {cid} (byte {at}) is damaged", at)
        pairs = np.frombuffer(mi, dtype="<u8", count=nbytes // 8, offset=off + 15).reshape(-1, 2)
        offs = pairs[:, 1]
        # before the int64 cast, so that a huge offset cannot wrap; an entry given twice makes the
        # channel's total disagree with the statistics (checked at the end)
        if offs.size and np.any(offs > buf.size - 9 - _MSG_FIXED):
            raise McapDamage(f"chunk at byte {where}: message index of channel {cid} points outside the chunk", at)
        offs = offs.astype(np.int64)
        if offs.size == 0:
            continue
        head = _heads(buf, offs)
        rec_len, log_t = head["len"], head["log_time"]
        ok = (
            (head["op"] == MESSAGE)
            & (head["channel"] == cid)
            & (log_t == pairs[:, 0])
            & (rec_len >= _MSG_FIXED)
            & (rec_len <= np.uint64(buf.size))
        )
        if not ok.all():
            raise McapDamage(
                f"chunk at byte {where}: message index of channel {cid} disagrees with the chunk's records", at
            )
        data_len = rec_len.astype(np.int64) - _MSG_FIXED
        start = offs + 9 + _MSG_FIXED
        if np.any(start + data_len > buf.size):
            raise McapDamage(f"chunk at byte {where}: a message of channel {cid} runs past the chunk end", where)
        plan.append((cid, start, data_len, log_t.astype(np.int64)))
    return plan


def _take(ch: _Channel, buf: np.ndarray, start: np.ndarray, data_len: np.ndarray, log_t: np.ndarray) -> None:
    for length in np.unique(data_len).tolist():
        sel = np.flatnonzero(data_len == length)
        s = start[sel]
        if s.size > 1 and np.all(np.diff(s) == s[1] - s[0]) and s[1] > s[0]:
            stride = int(s[1] - s[0])  # evenly interleaved: a zero-copy strided view on the chunk
            mat = np.lib.stride_tricks.as_strided(
                buf[s[0] :], shape=(s.size, length), strides=(stride, 1), writeable=False
            )
        else:
            mat = np.empty((s.size, length), dtype=np.uint8)
            for i, a in enumerate(s.tolist()):
                mat[i] = buf[a : a + length]
        ch.add_block(mat, log_t[sel])


def _load_chunk(r: _Reader, ci: ChunkIndex, crc: bool = True) -> tuple[bytes, bytes] | McapDamage:
    """A chunk's records, decompressed and CRC-checked, and its message indexes (runs in a thread:
    reads with ``os.pread``, and zstd and zlib release the GIL)."""
    fd = r.f.fileno()
    try:
        raw = os.pread(fd, ci.chunk_length, ci.chunk_start_offset)
        if len(raw) != ci.chunk_length or ci.chunk_length < _CHUNK_FIXED or raw[0] != CHUNK:
            raise McapDamage(
                f"chunk index points at byte {ci.chunk_start_offset}, where no chunk record is", ci.chunk_start_offset
            )
        (length,) = struct.unpack_from("<Q", raw, 1)
        if length != ci.chunk_length - 9:
            raise McapDamage(
                f"chunk record at byte {ci.chunk_start_offset} has a damaged length", ci.chunk_start_offset
            )
        rec, _ = _chunk_records(memoryview(raw)[9:], ci.chunk_start_offset, cut=False, crc=crc)
        return rec, os.pread(fd, ci.message_index_length, ci.chunk_start_offset + ci.chunk_length)
    except McapDamage as d:
        return d


def _prefetched(
    r: _Reader, cis: list[ChunkIndex], depth: int = 2, *, crc: bool = True
) -> Iterator[tuple[bytes, bytes] | McapDamage]:
    """``_load_chunk`` of every chunk index, in order, the next ``depth`` loading while one is used
    (``crc=False``: chunks whose CRC this read already checked)."""
    with ThreadPoolExecutor(depth, thread_name_prefix="mcap-read") as pool:
        pending: deque[Future[tuple[bytes, bytes] | McapDamage]] = deque()
        for ci in cis:
            if len(pending) > depth:
                yield pending.popleft().result()
            pending.append(pool.submit(_load_chunk, r, ci, crc))
        while pending:
            yield pending.popleft().result()


def summary_channels(r: _Reader, s: _Summary) -> dict[int, _Channel]:
    """The channels (and schemas) of a verified summary put into ``r``: id -> the channel the read fills."""
    r.schemas = dict(s.schemas)
    r.fixed_defs = True
    counts = s.statistics.channel_message_counts if s.statistics else {}
    for ch in s.channels.values():
        r.channel(ch, counts.get(ch.id, "?"))
    return r.out.channels


def chunks_to_read(s: _Summary, chans: Mapping[int, object]) -> list[tuple[ChunkIndex, list[int]]]:
    """The summary's chunks in file order, each with the ids of its channels in ``chans``; chunks with
    none left out."""
    todo = [
        (ci, [c for c in ci.message_index_offsets if c in chans])
        for ci in sorted(s.chunk_indexes, key=lambda c: c.chunk_start_offset)
    ]
    return [(ci, ids) for ci, ids in todo if ids]


def _read_indexed(r: _Reader, s: _Summary) -> None:
    """Chunk by chunk, through the message indexes; a damaged chunk is an error, or (lenient) read
    record by record on its own (``_recover_chunk``)."""
    chans = summary_channels(r, s)
    damaged = False
    todo = chunks_to_read(s, chans)
    for (ci, ids), loaded in zip(todo, _prefetched(r, [ci for ci, _ in todo]), strict=True):
        try:
            if isinstance(loaded, McapDamage):
                raise loaded
            rec, mi = loaded
            buf = np.frombuffer(rec, dtype=np.uint8)
            plan = _index_plan(r, ci, buf, mi, ids)
        except McapDamage as d:
            if not r.lenient:
                raise
            damaged = True
            _recover_chunk(r, ci.chunk_start_offset, d)
            continue
        for cid, start, data_len, log_t in plan:
            r.out.messages += start.size
            _take(chans[cid], buf, start, data_len, log_t)
    r.flush()
    if damaged:
        return
    check_counts(r, s, {cid: (ch.topic, ch.count) for cid, ch in chans.items()})


def check_counts(r: _Reader, s: _Summary, got: dict[int, tuple[str, int]]) -> None:
    """The messages read per channel (``got``: id -> (topic, count)) against the statistics' counts: a
    mismatch is damage (an error, or lenient: a note)."""
    if not s.statistics:
        return
    counts = s.statistics.channel_message_counts
    for cid, (topic, count) in got.items():
        want = counts.get(cid)
        if want is not None and want != count:
            damage = McapDamage(
                f"the statistics count {want} messages on {topic}, the chunk indexes {count} (a damaged index)", 0
            )
            if not r.lenient:
                raise damage
            r.damaged(damage, "the messages the indexes give were kept")
