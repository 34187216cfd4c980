"""ROS 2 CDR without ROS: message definitions, byte layouts, column-wise decoding, template encoding.

A ROS 2 message whose strings and sequence lengths do not change from one message to the next (a
JointState with the same joint names, a WrenchStamped with the same frame_id) has the same byte
layout every time. ``layout`` walks one message and records where every number lies; ``Layout.decode``
then checks the structural bytes (strings, lengths, padding) of a whole (k, L) block of messages against
that template with numpy and reads every numeric field as a column (a strided view on the bytes). Rows
that differ get their own layout (or the caller falls back to mcap_ros2's decoder).
"""

from __future__ import annotations

import re
import struct
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

PRIMITIVES: dict[str, tuple[str, int]] = {
    "bool": ("u1", 1),
    "byte": ("u1", 1),
    "char": ("u1", 1),
    "int8": ("i1", 1),
    "uint8": ("u1", 1),
    "int16": ("i2", 2),
    "uint16": ("u2", 2),
    "int32": ("i4", 4),
    "uint32": ("u4", 4),
    "int64": ("i8", 8),
    "uint64": ("u8", 8),
    "float32": ("f4", 4),
    "float64": ("f8", 8),
}
BUILTIN_DEFS = {
    "builtin_interfaces/Time": "int32 sec\nuint32 nanosec\n",
    "builtin_interfaces/Duration": "int32 sec\nuint32 nanosec\n",
}


class CdrError(ValueError):
    """A schema or a CDR payload that cannot be walked (the caller reports it with file and record)."""


@dataclass(frozen=True)
class FieldDef:
    """One field of a message definition: ``type name``; ``array`` is None, -1 (unbounded/bounded
    sequence) or the fixed length."""

    type: str
    name: str
    array: int | None = None


def _norm(name: str) -> str:
    parts = name.split("/")
    return f"{parts[0]}/{parts[-1]}" if len(parts) >= 2 else name


def parse_schema(name: str, text: str) -> dict[str, list[FieldDef]]:
    """Parse a concatenated ``ros2msg`` schema (top type, then ``===`` / ``MSG: pkg/Type`` sections)."""
    defs: dict[str, list[FieldDef]] = {}
    raw = {_norm(k): v for k, v in BUILTIN_DEFS.items()}
    current = _norm(name)
    for section in re.split(r"^={3,}\s*$", text, flags=re.MULTILINE):
        m = re.search(r"^MSG:\s*(\S+)\s*$", section, flags=re.MULTILINE)
        if m:
            current = _norm(m.group(1))
            section = section[: m.start()] + section[m.end() :]
        raw[current] = section
    for tname, body in raw.items():
        pkg = tname.split("/")[0]
        fields = []
        for line in body.splitlines():
            line = line.split("#", 1)[0].strip()
            if not line:
                continue
            toks = line.split()
            if len(toks) < 2:
                raise CdrError(f"cannot parse field line '{line}' in {tname}")
            ftype, fname = toks[0], toks[1]
            if "=" in fname or (len(toks) > 2 and toks[2].startswith("=")):
                continue  # a constant
            array = None
            am = re.match(r"^(.*?)\[(<=)?(\d*)\]$", ftype)
            if am:
                ftype = am.group(1)
                array = int(am.group(3)) if am.group(3) and not am.group(2) else -1
            ftype = re.sub(r"<=\d+$", "", ftype)  # bounded string
            if ftype not in PRIMITIVES and ftype not in ("string", "wstring"):
                if "/" in ftype:
                    ftype = _norm(ftype)
                elif ftype == "Header":
                    ftype = "std_msgs/Header"
                else:
                    ftype = f"{pkg}/{ftype}"
            fields.append(FieldDef(ftype, fname, array))
        defs[tname] = fields
    return defs


@dataclass
class Layout:
    """Where every field of one message lies.

    Args:
        size: payload length [bytes] (with the 4-byte encapsulation header).
        numeric: path -> (offset, numpy dtype string, count) of every number and number array.
        strings: path -> value of every string (constant for messages of this layout).
        counts: path -> length of every sequence.
        structural: (start, end) byte ranges that must equal the template's for a message to share
            this layout (strings, lengths, padding, the encapsulation header).
        template: the bytes of the message the layout was taken from.
    """

    size: int
    numeric: dict[str, tuple[int, str, int]] = field(default_factory=dict)
    strings: dict[str, str] = field(default_factory=dict)
    counts: dict[str, int] = field(default_factory=dict)
    structural: list[tuple[int, int]] = field(default_factory=list)
    template: bytes = b""

    def matches(self, mat: np.ndarray) -> np.ndarray:
        """Bool (k,): rows of the (k, size) uint8 block whose structural bytes equal the template's."""
        ok = np.ones(mat.shape[0], dtype=bool)
        tmpl = np.frombuffer(self.template, dtype=np.uint8)
        for a, b in self.structural:
            if b - a == 1:
                ok &= mat[:, a] == tmpl[a]
            else:
                ok &= (mat[:, a:b] == tmpl[a:b]).all(axis=1)
        return ok

    def column(self, mat: np.ndarray, path: str) -> np.ndarray:
        """The field ``path`` of every row as a (k, count) array (a copy, native float64 or int)."""
        off, dt, count = self.numeric[path]
        size = np.dtype(dt).itemsize
        block = np.ascontiguousarray(mat[:, off : off + size * count])
        return block.view(dt).reshape(mat.shape[0], count)


class _Walker:
    def __init__(self, defs: Mapping[str, list[FieldDef]], data: bytes) -> None:
        if len(data) < 4:
            raise CdrError(f"CDR payload of {len(data)} bytes is shorter than its 4-byte header")
        self.defs = defs
        self.data = data
        self.le = data[1] & 1 == 1
        self.e = "<" if self.le else ">"
        self.pos = 4
        self.layout = Layout(size=len(data), template=bytes(data))
        self._numeric_ranges: list[tuple[int, int]] = []

    def align(self, n: int) -> None:
        self.pos += (-(self.pos - 4)) % n

    def u32(self) -> int:
        self.align(4)
        if self.pos + 4 > len(self.data):
            raise CdrError(f"payload ends at byte {len(self.data)} inside a length field at byte {self.pos}")
        (v,) = struct.unpack_from(self.e + "I", self.data, self.pos)
        self.pos += 4
        return int(v)

    def string(self, path: str) -> None:
        n = self.u32()
        if self.pos + n > len(self.data):
            raise CdrError(f"string '{path}' of {n} bytes runs past the payload end ({len(self.data)} bytes)")
        raw = self.data[self.pos : self.pos + n]
        self.layout.strings[path] = raw[:-1].decode("utf-8", errors="replace") if n else ""
        self.pos += n

    def prim(self, ftype: str, path: str, count: int) -> None:
        dt, size = PRIMITIVES[ftype]
        if count == 0:
            self.layout.numeric[path] = (self.pos, self.e + dt, 0)
            return
        self.align(size)
        end = self.pos + size * count
        if end > len(self.data):
            raise CdrError(f"field '{path}' ({count} x {ftype}) runs past the payload end ({len(self.data)} bytes)")
        self.layout.numeric[path] = (self.pos, self.e + dt, count)
        self._numeric_ranges.append((self.pos, end))
        self.pos = end

    def message(self, tname: str, prefix: str) -> None:
        try:
            fields = self.defs[tname]
        except KeyError:
            raise CdrError(f"the schema has no definition of '{tname}'") from None
        if not fields:
            self.pos += 1  # ROS 2 adds a uint8 to empty messages
        for f in fields:
            path = f"{prefix}{f.name}"
            n = None
            if f.array is not None:
                n = f.array if f.array >= 0 else self.u32()
                if f.array < 0:
                    self.layout.counts[path] = n
            if f.type in PRIMITIVES:
                self.prim(f.type, path, 1 if n is None else n)
            elif f.type == "string":
                if n is None:
                    self.string(path)
                else:
                    for i in range(n):
                        self.string(f"{path}.{i}")
            elif f.type == "wstring":
                raise CdrError(f"wstring field '{path}' is not supported by the column-wise decoder")
            elif n is None:
                self.message(f.type, path + ".")
            else:
                for i in range(n):
                    self.message(f.type, f"{path}.{i}.")

    def finish(self) -> Layout:
        numeric = sorted(self._numeric_ranges)
        structural: list[tuple[int, int]] = []
        cur = 0
        for a, b in numeric:
            if a > cur:
                structural.append((cur, a))
            cur = max(cur, b)
        if cur < len(self.data):
            structural.append((cur, len(self.data)))
        self.layout.structural = structural
        return self.layout


def layout(defs: Mapping[str, list[FieldDef]], type_name: str, data: bytes) -> Layout:
    """Walk one CDR message of ``type_name`` and return its layout.

    Raises:
        CdrError: the payload does not fit the definition (truncated, wrong type).
    """
    w = _Walker(defs, data)
    w.message(_norm(type_name), "")
    if w.pos > len(data):
        raise CdrError(f"payload of {len(data)} bytes is shorter than the definition needs ({w.pos})")
    return w.finish()


def encode(defs: Mapping[str, list[FieldDef]], type_name: str, value: Mapping[str, Any]) -> bytes:
    """Little-endian CDR bytes of one message given as nested dicts (missing fields: zero / empty)."""
    out = bytearray(b"\x00\x01\x00\x00")

    def align(n: int) -> None:
        out.extend(b"\x00" * ((-(len(out) - 4)) % n))

    def put(ftype: str, v: Any) -> None:
        dt, size = PRIMITIVES[ftype]
        align(size)
        out.extend(np.array(v, dtype="<" + dt).tobytes())

    def put_string(s: str) -> None:
        b = s.encode() + b"\x00"
        align(4)
        out.extend(struct.pack("<I", len(b)))
        out.extend(b)

    def msg(tname: str, val: Mapping[str, Any]) -> None:
        fields = defs[tname]
        if not fields:
            out.append(0)
        for f in fields:
            v = val.get(f.name) if isinstance(val, Mapping) else None
            if f.array is not None:
                items = list(v) if v is not None else ([None] * f.array if f.array >= 0 else [])
                if f.array < 0:
                    align(4)
                    out.extend(struct.pack("<I", len(items)))
                if f.type in PRIMITIVES:
                    if items:
                        put(f.type, [0 if x is None else x for x in items])
                elif f.type == "string":
                    for s in items:
                        put_string(s or "")
                else:
                    for s in items:
                        msg(f.type, s or {})
            elif f.type in PRIMITIVES:
                put(f.type, 0 if v is None else v)
            elif f.type == "string":
                put_string(v or "")
            else:
                msg(f.type, v or {})

    msg(_norm(type_name), value)
    return bytes(out)
