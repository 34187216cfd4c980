"""ROS 2 / Foxglove messages of an MCAP: the schemas we read and write, the topic mapping, the per-channel
accumulation of message bytes into columns (``_cdr`` layouts, mcap_ros2's decoder for the rest) and the
handlers that turn a channel's columns into store signals. No file framing here (``_mcap_read``)."""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from impactlog.parsers._cdr import CdrError, FieldDef, Layout, layout, parse_schema
from impactlog.parsers._common import NS_PER_S, JointNaming, read_mapping

from impactlog import names
from impactlog.errors import ParseError
from impactlog.store import Signal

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
    clock: str = "auto"  # "auto" / "header" / "log" (``_mcap_clock``); the handlers see "header" or "log"


def load_mapping(mapping: str | os.PathLike[str] | Mapping[str, Any] | None) -> TopicMapping:
    """A TopicMapping from a dict, a TOML file or None (the defaults).

    Raises:
        ParseError: unreadable TOML or unknown keys (lists the valid ones).
    """
    if mapping is None:
        return TopicMapping()
    if isinstance(mapping, TopicMapping):
        return mapping
    data, src = read_mapping(mapping, ("topics", "base_frame", "base_frames", "clock"), "topic mapping")
    topics = data.get("topics", {})
    if not isinstance(topics, Mapping) or not all(isinstance(v, str) for v in topics.values()):
        raise ParseError(f"'topics' must map topic names to strings: {src}")
    frames: tuple[str, ...] = BASE_FRAMES
    if "base_frame" in data:
        frames = (str(data["base_frame"]),)
    if "base_frames" in data:
        frames = tuple(str(x) for x in data["base_frames"])
    clock = data.get("clock", "auto")
    if clock not in ("auto", "header", "log"):
        raise ParseError(f'\'clock\' must be "auto", "header" or "log", found {clock!r}: {src}')
    return TopicMapping(dict(topics), frames, clock)


# --- per-channel accumulation ------------------------------------------------------------------------
@dataclass
class _Group:
    """Messages of one channel sharing one layout (or one fallback-decoded message)."""

    strings: dict[str, str]
    counts: dict[str, int]
    log_t: list[np.ndarray] = field(default_factory=list)
    cols: dict[str, list[np.ndarray]] = field(default_factory=dict)
    one: bool = False  # one message decoded by mcap_ros2 (no layout): not kept from window to window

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
    """One channel's messages, accumulated into column groups.

    Args:
        topic, schema_name, schema_data, encoding: the channel and its schema.
        source: the file, for messages.
        lenient: a message that does not decode is skipped and counted (``undecodable``) instead of failing.
    """

    def __init__(
        self,
        topic: str,
        schema_name: str,
        schema_data: bytes,
        encoding: str,
        *,
        source: str = "",
        lenient: bool = False,
    ) -> None:
        self.topic = topic
        self.source = source
        self.lenient = lenient
        self.undecodable: list[int] = []  # log times [ns] of the messages skipped (lenient)
        self.type = schema_name
        self.encoding = encoding
        self.defs: Mapping[str, list[FieldDef]] | None = None
        self.schema_data = schema_data
        self.layouts: dict[int, list[tuple[Layout, _Group]]] = {}
        self.groups: list[_Group] = []
        self.json_rows: list[tuple[int, Any]] = []
        self.count = 0
        self.fallback_count = 0
        #: keep only the times of the messages (their header stamps and log times), not their values
        #: (``_mcap_windows``' first pass: the clock and the chunks' time ranges)
        self.times_only = False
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
                try:
                    self.json_rows.append((int(t), json.loads(row.tobytes())))
                except ValueError as exc:  # JSONDecodeError and UnicodeDecodeError
                    self._undecodable(int(t), f"is not JSON ({exc})")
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

    def clear(self) -> None:
        """Forget the messages taken so far but keep the layouts found (and their groups, in the order they
        were found): the next messages fall into the same groups as in a read of the whole file."""
        kept = {id(g) for cands in self.layouts.values() for _, g in cands}
        self.groups = [g for g in self.groups if id(g) in kept]
        for g in self.groups:
            g.log_t, g.cols = [], {}
        self.json_rows = []
        self.count = 0

    def _undecodable(self, log_t: int, why: str) -> None:
        """A message that does not decode: an error, or (lenient) skipped and counted."""
        if not self.lenient:
            raise ParseError(
                f"topic {self.topic}: message at log time {log_t} ns {why} (use --lenient to skip such messages): "
                f"{self.source}"
            )
        self.undecodable.append(log_t)

    def _extract(self, lay: Layout, group: _Group, mat: np.ndarray, log_t: np.ndarray) -> None:
        group.log_t.append(log_t)
        for path, (_, _, count) in lay.numeric.items():
            if self.times_only and not path.endswith(("header.stamp.sec", "header.stamp.nanosec")):
                continue
            group.cols.setdefault(path, []).append(lay.column(mat, path) if count else np.zeros((mat.shape[0], 0)))

    def _fallback(self, data: bytes, log_t: int) -> None:
        """mcap_ros2's decoder for a message the column-wise path cannot walk."""
        self.fallback_count += 1
        if self._decoder is None:
            try:  # mcap_ros2 (~0.01 CPU-s after this module, load 10): only for a message the column-wise
                # path cannot walk; a missing package becomes the ParseError below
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
            self._undecodable(log_t, f"does not decode as {self.type} ({type(exc).__name__}: {exc})")
            return
        flat: dict[str, Any] = {}
        _flatten(msg, "", flat)
        strings = {k: v for k, v in flat.items() if isinstance(v, str)}
        counts = {k[: -len(".__len__")]: v for k, v in flat.items() if k.endswith(".__len__")}
        g = _Group(strings, counts, [np.array([log_t], dtype=np.int64)], one=True)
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
    channels: dict[int, _Channel],
    naming: JointNaming,
    topics: TopicMapping,
    notes: list[str],
    *,
    drops: dict[str, tuple[np.ndarray, list[str]]] | None = None,
) -> list[Signal]:
    """The signals of the channels' messages, each sorted by time; messages repeating a time stamp are
    dropped (first kept) and said in ``notes``, or with ``drops`` given, their times and topics put there
    per signal (``_mcap_windows`` counts them window by window)."""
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
                # pandas: ~0.33 CPU-s after this module (load 10), only for a topic that repeats a stamp
                import pandas as pd

                df = pd.DataFrame(v).groupby(t, sort=True).first()
                t, v = df.index.to_numpy(dtype=np.int64), df.to_numpy(dtype=np.float64)
            else:
                keep = np.ones(t.size, dtype=bool)
                keep[dup + 1] = False
                if drops is not None:
                    drops[name] = (t[~keep], sorted(rows.topics))
                else:
                    notes.append(repeated_note(name, int((~keep).sum()), sorted(rows.topics)))
                t, v = t[keep], v[keep]
        attrs = {"topics": sorted(rows.topics)}
        sigs.append(Signal.canonical(name, t, v, rows.columns, frame=rows.frame, attrs=attrs))
    return sigs


def repeated_note(name: str, count: int, topics: list[str]) -> str:
    """The note for ``count`` messages of signal ``name`` dropped as they repeat a time stamp."""
    return f"{name}: {count} message(s) with a repeated time stamp on {', '.join(topics)} dropped (first kept)"


def _leaf(topic: str) -> str:
    return topic.rstrip("/").rsplit("/", 1)[-1] or topic


def _stamp(g: _Group, topics: TopicMapping, prefix: str = "header.stamp.") -> np.ndarray:
    """The times of a group's rows on the trial's clock (``topics.clock``, chosen by ``_mcap_clock``)."""
    if topics.clock == "log":
        return np.concatenate(g.log_t).astype(np.int64)
    return g.time_ns(prefix)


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
        t = _stamp(g, topics)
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
        r.t.append(_stamp(g, topics))
        r.v.append(v)
        r.topics.add(ch.topic)


def _imu(ch: _Channel, out: dict[str, _Rows], naming: JointNaming, topics: TopicMapping) -> None:
    for g in ch.groups:
        fid = g.strings.get("header.frame_id", "")
        sensor = topics.topics.get(ch.topic) or _leaf(ch.topic)
        t = _stamp(g, topics)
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
            t = _stamp(g, topics, p + "header.stamp.")
            v = np.hstack(
                [_xyz(g, p + "transform.translation"), *(g.column(f"{p}transform.rotation.{a}") for a in "xyzw")]
            )
            name = names.BASE if child in topics.base_frames else f"tf/{child}"
            _pose_rows(out, name, parent or "world", ch.topic, t, v)


def _point(ch: _Channel, out: dict[str, _Rows], naming: JointNaming, topics: TopicMapping) -> None:
    for g in ch.groups:
        name = topics.topics.get(ch.topic) or _leaf(ch.topic)
        r = out.setdefault(name, _Rows(list(names.XYZ), frame=g.strings.get("header.frame_id", "")))
        r.t.append(_stamp(g, topics))
        r.v.append(_xyz(g, "point"))
        r.topics.add(ch.topic)


def _pose(ch: _Channel, out: dict[str, _Rows], naming: JointNaming, topics: TopicMapping) -> None:
    for g in ch.groups:
        name = topics.topics.get(ch.topic) or _leaf(ch.topic)
        v = np.hstack([_xyz(g, "pose.position"), *(g.column(f"pose.orientation.{a}") for a in "xyzw")])
        _pose_rows(out, name, g.strings.get("header.frame_id", ""), ch.topic, _stamp(g, topics), v)


def _foxglove(ch: _Channel, out: dict[str, _Rows], naming: JointNaming, topics: TopicMapping) -> None:
    """JSON channels with Foxglove schemas (one Python step per message: JSON has no fixed layout).

    Each message is read whole before any of it is kept, so a message that does not fit its schema is
    an error, or (lenient) skipped and counted, never half taken."""

    def ts(m: Mapping[str, Any], log_t: int) -> int:
        st = m.get("timestamp")
        return int(st["sec"]) * NS_PER_S + int(st["nsec"]) if st and topics.clock != "log" else log_t

    def pose_of(tr: Mapping[str, Any], rot: Mapping[str, Any]) -> list[float]:
        return [float(v) for v in (tr["x"], tr["y"], tr["z"], rot["x"], rot["y"], rot["z"], rot["w"])]

    def rows_of(m: Any, log_t: int) -> list[tuple[str, list[str], str, int, Any]]:
        """(signal, columns, frame, time, row or {joint: value}) of one message."""
        if ch.type in ("foxglove.FrameTransform", "foxglove.FrameTransforms"):
            got = []
            for tr in m["transforms"] if ch.type.endswith("s") else [m]:
                child = tr["child_frame_id"]
                name = names.BASE if child in topics.base_frames else f"tf/{child}"
                row = pose_of(tr["translation"], tr["rotation"])
                got.append(
                    (name, list(names.POSE_COLUMNS), str(tr.get("parent_frame_id", "world")), ts(tr, log_t), row)
                )
            return got
        if ch.type == "foxglove.PoseInFrame":
            row = pose_of(m["pose"]["position"], m["pose"]["orientation"])
            return [(target, list(names.POSE_COLUMNS), str(m.get("frame_id", "")), ts(m, log_t), row)]
        if ch.type == "foxglove.Point3InFrame":
            p = m["point"]
            row = [float(p["x"]), float(p["y"]), float(p["z"])]
            return [(target, list(names.XYZ), str(m.get("frame_id", "")), ts(m, log_t), row)]
        if ch.type == "foxglove.JointStates":
            t = ts(m, log_t)
            joint_rows: list[tuple[str, list[str], str, int, Any]] = []
            for fld, sig in (("position", names.Q), ("velocity", names.DQ), ("effort", names.TAU)):
                js = {str(j["name"]): float(j[fld]) for j in m["joints"] if j.get(fld) is not None}
                if js:
                    joint_rows.append((sig, [], "", t, js))
            return joint_rows
        return []

    target = topics.topics.get(ch.topic) or _leaf(ch.topic)
    for log_t, m in ch.json_rows:
        try:
            got = rows_of(m, log_t)
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            ch._undecodable(log_t, f"as JSON does not fit {ch.type} ({type(exc).__name__}: {exc})")
            continue
        for name, cols, frame, t, row in got:
            if isinstance(row, dict):  # JointStates: by joint name, merged with the other messages
                r = out.setdefault(name, _Rows(list(naming.names or ()), merge=True))
                for j in row:
                    if j not in r.columns:
                        r.columns.append(j)
                        r.v = [np.hstack([x, np.full((x.shape[0], 1), np.nan)]) for x in r.v]
                full = np.full((1, len(r.columns)), np.nan)
                for j, v in row.items():
                    full[0, r.columns.index(j)] = v
            else:
                r = out.setdefault(name, _Rows(cols, frame=frame))
                full = np.array([row], dtype=np.float64)
            r.t.append(np.array([t], dtype=np.int64))
            r.v.append(full)
            r.topics.add(ch.topic)


_HANDLERS: dict[str, Callable[[_Channel, dict[str, _Rows], JointNaming, TopicMapping], None]] = {
    _short(JOINT_STATE): _joint_state,
    _short(WRENCH_STAMPED): _wrench,
    _short(IMU): _imu,
    _short(TF_MESSAGE): _tf,
    _short(POINT_STAMPED): _point,
    _short(POSE_STAMPED): _pose,
    **{k: _foxglove for k in FOXGLOVE},
}
