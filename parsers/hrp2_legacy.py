"""Legacy HRP-2 logs (OpenHRP + Kawada/GRX hrpsys): ``<name>-astate.log`` and ``<name>-rstate.log``.

Layout (formats.md §1.7, from third-party readers, never checked against a real file): ASCII,
whitespace-separated, ``%`` lines are comments (the first one may hold column labels). The actual
state has 176 values per line: 40 joint-angle slots (HRP-2 uses the first 30), 40 torques, 40 servo
states, four force sensors (fx fy fz mx my mz each), two accelerometers, a gyro, the body attitude
(3x3), the waist position and rotation (3x3), ``clockv2`` (the time, column 175, not column 1) and
``ControlTimeV2``. The reference state has 100: 40 joint angles, 40 joint velocities, an acceleration,
the ZMP, the waist position and rotation, ``clockv2``, ``ControlTimeV2``.

Choreonoid's "HRPSYS Log File" importer reads files of this family by a ``%`` label header instead
(``JA0 .. JV0 .. TQ0 .. FX0 .. MX0 .. AX0 .. WX0 .. zmpX .. waistX .. waistR .. R P Y``); a file whose
value count is not the documented one is read that way, by its labels.

Assumptions (overridable, stated in the trial's notes): the four force sensors are RL, LL, RA, LA
(``rfsensor lfsensor rhsensor lhsensor``, the order of sot-torque-control's ``load_hrpsys_log.py``;
another reader calls the first one the left foot); 3x3 matrices are row-major; the reference ZMP's
frame is decided from the data (``zmp_frame="auto"``, see ``read_hrp2_legacy``).
"""

from __future__ import annotations

import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from impactlog.parsers._common import (
    NS_PER_S,
    AtomicOutput,
    JointNaming,
    format_time_s,
    parse_error,
    point_to_world,
    read_mapping,
    recover,
    warn,
)
from impactlog.parsers._legacy_rows import _check_clock, _header, _longest_line, _read_rows, _Rows
from impactlog.parsers._text import (
    BOM,
    MAX_FIELDS,
    MAX_LINE_BYTES,
    TOO_LONG,
)

from impactlog import names
from impactlog.errors import FormatError, ParseError
from impactlog.spatial import matrix_to_quat, quat_to_matrix, rpy_to_matrix
from impactlog.store import Signal, Trial

SLOTS = 40
ASTATE, RSTATE = "astate", "rstate"
SUFFIX = {ASTATE: "-astate.log", RSTATE: "-rstate.log"}
#: the order of sot-torque-control's reader (forceRL, forceLL, forceRA, forceLA)
DEFAULT_FORCE_SENSORS = names.FORCE_SENSORS
ACC_SENSORS = (names.GSENSOR, "gsensor1")
GYRO_SENSORS = (names.GYROMETER, "gyrometer1")
CHOREONOID_RATE_HZ = 200  # HrpsysLogLoader's frame rate for label files without a clock column
ZMP_FRAMES = ("auto", "world", "base_link")
EPOCH_2000_NS = 946_684_800 * NS_PER_S
_MAP_KEYS = {"force_sensors", "zmp_frame"}


def _matrix_labels(prefix: str) -> list[str]:
    return [f"{prefix}{i}{j}" for i in range(3) for j in range(3)]


def _xyz(prefix: str, suffix: str = "") -> list[str]:
    return [f"{prefix}{a}{suffix}" for a in "XYZ"]


def layout_labels(role: str) -> list[str]:
    """The documented column labels of a ``-astate.log`` (176) or ``-rstate.log`` (100), as the writer's
    ``%`` header spells them (``attM00..`` and ``waistM00..`` are the 3x3 matrices, row-major)."""
    joints = [f"JA{i}" for i in range(SLOTS)]
    if role == ASTATE:
        wrenches = [f"{c}{a}{s}" for s in range(4) for c in "FM" for a in "XYZ"]
        return [
            *joints,
            *(f"TQ{i}" for i in range(SLOTS)),
            *(f"SS{i}" for i in range(SLOTS)),
            *wrenches,
            *_xyz("A", "0"),
            *_xyz("A", "1"),
            *_xyz("W", "0"),
            *_matrix_labels("attM"),
            *_xyz("waistP"),
            *_matrix_labels("waistM"),
            "clockv2",
            "ControlTimeV2",
        ]
    return [
        *joints,
        *(f"JV{i}" for i in range(SLOTS)),
        *_xyz("accRef"),
        *_xyz("zmp"),
        *_xyz("waistP"),
        *_matrix_labels("waistM"),
        "clockv2",
        "ControlTimeV2",
    ]


WIDTH = {ASTATE: len(layout_labels(ASTATE)), RSTATE: len(layout_labels(RSTATE))}
assert WIDTH == {ASTATE: 176, RSTATE: 100}


# --- which file is which ---------------------------------------------------------------------------
def find_pair(path: str | os.PathLike[str]) -> tuple[str, dict[str, Path]]:
    """The basename and the files (``astate``, ``rstate``) selected by a basename or either file.

    A ``.log`` that is neither (a Choreonoid label file) counts as an actual-state file.

    Raises:
        ParseError: nothing matches (says what was looked for).
    """
    p = Path(path)
    for suf in SUFFIX.values():
        if p.name.endswith(suf):
            base = p.with_name(p.name[: -len(suf)])
            break
    else:
        if p.is_file():
            return str(p.with_suffix("")), {ASTATE: p}
        base = p
    recover(base)  # a write that a crash interrupted is completed first
    found = {r: base.with_name(base.name + s) for r, s in SUFFIX.items()}
    found = {r: f for r, f in found.items() if f.is_file()}
    if not found:
        raise ParseError(
            f"no legacy HRP-2 log matches '{base.name}' (looked for {base.name}-astate.log and "
            f"{base.name}-rstate.log in {base.parent.resolve()})"
        )
    return str(base), found


def looks_like_legacy(path: str | os.PathLike[str]) -> bool:
    """True for ``*-astate.log`` / ``*-rstate.log``, a basename with one of them, or a text ``.log``
    whose first non-blank character is ``%`` (Choreonoid's label variant)."""
    p = Path(path)
    if p.name.endswith(tuple(SUFFIX.values())):
        return True
    if p.suffix.lower() == ".log" and p.is_file():
        with open(p, "rb") as f:
            return f.read(4096).lstrip().startswith(b"%")
    return not p.is_file() and any(p.with_name(p.name + s).is_file() for s in SUFFIX.values())


# --- labels -> signals -----------------------------------------------------------------------------
_JOINT = re.compile(r"^(JA|JV|TQ|SS)(\d+)$")
_SENSOR = re.compile(r"^([FMAW])([XYZ])(\d*)$")
_MATRIX = re.compile(r"^(attM|waistM)([0-2])([0-2])$")
_AXIS = {"X": 0, "Y": 1, "Z": 2, "R": 0, "P": 1}


def _classify(labels: Sequence[str]) -> list[tuple[Any, ...]]:
    """What each column is: ``("joint", kind, slot)``, ``("wrench", sensor, component)``, ``("acc" |
    "gyro", sensor, axis)``, ``("zmp" | "waist_pos" | "waist_rpy" | "att_rpy" | "acc_ref", axis)``,
    ``("waist_rot" | "att_rot", k)``, ``("time",)``, ``("control_time",)`` or ``("other", label)``.
    Choreonoid's rule: of the ``waist*`` labels the first three are the position, the next R P Y."""
    out: list[tuple[Any, ...]] = []
    waist_seen = 0
    for lab in labels:
        if m := _JOINT.match(lab):
            out.append(("joint", m.group(1), int(m.group(2))))
        elif m := _SENSOR.match(lab):
            kind, axis, idx = m.group(1), _AXIS[m.group(2)], int(m.group(3) or 0)
            if kind in "FM":
                out.append(("wrench", idx, axis + (3 if kind == "M" else 0)))
            else:
                out.append(("acc" if kind == "A" else "gyro", idx, axis))
        elif m := _MATRIX.match(lab):
            out.append(("att_rot" if m.group(1) == "attM" else "waist_rot", 3 * int(m.group(2)) + int(m.group(3))))
        elif m := re.match(r"^zmp([XYZ])$", lab):
            out.append(("zmp", _AXIS[m.group(1)]))
        elif m := re.match(r"^accRef([XYZ])$", lab):
            out.append(("acc_ref", _AXIS[m.group(1)]))
        elif m := re.match(r"^waistP?([XYZRP])$", lab):
            if waist_seen < 3 and m.group(1) in "XYZ":
                out.append(("waist_pos", _AXIS[m.group(1)]))
            else:
                out.append(("waist_rpy", {"R": 0, "P": 1, "Y": 2}[m.group(1)] if m.group(1) in "RPY" else 9))
            waist_seen += 1
        elif lab in ("R", "P", "Y"):
            out.append(("att_rpy", "RPY".index(lab)))
        elif lab.lower() == "clockv2":
            out.append(("time",))
        elif lab == "ControlTimeV2":
            out.append(("control_time",))
        else:
            out.append(("other", lab))
    return out


@dataclass(frozen=True)
class _Options:
    force_sensors: tuple[str, ...]
    zmp_frame: str


def _options(
    mapping: str | os.PathLike[str] | Mapping[str, Any] | None,
    force_sensors: Sequence[str] | None,
    zmp_frame: str | None,
) -> _Options:
    cfg, src = read_mapping(mapping, sorted(_MAP_KEYS), "legacy HRP-2 log mapping")
    fs = tuple(force_sensors if force_sensors is not None else cfg.get("force_sensors", DEFAULT_FORCE_SENSORS))
    if len(fs) != 4 or len(set(fs)) != 4 or not all(isinstance(s, str) and s for s in fs):
        raise ParseError(f"force_sensors must be 4 distinct sensor names (slots 0..3), found {list(fs)}: {src}")
    zf = zmp_frame if zmp_frame is not None else cfg.get("zmp_frame", "auto")
    if zf not in ZMP_FRAMES:
        raise ParseError(f"zmp_frame must be one of {', '.join(ZMP_FRAMES)}, found '{zf}': {src}")
    return _Options(fs, str(zf))


def read_hrp2_legacy(
    path: str | os.PathLike[str] | Sequence[str | os.PathLike[str]],
    *,
    naming: JointNaming,
    lenient: bool = False,
    mapping: str | os.PathLike[str] | Mapping[str, Any] | None = None,
    force_sensors: Sequence[str] | None = None,
    zmp_frame: str | None = None,
) -> Trial:
    """Read a legacy HRP-2 log pair (or one of its files, or a Choreonoid label file).

    Args:
        path: the basename (``walk`` for ``walk-astate.log`` + ``walk-rstate.log``), either file, both
            files, or a ``%``-labelled ``.log``.
        naming: joint names; the first ``len(naming.names)`` of the 40 slots are the robot's joints
            (the shipped 30-joint humanoid is HRP-2's order).
        lenient: skip and count damaged lines instead of failing.
        mapping: a dict or TOML file with ``force_sensors`` and / or ``zmp_frame`` (the CLI's ``--mapping``).
        force_sensors: the names of force-sensor slots 0..3 (default ``rfsensor lfsensor rhsensor
            lhsensor``, i.e. RL LL RA LA).
        zmp_frame: frame of the reference ZMP: ``world``, ``base_link`` (converted to the world with the
            reference waist pose), or ``auto`` (default): ``base_link`` when its median height is more than
            0.3 m below the reference waist's origin... i.e. when it lies near the floor only once seen from
            the waist, else ``world``.

    Returns:
        A measured Trial: ``q tau servo_state wrench/<s> imu/gsensor/acc imu/gsensor1/acc
        imu/gyrometer/gyro imu/gsensor/orientation base control_time`` from the actual state, ``q_ref
        dq_ref acc_ref zmp_ref base_ref control_time_ref`` from the reference state; times from the
        ``clockv2`` columns (t = 0 at the earlier first sample of the two files).

    Raises:
        ParseError: a basename matching nothing, an empty file, a line with a wrong value count or a
            non-number, a clock going backwards (each with ``file:line``), a label header whose count
            differs from the lines'.
    """
    opts = _options(mapping, force_sensors, zmp_frame)
    if isinstance(path, str | os.PathLike):
        _, files = find_pair(path)
    else:
        files = {}
        for f in map(Path, path):
            role = RSTATE if f.name.endswith(SUFFIX[RSTATE]) else ASTATE
            if role in files:
                raise ParseError(f"two {role} files given: {files[role]} and {f}")
            files[role] = f
    notes: list[str] = []
    warned: set[str] = set()
    parsed: dict[str, tuple[list[tuple[Any, ...]], _Rows, Path]] = {}
    for role, f in files.items():
        parsed[role] = _read_file(f, role, lenient, notes)
    starts = [int(r.t_ns[0]) for _, r, _ in parsed.values() if r.t_ns is not None]
    t0 = min(starts) if starts else 0
    start_ns = t0 if t0 >= EPOCH_2000_NS else None
    trial = Trial(
        role=names.ROLE_MEASURED,
        robot=naming.robot,
        sources=[str(f) for f in files.values()],
        start_ns=start_ns,
        notes=notes,
    )
    if start_ns is None:
        trial.meta["time_origin_ns"] = t0
    trial.meta["format"] = "hrp2-legacy"
    trial.meta["skipped_rows"] = sum(len(r.skipped) for _, r, _ in parsed.values())
    if any(k[0] == "wrench" for kinds, _, _ in parsed.values() for k in kinds):
        notes.append(
            f"force-sensor slots 0..3 assumed to be {', '.join(opts.force_sensors)} (RL LL RA LA, as "
            "sot-torque-control reads them; another reader names slot 0 the left foot): override with "
            "force_sensors= or a mapping's force_sensors"
        )
    for role, (kinds, rows, f) in parsed.items():
        for sig in _signals(role, kinds, rows, f, t0, naming, opts, notes, warned):
            trial.add(sig)
    return trial


def _read_file(f: Path, role: str, lenient: bool, notes: list[str]) -> tuple[list[tuple[Any, ...]], _Rows, Path]:
    try:
        raw = f.read_bytes()
    except OSError as exc:
        raise ParseError(f"cannot read the legacy HRP-2 log ({exc.strerror}): {f}") from None
    raw = raw.removeprefix(BOM)  # a BOM before the % header (an editor's save) is not a character of it
    longest, at = _longest_line(raw)
    if longest > MAX_LINE_BYTES and not lenient:
        raise parse_error(f, at, TOO_LONG + " (use --lenient to skip bad lines)")
    labels, header_line, width, first_data = _header(raw)
    if width == 0:
        raise ParseError(f"empty file (no data lines): {f}")
    if width > MAX_FIELDS:
        raise parse_error(f, first_data, f"{width} values on one line (the limit is {MAX_FIELDS})")
    if width == WIDTH[role]:
        if labels is not None and len(labels) == width and labels != layout_labels(role):
            notes.append(
                f"{f.name}: {width} values per line, read in the documented {role} layout (header labels ignored)"
            )
        kinds = _classify(layout_labels(role))
        what = f"the documented {SUFFIX[role]} layout"
    elif labels is not None:
        if len(labels) != width:
            raise parse_error(
                f,
                header_line,
                f"the % header names {len(labels)} columns but most data lines have {width} values",
            )
        kinds = _classify(labels)
        what = "one per header label"
    else:
        raise ParseError(
            f"expected {WIDTH[role]} values per line (the {SUFFIX[role]} layout) or a % header with one label "
            f"per column, found {width} values and no labels: {f}"
        )
    tcols = [j for j, k in enumerate(kinds) if k[0] == "time"]
    rows = _check_clock(f, _read_rows(f, raw, width, tcols[0] if tcols else None, what, lenient), lenient)
    if not tcols:
        rate = CHOREONOID_RATE_HZ
        t = np.arange(rows.values.shape[0], dtype=np.int64) * (NS_PER_S // rate)
        rows = _Rows(rows.values, t, rows.lines, rows.skipped)
        warn(notes, f"{f.name} has no clockv2 column: frames taken {1000 // rate} ms apart (Choreonoid's {rate} Hz)")
    for lineno, reason in rows.skipped[:20]:
        notes.append(f"skipped {f.name}:{lineno}: {reason}")
    if rows.skipped:
        warn(notes, f"{f}: {len(rows.skipped)} line(s) skipped")
    return kinds, rows, f


def _signals(
    role: str,
    kinds: list[tuple[Any, ...]],
    rows: _Rows,
    f: Path,
    t0: int,
    naming: JointNaming,
    opts: _Options,
    notes: list[str],
    warned: set[str],
) -> list[Signal]:
    assert rows.t_ns is not None
    t = rows.t_ns - np.int64(t0)
    v = rows.values
    ref = role == RSTATE
    attrs = {"file": f.name}
    out: list[Signal] = []

    def cols_of(kind: str) -> dict[Any, int]:
        return {k[1:] if len(k) > 2 else k[1]: j for j, k in enumerate(kinds) if k[0] == kind}

    joint = {(k[1], k[2]): j for j, k in enumerate(kinds) if k[0] == "joint"}  # (JA|JV|TQ|SS, slot) -> column
    joint_names = {"JA": names.Q_REF if ref else names.Q, "JV": "dq_ref" if ref else names.DQ}
    joint_names |= {"TQ": "tau_ref" if ref else names.TAU, "SS": "servo_state"}
    for kind, sig_name in joint_names.items():
        slots = sorted(s for kk, s in joint if kk == kind)
        if not slots:
            continue
        n = len(naming.names) if naming.names is not None and len(naming.names) <= len(slots) else None
        if n is not None:
            used, cols = slots[:n], naming.names
        else:
            used = slots
            cols = naming.columns(
                len(slots), source=f"'{f.name}' ({len(slots)} {kind} slots)", notes=notes, warned=warned
            )
        assert cols is not None
        block = v[:, [joint[(kind, s)] for s in used]]
        unit, sk = names.CANONICAL.get(sig_name, ("", names.KIND_OTHER))
        if sig_name in ("dq_ref", "tau_ref"):
            unit, sk = names.CANONICAL[names.DQ if kind == "JV" else names.TAU]
        if sig_name == "servo_state":
            unit, sk = "", names.KIND_OTHER
        out.append(
            Signal(sig_name, t, block, cols, unit=unit, kind=sk, attrs={**attrs, "slots": f"{kind}0..{kind}{used[-1]}"})
        )
        rest = slots[len(used) :]
        if rest:
            extra = v[:, [joint[(kind, s)] for s in rest]]
            if np.any(extra != 0):
                out.append(
                    Signal(
                        f"{sig_name}_unused_slots",
                        t,
                        extra,
                        tuple(f"{kind}{s}" for s in rest),
                        unit=unit,
                        kind=sk,
                        attrs=attrs,
                    )
                )
            elif "unused" not in warned:
                warned.add("unused")
                notes.append(f"{f.name}: joint slots {rest[0]}..{rest[-1]} are all zero (unused) and not kept")
    wr = cols_of("wrench")
    for idx in sorted({k[0] for k in wr}):
        comps = sorted(c for i, c in wr if i == idx)
        sensor = opts.force_sensors[idx] if idx < 4 else f"force{idx}"
        sig = names.wrench(sensor) if not ref else f"wrench_ref/{sensor}"
        out.append(
            Signal.canonical(
                sig,
                t,
                v[:, [wr[(idx, c)] for c in comps]],
                [names.WRENCH_COLUMNS[c] for c in comps],
                frame=sensor,
                attrs={**attrs, "slot": idx},
            )
        )
    for kind, sensors, colnames, fn in (
        ("acc", ACC_SENSORS, ("ax", "ay", "az"), names.imu_acc),
        ("gyro", GYRO_SENSORS, ("wx", "wy", "wz"), names.imu_gyro),
    ):
        got = cols_of(kind)
        for idx in sorted({k[0] for k in got}):
            axes = sorted(a for i, a in got if i == idx)
            sensor = sensors[idx] if idx < len(sensors) else f"{sensors[0]}{idx}"
            out.append(
                Signal.canonical(
                    fn(sensor),
                    t,
                    v[:, [got[(idx, a)] for a in axes]],
                    [colnames[a] for a in axes],
                    frame=sensor,
                    attrs=attrs,
                )
            )
    att_rot, att_rpy = cols_of("att_rot"), cols_of("att_rpy")
    if len(att_rot) == 9 or len(att_rpy) == 3:
        rot = (
            v[:, [att_rot[k] for k in range(9)]].reshape(-1, 3, 3)
            if len(att_rot) == 9
            else rpy_to_matrix(v[:, [att_rpy[a] for a in range(3)]])
        )
        out.append(
            Signal(
                f"{names.IMU_PREFIX}{ACC_SENSORS[0]}/orientation",
                t,
                matrix_to_quat(rot),
                ("qx", "qy", "qz", "qw"),
                frame="world",
                kind=names.KIND_OTHER,
                attrs={**attrs, "from": "body attitude 3x3" if len(att_rot) == 9 else "R P Y"},
            )
        )
    base = _pose(cols_of("waist_pos"), cols_of("waist_rot"), cols_of("waist_rpy"), v)
    if base is not None:
        out.append(
            Signal.canonical(
                "base_ref" if ref else names.BASE,
                t,
                base,
                names.POSE_COLUMNS,
                frame="world",
                unit="m",
                kind=names.KIND_POSE,
                attrs=attrs,
            )
        )
    zmp = cols_of("zmp")
    if len(zmp) == 3:
        p = v[:, [zmp[a] for a in range(3)]]
        out.append(_zmp_signal(names.ZMP_REF if ref else names.ZMP, t, p, base, opts.zmp_frame, f, notes, attrs))
    acc_ref = cols_of("acc_ref")
    if acc_ref:
        axes = sorted(acc_ref)
        out.append(
            Signal(
                "acc_ref",
                t,
                v[:, [acc_ref[a] for a in axes]],
                tuple(names.XYZ[a] for a in axes),
                unit="m/s^2",
                kind=names.KIND_ACCELERATION,
                attrs=attrs,
            )
        )
    ct = [j for j, k in enumerate(kinds) if k[0] == "control_time"]
    if ct:
        out.append(
            Signal(
                "control_time_ref" if ref else "control_time",
                t,
                v[:, ct],
                ("s",),
                unit="s",
                kind=names.KIND_SCALAR,
                attrs=attrs,
            )
        )
    others = [(j, k[1]) for j, k in enumerate(kinds) if k[0] == "other" or (k[0] == "waist_rpy" and k[1] == 9)]
    out.extend(_other_signals(others, t, v, attrs, ref))
    return out


def _pose(pos: dict[Any, int], rot: dict[Any, int], rpy: dict[Any, int], v: np.ndarray) -> np.ndarray | None:
    """(n, 7) x y z qx qy qz qw from a waist position and a 3x3 matrix (row-major) or R P Y."""
    if len(pos) != 3 or (len(rot) != 9 and len(rpy) != 3):
        return None
    xyz = v[:, [pos[a] for a in range(3)]]
    m = (
        v[:, [rot[k] for k in range(9)]].reshape(-1, 3, 3)
        if len(rot) == 9
        else rpy_to_matrix(v[:, [rpy[a] for a in range(3)]])
    )
    return np.hstack([xyz, matrix_to_quat(m)])


def _zmp_signal(
    name: str, t: np.ndarray, p: np.ndarray, base: np.ndarray | None, frame: str, f: Path, notes: list[str], attrs: dict
) -> Signal:
    """The ZMP in the world: as written (``world``), or from the waist frame (``base_link``; ``auto``
    picks it when the point lies more than 0.3 m below the waist's origin, i.e. about the waist height
    below it, while its world height would then be near the floor)."""
    chosen = frame
    if frame == "auto":
        chosen = "world"
        if base is not None:
            below = float(np.median(p[:, 2]))
            world_z = float(np.median(point_to_world(p, base)[:, 2]))
            if below < -0.3 and abs(world_z) < abs(below):
                chosen = "base_link"
        why = (
            "its height is about the waist's below the waist origin" if chosen == "base_link" else "it lies near z = 0"
        )
        notes.append(f"{f.name}: the ZMP frame is not documented; taken as {chosen} ({why}); override with zmp_frame=")
    if chosen == "base_link":
        if base is None:
            return Signal.canonical(name, t, p, names.XYZ, frame="base_link", attrs=attrs)
        return Signal.canonical(
            name, t, point_to_world(p, base), names.XYZ, frame="world", attrs={**attrs, "converted_from": "base_link"}
        )
    return Signal.canonical(name, t, p, names.XYZ, frame="world", attrs=attrs)


def _other_signals(others: list[tuple[int, str]], t: np.ndarray, v: np.ndarray, attrs: dict, ref: bool) -> list[Signal]:
    """Unrecognised labels under their own names: ``SS0 SS1 ..`` (a shared prefix + index) form one
    signal ``SS``, a lone label its own one-column signal."""
    groups: dict[str, list[tuple[int, str]]] = {}
    for j, lab in others:
        prefix = re.sub(r"\d+$", "", lab) or lab
        groups.setdefault(prefix, []).append((j, lab))
    out = []
    for prefix, members in groups.items():
        if len(members) == 1:
            members_name = members[0][1]
            out.append(
                Signal(members_name + ("_ref" if ref else ""), t, v[:, [members[0][0]]], ("value",), attrs=attrs)
            )
        else:
            out.append(
                Signal(
                    prefix + ("_ref" if ref else ""),
                    t,
                    v[:, [j for j, _ in members]],
                    tuple(lab for _, lab in members),
                    attrs=attrs,
                )
            )
    return out


# --- writer ----------------------------------------------------------------------------------------
def write_hrp2_legacy(
    trial: Trial, basename: str | os.PathLike[str], *, force_sensors: Sequence[str] = DEFAULT_FORCE_SENSORS
) -> list[Path]:
    """Write ``<basename>-astate.log`` (from ``q``'s clock) and ``<basename>-rstate.log`` (from
    ``q_ref``'s) in the documented layout, with a ``%`` label header.

    Every signal written to a file must have samples at exactly its clock's times; a quantity the trial
    does not have is written as zeros (the legacy layout has no "absent"). Values are printed with
    Python's shortest round-trip repr and ``clockv2`` as exact decimal seconds, so a read returns the
    same float64 and int64 ns (``control_time`` defaults to ``clockv2``).

    Raises:
        FormatError: no ``q`` and no ``q_ref``, more than 40 joints, or a signal on another clock.
    """
    out_base = Path(basename)
    origin = trial.start_ns if trial.start_ns is not None else int(trial.meta.get("time_origin_ns", 0))
    plans: list[tuple[Path, list[str], list[list[Any]]]] = []
    for role, clock in ((ASTATE, names.Q), (RSTATE, names.Q_REF)):
        q = trial.get(clock)
        if q is None:
            continue
        labels = layout_labels(role)
        idx = {lab: j for j, lab in enumerate(labels)}
        block = np.zeros((q.rows, len(labels)))

        def put(
            name: str,
            cols: Sequence[str],
            vals: np.ndarray,
            role: str = role,
            q: Signal = q,
            block: np.ndarray = block,
            idx: dict[str, int] = idx,
        ) -> None:
            block[:, [idx[c] for c in cols]] = _on_clock(trial, name, q, role, vals)

        if q.values.shape[1] > SLOTS:
            raise FormatError(f"'{clock}' has {q.values.shape[1]} joints; the legacy layout has {SLOTS} slots")
        joint_sigs = [
            (clock, "JA"),
            ("tau" if role == ASTATE else "", "TQ"),
            ("servo_state" if role == ASTATE else "", "SS"),
        ]
        joint_sigs.append(("dq_ref" if role == RSTATE else "", "JV"))
        for name, kind in joint_sigs:
            s = trial.get(name) if name else None
            if s is not None:
                put(name, [f"{kind}{i}" for i in range(s.values.shape[1])], s.values)
        if role == ASTATE:
            for i, sensor in enumerate(force_sensors):
                s = trial.get(names.wrench(sensor))
                if s is not None:
                    put(s.name, [f"{c}{a}{i}" for c in "FM" for a in "XYZ"], s.select(names.WRENCH_COLUMNS).values)
            for i, sensor in enumerate(ACC_SENSORS):
                s = trial.get(names.imu_acc(sensor))
                if s is not None:
                    put(s.name, _xyz("A", str(i)), s.values)
            s = trial.get(names.imu_gyro(GYRO_SENSORS[0]))
            if s is not None:
                put(s.name, _xyz("W", "0"), s.values)
            s = trial.get(f"{names.IMU_PREFIX}{ACC_SENSORS[0]}/orientation")
            if s is not None:
                put(s.name, _matrix_labels("attM"), quat_to_matrix(s.values).reshape(-1, 9))
        else:
            s = trial.get("acc_ref")
            if s is not None:
                put(s.name, _xyz("accRef"), s.values)
            s = trial.get(names.ZMP_REF)
            if s is not None:
                if s.frame not in ("world", ""):
                    raise FormatError(f"'{names.ZMP_REF}' is in frame '{s.frame}'; the writer writes world ZMPs")
                put(s.name, _xyz("zmp"), s.values)
        base = trial.get(names.BASE if role == ASTATE else "base_ref")
        if base is not None:
            put(base.name, _xyz("waistP"), base.values[:, 0:3])
            put(base.name, _matrix_labels("waistM"), quat_to_matrix(base.values[:, 3:7]).reshape(-1, 9))
        ct = trial.get("control_time" if role == ASTATE else "control_time_ref")
        t_abs = q.t_ns + np.int64(origin)
        block[:, idx["ControlTimeV2"]] = (
            _on_clock(trial, ct.name, q, role, ct.values)[:, 0] if ct is not None else t_abs / NS_PER_S
        )
        columns: list[list[Any]] = [block[:, j].tolist() for j in range(len(labels))]
        columns[idx["clockv2"]] = format_time_s(t_abs)
        plans.append((out_base.with_name(out_base.name + SUFFIX[role]), labels, columns))
    if not plans:
        raise FormatError(f"nothing to write: the legacy HRP-2 layout needs '{names.Q}' and / or '{names.Q_REF}'")
    old = [out_base.with_name(out_base.name + suf) for suf in SUFFIX.values()]
    with AtomicOutput(group=out_base, replaces=old) as atomic:  # the pair replaces the old pair as a whole
        for final, labels, columns in plans:
            fmt = " ".join("%s" if lab == "clockv2" else "%r" for lab in labels)
            with open(atomic.path(final), "w", encoding="ascii", newline="\n") as fh:
                fh.write("%" + " ".join(labels) + "\n")
                rows = zip(*columns, strict=True)
                fh.write("".join(fmt % r + "\n" for r in rows))
    return atomic.finals


def _on_clock(trial: Trial, name: str, clock: Signal, role: str, vals: np.ndarray) -> np.ndarray:
    s = trial[name]
    if s.rows != clock.rows or not np.array_equal(s.t_ns, clock.t_ns):
        raise FormatError(
            f"signal '{name}' has {s.rows} samples at other times than '{clock.name}' ({clock.rows}); a "
            f"{SUFFIX[role]} holds one clock: resample it first"
        )
    return vals
