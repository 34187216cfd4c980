"""Legacy HRP-2 logs: column labels -> store Signals (joints, sensors, attitude, waist pose, ZMP)."""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from impactlog.parsers._common import (
    JointNaming,
    point_to_world,
)
from impactlog.parsers._legacy_layout import ACC_SENSORS, GYRO_SENSORS, RSTATE, _Options
from impactlog.parsers._legacy_rows import _Rows

from impactlog import names
from impactlog.spatial import matrix_to_quat, rpy_to_matrix
from impactlog.store import Signal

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
