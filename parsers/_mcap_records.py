"""MCAP records for reading (``_mcap_read``'s framing): the opcodes, one record parsed and checked, the
records filling a buffer, a chunk's header and decompression, which channels are read, and the file
cursor (:class:`_Reader`) both routes share, with the recovery of a damaged chunk record by record.
"""

from __future__ import annotations

import io
import struct
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any, BinaryIO

import lz4.frame
import numpy as np
import zstandard
from impactlog.parsers._mcap_messages import _KNOWN, FOXGLOVE, TopicMapping, _Channel, _short
from mcap.data_stream import ReadDataStream
from mcap.exceptions import EndOfFile
from mcap.records import Channel, Schema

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


def _chunk_records(body: bytes | memoryview, offset: int, *, cut: bool, crc: bool = True) -> tuple[bytes, bool]:
    """A chunk record's decompressed records, checked against its size and CRC, and whether they are
    complete. ``cut``: the file ends inside this record (its tail is missing). ``crc=False``: the CRC is
    not computed (a chunk this read already checked)."""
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
        if crc and head.crc and zlib.crc32(rec) != head.crc:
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
