"""MCAP framing for reading: the summary, chunks and message indexes of a file, or its records one by
one, handed to the per-channel accumulators of ``_mcap_messages``."""

from __future__ import annotations

import struct
from pathlib import Path
from typing import Any

import numpy as np
from impactlog.parsers._mcap_messages import _KNOWN, FOXGLOVE, TopicMapping, _Channel, _short
from mcap.stream_reader import StreamReader

from impactlog.errors import ParseError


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


def _read_indexed(
    f: Any, summary: Any, channels: dict[int, _Channel], unknown: dict[int, list[Any]], topics: TopicMapping
) -> None:
    """Chunk by chunk, with the message indexes giving every message's offset: no per-message Python
    except for messages of irregular layout."""
    import lz4.frame
    import zstandard

    dctx = zstandard.ZstdDecompressor()
    counts = summary.statistics.channel_message_counts if summary.statistics else {}
    for cid, ch in summary.channels.items():
        schema = summary.schemas.get(ch.schema_id)
        kind = _wanted(ch, schema, topics)
        if kind in ("cdr", "json"):
            channels[cid] = _Channel(ch.topic, schema.name, schema.data, kind)
        elif kind == "unknown":
            unknown[cid] = [
                ch.topic,
                _describe(schema, ch),
                counts.get(cid, "?"),
            ]
    for ci_num, ci in enumerate(sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)):
        ids = [c for c in ci.message_index_offsets if c in channels]
        if not ids:
            continue
        f.seek(ci.chunk_start_offset)
        raw = f.read(ci.chunk_length)
        if len(raw) != ci.chunk_length or raw[0] != 0x06:
            raise ParseError(f"chunk {ci_num} at byte {ci.chunk_start_offset} is truncated or not a chunk record")
        pos = 9 + 8 + 8
        usize, _crc = struct.unpack_from("<QI", raw, pos)
        pos += 12
        (clen,) = struct.unpack_from("<I", raw, pos)
        compression = raw[pos + 4 : pos + 4 + clen].decode()
        pos += 4 + clen
        (rlen,) = struct.unpack_from("<Q", raw, pos)
        payload = raw[pos + 8 : pos + 8 + rlen]
        if compression == "zstd":
            rec = dctx.decompress(payload, max_output_size=usize)
        elif compression == "lz4":
            rec = lz4.frame.decompress(payload)
        elif compression == "":
            rec = payload
        else:
            raise ParseError(f"chunk {ci_num}: unsupported compression '{compression}'")
        if len(rec) != usize:
            raise ParseError(
                f"chunk {ci_num} at byte {ci.chunk_start_offset}: decompressed to {len(rec)} bytes, "
                f"the index says {usize}"
            )
        buf = np.frombuffer(rec, dtype=np.uint8)
        f.seek(ci.chunk_start_offset + ci.chunk_length)
        mi = f.read(ci.message_index_length)
        for cid in ids:
            off = ci.message_index_offsets[cid] - (ci.chunk_start_offset + ci.chunk_length)
            if mi[off] != 0x07:
                raise ParseError(f"chunk {ci_num}: message index of channel {cid} is damaged")
            (nbytes,) = struct.unpack_from("<I", mi, off + 9 + 2)
            pairs = np.frombuffer(mi, dtype="<u8", count=nbytes // 8, offset=off + 15).reshape(-1, 2)
            _take_messages(buf, pairs[:, 1].astype(np.int64), channels[cid], ci_num)


def _gather_u64(buf: np.ndarray, at: np.ndarray) -> np.ndarray:
    return buf[at[:, None] + np.arange(8)].copy().view("<u8").ravel()


def _take_messages(buf: np.ndarray, offs: np.ndarray, ch: _Channel, ci_num: int) -> None:
    if offs.size == 0:
        return
    if np.any(offs + 31 > buf.size) or np.any(buf[offs] != 0x05):
        raise ParseError(f"chunk {ci_num}: a message index points outside the chunk's messages (topic {ch.topic})")
    rec_len = _gather_u64(buf, offs + 1).astype(np.int64)
    log_t = _gather_u64(buf, offs + 9 + 2 + 4).astype(np.int64)
    data_len = rec_len - 22
    start = offs + 31
    if np.any(start + data_len > buf.size):
        raise ParseError(f"chunk {ci_num}: a message of topic {ch.topic} runs past the chunk end")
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


def _read_stream(
    f: Any,
    channels: dict[int, _Channel],
    unknown: dict[int, list[Any]],
    topics: TopicMapping,
    *,
    lenient: bool,
    path: Path,
) -> tuple[int, str | None]:
    """Record by record (files without an index, or damaged ones): every message up to the damage."""
    from mcap.records import Channel as ChannelRec
    from mcap.records import Message
    from mcap.records import Schema as SchemaRec

    schemas: dict[int, Any] = {}
    data: dict[int, tuple[list[int], list[bytes]]] = {}
    n = 0
    err: str | None = None
    try:
        for rec in StreamReader(f, skip_magic=False).records:
            if isinstance(rec, SchemaRec):
                schemas[rec.id] = rec
            elif isinstance(rec, ChannelRec):
                if rec.id in channels or rec.id in unknown:
                    continue
                schema = schemas.get(rec.schema_id)
                kind = _wanted(rec, schema, topics)
                if kind in ("cdr", "json") and schema is not None:
                    channels[rec.id] = _Channel(rec.topic, schema.name, schema.data, kind)
                elif kind == "unknown":
                    unknown[rec.id] = [rec.topic, _describe(schema, rec), 0]
            elif isinstance(rec, Message):
                n += 1
                if rec.channel_id in channels:
                    ts, ds = data.setdefault(rec.channel_id, ([], []))
                    ts.append(rec.log_time)
                    ds.append(rec.data)
                elif rec.channel_id in unknown:
                    unknown[rec.channel_id][2] += 1
    except Exception as exc:  # noqa: BLE001 - damaged stream: keep what came before
        if not lenient:
            raise ParseError(
                f"truncated or corrupt MCAP after {n} messages ({type(exc).__name__}: {exc}); --lenient "
                f"recovers the messages before the damage: {path}"
            ) from exc
        err = f"{type(exc).__name__}: {exc}"
    for cid, (ts, ds) in data.items():
        lens = np.fromiter((len(d) for d in ds), dtype=np.int64, count=len(ds))
        t = np.asarray(ts, dtype=np.int64)
        for length in np.unique(lens).tolist():
            sel = np.flatnonzero(lens == length)
            blob = b"".join(ds[i] for i in sel.tolist())
            channels[cid].add_block(np.frombuffer(blob, dtype=np.uint8).reshape(sel.size, length), t[sel])
    return n, err
