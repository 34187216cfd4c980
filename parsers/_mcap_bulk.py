"""MCAP files written in bulk: blocks of same-size messages framed, indexed and compressed with numpy.

The stock ``mcap.writer.Writer`` builds every message record in Python (~10 µs each). Here a chunk
covers a window of log time; in it every channel's messages of the window lie side by side as one
(k, 31 + L) block of records (numpy structured rows: opcode, length, channel, sequence, log and
publish time, the payload), so a chunk costs a few numpy assignments per channel, its message index
one array, and its zstd compression and CRC run in threads outside the GIL. The file is a standard
MCAP (spec v0, the layout ``mcap.writer.Writer`` produces: header, schemas and channels, chunks each
followed by their message indexes, data end, summary with schemas, channels, statistics and chunk
indexes, summary offsets, footer). Chunks follow each other in log time (their ranges do not overlap);
inside a chunk each block's records are in log-time order, and a channel with several blocks (signals
on different clocks sharing a topic) has them one after the other, ordered by its message index,
which is sorted by log time (MCAP does not require the records of a chunk to be in time order; the
stock reader's ``log_time_order`` sorts them).
"""

from __future__ import annotations

import os
import struct
import zlib
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from typing import BinaryIO

import numpy as np
import zstandard
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import Channel, ChunkIndex, DataEnd, Footer, Header, Schema, Statistics, SummaryOffset

MAGIC = b"\x89MCAP0\r\n"
#: uncompressed bytes a chunk holds (about; a chunk ends at a log time)
CHUNK_BYTES = 1 << 20
#: opcode + u64 record length
_PREFIX = 9
#: a message record's fixed part after the prefix: channel u16, sequence u32, log and publish time u64
_MSG_FIXED = 22


@dataclass(frozen=True)
class MessageBlock:
    """The messages of one channel that share one payload size, rendered on demand.

    Args:
        channel_id: the channel (registered in ``write_bulk``'s ``channels``).
        log_time_ns: (n,) int64 log (and publish) time of every message [ns], non-decreasing.
        sequence: (n,) uint32 sequence numbers.
        size: payload bytes of every message.
        fill: ``fill(lo, hi, out)`` writes the payloads of messages ``lo..hi-1`` into the
            (hi - lo, size) uint8 array ``out`` (a strided view into the chunk).
    """

    channel_id: int
    log_time_ns: np.ndarray
    sequence: np.ndarray
    size: int
    fill: Callable[[int, int, np.ndarray], None]

    @property
    def record_size(self) -> int:
        """Bytes of one message record [bytes]."""
        return _PREFIX + _MSG_FIXED + self.size


def _record_dtype(size: int) -> np.dtype:
    return np.dtype(
        [
            ("op", "u1"),
            ("len", "<u8"),
            ("channel", "<u2"),
            ("sequence", "<u4"),
            ("log_time", "<u8"),
            ("publish_time", "<u8"),
            ("data", "u1", (size,)),
        ]
    )  # packed: no alignment padding, the record layout byte for byte


def _bounds(blocks: Sequence[MessageBlock], target: int) -> np.ndarray:
    """Log times where chunks start (after the first): each chunk ~``target`` uncompressed bytes."""
    cands = [b.log_time_ns[:: max(1, target // (8 * b.record_size))] for b in blocks if b.log_time_ns.size]
    if not cands:
        return np.zeros(0, dtype=np.int64)
    cand = np.unique(np.concatenate(cands))
    before = sum(b.record_size * np.searchsorted(b.log_time_ns, cand, "left") for b in blocks)  # bytes < cand
    total = sum(b.record_size * b.log_time_ns.size for b in blocks)
    at = np.searchsorted(before, np.arange(target, total, target), "left")
    return np.unique(cand[at[at < cand.size]])


@dataclass
class _Chunk:
    start: int
    end: int
    usize: int
    crc: int
    data: bytes
    index: dict[int, np.ndarray]  # channel -> (k, 2) uint64 (log time, offset in the chunk), by log time


def _build(
    blocks: Sequence[MessageBlock], rows: list[tuple[int, int]], compress: Callable[[memoryview], bytes]
) -> _Chunk:
    """One chunk: block b's messages rows[b][0]..rows[b][1]-1, each block's records side by side."""
    sizes = [(hi - lo) * b.record_size for b, (lo, hi) in zip(blocks, rows, strict=True)]
    buf = np.empty(sum(sizes), dtype=np.uint8)
    pos = 0
    parts: dict[int, list[np.ndarray]] = {}
    start, end = None, None
    for b, (lo, hi), nbytes in zip(blocks, rows, sizes, strict=True):
        if hi == lo:
            continue
        t = b.log_time_ns[lo:hi]
        rec = buf[pos : pos + nbytes].view(_record_dtype(b.size))
        rec["op"] = Opcode.MESSAGE
        rec["len"] = _MSG_FIXED + b.size
        rec["channel"] = b.channel_id
        rec["sequence"] = b.sequence[lo:hi]
        rec["log_time"] = t
        rec["publish_time"] = t
        b.fill(lo, hi, rec["data"])
        offs = pos + np.arange(hi - lo, dtype=np.uint64) * np.uint64(b.record_size)
        parts.setdefault(b.channel_id, []).append(np.column_stack([t.astype(np.uint64), offs]))
        start = int(t[0]) if start is None else min(start, int(t[0]))
        end = int(t[-1]) if end is None else max(end, int(t[-1]))
        pos += nbytes
    index = {}
    for cid, p in parts.items():
        pairs = p[0] if len(p) == 1 else np.concatenate(p)
        if len(p) > 1:
            pairs = pairs[np.argsort(pairs[:, 0], kind="stable")]
        index[cid] = np.ascontiguousarray(pairs, dtype="<u8")
    raw = buf.data
    return _Chunk(start or 0, end or 0, buf.size, zlib.crc32(raw), compress(raw), index)


def _message_index(cid: int, pairs: np.ndarray) -> bytes:
    body = pairs.tobytes()
    return struct.pack("<BQHI", Opcode.MESSAGE_INDEX, 2 + 4 + len(body), cid, len(body)) + body


def _chunk_header(c: _Chunk, compression: str) -> bytes:
    comp = compression.encode()
    length = 8 + 8 + 8 + 4 + 4 + len(comp) + 8 + len(c.data)
    return struct.pack("<BQQQQI", Opcode.CHUNK, length, c.start, c.end, c.usize, c.crc) + (
        struct.pack("<I", len(comp)) + comp + struct.pack("<Q", len(c.data))
    )


def _records(*recs: Schema | Channel | Header | Statistics | ChunkIndex | SummaryOffset | DataEnd | Footer) -> bytes:
    rb = RecordBuilder()
    for r in recs:
        r.write(rb)
    return bytes(rb.end())


def write_bulk(
    f: BinaryIO,
    *,
    profile: str,
    library: str,
    schemas: Sequence[Schema],
    channels: Sequence[Channel],
    blocks: Sequence[MessageBlock],
    chunk_bytes: int = CHUNK_BYTES,
    workers: int | None = None,
) -> None:
    """Write a complete MCAP file to ``f``: the blocks' messages in zstd chunks, indexed, with a summary.

    Args:
        f: a binary file open for writing at its start.
        profile: the header's profile (``"ros2"``).
        library: the header's library string.
        schemas: the schemas (ids from 1).
        channels: the channels (ids from 1) the blocks refer to.
        blocks: the messages; one channel may have several blocks (different payload sizes or clocks).
        chunk_bytes: uncompressed chunk size to aim at [bytes].
        workers: threads that build and compress chunks (default: up to 4, one per CPU).
    """
    pos = 0
    data_crc = (
        0  # of the data section (everything before DataEnd), so a reader that reads record by record can check it
    )

    def put(data: bytes | memoryview) -> None:
        nonlocal pos, data_crc
        f.write(data)
        pos += len(data)
        data_crc = zlib.crc32(data, data_crc)

    put(MAGIC)
    put(_records(Header(profile=profile, library=library), *schemas, *channels))
    bounds = _bounds(blocks, chunk_bytes)
    edges = [
        np.concatenate([[0], np.searchsorted(b.log_time_ns, bounds, "left"), [b.log_time_ns.size]]) for b in blocks
    ]
    jobs = [
        [(int(e[k]), int(e[k + 1])) for e in edges]
        for k in range(bounds.size + 1)
        if any(e[k + 1] > e[k] for e in edges)
    ]
    workers = workers or max(1, min(4, os.cpu_count() or 1))

    def job(rows: list[tuple[int, int]]) -> _Chunk:
        return _build(blocks, rows, zstandard.ZstdCompressor(level=3).compress)  # one compressor per call

    indexes: list[ChunkIndex] = []
    with ThreadPoolExecutor(workers, thread_name_prefix="mcap") as pool:
        for c in _in_order(pool, job, jobs, workers + 1):
            chunk_start = pos
            put(_chunk_header(c, "zstd"))
            put(c.data)
            chunk_length = pos - chunk_start
            offsets: dict[int, int] = {}
            mi_start = pos
            for cid in sorted(c.index):
                offsets[cid] = pos
                put(_message_index(cid, c.index[cid]))
            indexes.append(
                ChunkIndex(
                    message_start_time=c.start,
                    message_end_time=c.end,
                    chunk_start_offset=chunk_start,
                    chunk_length=chunk_length,
                    message_index_offsets=offsets,
                    message_index_length=pos - mi_start,
                    compression="zstd",
                    compressed_size=len(c.data),
                    uncompressed_size=c.usize,
                )
            )
    put(_records(DataEnd(data_section_crc=data_crc)))
    counts: dict[int, int] = {}
    for b in blocks:
        counts[b.channel_id] = counts.get(b.channel_id, 0) + int(b.log_time_ns.size)
    times = [b.log_time_ns for b in blocks if b.log_time_ns.size]
    stats = Statistics(
        message_count=sum(counts.values()),
        schema_count=len(schemas),
        channel_count=len(channels),
        attachment_count=0,
        metadata_count=0,
        chunk_count=len(indexes),
        message_start_time=min(int(t[0]) for t in times) if times else 0,
        message_end_time=max(int(t[-1]) for t in times) if times else 0,
        channel_message_counts={c.id: counts.get(c.id, 0) for c in channels},
    )
    summary_start = pos
    groups: list[tuple[Opcode, bytes]] = [
        (Opcode.SCHEMA, _records(*schemas)),
        (Opcode.CHANNEL, _records(*channels)),
        (Opcode.STATISTICS, _records(stats)),
        (Opcode.CHUNK_INDEX, _records(*indexes)),
    ]
    summary = b""
    offsets_recs = []
    for op, data in groups:
        offsets_recs.append(
            SummaryOffset(group_opcode=op, group_start=summary_start + len(summary), group_length=len(data))
        )
        summary += data
    summary_offset_start = summary_start + len(summary)
    summary += _records(*offsets_recs)
    crc = zlib.crc32(
        struct.pack("<BQQQ", Opcode.FOOTER, 8 + 8 + 4, summary_start, summary_offset_start), zlib.crc32(summary)
    )
    put(summary)
    put(_records(Footer(summary_start=summary_start, summary_offset_start=summary_offset_start, summary_crc=crc)))
    put(MAGIC)


def _in_order(
    pool: ThreadPoolExecutor, fn: Callable[[list[tuple[int, int]]], _Chunk], jobs: list, depth: int
) -> Iterator[_Chunk]:
    """``fn(job)`` for every job, in order, at most ``depth`` in flight (bounded memory)."""
    pending: deque[Future[_Chunk]] = deque()
    for j in jobs:
        if len(pending) >= depth:
            yield pending.popleft().result()
        pending.append(pool.submit(fn, j))
    while pending:
        yield pending.popleft().result()
