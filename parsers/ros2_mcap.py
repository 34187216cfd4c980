"""ROS 2 MCAP bags (formats.md §5): read and write without a ROS install.

Reading is column-wise: the chunk and message indexes of the file give every message's offset, the
messages of one channel with one byte layout form a (k, L) uint8 block, and every numeric field is
read from it with numpy (see ``_cdr``). Messages whose layout cannot be walked fall back to
mcap_ros2's decoder. Read: ``sensor_msgs/JointState`` (by joint name, any order, partial messages),
``geometry_msgs/WrenchStamped``, ``sensor_msgs/Imu``, ``tf2_msgs/TFMessage`` (base pose),
``geometry_msgs/PointStamped`` and ``PoseStamped``, and JSON channels with the Foxglove schemas
``foxglove.FrameTransform(s)``, ``foxglove.PoseInFrame``, ``foxglove.Point3InFrame``,
``foxglove.JointStates``. Other message types are listed in the trial's notes, not silently ignored.

Topic mapping (a dict or a TOML file)::

    base_frame = "WAIST"            # child frame of the base pose in TF / FrameTransform
    [topics]
    "/joint_states" = "q"           # JointState: "q" (-> q dq tau) or "q_ref" (-> q_ref dq_ref tau_ref)
    "/ft/right_ankle" = "rfsensor"  # WrenchStamped: the sensor -> wrench/rfsensor
    "/imu" = "gsensor"              # Imu: the sensor -> imu/gsensor/acc, .../gyro, .../orientation
    "/zmp" = "zmp"                  # PointStamped / Point3InFrame / PoseStamped: the signal name
    "/camera/debug" = ""            # "" ignores a topic
"""

from __future__ import annotations

import io
import json
import os
import struct
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from impactlog.parsers._cdr import CdrError, FieldDef, Layout, encode, layout, parse_schema
from impactlog.parsers._common import NS_PER_S, AtomicOutput, JointNaming, read_mapping, warn

from impactlog import names
from impactlog.errors import FormatError, ParseError
from impactlog.store import Signal, Trial

try:
    from mcap.reader import make_reader
    from mcap.stream_reader import StreamReader
except ImportError as exc:  # soft dependency: the registry reports the pip line
    raise ImportError(
        "mcap is needed for MCAP files: pip install 'mcap>=1.2,<2' 'mcap-ros2-support>=0.5,<0.7'", name="mcap"
    ) from exc

SEP = "=" * 80 + "\n"
_HEADER = "MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n"
_TIME = "MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n"
_VEC3 = "MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n"
_QUAT = "MSG: geometry_msgs/Quaternion\nfloat64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"
_POINT = "MSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n"
JOINT_STATE = "sensor_msgs/msg/JointState"
WRENCH_STAMPED = "geometry_msgs/msg/WrenchStamped"
IMU = "sensor_msgs/msg/Imu"
TF_MESSAGE = "tf2_msgs/msg/TFMessage"
POINT_STAMPED = "geometry_msgs/msg/PointStamped"
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
#: concatenated ros2msg definitions, as rosbag2 stores them
SCHEMAS: dict[str, str] = {
    JOINT_STATE: "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n"
    + SEP
    + _HEADER
    + SEP
    + _TIME,
    WRENCH_STAMPED: "std_msgs/Header header\ngeometry_msgs/Wrench wrench\n"
    + SEP
    + _HEADER
    + SEP
    + _TIME
    + SEP
    + "MSG: geometry_msgs/Wrench\nVector3 force\nVector3 torque\n"
    + SEP
    + _VEC3,
    IMU: "std_msgs/Header header\ngeometry_msgs/Quaternion orientation\nfloat64[9] orientation_covariance\n"
    "geometry_msgs/Vector3 angular_velocity\nfloat64[9] angular_velocity_covariance\n"
    "geometry_msgs/Vector3 linear_acceleration\nfloat64[9] linear_acceleration_covariance\n"
    + SEP
    + _HEADER
    + SEP
    + _TIME
    + SEP
    + _QUAT
    + SEP
    + _VEC3,
    TF_MESSAGE: "geometry_msgs/TransformStamped[] transforms\n"
    + SEP
    + "MSG: geometry_msgs/TransformStamped\nstd_msgs/Header header\nstring child_frame_id\nTransform transform\n"
    + SEP
    + _HEADER
    + SEP
    + _TIME
    + SEP
    + "MSG: geometry_msgs/Transform\nVector3 translation\nQuaternion rotation\n"
    + SEP
    + _VEC3
    + SEP
    + _QUAT,
    POINT_STAMPED: "std_msgs/Header header\ngeometry_msgs/Point point\n" + SEP + _HEADER + SEP + _TIME + SEP + _POINT,
    POSE_STAMPED: "std_msgs/Header header\ngeometry_msgs/Pose pose\n"
    + SEP
    + _HEADER
    + SEP
    + _TIME
    + SEP
    + "MSG: geometry_msgs/Pose\nPoint position\nQuaternion orientation\n"
    + SEP
    + _POINT
    + SEP
    + _QUAT,
}
BASE_FRAMES = ("WAIST", "base_link", "base", "BODY", "pelvis", "waist", "base_footprint")
FOXGLOVE = (
    "foxglove.FrameTransform",
    "foxglove.FrameTransforms",
    "foxglove.PoseInFrame",
    "foxglove.Point3InFrame",
    "foxglove.JointStates",
)
_MAX_LAYOUTS = 64  # distinct byte layouts per channel before the rest goes to mcap_ros2's decoder


def _short(type_name: str) -> str:
    p = type_name.split("/")
    return f"{p[0]}/{p[-1]}" if len(p) > 1 else type_name


_KNOWN = {_short(k) for k in SCHEMAS}


# --- topic mapping ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class TopicMapping:
    """Which signal each topic feeds.

    Args:
        topics: topic -> target (JointState: "q"/"q_ref"/prefix; WrenchStamped / Imu: the sensor name;
            points and poses: the signal name; "" ignores the topic).
        base_frames: child frame ids taken as the base pose in TF / FrameTransform, first match wins.
    """

    topics: Mapping[str, str] = field(default_factory=dict)
    base_frames: tuple[str, ...] = BASE_FRAMES


def load_mapping(mapping: str | os.PathLike[str] | Mapping[str, Any] | None) -> TopicMapping:
    """A TopicMapping from a dict, a TOML file or None (the defaults).

    Raises:
        ParseError: unreadable TOML or unknown keys (lists the valid ones).
    """
    if mapping is None:
        return TopicMapping()
    if isinstance(mapping, TopicMapping):
        return mapping
    data, src = read_mapping(mapping, ("topics", "base_frame", "base_frames"), "topic mapping")
    topics = data.get("topics", {})
    if not isinstance(topics, Mapping) or not all(isinstance(v, str) for v in topics.values()):
        raise ParseError(f"'topics' must map topic names to strings: {src}")
    frames: tuple[str, ...] = BASE_FRAMES
    if "base_frame" in data:
        frames = (str(data["base_frame"]),)
    if "base_frames" in data:
        frames = tuple(str(x) for x in data["base_frames"])
    return TopicMapping(dict(topics), frames)


# --- per-channel accumulation ------------------------------------------------------------------------
@dataclass
class _Group:
    """Messages of one channel sharing one layout (or one fallback-decoded message)."""

    strings: dict[str, str]
    counts: dict[str, int]
    log_t: list[np.ndarray] = field(default_factory=list)
    cols: dict[str, list[np.ndarray]] = field(default_factory=dict)

    def column(self, path: str) -> np.ndarray:
        return np.concatenate(self.cols[path]) if path in self.cols else np.zeros((self.rows, 0))

    @property
    def rows(self) -> int:
        return int(sum(len(t) for t in self.log_t))

    def time_ns(self, prefix: str = "header.stamp.") -> np.ndarray:
        """Header stamp [ns] per row (int64, exact), or the log time where the stamp is absent."""
        log_t = np.concatenate(self.log_t).astype(np.int64)
        if f"{prefix}sec" not in self.cols:
            return log_t
        sec = self.column(f"{prefix}sec").astype(np.int64).ravel()
        nsec = self.column(f"{prefix}nanosec").astype(np.int64).ravel()
        return sec * NS_PER_S + nsec


class _Channel:
    def __init__(self, topic: str, schema_name: str, schema_data: bytes, encoding: str) -> None:
        self.topic = topic
        self.type = schema_name
        self.encoding = encoding
        self.defs: Mapping[str, list[FieldDef]] | None = None
        self.schema_data = schema_data
        self.layouts: dict[int, list[tuple[Layout, _Group]]] = {}
        self.groups: list[_Group] = []
        self.json_rows: list[tuple[int, Any]] = []
        self.count = 0
        self.fallback_count = 0
        self._decoder: Callable[[bytes], Any] | None = None
        if encoding == "cdr":
            try:
                self.defs = parse_schema(schema_name, schema_data.decode())
            except (CdrError, UnicodeDecodeError):
                self.defs = None

    def add_block(self, mat: np.ndarray, log_t: np.ndarray) -> None:
        """A (k, L) block of messages of one length, in any order."""
        self.count += mat.shape[0]
        length = mat.shape[1]
        if self.encoding == "json":
            for row, t in zip(mat, log_t.tolist(), strict=True):
                self.json_rows.append((int(t), json.loads(row.tobytes())))
            return
        candidates = self.layouts.setdefault(length, [])
        rows = mat
        times = log_t
        while rows.shape[0]:
            for lay, group in candidates:
                ok = lay.matches(rows)
                if ok.any():
                    self._extract(lay, group, rows[ok], times[ok])
                    rows, times = rows[~ok], times[~ok]
                    if not rows.shape[0]:
                        return
            if self.defs is None or sum(len(v) for v in self.layouts.values()) >= _MAX_LAYOUTS:
                break
            try:
                lay = layout(self.defs, self.type, rows[0].tobytes())
            except CdrError:
                break
            group = _Group(lay.strings, lay.counts)
            self.groups.append(group)
            candidates.append((lay, group))
        for row, t in zip(rows, times.tolist(), strict=True):  # the slow path, message by message
            self._fallback(row.tobytes(), int(t))

    def _extract(self, lay: Layout, group: _Group, mat: np.ndarray, log_t: np.ndarray) -> None:
        group.log_t.append(log_t)
        for path, (_, _, count) in lay.numeric.items():
            group.cols.setdefault(path, []).append(lay.column(mat, path) if count else np.zeros((mat.shape[0], 0)))

    def _fallback(self, data: bytes, log_t: int) -> None:
        """mcap_ros2's decoder for a message the column-wise path cannot walk."""
        self.fallback_count += 1
        if self._decoder is None:
            try:
                from mcap.records import Schema
                from mcap_ros2.decoder import DecoderFactory
            except ImportError as exc:
                raise ParseError(
                    f"topic {self.topic}: cannot decode {self.type} without mcap-ros2-support: pip "
                    "install 'mcap-ros2-support>=0.5,<0.7'"
                ) from exc
            dec = DecoderFactory().decoder_for(
                "cdr", Schema(id=1, name=self.type, encoding="ros2msg", data=self.schema_data)
            )
            if dec is None:
                raise ParseError(f"topic {self.topic}: no decoder for schema {self.type}")
            self._decoder = dec
        try:
            msg = self._decoder(data)
        except Exception as exc:  # noqa: BLE001 - any decoder failure is a damaged record
            raise ParseError(
                f"topic {self.topic}: message at log time {log_t} ns does not decode as {self.type} ({exc})"
            ) from exc
        flat: dict[str, Any] = {}
        _flatten(msg, "", flat)
        strings = {k: v for k, v in flat.items() if isinstance(v, str)}
        counts = {k[: -len(".__len__")]: v for k, v in flat.items() if k.endswith(".__len__")}
        g = _Group(strings, counts, [np.array([log_t], dtype=np.int64)])
        for k, v in flat.items():
            if isinstance(v, str) or k.endswith(".__len__"):
                continue
            arr = np.atleast_1d(np.asarray(v, dtype=np.float64 if not isinstance(v, int) else np.int64))
            g.cols[k] = [arr.reshape(1, -1)]
        self.groups.append(g)


def _flatten(obj: Any, prefix: str, out: dict[str, Any]) -> None:
    for name in getattr(obj, "__slots__", ()):
        v = getattr(obj, name)
        path = prefix + name
        if isinstance(v, str | int | float | bool):
            out[path] = v
        elif isinstance(v, bytes | bytearray):
            out[path] = np.frombuffer(v, dtype=np.uint8).astype(np.float64)
        elif isinstance(v, list | tuple):
            out[path + ".__len__"] = len(v)
            if v and hasattr(v[0], "__slots__"):
                for i, item in enumerate(v):
                    _flatten(item, f"{path}.{i}.", out)
            elif v and isinstance(v[0], str):
                for i, item in enumerate(v):
                    out[f"{path}.{i}"] = item
            else:
                out[path] = np.asarray(v, dtype=np.float64)
        elif hasattr(v, "__slots__"):
            _flatten(v, path + ".", out)


# --- reading ---------------------------------------------------------------------------------------------
def read_mcap(
    path: str | os.PathLike[str],
    *,
    naming: JointNaming,
    lenient: bool = False,
    mapping: str | os.PathLike[str] | Mapping[str, Any] | None = None,
) -> Trial:
    """Read a ROS 2 MCAP file into a measured Trial.

    Args:
        path: the ``.mcap`` file.
        naming: joint order of the robot (JointState names are matched by name; names the model does not
            have are appended in order of appearance).
        lenient: for a truncated or corrupt file, recover every message before the damage (counted in
            the notes) instead of failing.
        mapping: topic mapping (see the module docstring).

    Returns:
        Signals named as the store expects; times are header stamps (the log time when a message has no
        header), relative to the earliest one.

    Raises:
        ParseError: a truncated or corrupt file (not lenient), a message that does not decode.
    """
    path = Path(path)
    topics = load_mapping(mapping)
    notes: list[str] = []
    if not path.is_file():
        raise ParseError(f"no such MCAP file: {path}")
    if path.stat().st_size == 0:
        raise ParseError(f"empty file (not an MCAP): {path}")
    channels: dict[int, _Channel] = {}
    unknown: dict[int, list[Any]] = {}
    recovered = None
    with open(path, "rb") as f:
        try:
            summary = make_reader(f).get_summary()
        except Exception as exc:  # noqa: BLE001 - mcap raises many types on damaged files
            summary = None
            if not lenient:
                raise ParseError(
                    f"truncated or corrupt MCAP ({type(exc).__name__}: {exc}); --lenient recovers the "
                    f"messages before the damage: {path}"
                ) from exc
            damaged: str | None = f"{type(exc).__name__}: {exc}"
        else:
            damaged = None
        if summary is not None and summary.chunk_indexes:
            try:
                _read_indexed(f, summary, channels, unknown, topics)
            except Exception as exc:  # noqa: BLE001 - zstd / lz4 / struct errors all mean a damaged chunk
                if isinstance(exc, ParseError) and "does not decode" in str(exc):
                    raise
                if not lenient:
                    raise ParseError(
                        f"corrupt MCAP chunk ({exc}); --lenient recovers the messages before the damage: {path}"
                    ) from exc
                channels.clear()
                unknown.clear()
                damaged = str(exc)
                summary = None
        if summary is None or not summary.chunk_indexes:
            f.seek(0)
            recovered = _read_stream(f, channels, unknown, topics, lenient=lenient, path=path)
    trial = Trial(role=names.ROLE_MEASURED, robot=naming.robot, sources=[str(path)], notes=notes)
    trial.meta["format"] = "ros2-mcap"
    if recovered is not None and recovered[1] is not None:
        count, err = recovered
        warn(notes, f"MCAP damaged ({err}); recovered {count} messages before the damage")
        trial.meta["recovered_messages"] = count
    elif damaged is not None and recovered is not None:
        warn(notes, f"MCAP index unreadable ({damaged}); read {recovered[0]} messages sequentially")
    if unknown:
        listed = "; ".join(f"{info[0]} [{info[1]}] {info[2]} messages" for info in unknown.values())
        warn(notes, f"not read (unknown message types): {listed}")
        trial.meta["unknown_topics"] = {info[0]: info[1] for info in unknown.values()}
    sigs = _assemble(channels, naming, topics, notes)
    if sigs:
        t0 = min(int(s.t_ns[0]) for s in sigs if s.rows)
        trial.start_ns = t0 if t0 >= 946_684_800 * NS_PER_S else None
        if trial.start_ns is None:
            trial.meta["time_origin_ns"] = t0
        for s in sigs:
            trial.add(s.shifted(-t0))
    fb = sum(c.fallback_count for c in channels.values())
    if fb:
        notes.append(f"{fb} message(s) decoded one by one with mcap_ros2 (no fixed layout)")
    return trial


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


# --- from groups to signals ----------------------------------------------------------------------------
@dataclass
class _Rows:
    """Rows for one output signal, gathered over groups and channels."""

    columns: list[str]
    t: list[np.ndarray] = field(default_factory=list)
    v: list[np.ndarray] = field(default_factory=list)
    frame: str = ""
    topics: set[str] = field(default_factory=set)
    merge: bool = False  # JointState: partial messages at one time are merged column by column
    seen: set[str] = field(default_factory=set)  # JointState: joints that some message carried


def _assemble(
    channels: dict[int, _Channel], naming: JointNaming, topics: TopicMapping, notes: list[str]
) -> list[Signal]:
    out: dict[str, _Rows] = {}
    for ch in channels.values():
        kind = _short(ch.type) if ch.encoding == "cdr" else ch.type
        handler = _HANDLERS.get(kind)
        if handler is None:
            continue
        handler(ch, out, naming, topics)
    sigs = []
    for name, rows in out.items():
        if not rows.t:
            continue
        t = np.concatenate(rows.t)
        v = np.concatenate([np.asarray(x, dtype=np.float64) for x in rows.v])
        order = np.argsort(t, kind="stable")
        t, v = t[order], v[order]
        dup = np.flatnonzero(np.diff(t) == 0)
        if dup.size:
            if rows.merge:
                import pandas as pd

                df = pd.DataFrame(v).groupby(t, sort=True).first()
                t, v = df.index.to_numpy(dtype=np.int64), df.to_numpy(dtype=np.float64)
            else:
                keep = np.ones(t.size, dtype=bool)
                keep[dup + 1] = False
                notes.append(
                    f"{name}: {int((~keep).sum())} message(s) with a repeated time stamp on "
                    f"{', '.join(sorted(rows.topics))} dropped (first kept)"
                )
                t, v = t[keep], v[keep]
        attrs = {"topics": sorted(rows.topics)}
        sigs.append(Signal.canonical(name, t, v, rows.columns, frame=rows.frame, attrs=attrs))
    return sigs


def _leaf(topic: str) -> str:
    return topic.rstrip("/").rsplit("/", 1)[-1] or topic


def _stamp(g: _Group) -> np.ndarray:
    t = g.time_ns()
    if t.size and not t.any():
        return np.concatenate(g.log_t).astype(np.int64)
    return t


def _joint_state(ch: _Channel, out: dict[str, _Rows], naming: JointNaming, topics: TopicMapping) -> None:
    target = topics.topics.get(ch.topic)
    if target is None:
        low = ch.topic.lower()
        target = names.Q_REF if ("ref" in low or "command" in low) else names.Q
    if target == names.Q:
        fields = {"position": names.Q, "velocity": names.DQ, "effort": names.TAU}
    elif target == names.Q_REF:
        fields = {"position": names.Q_REF, "velocity": "dq_ref", "effort": "tau_ref"}
    else:
        fields = {"position": target, "velocity": f"{target}/velocity", "effort": f"{target}/effort"}
    order = list(naming.names or ())
    for g in ch.groups:
        jn = [g.strings.get(f"name.{i}", f"j{i}") for i in range(g.counts.get("name", 0))]
        t = _stamp(g)
        for fld, sig in fields.items():
            vals = g.column(fld)
            if vals.shape[1] == 0:
                continue
            if vals.shape[1] != len(jn):
                jn_f = [f"j{i}" for i in range(vals.shape[1])] if not jn else jn[: vals.shape[1]]
            else:
                jn_f = jn
            rows = out.get(sig)
            if rows is None:
                rows = out[sig] = _Rows(list(order), merge=True)
            for j in jn_f:
                if j not in rows.columns:
                    rows.columns.append(j)
                    rows.v = [np.hstack([x, np.full((x.shape[0], 1), np.nan)]) for x in rows.v]
            idx = [rows.columns.index(j) for j in jn_f]
            if idx == list(range(len(rows.columns))):
                full = vals  # the message order is the column order: no scatter
            else:
                full = np.full((vals.shape[0], len(rows.columns)), np.nan)
                full[:, idx] = vals
            rows.seen.update(jn_f)
            rows.t.append(t)
            rows.v.append(full)
            rows.topics.add(ch.topic)
    for sig in fields.values():  # model joints the bag never published are not columns
        rows = out.get(sig)
        if rows is None or not rows.v or len(rows.seen) == len(rows.columns):
            continue
        keep = [i for i, c in enumerate(rows.columns) if c in rows.seen]
        rows.columns = [rows.columns[i] for i in keep]
        rows.v = [x[:, keep] for x in rows.v]


def _xyz(g: _Group, prefix: str) -> np.ndarray:
    return np.hstack([g.column(f"{prefix}.{a}") for a in "xyz"])


def _wrench(ch: _Channel, out: dict[str, _Rows], naming: JointNaming, topics: TopicMapping) -> None:
    for g in ch.groups:
        fid = g.strings.get("header.frame_id", "")
        sensor = topics.topics.get(ch.topic) or (fid if fid in names.FORCE_SENSORS else _leaf(ch.topic))
        v = np.hstack([_xyz(g, "wrench.force"), _xyz(g, "wrench.torque")])
        r = out.setdefault(names.wrench(sensor), _Rows(list(names.WRENCH_COLUMNS), frame=fid or sensor))
        r.t.append(_stamp(g))
        r.v.append(v)
        r.topics.add(ch.topic)


def _imu(ch: _Channel, out: dict[str, _Rows], naming: JointNaming, topics: TopicMapping) -> None:
    for g in ch.groups:
        fid = g.strings.get("header.frame_id", "")
        sensor = topics.topics.get(ch.topic) or _leaf(ch.topic)
        t = _stamp(g)
        parts = (
            ("linear_acceleration", names.imu_acc(sensor), ("ax", "ay", "az")),
            ("angular_velocity", names.imu_gyro(sensor), ("wx", "wy", "wz")),
            ("orientation", f"{names.IMU_PREFIX}{sensor}/orientation", ("qx", "qy", "qz", "qw")),
        )
        for fld, sig, cols in parts:
            cov = g.column(f"{fld}_covariance")
            given = cov[:, 0] != -1 if cov.shape[1] else np.ones(t.size, dtype=bool)
            if not given.any():
                continue
            v = _xyz(g, fld) if fld != "orientation" else np.hstack([g.column(f"orientation.{a}") for a in "xyzw"])
            r = out.setdefault(sig, _Rows(list(cols), frame=fid or sensor))
            r.t.append(t[given])
            r.v.append(v[given])
            r.topics.add(ch.topic)


def _pose_rows(out: dict[str, _Rows], name: str, frame: str, topic: str, t: np.ndarray, v: np.ndarray) -> None:
    r = out.setdefault(name, _Rows(list(names.POSE_COLUMNS), frame=frame))
    r.t.append(t)
    r.v.append(v)
    r.topics.add(topic)


def _tf(ch: _Channel, out: dict[str, _Rows], naming: JointNaming, topics: TopicMapping) -> None:
    for g in ch.groups:
        for i in range(g.counts.get("transforms", 0)):
            p = f"transforms.{i}."
            child = g.strings.get(p + "child_frame_id", "")
            parent = g.strings.get(p + "header.frame_id", "")
            t = g.time_ns(p + "header.stamp.")
            if t.size and not t.any():
                t = np.concatenate(g.log_t).astype(np.int64)
            v = np.hstack(
                [_xyz(g, p + "transform.translation"), *(g.column(f"{p}transform.rotation.{a}") for a in "xyzw")]
            )
            name = names.BASE if child in topics.base_frames else f"tf/{child}"
            _pose_rows(out, name, parent or "world", ch.topic, t, v)


def _point(ch: _Channel, out: dict[str, _Rows], naming: JointNaming, topics: TopicMapping) -> None:
    for g in ch.groups:
        name = topics.topics.get(ch.topic) or _leaf(ch.topic)
        r = out.setdefault(name, _Rows(list(names.XYZ), frame=g.strings.get("header.frame_id", "")))
        r.t.append(_stamp(g))
        r.v.append(_xyz(g, "point"))
        r.topics.add(ch.topic)


def _pose(ch: _Channel, out: dict[str, _Rows], naming: JointNaming, topics: TopicMapping) -> None:
    for g in ch.groups:
        name = topics.topics.get(ch.topic) or _leaf(ch.topic)
        v = np.hstack([_xyz(g, "pose.position"), *(g.column(f"pose.orientation.{a}") for a in "xyzw")])
        _pose_rows(out, name, g.strings.get("header.frame_id", ""), ch.topic, _stamp(g), v)


def _foxglove(ch: _Channel, out: dict[str, _Rows], naming: JointNaming, topics: TopicMapping) -> None:
    """JSON channels with Foxglove schemas (one Python step per message: JSON has no fixed layout)."""

    def ts(m: Mapping[str, Any], log_t: int) -> int:
        st = m.get("timestamp")
        return int(st["sec"]) * NS_PER_S + int(st["nsec"]) if st else log_t

    def pose_of(tr: Mapping[str, Any], rot: Mapping[str, Any]) -> list[float]:
        return [tr["x"], tr["y"], tr["z"], rot["x"], rot["y"], rot["z"], rot["w"]]

    def add(name: str, cols: list[str], frame: str, t: int, row: list[float], merge: bool = False) -> None:
        r = out.setdefault(name, _Rows(cols, frame=frame, merge=merge))
        r.t.append(np.array([t], dtype=np.int64))
        r.v.append(np.array([row], dtype=np.float64))
        r.topics.add(ch.topic)

    target = topics.topics.get(ch.topic) or _leaf(ch.topic)
    for log_t, m in ch.json_rows:
        try:
            if ch.type in ("foxglove.FrameTransform", "foxglove.FrameTransforms"):
                for tr in m["transforms"] if ch.type.endswith("s") else [m]:
                    child = tr["child_frame_id"]
                    name = names.BASE if child in topics.base_frames else f"tf/{child}"
                    add(
                        name,
                        list(names.POSE_COLUMNS),
                        tr.get("parent_frame_id", "world"),
                        ts(tr, log_t),
                        pose_of(tr["translation"], tr["rotation"]),
                    )
            elif ch.type == "foxglove.PoseInFrame":
                add(
                    target,
                    list(names.POSE_COLUMNS),
                    m.get("frame_id", ""),
                    ts(m, log_t),
                    pose_of(m["pose"]["position"], m["pose"]["orientation"]),
                )
            elif ch.type == "foxglove.Point3InFrame":
                p = m["point"]
                add(target, list(names.XYZ), m.get("frame_id", ""), ts(m, log_t), [p["x"], p["y"], p["z"]])
            elif ch.type == "foxglove.JointStates":
                t = ts(m, log_t)
                for fld, sig in (("position", names.Q), ("velocity", names.DQ), ("effort", names.TAU)):
                    js = [j for j in m["joints"] if j.get(fld) is not None]
                    if not js:
                        continue
                    r = out.setdefault(sig, _Rows(list(naming.names or ()), merge=True))
                    for j in js:
                        if j["name"] not in r.columns:
                            r.columns.append(j["name"])
                            r.v = [np.hstack([x, np.full((x.shape[0], 1), np.nan)]) for x in r.v]
                    row = np.full((1, len(r.columns)), np.nan)
                    for j in js:
                        row[0, r.columns.index(j["name"])] = j[fld]
                    r.t.append(np.array([t], dtype=np.int64))
                    r.v.append(row)
                    r.topics.add(ch.topic)
        except (KeyError, TypeError) as exc:
            raise ParseError(
                f"topic {ch.topic}: JSON message at log time {log_t} ns does not fit {ch.type} (missing {exc})"
            ) from exc


_HANDLERS: dict[str, Callable[[_Channel, dict[str, _Rows], JointNaming, TopicMapping], None]] = {
    _short(JOINT_STATE): _joint_state,
    _short(WRENCH_STAMPED): _wrench,
    _short(IMU): _imu,
    _short(TF_MESSAGE): _tf,
    _short(POINT_STAMPED): _point,
    _short(POSE_STAMPED): _pose,
    **{k: _foxglove for k in FOXGLOVE},
}


# --- writing -------------------------------------------------------------------------------------------
def _stamp_fields(t_abs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    sec, nsec = np.divmod(t_abs, NS_PER_S)
    return sec.astype("<i4"), nsec.astype("<u4")


class _Batch:
    """n messages of one type and one layout: a template message and the columns that vary, rendered into
    chunks on demand (``fill``), so the whole bag is never held as bytes."""

    def __init__(self, type_name: str, template: Mapping[str, Any], t_abs: np.ndarray) -> None:
        self.type = type_name
        self.defs = parse_schema(type_name, SCHEMAS[type_name])
        data = encode(self.defs, type_name, template)
        self.layout = layout(self.defs, type_name, data)
        self.t = t_abs
        self.template = np.frombuffer(data, dtype=np.uint8)
        self.columns: list[tuple[int, np.ndarray]] = []  # (byte offset, (n or 1, nbytes) uint8)

    def put(self, path: str, values: np.ndarray) -> None:
        """Field ``path`` of every message: (n, count) values, or (1, count) for the same in every message."""
        off, dt, count = self.layout.numeric[path]
        v = np.asarray(values)
        rows = 1 if v.size == count and self.t.size != 1 else self.t.size
        v = np.ascontiguousarray(v.reshape(rows, count), dtype=dt)
        self.columns.append((off, v.view(np.uint8).reshape(rows, -1)))

    def fill(self, lo: int, hi: int, out: np.ndarray) -> None:
        """The payloads of messages ``lo..hi-1`` into the (hi - lo, size) uint8 array ``out``."""
        out[:] = self.template
        for off, col in self.columns:
            out[:, off : off + col.shape[1]] = col if col.shape[0] == 1 else col[lo:hi]

    def stamp(self, prefix: str = "header.stamp.") -> None:
        sec, nsec = _stamp_fields(self.t)
        self.put(prefix + "sec", sec)
        self.put(prefix + "nanosec", nsec)


def write_mcap(
    trial: Trial,
    out: str | os.PathLike[str],
    *,
    base_frame: str = "WAIST",
    world_frame: str = "world",
    chunk_size: int = 4 << 20,
) -> list[Path]:
    """Write ``trial`` as a ROS 2 MCAP (profile ros2, ros2msg schemas, cdr messages, zstd chunks, indexed).

    ``q dq tau`` -> ``/joint_states`` (one JointState per time when they share a clock), ``q_ref`` ->
    ``/joint_states_ref``, ``wrench/<s>`` -> ``/wrench/<s>`` (frame_id = the sensor), ``imu/<s>/acc|gyro|
    orientation`` -> ``/imu/<s>`` (absent parts flagged with covariance[0] = -1), ``base`` -> ``/tf``
    (``world_frame`` -> ``base_frame``), 3-column point signals (``zmp zmp_ref com`` ...) ->
    ``/<name>`` PointStamped. Header stamps and log times are the absolute times (``start_ns`` or
    ``meta["time_origin_ns"]`` + t). Other signals are not written (a ParserWarning lists them).

    Args:
        trial: what to write.
        out: the ``.mcap`` file.
        base_frame: child frame of the base pose in ``/tf``.
        world_frame: parent frame of ``/tf`` and of point signals without a frame.
        chunk_size: uncompressed bytes per chunk to aim at [bytes] (a chunk ends at a log time).

    Returns:
        ``[out]``; the file appears only when complete.
    """
    out = Path(out)
    origin = trial.start_ns if trial.start_ns is not None else int(trial.meta.get("time_origin_ns", 0))
    batches: list[tuple[str, _Batch]] = []
    done: set[str] = set()

    def abs_t(s: Signal) -> np.ndarray:
        t = s.t_ns + np.int64(origin)
        if t.size and (t[0] < 0 or t[-1] >= 2**31 * NS_PER_S):
            raise FormatError(
                f"signal '{s.name}': absolute times {t[0]}..{t[-1]} ns do not fit a ROS 2 stamp "
                "(int32 seconds, not negative)"
            )
        return t

    def joints(topic: str, trio: tuple[str, str, str]) -> None:
        sigs = [trial.get(n) for n in trio]
        present = [s for s in sigs if s is not None]
        if not present:
            return
        same = all(np.array_equal(s.t_ns, present[0].t_ns) and s.columns == present[0].columns for s in present)
        groups = [sigs] if same else [[s if s is x else None for s in sigs] for x in present]
        for grp in groups:
            ref = next(s for s in grp if s is not None)
            tmpl: dict[str, Any] = {"name": list(ref.columns)}
            for fld, s in zip(("position", "velocity", "effort"), grp, strict=True):
                tmpl[fld] = [0.0] * len(ref.columns) if s is not None else []
            b = _Batch(JOINT_STATE, tmpl, abs_t(ref))
            b.stamp()
            for fld, s in zip(("position", "velocity", "effort"), grp, strict=True):
                if s is not None:
                    b.put(fld, s.values)
            batches.append((topic, b))
        done.update(s.name for s in present)

    joints("/joint_states", (names.Q, names.DQ, names.TAU))
    joints("/joint_states_ref", (names.Q_REF, "dq_ref", "tau_ref"))
    for s in trial:
        if s.name.startswith(names.WRENCH_PREFIX) and s.values.shape[1] == 6:
            sensor = s.name[len(names.WRENCH_PREFIX) :]
            b = _Batch(WRENCH_STAMPED, {"header": {"frame_id": s.frame or sensor}}, abs_t(s))
            b.stamp()
            w = s.select(names.WRENCH_COLUMNS).values if set(names.WRENCH_COLUMNS) <= set(s.columns) else s.values
            for j, path in enumerate(("force.x", "force.y", "force.z", "torque.x", "torque.y", "torque.z")):
                b.put("wrench." + path, w[:, j])
            batches.append((f"/{s.name}", b))
            done.add(s.name)
    imus: dict[str, dict[str, Signal]] = {}
    for s in trial:
        if s.name.startswith(names.IMU_PREFIX):
            sensor, _, part = s.name[len(names.IMU_PREFIX) :].rpartition("/")
            if part in ("acc", "gyro", "orientation") and sensor:
                imus.setdefault(sensor, {})[part] = s
    for sensor, parts in imus.items():
        plist = list(parts.items())
        same = all(np.array_equal(p.t_ns, plist[0][1].t_ns) for _, p in plist)
        for grp in [plist] if same else [[x] for x in plist]:
            ref = grp[0][1]
            b = _Batch(IMU, {"header": {"frame_id": ref.frame or sensor}}, abs_t(ref))
            b.stamp()
            have = dict(grp)
            for part, fld in (
                ("acc", "linear_acceleration"),
                ("gyro", "angular_velocity"),
                ("orientation", "orientation"),
            ):
                if part in have:  # covariance all zero ("unknown"), as in the template
                    v = have[part].values
                    axes = "xyzw" if part == "orientation" else "xyz"
                    for j, a in enumerate(axes):
                        b.put(f"{fld}.{a}", v[:, j])
                    done.add(have[part].name)
                else:  # absent: covariance[0] = -1 (REP 145), the same in every message
                    b.put(f"{fld}_covariance", np.array([-1.0, 0, 0, 0, 0, 0, 0, 0, 0]))
                    if part == "orientation":
                        b.put("orientation.w", np.array([1.0]))
            batches.append((f"/imu/{sensor}", b))
    base = trial.get(names.BASE)
    if base is not None:
        tmpl = {"transforms": [{"header": {"frame_id": world_frame}, "child_frame_id": base_frame}]}
        b = _Batch(TF_MESSAGE, tmpl, abs_t(base))
        b.stamp("transforms.0.header.stamp.")
        v = base.select(names.POSE_COLUMNS).values
        for j, a in enumerate("xyz"):
            b.put(f"transforms.0.transform.translation.{a}", v[:, j])
        for j, a in enumerate("xyzw"):
            b.put(f"transforms.0.transform.rotation.{a}", v[:, 3 + j])
        batches.append(("/tf", b))
        done.add(names.BASE)
    for s in trial:
        if s.name not in done and s.columns == names.XYZ:
            b = _Batch(POINT_STAMPED, {"header": {"frame_id": s.frame or world_frame}}, abs_t(s))
            b.stamp()
            for j, a in enumerate("xyz"):
                b.put(f"point.{a}", s.values[:, j])
            batches.append((f"/{s.name}", b))
            done.add(s.name)
    skipped = [s.name for s in trial if s.name not in done]
    if skipped:
        import warnings

        from impactlog.parsers._common import ParserWarning

        warnings.warn(
            f"not written to MCAP (no ROS 2 message for them): {', '.join(skipped)}", ParserWarning, stacklevel=2
        )
    if not batches:
        raise FormatError(
            f"nothing to write to MCAP: the trial has no joint, wrench, IMU, base or point signals "
            f"(it has: {', '.join(trial.signals) or 'no signals'})"
        )
    with AtomicOutput() as atomic:
        tmp = atomic.path(out)
        with open(tmp, "wb") as f:
            _write_batches(f, batches, chunk_size)
    return atomic.finals


def _write_batches(f: io.BufferedWriter | Any, batches: list[tuple[str, _Batch]], chunk_size: int) -> None:
    """Every batch's messages into ``f`` as one MCAP (``_mcap_bulk``: chunks built with numpy)."""
    from impactlog.parsers._mcap_bulk import MessageBlock, write_bulk
    from mcap.records import Channel as ChannelRec
    from mcap.records import Schema as SchemaRec

    schema_ids: dict[str, int] = {}
    channel_ids: dict[str, int] = {}
    schemas: list[SchemaRec] = []
    channels: list[ChannelRec] = []
    for topic, b in batches:
        if b.type not in schema_ids:
            schema_ids[b.type] = len(schemas) + 1
            schemas.append(
                SchemaRec(id=schema_ids[b.type], name=b.type, encoding="ros2msg", data=SCHEMAS[b.type].encode())
            )
        if topic not in channel_ids:
            channel_ids[topic] = len(channels) + 1
            channels.append(
                ChannelRec(
                    id=channel_ids[topic],
                    topic=topic,
                    message_encoding="cdr",
                    schema_id=schema_ids[b.type],
                    metadata={},
                )
            )
    # sequence numbers count a channel's messages in log-time order (its batches merged, stable)
    seqs: list[np.ndarray] = [np.empty(0, dtype=np.uint32)] * len(batches)
    for topic in channel_ids:
        mine = [i for i, (tp, _) in enumerate(batches) if tp == topic]
        t = np.concatenate([batches[i][1].t for i in mine])
        seq = np.empty(t.size, dtype=np.uint32)
        seq[np.argsort(t, kind="stable")] = np.arange(t.size, dtype=np.uint32)
        for i, part in zip(mine, np.split(seq, np.cumsum([batches[i][1].t.size for i in mine])[:-1]), strict=True):
            seqs[i] = part
    blocks = [
        MessageBlock(channel_ids[topic], b.t, seqs[i], b.layout.size, b.fill) for i, (topic, b) in enumerate(batches)
    ]
    write_bulk(
        f,
        profile="ros2",
        library="impactlog",
        schemas=schemas,
        channels=channels,
        blocks=blocks,
        chunk_bytes=chunk_size,
    )
