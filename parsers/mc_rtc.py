"""mc_rtc binary logs (``<tmpl>-<controller>-YYYY-MM-DD-HH-MM-SS.bin``), formats.md §4.

Framing: the magic ``ANN`` + one byte ``0x45 + version`` (``ANNE`` version 0, ``ANNF`` version 1), then
records of ``uint64 size`` (little-endian) + one MessagePack value of that size, one per control
iteration. A record is ``[keys_or_events, values]``:

* version 0: ``[keys | nil, [type0, data0, type1, data1, ...]]`` (``nil``: the keys did not change);
* version 1: ``[events | nil, [data0, data1, ...]]``, the key list kept by the events ``[0, type, key]``
  (KeyAdded), ``[1, key]`` (KeyRemoved), ``[2, category, name, data]`` (GUI) and ``[3, timestep,
  main_robot, module, init, init_q, calibs]`` (Start / Meta).

Decoding is column-wise: the records of one key list are kept as they come (one list per record)
and transposed once per key list (``zip``), so each key becomes one numpy array without per-sample
Python work beyond MessagePack's own decoding.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import msgpack
import numpy as np
from impactlog.parsers._common import JointNaming, MappingSource, keep_before_damage, read_mapping, times_in_order, warn
from impactlog.parsers._mc_rtc_templates import _decode_steady, _Epoch

from impactlog import names
from impactlog.errors import ParseError, check_not_lfs_pointer
from impactlog.spatial import matrix_to_quat
from impactlog.store import Signal, Trial

MAGIC = b"ANN"
VERSION_BASE = 0x45
MAX_VERSION = 1

# LogType ids (mc_rtc include/mc_rtc/log/utils.h)
NONE, BOOL = 0, 1
INTS = range(2, 10)  # Int8..Int64, Uint8..Uint64
FLOAT, DOUBLE, STRING = 10, 11, 12
VECTOR2D, VECTOR3D, VECTOR6D, VECTORXD = 13, 14, 15, 16
QUATERNIOND, PTRANSFORMD, FORCEVECD, MOTIONVECD, VECTORDOUBLE = 17, 18, 19, 20, 21
TYPE_NAMES = {
    0: "None",
    1: "Bool",
    2: "Int8_t",
    3: "Int16_t",
    4: "Int32_t",
    5: "Int64_t",
    6: "Uint8_t",
    7: "Uint16_t",
    8: "Uint32_t",
    9: "Uint64_t",
    10: "Float",
    11: "Double",
    12: "String",
    13: "Vector2d",
    14: "Vector3d",
    15: "Vector6d",
    16: "VectorXd",
    17: "Quaterniond",
    18: "PTransformd",
    19: "ForceVecd",
    20: "MotionVecd",
    21: "VectorDouble",
}
#: mc_rtc keys with a canonical meaning (the joint vectors are in the robot's reference joint order)
JOINT_KEYS = {"qIn": names.Q, "qOut": names.Q_REF, "tauIn": names.TAU, "alphaIn": names.DQ}
BASE_KEY = "ff"
#: the force-sensor names of mc_rtc's humanoid robot modules (HRP-2, HRP-4, JVRC-1) -> hrpsys names, so
#: that the analysis finds the feet and hands without a mapping (a mapping's ``signals`` wins)
SENSOR_NAMES = {
    "RightFootForceSensor": names.RFSENSOR,
    "LeftFootForceSensor": names.LFSENSOR,
    "RightHandForceSensor": names.RHSENSOR,
    "LeftHandForceSensor": names.LHSENSOR,
}
_MAP_KEYS = {"signals"}


def _load_mapping(mapping: MappingSource) -> dict[str, str]:
    example = ' (signals = { RightFootForceSensor = "wrench/rfsensor" })'
    cfg, _ = read_mapping(mapping, sorted(_MAP_KEYS), "mc_rtc mapping", example)
    return {str(k): str(v) for k, v in dict(cfg.get("signals", {})).items()}


def read_mc_rtc(
    path: str | os.PathLike[str], *, naming: JointNaming, lenient: bool = False, mapping: MappingSource = None
) -> Trial:
    """Read an mc_rtc ``.bin`` log (version 0 or 1).

    Args:
        path: the ``.bin`` file.
        naming: joint names for ``qIn qOut tauIn alphaIn`` (mc_rtc logs carry none: the robot model's
            names when the counts match, else ``j0..`` with a warning).
        lenient: a truncated file keeps every record before the damage; a record that does not decode
            is skipped (both counted in ``meta["skipped_rows"]``).
        mapping: ``signals = { <key> = "<signal name>" }`` (dict or TOML) renames keys, e.g. a force
            sensor ``RightFootForceSensor = "wrench/rfsensor"``.

    Returns:
        A measured Trial on the controller clock ``t`` (t = 0 at the first record): ``q q_ref tau dq``,
        ``base`` from ``ff`` (PTransformd: orientation = the transpose of the stored rotation E),
        ``wrench/<key>`` for every ForceVecd key (reordered to fx fy fz tx ty tz), every other numeric
        key under its own name; ``meta["mc_rtc"]`` holds the version, timestep and main robot.

    Raises:
        ParseError: wrong magic or version, a truncated or undecodable record (its index and byte
            offset), values not matching the key list, ``t`` missing or not increasing.
    """
    path, rename = Path(path), _load_mapping(mapping)
    try:
        buf = path.read_bytes()
    except OSError as exc:
        raise ParseError(f"cannot read the mc_rtc log ({exc.strerror}): {path}") from None
    if len(buf) < 4 or buf[:3] != MAGIC:
        check_not_lfs_pointer(path, buf[:64])
        raise ParseError(
            f"not an mc_rtc log: expected the magic 'ANN' + a version byte (41 4E 4E 45/46), found "
            f"{buf[:4].hex(' ').upper() or 'an empty file'}: {path}"
        )
    version = buf[3] - VERSION_BASE
    if not 0 <= version <= MAX_VERSION:
        raise ParseError(
            f"unsupported mc_rtc log version {version} (byte 0x{buf[3]:02X}); this reader knows versions 0 and "
            f"{MAX_VERSION}: {path}"
        )
    notes: list[str] = []
    epochs: list[_Epoch] = []
    keys: list[tuple[int, str]] = []
    meta: dict[str, Any] = {"version": version}
    gui_events = 0
    starts, sizes, skipped = _framing(buf, path, lenient, notes)
    current: _Epoch | None = None
    key_names: list[str] | None = None  # version 0: the last key list sent
    a = np.frombuffer(buf, dtype=np.uint8)
    # [nil, values]: no events / keys unchanged (most records): decoded together from byte templates
    steady = np.zeros(starts.size, dtype=bool)
    big = sizes >= 2  # an empty or one-byte record goes to msgpack (which says what is wrong)
    steady[big] = (a[starts[big]] == 0x92) & (a[starts[big] + 1] == 0xC0)
    nrec, rec = int(starts.size), 0
    while rec < nrec:
        if steady[rec] and current is not None:
            stop = rec + int(np.argmin(steady[rec:])) if not steady[rec:].all() else nrec
            nvals = len(current.keys) * (2 if version == 0 else 1)
            left = _decode_steady(a, buf, starts, sizes, rec, stop, nvals, version, current)
            for r in left.tolist():  # records of another layout: one by one
                skipped += _append(buf, starts, sizes, r, version, current, path, lenient, notes)
            rec = stop
            continue
        where = f"record {rec} at byte {int(starts[rec]) - 8}"
        pair = _unpack_record(buf, int(starts[rec]), int(sizes[rec]), where, path, lenient, notes)
        if pair is None:
            skipped += 1
            rec += 1
            continue
        first, data = pair
        if version == 0:
            if first is not None:
                key_names = [str(k) for k in first]
                current = None
            if key_names is None:
                raise ParseError(f"{where}: values before any key list (version 0 logs start with one): {path}")
            if len(data) != 2 * len(key_names):
                raise ParseError(f"{where}: {len(data) // 2} typed values for {len(key_names)} keys: {path}")
            values = data[1::2]
            if current is None:
                keys = [(int(ty), k) for ty, k in zip(data[0::2], key_names, strict=True)]
        else:
            for ev in first or ():
                kind = ev[0] if isinstance(ev, list) and ev else None
                if kind == 0:
                    keys.append((int(ev[1]), str(ev[2])))
                    current = None
                elif kind == 1:
                    keys = [k for k in keys if k[1] != ev[1]]
                    current = None
                elif kind == 2:
                    gui_events += 1
                elif kind == 3:
                    meta.update(_start_event(ev))
                else:
                    notes.append(f"{path.name} {where}: unknown event {str(ev)[:60]} ignored")
            values = data
        if current is None:
            current = _Epoch(list(keys))
            epochs.append(current)
        if len(values) != len(current.keys):
            raise ParseError(f"{where}: {len(values)} values for {len(current.keys)} keys: {path}")
        current.rows.append(values)
        current.records.append(rec)
        rec += 1
    return _trial(path, epochs, naming, lenient, rename, notes, meta, gui_events, skipped)


def _framing(buf: bytes, path: Path, lenient: bool, notes: list[str]) -> tuple[np.ndarray, np.ndarray, int]:
    """Byte offsets and sizes of the MessagePack body of every complete record; 1 when a damaged end
    was dropped (lenient), else 0."""
    starts: list[int] = []
    sizes: list[int] = []
    pos, end = 4, len(buf)
    from_bytes = int.from_bytes
    while pos < end:
        rec = len(starts)
        where = f"record {rec} at byte {pos}"
        damage = ""
        if pos + 8 > end:
            damage = f"{where}: truncated size field ({end - pos} of 8 bytes)"
        else:
            size = from_bytes(buf[pos : pos + 8], "little")
            if pos + 8 + size > end:
                damage = f"{where}: truncated ({end - pos - 8} of {size} bytes)"
        if damage:
            keep_before_damage(damage, rec, "records", path, lenient=lenient, notes=notes)
            return np.asarray(starts, dtype=np.int64), np.asarray(sizes, dtype=np.int64), 1
        starts.append(pos + 8)
        sizes.append(size)
        pos += 8 + size
    return np.asarray(starts, dtype=np.int64), np.asarray(sizes, dtype=np.int64), 0


def _unpack_record(
    buf: bytes, start: int, size: int, where: str, path: Path, lenient: bool, notes: list[str]
) -> tuple[Any, list] | None:
    """One record's ``[keys/events, values]`` pair by msgpack; None (noted) when lenient skips it.

    Raises:
        ParseError: the record is not such a pair (not lenient).
    """
    try:
        first, data = msgpack.unpackb(buf[start : start + size], raw=False, strict_map_key=False, use_list=True)
        if not isinstance(data, list):
            raise ValueError(f"values are a {type(data).__name__}, not an array")
    except (ValueError, TypeError, msgpack.ExtraData, msgpack.FormatError, msgpack.StackError) as exc:
        if not lenient:
            raise ParseError(
                f"{where}: not a MessagePack [keys/events, values] pair ({exc}) (use --lenient to skip it): {path}"
            ) from None
        notes.append(f"skipped {path.name} {where}: {exc}")
        return None
    return first, data


def _append(
    buf: bytes,
    starts: np.ndarray,
    sizes: np.ndarray,
    rec: int,
    version: int,
    epoch: _Epoch,
    path: Path,
    lenient: bool,
    notes: list[str],
) -> int:
    """Decode one ``[nil, values]`` record with msgpack into ``epoch``; 1 if it was skipped (lenient)."""
    where = f"record {rec} at byte {int(starts[rec]) - 8}"
    pair = _unpack_record(buf, int(starts[rec]), int(sizes[rec]), where, path, lenient, notes)
    if pair is None:
        return 1
    data = pair[1]
    values = data[1::2] if version == 0 else data
    if version == 0 and len(data) != 2 * len(epoch.keys):
        raise ParseError(f"{where}: {len(data) // 2} typed values for {len(epoch.keys)} keys: {path}")
    if len(values) != len(epoch.keys):
        raise ParseError(f"{where}: {len(values)} values for {len(epoch.keys)} keys: {path}")
    epoch.rows.append(values)
    epoch.records.append(rec)
    return 0


def _start_event(ev: list[Any]) -> dict[str, Any]:
    """The Start / Meta event ``[3, timestep, main_robot, main_robot_module, init, init_q, calibs]``."""
    out: dict[str, Any] = {}
    if len(ev) > 1 and isinstance(ev[1], int | float):
        out["timestep_s"] = float(ev[1])
    if len(ev) > 2:
        out["main_robot"] = str(ev[2])
    if len(ev) > 3 and isinstance(ev[3], list):
        out["main_robot_module"] = [str(x) for x in ev[3]]
    return out


def _column_names(ty: int, width: int) -> tuple[str, ...]:
    if ty == VECTOR2D:
        return ("x", "y")
    if ty == VECTOR3D:
        return names.XYZ
    if ty == MOTIONVECD:
        return ("wx", "wy", "wz", "vx", "vy", "vz")
    if ty == QUATERNIOND:
        return ("qx", "qy", "qz", "qw")
    if width == 1:
        return ("value",)
    return tuple(f"v{j}" for j in range(width))


def _as_matrix(col: tuple[Any, ...], ty: int) -> np.ndarray:
    """One key's samples to (n, m) float64: scalars (n, 1); vectors (n, m), NaN-padded when they vary."""
    if ty in (BOOL, FLOAT, DOUBLE) or ty in INTS:
        return np.asarray(col, dtype=np.float64).reshape(-1, 1)
    try:
        return np.asarray(col, dtype=np.float64).reshape(len(col), -1)
    except ValueError:  # VectorXd / VectorDouble whose size changed along the log
        width = max(map(len, col))
        out = np.full((len(col), width), np.nan)
        lens = np.fromiter(map(len, col), dtype=np.int64, count=len(col))
        for m in np.unique(lens).tolist():
            idx = np.flatnonzero(lens == m)
            if m:
                out[idx, :m] = np.asarray([col[i] for i in idx.tolist()], dtype=np.float64)
        return out


def _stack(blocks: list[np.ndarray]) -> np.ndarray:
    """Blocks of one key from several key lists, one under the other; narrower ones NaN-padded."""
    if len(blocks) == 1:
        return blocks[0]
    width = max(b.shape[1] for b in blocks)
    return np.concatenate([np.pad(b, ((0, 0), (0, width - b.shape[1])), constant_values=np.nan) for b in blocks])


def _trial(
    path: Path,
    epochs: list[_Epoch],
    naming: JointNaming,
    lenient: bool,
    rename: dict[str, str],
    notes: list[str],
    meta: dict[str, Any],
    gui_events: int,
    skipped: int,
) -> Trial:
    if not any(e.rows or e.blocks for e in epochs):
        raise ParseError(f"no records in the mc_rtc log (only the {len(MAGIC) + 1}-byte header): {path}")
    # every key's samples: record indices + values, per key list and per decoding path
    per_key: dict[str, tuple[int, list[np.ndarray], list[np.ndarray]]] = {}
    dropped: dict[str, str] = {}
    for e in epochs:
        recs = np.asarray(e.records, dtype=np.int64)
        cols = list(zip(*e.rows, strict=True)) if e.rows else [()] * len(e.keys)
        for j, ((ty, key), col) in enumerate(zip(e.keys, cols, strict=True)):
            if ty in (NONE, STRING) or ty not in TYPE_NAMES:
                dropped.setdefault(key, TYPE_NAMES.get(ty, f"type {ty}"))
                continue
            if key in per_key and per_key[key][0] != ty:
                dropped.setdefault(
                    f"{key} (as {TYPE_NAMES[ty]})", f"re-added with another type than {TYPE_NAMES[per_key[key][0]]}"
                )
                continue
            entry = per_key.setdefault(key, (ty, [], []))
            if e.rows:
                try:
                    vals = _as_matrix(col, ty)
                except (TypeError, ValueError) as exc:
                    raise ParseError(
                        f"key '{key}' ({TYPE_NAMES[ty]}): values are not numbers ({exc}): {path}"
                    ) from None
                entry[1].append(recs)
                entry[2].append(vals)
            for brecs, bvals in e.blocks.get(j, ()):
                entry[1].append(brecs)
                entry[2].append(bvals)
    if "t" not in per_key:
        raise ParseError(f"no 't' key (the controller time every mc_rtc log has): {path}")
    t_rec = np.concatenate(per_key["t"][1])
    t_s = np.concatenate(per_key["t"][2])[:, 0]
    t_ns = np.rint(t_s * names.NS_PER_S).astype(np.int64)
    order = np.argsort(t_rec, kind="stable")
    t_rec, t_ns = t_rec[order], t_ns[order]
    keep = np.ones(t_ns.size, dtype=bool)
    later = times_in_order(
        t_ns,
        lenient=lenient,
        refusal=lambda i: (
            f"record {int(t_rec[i])}: t = {float(t_s[order][i])!r} s is not after the previous record's "
            f"{float(t_s[order][i - 1])!r} s (use --lenient to skip such records): {path}"
        ),
    )
    if later is not None:
        keep = later
        warn(notes, f"{path.name}: {int((~keep).sum())} record(s) whose t is not after the previous one skipped")
        skipped += int((~keep).sum())
    rec_t = np.full(int(t_rec.max()) + 1, -1, dtype=np.int64)  # record index -> time [ns], -1: none
    rec_t[t_rec[keep]] = t_ns[keep]
    t0 = int(t_ns[keep][0])
    trial = Trial(role=names.ROLE_MEASURED, robot=naming.robot, sources=[str(path)], notes=notes)
    trial.meta.update(
        {"format": "mc_rtc", "skipped_rows": skipped, "time_origin_ns": t0, "mc_rtc": meta, "gui_events": gui_events}
    )
    warned: set[str] = set()
    for key, (ty, recs_l, vals_l) in per_key.items():
        if key == "t":
            continue
        recs = np.concatenate(recs_l)
        vals = _stack(vals_l)
        tk = rec_t[np.minimum(recs, rec_t.size - 1)]
        ok = (recs < rec_t.size) & (tk >= 0)
        if not ok.all():
            tk, vals = tk[ok], vals[ok]
        srt = np.argsort(tk, kind="stable")
        tk, vals = tk[srt] - np.int64(t0), vals[srt]
        trial.add(_signal(key, ty, tk, vals, naming, rename, notes, warned, path))
    if dropped:
        notes.append("not kept (not numeric): " + ", ".join(f"{k} ({why})" for k, why in sorted(dropped.items())))
    if gui_events:
        notes.append(f"{gui_events} GUI event(s) in the log (not kept)")
    return trial


def _signal(
    key: str,
    ty: int,
    t: np.ndarray,
    v: np.ndarray,
    naming: JointNaming,
    rename: dict[str, str],
    notes: list[str],
    warned: set[str],
    path: Path,
) -> Signal:
    attrs = {"key": key, "type": TYPE_NAMES[ty]}
    target = rename.get(key)
    if key in JOINT_KEYS and ty in (VECTORXD, VECTORDOUBLE):
        cols = naming.columns(v.shape[1], source=f"'{key}' of {path.name}", notes=notes, warned=warned)
        return Signal.canonical(target or JOINT_KEYS[key], t, v, cols, attrs=attrs)
    if ty == PTRANSFORMD:
        # SpaceVecAlg stores E, the transpose of the body orientation R: R = E^T
        e = v[:, 0:9].reshape(-1, 3, 3)
        pose = np.hstack([v[:, 9:12], matrix_to_quat(np.transpose(e, (0, 2, 1)))])
        name = target or (names.BASE if key == BASE_KEY else key)
        return Signal.canonical(name, t, pose, names.POSE_COLUMNS, frame="world", attrs={**attrs, "rotation": "E^T"})
    if ty == FORCEVECD:
        name = target or names.wrench(SENSOR_NAMES.get(key, key))
        frame = name[len(names.WRENCH_PREFIX) :] if name.startswith(names.WRENCH_PREFIX) else key
        return Signal.canonical(name, t, v[:, [3, 4, 5, 0, 1, 2]], names.WRENCH_COLUMNS, frame=frame, attrs=attrs)
    if ty == QUATERNIOND:
        v = v[:, [1, 2, 3, 0]]  # mc_rtc writes w x y z
    return Signal.canonical(target or key, t, v, _column_names(ty, v.shape[1]), attrs=attrs)
