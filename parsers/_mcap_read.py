"""MCAP framing for reading: every byte we use is checked before a value is kept.

Two routes hand message bytes to the per-channel accumulators of ``_mcap_messages``:

* **indexed** (a footer, a summary whose CRC holds, chunk indexes): chunk by chunk, the message
  indexes giving every message's offset, numpy gathering the payloads (no Python step per message).
  A chunk's CRC over its decompressed records is checked (a CRC of 0 means "not computed", as the
  spec allows, and is skipped); every index entry must point at a message record of its channel with
  its log time; the per-channel totals must match the statistics.
* **sequential** (no summary, or ``lenient`` after damage): record by record from the magic, chunks
  decompressed and CRC-checked, the data section's CRC checked at DataEnd when written.

Damage is a ``ParseError`` naming the record and its byte offset, or with ``lenient``:

* a chunk whose CRC fails (or that does not decompress) is skipped whole: its CRC covers the whole
  chunk, so nothing says which of its messages are intact;
* a chunk cut by the end of the file (a writer that stopped) is decompressed as far as its bytes go
  (zstd to the last complete block, lz4 to the last complete block, uncompressed to the byte) and
  every complete message record in it is kept: a prefix of a correct stream is correct;
* after a record whose framing is broken, the file is scanned for the next chunk record whose
  header, decompression and CRC all hold, and reading resumes there;
* a message that does not decode is skipped and counted (``_Channel.undecodable``).

Everything skipped is reported with its byte offset (``McapContent.damage``).
"""

from __future__ import annotations

import io
import os
import struct
import zlib
from collections import deque
from collections.abc import Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any, BinaryIO

import numpy as np
from impactlog.parsers._mcap_messages import _KNOWN, FOXGLOVE, TopicMapping, _Channel, _short
from mcap.data_stream import ReadDataStream
from mcap.exceptions import EndOfFile
from mcap.records import Channel, ChunkIndex, Schema, Statistics

MAGIC = b"\x89MCAP0\r\n"
HEADER, FOOTER, SCHEMA, CHANNEL, MESSAGE, CHUNK, MESSAGE_INDEX, CHUNK_INDEX = 1, 2, 3, 4, 5, 6, 7, 8
STATISTICS, SUMMARY_OFFSET, DATA_END = 0x0B, 0x0E, 0x0F
_NAMES = {
    1: "header",
    2: "footer",
    3: "schema",
    4: "channel",
    5: "message",
    6: "chunk",
    7: "message index",
    8: "chunk index",
    9: "attachment",
    0x0A: "attachment index",
    0x0B: "statistics",
    0x0C: "metadata",
    0x0D: "metadata index",
    0x0E: "summary offset",
    0x0F: "data end",
}
_FOOTER_BYTES = 9 + 8 + 8 + 4
#: a chunk record's fixed header: opcode, record length, start and end time, uncompressed size, CRC
_CHUNK_FIXED = 9 + 8 + 8 + 8 + 4
_COMPRESSIONS = ("", "zstd", "lz4")
#: the fixed part of a message record after its prefix: channel, sequence, log and publish time
_MSG_FIXED = 2 + 4 + 8 + 8
_SCAN_BLOCK = 1 << 20


class McapDamage(Exception):
    """Damage found at ``offset`` (bytes from the start of the file)."""

    def __init__(self, what: str, offset: int) -> None:
        super().__init__(what)
        self.what = what
        self.offset = offset


@dataclass
class McapContent:
    """What the framing delivered: the channels we read, the ones we do not, and what was skipped."""

    channels: dict[int, _Channel] = field(default_factory=dict)
    unknown: dict[int, list[Any]] = field(default_factory=dict)
    damage: list[str] = field(default_factory=list)
    messages: int = 0
    indexed: bool = False


# --- records ---------------------------------------------------------------------------------------
class _Exact(ReadDataStream):
    """A ReadDataStream that refuses a short read (mcap's returns what is there)."""

    def read(self, length: int) -> bytes:
        data = super().read(length)
        if len(data) != length:
            raise EndOfFile()
        return data


def _parse(cls: Any, body: bytes | memoryview, op: int, offset: int) -> Any:
    """A record of type ``cls`` from its body, which it must fill exactly."""
    stream = _Exact(io.BytesIO(body))
    try:
        rec = cls.read(stream)
    except (EndOfFile, struct.error, UnicodeDecodeError, ValueError) as exc:
        raise McapDamage(f"malformed {_NAMES[op]} record at byte {offset} ({type(exc).__name__})", offset) from None
    if stream.count != len(body):
        raise McapDamage(
            f"malformed {_NAMES[op]} record at byte {offset} ({len(body) - stream.count} bytes left over)", offset
        )
    return rec


def _frames(data: bytes | memoryview, base: int, *, partial: bool) -> Iterator[tuple[int, int, memoryview]]:
    """(opcode, offset, body) of the records filling ``data`` (``base``: offset of ``data[0]``). With
    ``partial`` a record cut by the end of ``data`` ends the iteration; otherwise it is damage."""
    view = memoryview(data)
    pos, end = 0, len(view)
    while pos < end:
        if end - pos < 9:
            if partial:
                return
            raise McapDamage(f"a record header at byte {base + pos} is cut after {end - pos} bytes", base + pos)
        op, length = struct.unpack_from("<BQ", view, pos)
        if op == 0 or (op > DATA_END and op < 0x80):
            raise McapDamage(f"unknown record opcode 0x{op:02x} at byte {base + pos}", base + pos)
        if pos + 9 + length > end:
            if partial:
                return
            raise McapDamage(
                f"{_NAMES.get(op, 'user')} record at byte {base + pos} claims {length} bytes, only "
                f"{end - pos - 9} follow",
                base + pos,
            )
        yield op, base + pos, view[pos + 9 : pos + 9 + length]
        pos += 9 + length


@dataclass(frozen=True)
class _ChunkHead:
    usize: int
    crc: int
    compression: str
    payload_at: int  # offset of the compressed records in the record body
    payload_len: int


def _chunk_head(body: bytes | memoryview, offset: int) -> _ChunkHead:
    """The header of a chunk record body (``offset``: the record's byte offset)."""
    if len(body) < 8 + 8 + 8 + 4 + 4:
        raise McapDamage(f"chunk record at byte {offset} is cut inside its header", offset)
    usize, crc, clen = struct.unpack_from("<QII", body, 16)
    if clen > 4 or len(body) < 32 + clen + 8:
        raise McapDamage(f"chunk record at byte {offset} has a damaged header", offset)
    comp = bytes(body[32 : 32 + clen]).decode("ascii", errors="replace")
    if comp not in _COMPRESSIONS:
        raise McapDamage(f"chunk at byte {offset}: unknown compression '{comp}'", offset)
    (rlen,) = struct.unpack_from("<Q", body, 32 + clen)
    return _ChunkHead(usize, crc, comp, 32 + clen + 8, rlen)


def _decompress(head: _ChunkHead, payload: bytes | memoryview, offset: int, *, partial: bool) -> bytes:
    """The chunk's records; with ``partial`` (the file ends inside the chunk) as far as they decode."""
    import lz4.frame
    import zstandard

    try:
        if head.compression == "":
            return bytes(payload)
        if head.compression == "zstd":
            if partial:
                return zstandard.ZstdDecompressor().decompressobj().decompress(bytes(payload))
            return zstandard.ZstdDecompressor().decompress(payload, max_output_size=head.usize)
        if partial:
            return lz4.frame.LZ4FrameDecompressor().decompress(bytes(payload))
        return lz4.frame.decompress(bytes(payload))
    except (zstandard.ZstdError, RuntimeError, ValueError) as exc:
        raise McapDamage(f"chunk at byte {offset} does not decompress ({head.compression}: {exc})", offset) from None


def _chunk_records(body: bytes | memoryview, offset: int, *, cut: bool) -> tuple[bytes, bool]:
    """A chunk record's decompressed records, checked against its size and CRC, and whether they are
    complete. ``cut``: the file ends inside this record (its tail is missing)."""
    head = _chunk_head(body, offset)
    payload = memoryview(body)[head.payload_at : head.payload_at + head.payload_len]
    if not cut and len(payload) != head.payload_len:
        raise McapDamage(f"chunk at byte {offset}: its records run past the record's end", offset)
    if not cut and head.payload_at + head.payload_len != len(body):
        raise McapDamage(f"chunk at byte {offset}: its record length and records length disagree", offset)
    rec = _decompress(head, payload, offset, partial=cut)
    if len(rec) >= head.usize:
        rec = rec[: head.usize] if len(rec) > head.usize and cut else rec
        if len(rec) != head.usize:
            raise McapDamage(
                f"chunk at byte {offset} decompressed to {len(rec)} bytes, its header says {head.usize}", offset
            )
        if head.crc and zlib.crc32(rec) != head.crc:
            raise McapDamage(
                f"chunk at byte {offset}: CRC mismatch (stored {head.crc:08x}, computed {zlib.crc32(rec):08x})",
                offset,
            )
        return rec, True
    if not cut:
        raise McapDamage(
            f"chunk at byte {offset} decompressed to {len(rec)} bytes, its header says {head.usize}", offset
        )
    return rec, False


# --- which channels we read ------------------------------------------------------------------------
def _describe(schema: Any, channel: Any) -> str:
    """A message type as listed for unknown channels: name, plus the encodings when not ros2msg/cdr."""
    if schema is None:
        return f"schemaless {channel.message_encoding}"
    if schema.encoding in ("ros2msg", "jsonschema") and channel.message_encoding in ("cdr", "json"):
        return str(schema.name)
    return f"{schema.name} ({schema.encoding or 'no'} schema, {channel.message_encoding} messages)"


def _wanted(channel: Any, schema: Any, topics: TopicMapping) -> str:
    """'cdr' / 'json' for channels we read, '' for ignored ones, 'unknown' for unknown types."""
    if topics.topics.get(channel.topic) == "":
        return ""
    if (
        channel.message_encoding == "cdr"
        and schema is not None
        and schema.encoding == "ros2msg"
        and _short(schema.name) in _KNOWN
    ):
        return "cdr"
    if channel.message_encoding == "json" and schema is not None and schema.name in FOXGLOVE:
        return "json"
    return "unknown"


class _Reader:
    """One file: its size, reads at offsets, and the channels found so far."""

    def __init__(self, f: BinaryIO, source: str, topics: TopicMapping, lenient: bool) -> None:
        self.f = f
        f.seek(0, io.SEEK_END)
        self.size = f.tell()
        self.source = source
        self.topics = topics
        self.lenient = lenient
        self.out = McapContent()
        self.schemas: dict[int, Schema] = {}
        self.fixed_defs = False  # channels and schemas come from a verified summary
        self.pending: dict[int, tuple[list[int], list[bytes]]] = {}

    def at(self, offset: int, n: int) -> bytes:
        self.f.seek(offset)
        return self.f.read(n)

    def channel(self, ch: Channel, count: int | str = 0) -> None:
        """Register a channel (the first definition of an id wins)."""
        if ch.id in self.out.channels or ch.id in self.out.unknown:
            return
        schema = self.schemas.get(ch.schema_id)
        kind = _wanted(ch, schema, self.topics)
        if kind in ("cdr", "json") and schema is not None:
            self.out.channels[ch.id] = _Channel(
                ch.topic, schema.name, schema.data, kind, source=self.source, lenient=self.lenient
            )
        elif kind == "unknown":
            self.out.unknown[ch.id] = [ch.topic, _describe(schema, ch), count]

    def damaged(self, d: McapDamage, what_next: str) -> None:
        self.out.damage.append(f"{d.what}; {what_next}")

    # --- per message (sequential route) ---
    def message(self, body: memoryview, offset: int) -> None:
        if len(body) < _MSG_FIXED:
            raise McapDamage(f"malformed message record at byte {offset} (shorter than its fixed fields)", offset)
        cid, _seq, log_t = struct.unpack_from("<HIQ", body, 0)
        self.out.messages += 1
        if cid in self.out.channels:
            ts, ds = self.pending.setdefault(cid, ([], []))
            ts.append(log_t)
            ds.append(bytes(body[_MSG_FIXED:]))
        elif cid in self.out.unknown:
            if isinstance(self.out.unknown[cid][2], int):
                self.out.unknown[cid][2] += 1

    def flush(self) -> None:
        """Messages gathered one by one into the channels, one block per payload length."""
        for cid, (ts, ds) in self.pending.items():
            lens = np.fromiter((len(d) for d in ds), dtype=np.int64, count=len(ds))
            t = np.asarray(ts, dtype=np.int64)
            for length in np.unique(lens).tolist():
                sel = np.flatnonzero(lens == length)
                blob = b"".join(ds[i] for i in sel.tolist())
                self.out.channels[cid].add_block(np.frombuffer(blob, dtype=np.uint8).reshape(sel.size, length), t[sel])
        self.pending.clear()

    def define(self, op: int, body: memoryview, offset: int) -> None:
        """A schema or channel record (ignored when a verified summary already defined them all)."""
        rec = _parse(Schema if op == SCHEMA else Channel, body, op, offset)
        if self.fixed_defs:
            return
        if op == SCHEMA:
            self.schemas.setdefault(rec.id, rec)
        else:
            self.channel(rec)

    def chunk_content(self, rec: bytes, offset: int, *, complete: bool) -> None:
        """The records inside a chunk (all of them, or every complete one of a cut chunk)."""
        base = self.out.messages
        start = dict((k, len(v[0])) for k, v in self.pending.items())
        try:
            for op, _, body in _frames(rec, 0, partial=not complete):
                if op == MESSAGE:
                    self.message(body, offset)
                elif op in (SCHEMA, CHANNEL):
                    self.define(op, body, offset)
        except McapDamage as d:  # inside a chunk whose CRC held (or had none): the chunk is dropped whole
            self.out.messages = base
            for k, v in self.pending.items():
                del v[0][start.get(k, 0) :], v[1][start.get(k, 0) :]
            raise McapDamage(f"chunk at byte {offset}: {d.what} (offset in the decompressed records)", offset) from None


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
def _gather_u64(buf: np.ndarray, at: np.ndarray) -> np.ndarray:
    return buf[at[:, None] + np.arange(8)].copy().view("<u8").ravel()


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
        rec_len = _gather_u64(buf, offs + 1)
        chan = buf[offs + 9] | (buf[offs + 10].astype(np.uint16) << 8)
        log_t = _gather_u64(buf, offs + 9 + 2 + 4)
        ok = (
            (buf[offs] == MESSAGE)
            & (chan == cid)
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


def _load_chunk(r: _Reader, ci: ChunkIndex) -> tuple[bytes, bytes] | McapDamage:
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
        rec, _ = _chunk_records(memoryview(raw)[9:], ci.chunk_start_offset, cut=False)
        return rec, os.pread(fd, ci.message_index_length, ci.chunk_start_offset + ci.chunk_length)
    except McapDamage as d:
        return d


def _prefetched(r: _Reader, cis: list[ChunkIndex], depth: int = 2) -> Iterator[tuple[bytes, bytes] | McapDamage]:
    """``_load_chunk`` of every chunk index, in order, the next ``depth`` loading while one is used."""
    with ThreadPoolExecutor(depth, thread_name_prefix="mcap-read") as pool:
        pending: deque[Future[tuple[bytes, bytes] | McapDamage]] = deque()
        for ci in cis:
            if len(pending) > depth:
                yield pending.popleft().result()
            pending.append(pool.submit(_load_chunk, r, ci))
        while pending:
            yield pending.popleft().result()


def _read_indexed(r: _Reader, s: _Summary) -> None:
    """Chunk by chunk, through the message indexes; a damaged chunk is an error, or (lenient) read
    record by record on its own (``_recover_chunk``)."""
    r.schemas = dict(s.schemas)
    r.fixed_defs = True
    counts = s.statistics.channel_message_counts if s.statistics else {}
    for ch in s.channels.values():
        r.channel(ch, counts.get(ch.id, "?"))
    chans = r.out.channels
    damaged = False
    todo = [
        (ci, [c for c in ci.message_index_offsets if c in chans])
        for ci in sorted(s.chunk_indexes, key=lambda c: c.chunk_start_offset)
    ]
    todo = [(ci, ids) for ci, ids in todo if ids]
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
    if damaged or not s.statistics:
        return
    for cid, ch in chans.items():
        want = counts.get(cid)
        if want is not None and want != ch.count:
            damage = McapDamage(
                f"the statistics count {want} messages on {ch.topic}, the chunk indexes {ch.count} (a damaged index)",
                0,
            )
            if not r.lenient:
                raise damage
            r.damaged(damage, "the messages the indexes give were kept")


def _recover_chunk(r: _Reader, offset: int, d: McapDamage) -> None:
    """Lenient: one damaged chunk read on its own, record by record (a cut chunk as far as it goes)."""
    head = r.at(offset, 9)
    if len(head) == 9 and head[0] == CHUNK:
        (length,) = struct.unpack("<Q", head[1:])
        body = r.at(offset + 9, min(length, r.size - offset - 9))
        try:
            rec, complete = _chunk_records(body, offset, cut=len(body) < length)
            r.chunk_content(rec, offset, complete=complete)
        except McapDamage as d2:
            r.damaged(d2, "its messages were skipped")
            return
        if complete:  # the chunk itself was sound (e.g. a damaged message index): read without the index
            r.damaged(d, "the chunk was read record by record")
        else:
            r.damaged(d, f"the messages in its first {len(rec)} decompressed bytes were kept")
        return
    r.damaged(d, "its messages were skipped")


# --- the sequential route ----------------------------------------------------------------------------
def _next_chunk(r: _Reader, start: int) -> int | None:
    """Offset of the next chunk record at or after ``start`` whose header, decompression and CRC hold."""
    pos = start
    while pos < r.size - _CHUNK_FIXED:
        block = r.at(pos, _SCAN_BLOCK + 64)
        i = block.find(bytes([CHUNK]))
        while 0 <= i < _SCAN_BLOCK:
            cand = pos + i
            hdr = block[i : i + 64] if i + 64 <= len(block) else r.at(cand, 64)
            if len(hdr) >= _CHUNK_FIXED + 4:
                (length,) = struct.unpack_from("<Q", hdr, 1)
                (clen,) = struct.unpack_from("<I", hdr, _CHUNK_FIXED)
                if clen in (0, 3, 4) and cand + 9 + length <= r.size and length >= 8 + 8 + 8 + 4 + 4 + clen + 8:
                    try:
                        rec, _ = _chunk_records(r.at(cand + 9, length), cand, cut=False)
                        list(_frames(rec, 0, partial=False))
                    except McapDamage:
                        pass
                    else:
                        return cand
            i = block.find(bytes([CHUNK]), i + 1)
        pos += _SCAN_BLOCK
    return None


def _read_sequential(r: _Reader) -> None:
    """Record by record from the magic to the footer."""
    pos = len(MAGIC)
    crc = zlib.crc32(MAGIC)
    clean = True  # no damage so far: the running data-section CRC means something
    while True:
        try:
            if pos >= r.size:
                raise McapDamage(
                    f"the file ends at byte {r.size}, after a complete record but before the footer (truncated)",
                    r.size,
                )
            hdr = r.at(pos, 9)
            if len(hdr) < 9:
                raise McapDamage(
                    f"the file ends at byte {r.size} inside a record header at byte {pos} (truncated)", pos
                )
            op, length = struct.unpack("<BQ", hdr)
            name = _NAMES.get(op, "user")
            if pos == len(MAGIC) and op != HEADER:
                raise McapDamage(f"expected the header record at byte {pos}, found opcode 0x{op:02x}", pos)
            if op == 0 or (DATA_END < op < 0x80):
                raise McapDamage(f"unknown record opcode 0x{op:02x} at byte {pos}", pos)
            if op == HEADER and pos != len(MAGIC):
                raise McapDamage(f"a second header record at byte {pos}", pos)
            if pos + 9 + length > r.size:
                cut = McapDamage(
                    f"{name} record at byte {pos} claims {length} bytes, the file ends {r.size - pos - 9} bytes "
                    "into it (truncated)",
                    pos,
                )
                if op == CHUNK and r.lenient:
                    _recover_chunk(r, pos, cut)
                    nxt = _next_chunk(r, pos + 1)  # a damaged length, not an end: chunks may follow
                    if nxt is None:
                        return
                    r.out.damage.append(f"reading resumed at the next intact chunk, byte {nxt}")
                    pos, clean = nxt, False
                    continue
                raise cut
            body = memoryview(r.at(pos + 9, length))
            if op in (SCHEMA, CHANNEL):
                r.define(op, body, pos)
            elif op == MESSAGE:
                r.message(body, pos)
            elif op == CHUNK:
                rec, _ = _chunk_records(body, pos, cut=False)
                r.chunk_content(rec, pos, complete=True)
            elif op == HEADER:
                _parse(_HeaderRec, body, op, pos)
            elif op == DATA_END:
                (stored,) = struct.unpack_from("<I", body, 0) if len(body) >= 4 else (0,)
                if stored and clean and stored != crc:
                    raise McapDamage(
                        f"data section CRC mismatch at byte {pos} (stored {stored:08x}, computed {crc:08x})", pos
                    )
            elif op == FOOTER:
                if r.at(pos + 9 + length, len(MAGIC)) != MAGIC:
                    raise McapDamage(f"no closing magic after the footer at byte {pos}", pos)
                return
            if clean:
                crc = zlib.crc32(body, zlib.crc32(hdr, crc))
            pos += 9 + length
        except McapDamage as d:
            if not r.lenient:
                raise
            if pos >= r.size or len(r.at(pos, 9)) < 9:
                r.damaged(d, "nothing follows")
                return
            nxt = _next_chunk(r, pos + 1)
            r.damaged(
                d, f"reading resumed at the next intact chunk, byte {nxt}" if nxt else "nothing after it was read"
            )
            if nxt is None:
                return
            pos, clean = nxt, False


class _HeaderRec:
    """The header record: two strings (profile, library), checked for framing only."""

    @staticmethod
    def read(stream: ReadDataStream) -> tuple[str, str]:
        return stream.read_prefixed_string(), stream.read_prefixed_string()


# --- entry point ---------------------------------------------------------------------------------------
def read_channels(f: BinaryIO, source: str, topics: TopicMapping, *, lenient: bool) -> McapContent:
    """Every wanted channel's messages of an open MCAP file.

    Raises:
        McapDamage: not an MCAP, only the magic, or (not lenient) any damage, with its byte offset.
    """
    r = _Reader(f, source, topics, lenient)
    magic = r.at(0, len(MAGIC))
    if magic != MAGIC:
        if len(magic) < len(MAGIC) and MAGIC.startswith(magic):
            raise McapDamage(f"the file ends at byte {len(magic)}, inside the MCAP magic", 0)
        raise McapDamage(
            f"not an MCAP file: expected the magic 89 4d 43 41 50 30 0d 0a at byte 0, found {magic.hex(' ')}", 0
        )
    if r.size == len(MAGIC):
        raise McapDamage("the file holds only the MCAP magic (no header record at byte 8)", len(MAGIC))
    summary = None
    try:
        foot = _footer(r)
        if foot is not None and foot[0]:
            summary = _summary(r, foot[0], foot[1] or foot[2])
    except McapDamage as d:
        if not lenient:
            raise
        r.damaged(d, "the summary was not used; the file was read record by record")
    if summary is not None and summary.chunk_indexes:
        r.out.indexed = True
        _read_indexed(r, summary)
        return r.out
    if summary is not None:  # a summary without chunk indexes: its definitions still hold
        r.schemas = dict(summary.schemas)
        for ch in summary.channels.values():
            r.channel(ch)
        r.fixed_defs = bool(summary.channels)
    _read_sequential(r)
    r.flush()
    return r.out
