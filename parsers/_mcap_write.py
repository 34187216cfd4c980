"""Writing a Trial as a ROS 2 MCAP: signals to message batches (a template message and the columns that
vary), framed in bulk by ``_mcap_bulk``."""

from __future__ import annotations

import io
import os
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from impactlog.parsers._cdr import encode, layout, parse_schema
from impactlog.parsers._common import NS_PER_S, AtomicOutput, ParserWarning
from impactlog.parsers._mcap_bulk import CHUNK_BYTES, MessageBlock, write_bulk
from impactlog.parsers._mcap_messages import (
    IMU,
    JOINT_STATE,
    POINT_STAMPED,
    SCHEMAS,
    TF_MESSAGE,
    WRENCH_STAMPED,
)
from mcap.records import Channel as ChannelRec
from mcap.records import Schema as SchemaRec

from impactlog import names
from impactlog.errors import FormatError
from impactlog.store import Signal, Trial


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
    chunk_size: int = CHUNK_BYTES,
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
