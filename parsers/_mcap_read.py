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

import struct
import zlib
from typing import BinaryIO

from impactlog.parsers._mcap_indexed import (
    _footer,
    _read_indexed,
    _Summary,
    _summary,
)
from impactlog.parsers._mcap_messages import TopicMapping
from impactlog.parsers._mcap_records import (
    _CHUNK_FIXED,
    _NAMES,
    _SCAN_BLOCK,
    CHANNEL,
    CHUNK,
    DATA_END,
    FOOTER,
    HEADER,
    MAGIC,
    MESSAGE,
    SCHEMA,
    McapContent,
    McapDamage,
    _chunk_records,
    _frames,
    _parse,
    _Reader,
    _recover_chunk,
)
from mcap.data_stream import ReadDataStream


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
    check_magic(r)
    summary = None
    try:
        summary = read_summary(r)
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


def check_magic(r: _Reader) -> None:
    """The file starts with the MCAP magic and holds more (``McapDamage`` else)."""
    magic = r.at(0, len(MAGIC))
    if magic != MAGIC:
        if len(magic) < len(MAGIC) and MAGIC.startswith(magic):
            raise McapDamage(f"the file ends at byte {len(magic)}, inside the MCAP magic", 0)
        raise McapDamage(
            f"not an MCAP file: expected the magic 89 4d 43 41 50 30 0d 0a at byte 0, found {magic.hex(' ')}", 0
        )
    if r.size == len(MAGIC):
        raise McapDamage("the file holds only the MCAP magic (no header record at byte 8)", len(MAGIC))


def read_summary(r: _Reader) -> _Summary | None:
    """The summary section, its CRC checked; None when the file has no footer (truncated) or no summary.

    Raises:
        McapDamage: a footer or summary that is there but damaged.
    """
    foot = _footer(r)
    if foot is not None and foot[0]:
        return _summary(r, foot[0], foot[1] or foot[2])
    return None
