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
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from impactlog.parsers._common import (
    NS_PER_S,
    JointNaming,
    MappingSource,
    parse_error,
    warn,
)
from impactlog.parsers._legacy_layout import (
    ACC_SENSORS,
    ASTATE,
    CHOREONOID_RATE_HZ,
    DEFAULT_FORCE_SENSORS,
    EPOCH_2000_NS,
    GYRO_SENSORS,
    RSTATE,
    SLOTS,
    SUFFIX,
    WIDTH,
    ZMP_FRAMES,
    _options,
    find_pair,
    layout_labels,
    looks_like_legacy,
)
from impactlog.parsers._legacy_rows import _check_clock, _header, _longest_line, _read_rows, _Rows
from impactlog.parsers._legacy_signals import _classify, _signals
from impactlog.parsers._legacy_write import write_hrp2_legacy
from impactlog.parsers._text import (
    BOM,
    MAX_FIELDS,
    MAX_LINE_BYTES,
    TOO_LONG,
)

from impactlog import names
from impactlog.errors import ParseError
from impactlog.store import Trial

__all__ = [  # the format's public names, wherever they are defined (layout, writer)
    "ACC_SENSORS",
    "ASTATE",
    "CHOREONOID_RATE_HZ",
    "DEFAULT_FORCE_SENSORS",
    "GYRO_SENSORS",
    "RSTATE",
    "SLOTS",
    "SUFFIX",
    "WIDTH",
    "ZMP_FRAMES",
    "find_pair",
    "layout_labels",
    "looks_like_legacy",
    "read_hrp2_legacy",
    "write_hrp2_legacy",
]


def read_hrp2_legacy(
    path: str | os.PathLike[str] | Sequence[str | os.PathLike[str]],
    *,
    naming: JointNaming,
    lenient: bool = False,
    mapping: MappingSource = None,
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
