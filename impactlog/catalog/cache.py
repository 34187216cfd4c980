"""Whether a source changed since the last build: file size and modification time, then content hash.

A source's fingerprint is, for each of its files, ``(path, size, mtime_ns, sha256)``. A rebuild
compares size and mtime first (no reading); a file whose size or time moved is hashed, and only a
different hash makes the source be converted and analysed again (a file touched or copied with its
content unchanged is not redone; its new time is remembered). The cache holds one JSON record per
source in ``CATALOG/cache/<id>.json``: the fingerprint and the rows it gave (or its error).
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from impactlog.errors import CatalogError

CACHE_DIR = "cache"
CACHE_VERSION = 1
_CHUNK = 1 << 20


@dataclass(frozen=True)
class FileStamp:
    """One file of a source: path, size [bytes], modification time [ns] and SHA-256 ("" until hashed)."""

    path: str
    size: int
    mtime_ns: int
    sha256: str = ""


def stat_files(files: Sequence[str]) -> tuple[FileStamp, ...]:
    """Size and time of each file, without reading it (a missing file: size -1)."""
    out = []
    for f in files:
        try:
            st = os.stat(f)
        except OSError:
            out.append(FileStamp(f, -1, -1))
            continue
        out.append(FileStamp(f, st.st_size, st.st_mtime_ns))
    return tuple(out)


def sha256_file(path: str) -> str:
    """The SHA-256 of a file's content (hex)."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        while chunk := fh.read(_CHUNK):
            h.update(chunk)
    return h.hexdigest()


def hashed(stamps: Sequence[FileStamp]) -> tuple[FileStamp, ...]:
    """The stamps with their content hashes."""
    return tuple(FileStamp(s.path, s.size, s.mtime_ns, sha256_file(s.path) if s.size >= 0 else "") for s in stamps)


def same_stat(a: Sequence[FileStamp], b: Sequence[FileStamp]) -> bool:
    """Same files, sizes and times (the cheap check)."""
    return [(s.path, s.size, s.mtime_ns) for s in a] == [(s.path, s.size, s.mtime_ns) for s in b]


def same_content(a: Sequence[FileStamp], b: Sequence[FileStamp]) -> bool:
    """Same files, sizes and hashes (times may differ)."""
    return [(s.path, s.size, s.sha256) for s in a] == [(s.path, s.size, s.sha256) for s in b]


def stamps_to_json(stamps: Sequence[FileStamp]) -> list[list[Any]]:
    return [[s.path, s.size, s.mtime_ns, s.sha256] for s in stamps]


def stamps_from_json(data: Sequence[Sequence[Any]]) -> tuple[FileStamp, ...]:
    return tuple(FileStamp(str(p), int(n), int(t), str(h)) for p, n, t, h in data)


def cache_path(catalog: Path, source_id: str) -> Path:
    return catalog / CACHE_DIR / f"{source_id}.json"


def load_record(catalog: Path, source_id: str) -> dict[str, Any] | None:
    """The cached record of a source, or None (never built, another cache version, or unreadable:
    then the source is simply redone)."""
    p = cache_path(catalog, source_id)
    try:
        rec = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(rec, dict) or rec.get("cache_version") != CACHE_VERSION:
        return None
    return rec


def save_record(catalog: Path, source_id: str, record: dict[str, Any]) -> None:
    """Write a source's record atomically (a temporary name, then rename)."""
    p = cache_path(catalog, source_id)
    tmp = p.with_name(p.name + ".tmp")
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
        tmp.write_text(json.dumps({**record, "cache_version": CACHE_VERSION}, allow_nan=False), encoding="utf-8")
        os.replace(tmp, p)
    except (OSError, ValueError) as exc:
        tmp.unlink(missing_ok=True)
        raise CatalogError(f"cannot write the catalog cache ({exc}): {p}") from exc
