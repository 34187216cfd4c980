"""Choreonoid WorldLogFile ``.log`` (``CNOID-WORLD-LOG``), formats.md §3.3: a simulation's recorded states.

Little-endian binary: ``int32 header_size`` + body names (``int16 len`` + bytes each), then frames of
``int32 prev_frame_offset, float32 time, int32 data_size`` + one BODY_STATE block per body (``uint8 id,
int32 size`` + payload) holding LINK_POSITIONS (``int16 n`` + n x ``x y z qw qx qy qz``),
JOINT_POSITIONS (``int16 n`` + n floats) and DEVICE_STATES (per device ``int16 h``: h floats; 0: no
state; -1: ``int32`` file position of an earlier ``[int16 n][n floats]``, the state unchanged). Every
number is float32.

Reading is column-wise: frames whose bytes have one layout (the same sizes, ids and headers) are read
together with numpy from a template parsed once, so a long log costs a few vectorised gathers rather
than a Python loop over its values. A frame of another layout gets its own template.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from impactlog.parsers._common import JointNaming, MappingSource, keep_before_damage, read_mapping, times_in_order, warn

from impactlog import names
from impactlog.errors import ParseError, check_not_lfs_pointer
from impactlog.store import Signal, Trial

BODY_STATE, LINK_POSITIONS, JOINT_POSITIONS, DEVICE_STATES = 0, 1, 2, 3
FRAME_HEADER = 12  # int32 prev offset, float32 time, int32 data size
_MAP_KEYS = {"devices"}
_ACC = frozenset({names.GSENSOR, "accelerometer", "accsensor", "acc"})
_GYRO = frozenset({names.GYROMETER, "gyro", "gyrosensor", "rategyro"})

Target = tuple[Any, ...]  # ("links", body) | ("joints", body) | ("device", body, k)


class _Corrupt(Exception):
    """A block that does not fit its frame (message says what and where)."""


@dataclass
class _Template:
    """One frame layout: the float runs (offset, count, target) and the -1 device references (offset,
    target), offsets from the frame start; ``fixed`` the byte positions that must match for a frame
    to share it."""

    size: int
    floats: list[tuple[int, int, Target]] = field(default_factory=list)
    refs: list[tuple[int, Target]] = field(default_factory=list)
    fixed: np.ndarray | None = None


def _i16(b: bytes | memoryview, p: int) -> int:
    return int.from_bytes(b[p : p + 2], "little", signed=True)


def _i32(b: bytes | memoryview, p: int) -> int:
    return int.from_bytes(b[p : p + 4], "little", signed=True)


def read_header(buf: bytes) -> tuple[list[str], int]:
    """The body names and the offset of the first frame.

    Raises:
        _Corrupt: a header size or a name that runs past the file.
    """
    if len(buf) < 4:
        raise _Corrupt(f"file of {len(buf)} bytes: no header")
    size = _i32(buf, 0)
    if size < 0 or 4 + size > len(buf):
        raise _Corrupt(f"header size {size} does not fit a file of {len(buf)} bytes")
    out, p, end = [], 4, 4 + size
    while p < end:
        n = _i16(buf, p)
        if n < 0 or p + 2 + n > end:
            raise _Corrupt(f"body name at byte {p} of length {n} runs past the header (ends at {end})")
        out.append(bytes(buf[p + 2 : p + 2 + n]).decode("utf-8", errors="replace"))
        p += 2 + n
    return out, end


def _template(buf: bytes, start: int, size: int) -> _Template:
    """Parse the frame at ``start`` (``size`` bytes with its header) into its layout."""
    t = _Template(size)
    fixed = np.ones(size, dtype=bool)
    fixed[0:8] = False  # prev offset and time vary from frame to frame
    end = start + size
    p, body = start + FRAME_HEADER, 0

    def block(p: int, limit: int, what: str) -> tuple[int, int]:
        if p + 5 > limit:
            raise _Corrupt(f"{what} block header at byte {p} runs past its enclosing block (ends at {limit})")
        n = _i32(buf, p + 1)
        if n < 0 or p + 5 + n > limit:
            raise _Corrupt(f"{what} block at byte {p} of size {n} runs past its enclosing block (ends at {limit})")
        return buf[p], p + 5 + n

    while p < end:
        ident, nxt = block(p, end, "body")
        if ident == BODY_STATE:
            q = p + 5
            while q < nxt:
                sub, snext = block(q, nxt, "body-state")
                if sub in (LINK_POSITIONS, JOINT_POSITIONS):
                    n = _i16(buf, q + 5)
                    width = 7 if sub == LINK_POSITIONS else 1
                    if n < 0 or q + 7 + 4 * width * n > snext:
                        raise _Corrupt(f"{n} values at byte {q + 7} overrun their block (ends at {snext})")
                    target: Target = ("links", body) if sub == LINK_POSITIONS else ("joints", body)
                    off = q + 7 - start
                    t.floats.append((off, width * n, target))
                    fixed[off : off + 4 * width * n] = False
                elif sub == DEVICE_STATES:
                    r, k = q + 5, 0
                    while r < snext:
                        h = _i16(buf, r)
                        if h >= 0:
                            if r + 2 + 4 * h > snext:
                                raise _Corrupt(f"device {k} state of {h} values at byte {r} overruns its block")
                            t.floats.append((r + 2 - start, h, ("device", body, k)))
                            fixed[r + 2 - start : r + 2 - start + 4 * h] = False
                            r += 2 + 4 * h
                        else:
                            t.refs.append((r + 2 - start, ("device", body, k)))
                            fixed[r + 2 - start : r + 6 - start] = False
                            r += 6
                        k += 1
                q = snext
            body += 1
        p = nxt
    t.fixed = np.flatnonzero(fixed)
    return t


def _frames(buf: bytes, first: int, path: Path, lenient: bool, notes: list[str]) -> tuple[np.ndarray, np.ndarray, int]:
    """Start offsets and sizes (with header) of every complete frame; the count of dropped ones."""
    starts: list[int] = []
    sizes: list[int] = []
    p, end = first, len(buf)
    a = np.frombuffer(buf, dtype=np.uint8)
    while p < end:
        k = len(starts)
        damage = ""
        if p + FRAME_HEADER > end:
            damage = f"frame {k} at byte {p}: truncated header ({end - p} of {FRAME_HEADER} bytes)"
        else:
            n = _i32(buf, p + 8)
            if n < 0:
                damage = f"frame {k} at byte {p}: negative data size {n}"
            elif p + FRAME_HEADER + n > end:
                damage = f"frame {k} at byte {p}: truncated ({end - p - FRAME_HEADER} of {n} data bytes)"
        if damage:
            keep_before_damage(damage, k, "frames", path, lenient=lenient, notes=notes)
            return np.asarray(starts, dtype=np.int64), np.asarray(sizes, dtype=np.int64), 1
        # frames of one size follow each other: check the size fields of a window of them at once
        step = FRAME_HEADER + n
        run = 1
        while True:
            k = min((end - p) // step - run, 4096 * run)
            if k <= 0:
                break
            at = p + step * np.arange(run, run + k, dtype=np.int64)
            same = _gather(a, at, 8, 4).view("<i4")[:, 0] == n
            good = k if same.all() else int(np.argmin(same))
            run += good
            if good < k:
                break
        starts.extend(range(p, p + run * step, step))
        sizes.extend([step] * run)
        p += run * step
    return np.asarray(starts, dtype=np.int64), np.asarray(sizes, dtype=np.int64), 0


def _gather(a: np.ndarray, starts: np.ndarray, off: int, nbytes: int) -> np.ndarray:
    """(n, nbytes) uint8: the bytes at ``starts + off`` of every row (one vectorised step per byte
    column: no index array of n x nbytes)."""
    if starts.size > 1 and starts[0] + off >= 0:
        d = int(starts[1] - starts[0])
        if d > 0 and np.all(np.diff(starts) == d) and int(starts[-1]) + off + nbytes <= a.size:
            # evenly spaced (frames of one size in a row): a strided view of the file, copied once
            view = np.lib.stride_tricks.as_strided(a[int(starts[0]) + off :], (starts.size, nbytes), (d, 1))
            return np.array(view)
    out = np.empty((starts.size, nbytes), dtype=np.uint8)
    base = starts + off
    for j in range(nbytes):
        out[:, j] = a[base + j]
    return out


def _matching(a: np.ndarray, starts: np.ndarray, fixed: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """Which frames at ``starts`` have the template's bytes ``ref`` at the positions ``fixed``."""
    ok = np.ones(starts.size, dtype=bool)
    for pos, byte in zip(fixed.tolist(), ref.tolist(), strict=True):
        ok &= a[starts + pos] == byte
    return ok


def _load_devices(mapping: MappingSource) -> dict[str, list[str]]:
    example = ' ([devices] HRP2 = ["gsensor", "gyrometer", "rfsensor", ...], in the body file\'s device order)'
    cfg, _ = read_mapping(mapping, sorted(_MAP_KEYS), "world-log mapping", example)
    return {str(b): [str(d) for d in v] for b, v in dict(cfg.get("devices", {})).items()}


def read_worldlog(
    path: str | os.PathLike[str], *, naming: JointNaming, lenient: bool = False, mapping: MappingSource = None
) -> Trial:
    """Read a Choreonoid world log.

    Args:
        path: the ``.log`` file.
        naming: joint names of the robot (the first body with joints).
        lenient: keep every frame before a truncated one, and skip frames whose time does not
            increase, instead of failing.
        mapping: ``[devices] <body> = [names in the body's device order]`` (dict or TOML): a 6-value
            device becomes ``wrench/<name>`` (fx fy fz tx ty tz, Choreonoid's ForceSensor state), a
            3-value ``gsensor``/``gyrometer`` an IMU signal. The log holds no device names.

    Returns:
        A simulated Trial: for the robot, ``base`` (root link pose), ``q``, its devices; for every
        other body ``<body>/pose`` (and ``<body>/q``); all links when recorded as
        ``<body>/links``. Devices not named by the mapping are ``<body>/device<k>`` (``v0..``).
    """
    path = Path(path)
    devices = _load_devices(mapping)
    try:
        buf = path.read_bytes()
    except OSError as exc:
        raise ParseError(f"cannot read the world log ({exc.strerror}): {path}") from None
    check_not_lfs_pointer(path, buf[:64])
    notes: list[str] = []
    try:
        bodies, first = read_header(buf)
    except _Corrupt as exc:
        raise ParseError(f"not a Choreonoid world log ({exc}): {path}") from None
    if not bodies:
        raise ParseError(f"a Choreonoid world log without bodies (empty header): {path}")
    starts, sizes, dropped = _frames(buf, first, path, lenient, notes)
    if starts.size == 0:
        raise ParseError(f"no frames in the world log (bodies: {', '.join(bodies)}): {path}")
    a = np.frombuffer(buf, dtype=np.uint8)
    nf = starts.size
    t32 = _gather(a, starts, 4, 4).view("<f4")[:, 0]
    columns: dict[Target, list[tuple[np.ndarray, np.ndarray]]] = {}  # target -> (frame rows, values)
    todo = np.arange(nf)
    corrupt: list[int] = []
    while todo.size:
        f0 = int(todo[0])
        try:
            tmpl = _template(buf, int(starts[f0]), int(sizes[f0]))
        except _Corrupt as exc:
            if not lenient:
                raise ParseError(
                    f"frame {f0} at byte {int(starts[f0])}: {exc} (use --lenient to skip the frame): {path}"
                ) from None
            notes.append(f"skipped {path.name} frame {f0} at byte {int(starts[f0])}: {exc}")
            corrupt.append(f0)
            todo = todo[1:]
            continue
        assert tmpl.fixed is not None
        same = todo[sizes[todo] == tmpl.size]
        ref = a[starts[f0] + tmpl.fixed]
        rows = same[_matching(a, starts[same], tmpl.fixed, ref)]
        for off, cnt, target in tmpl.floats:
            vals = _gather(a, starts[rows], off, 4 * cnt).view("<f4").astype(np.float64).reshape(rows.size, cnt)
            columns.setdefault(target, []).append((rows, vals))
        for off, target in tmpl.refs:
            pos = _gather(a, starts[rows], off, 4).view("<i4")[:, 0].astype(np.int64)
            columns.setdefault(target, []).append((rows, _referenced(a, pos, path, target)))
        todo = np.setdiff1d(todo, rows, assume_unique=True)
    t_ns = float32_seconds_to_ns(t32)
    keep = np.ones(nf, dtype=bool)
    keep[corrupt] = False
    if corrupt:
        warn(notes, f"{path.name}: {len(corrupt)} corrupt frame(s) skipped")
    late = times_in_order(
        t_ns,
        lenient=lenient,
        valid=keep,
        refusal=lambda i: (
            f"frame {i} at byte {int(starts[i])}: time {str(t32[i])} s is not after the previous frame's "
            f"{str(t32[i - 1])} s (float32 times; use --lenient to skip such frames): {path}"
        ),
    )
    if late is not None:
        warn(
            notes, f"{path.name}: {int((keep & ~late).sum())} frame(s) whose time is not after the previous one skipped"
        )
        keep &= late
    t0 = int(t_ns[keep][0])
    trial = Trial(role=names.ROLE_SIMULATED, robot=naming.robot, sources=[str(path)], notes=notes)
    trial.meta.update(
        {
            "format": "choreonoid-worldlog",
            "bodies": bodies,
            "frames": nf,
            "skipped_rows": dropped + int((~keep).sum()),
            "time_origin_ns": t0,
        }
    )
    robot = next((b for b in range(len(bodies)) if _width(columns.get(("joints", b))) > 0), None)
    warned: set[str] = set()
    for target in sorted(columns, key=lambda k: (k[1], k[0], k[2:] if len(k) > 2 else ())):
        v = _assemble(columns[target], nf)[keep]
        present = ~np.all(np.isnan(v), axis=1) if v.shape[1] else np.zeros(v.shape[0], bool)
        if not present.any():
            continue
        t = t_ns[keep][present] - np.int64(t0)
        v = v[present]
        trial.add(_signal(target, bodies, robot, t, v, naming, devices, notes, warned))
    return trial


def float32_seconds_to_ns(t32: np.ndarray) -> np.ndarray:
    """float32 seconds to int64 ns: the coarsest decimal (1 s, 0.1 s, ... 1 ns) that rounds to the same
    float32, i.e. the time the simulator most likely had (``float32(0.04)`` is 0.039999999 s: 40 ms)."""
    exact = t32.astype(np.float64) * names.NS_PER_S
    out = np.rint(exact).astype(np.int64)
    done = np.zeros(t32.shape, dtype=bool)
    for k in range(9, 0, -1):
        step = 10**k
        cand = np.rint(exact / step).astype(np.int64) * step
        ok = ~done & ((cand / names.NS_PER_S).astype(np.float32) == t32)
        out[ok] = cand[ok]
        done |= ok
    return out


def _referenced(a: np.ndarray, pos: np.ndarray, path: Path, target: Target) -> np.ndarray:
    """The ``[int16 n][n floats]`` records at file positions ``pos`` (a device state left unchanged)."""
    if np.any(pos < 0) or np.any(pos + 2 > a.size):
        i = int(np.flatnonzero((pos < 0) | (pos + 2 > a.size))[0])
        raise ParseError(
            f"device {target[2]} of body {target[1]}: reference to byte {int(pos[i])} outside the file: {path}"
        )
    n = _gather(a, pos, 0, 2).view("<i2")[:, 0].astype(np.int64)
    width = int(n.max()) if n.size else 0
    out = np.full((pos.size, width), np.nan)
    for m in np.unique(n).tolist():
        if m <= 0:
            continue
        idx = np.flatnonzero(n == m)
        if np.any(pos[idx] + 2 + 4 * m > a.size):
            raise ParseError(f"device {target[2]} of body {target[1]}: a referenced state runs past the file: {path}")
        out[idx, :m] = _gather(a, pos[idx], 2, 4 * m).view("<f4").astype(np.float64)
    return out


def _width(parts: list[tuple[np.ndarray, np.ndarray]] | None) -> int:
    return max((v.shape[1] for _, v in parts), default=0) if parts else 0


def _assemble(parts: list[tuple[np.ndarray, np.ndarray]], nf: int) -> np.ndarray:
    """One (frames, width) block from the per-layout pieces; NaN where a frame has no value."""
    out = np.full((nf, _width(parts)), np.nan)
    for rows, v in parts:
        out[rows, : v.shape[1]] = v
    return out


def _signal(
    target: Target,
    bodies: list[str],
    robot: int | None,
    t: np.ndarray,
    v: np.ndarray,
    naming: JointNaming,
    devices: dict[str, list[str]],
    notes: list[str],
    warned: set[str],
) -> Signal:
    kind, b = target[0], target[1]
    body = bodies[b] if b < len(bodies) else f"body{b}"
    attrs: dict[str, Any] = {"body": body}
    is_robot = b == robot
    if kind == "links":
        pose = v[:, 0:7][:, [0, 1, 2, 4, 5, 6, 3]]  # x y z qw qx qy qz -> x y z qx qy qz qw
        if v.shape[1] == 7:
            name = names.BASE if is_robot else f"{body}/pose"
            return Signal.canonical(
                name, t, pose, names.POSE_COLUMNS, frame="world", unit="m", kind=names.KIND_POSE, attrs=attrs
            )
        links = v.reshape(v.shape[0], -1, 7)[:, :, [0, 1, 2, 4, 5, 6, 3]].reshape(v.shape[0], -1)
        cols = tuple(f"link{i}.{c}" for i in range(v.shape[1] // 7) for c in names.POSE_COLUMNS)
        return Signal(f"{body}/links", t, links, cols, unit="m", frame="world", kind=names.KIND_POSE, attrs=attrs)
    if kind == "joints":
        if is_robot:
            cols = naming.columns(v.shape[1], source=f"body '{body}'", notes=notes, warned=warned)
            return Signal.canonical(names.Q, t, v, cols, attrs=attrs)
        return Signal(
            f"{body}/q",
            t,
            v,
            tuple(f"j{i}" for i in range(v.shape[1])),
            unit="rad",
            kind=names.KIND_JOINT_POSITION,
            attrs=attrs,
        )
    k = int(target[2])
    dev_names = devices.get(body, [])
    dev = dev_names[k] if k < len(dev_names) else None
    attrs["device"] = k
    if dev is not None and v.shape[1] == 6:
        return Signal.canonical(names.wrench(dev), t, v, names.WRENCH_COLUMNS, frame=dev, attrs=attrs)
    if dev is not None and v.shape[1] == 3 and dev in _ACC:
        return Signal.canonical(names.imu_acc(dev), t, v, ("ax", "ay", "az"), frame=dev, attrs=attrs)
    if dev is not None and v.shape[1] == 3 and dev in _GYRO:
        return Signal.canonical(names.imu_gyro(dev), t, v, ("wx", "wy", "wz"), frame=dev, attrs=attrs)
    name = f"{body}/{dev}" if dev is not None else f"{body}/device{k}"
    return Signal(name, t, v, tuple(f"v{j}" for j in range(v.shape[1])), attrs=attrs)
