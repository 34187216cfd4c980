"""hrpsys SequencePlayer pattern files: ``<basename>.pos .zmp .waist .hip .gsens .torque .wrenches
.optionaldata`` (formats.md §2), read with the loader's semantics and written for ``loadPattern``.

Each file is ``time v1 ... vN`` per row; only time *differences* matter (``seqplay::loadPattern`` ignores
the first row's time), so every file is read on its own clock starting at t = 0. ``.zmp`` is in the
base (root) link frame and is converted to the world with ``.waist`` when present; ``.waist`` is
``x y z roll pitch yaw`` with R = Rz(yaw) Ry(pitch) Rx(roll).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from impactlog.parsers._common import (
    AtomicOutput,
    JointNaming,
    base_at,
    format_time_s,
    point_to_base,
    point_to_world,
    recover,
    warn,
)
from impactlog.parsers._text import read_numeric_text, skipped_notes

from impactlog import names
from impactlog.errors import FormatError, ParseError
from impactlog.spatial import matrix_to_quat, matrix_to_rpy, quat_to_matrix, rpy_to_matrix
from impactlog.store import Signal, Trial

EXTENSIONS = ("pos", "zmp", "waist", "hip", "gsens", "torque", "wrenches", "optionaldata")
WIDTH = {"zmp": 3, "waist": 6, "hip": 3, "gsens": 3}


def find_pattern(path: str | os.PathLike[str]) -> tuple[str, list[Path]]:
    """The basename and the pattern files from a basename or any one pattern file.

    Raises:
        ParseError: no ``<basename>.<ext>`` exists (lists the extensions looked for).
    """
    p = Path(path)
    base = p.with_suffix("") if p.suffix.lstrip(".") in EXTENSIONS else p
    recover(base)  # a write that a crash interrupted is completed first
    files = [base.with_name(f"{base.name}.{e}") for e in EXTENSIONS]
    files = [f for f in files if f.is_file()]
    if not files:
        raise ParseError(
            f"no SequencePlayer pattern files match '{base.name}' (looked for "
            f"{', '.join('.' + e for e in EXTENSIONS)} in {base.parent.resolve()})"
        )
    return str(base), files


def read_pattern(
    path: str | os.PathLike[str] | Sequence[str | os.PathLike[str]],
    *,
    naming: JointNaming,
    lenient: bool = False,
    sensors: Sequence[str] = names.FORCE_SENSORS,
) -> Trial:
    """Read a pattern set into a designed Trial.

    Args:
        path: basename, one of the files, or a list of the files.
        naming: joint names for ``.pos`` and ``.torque``.
        lenient: skip and count bad rows instead of failing.
        sensors: force-sensor names in sensor-id order, for the 6-column blocks of ``.wrenches``.

    Returns:
        Signals ``q`` (.pos), ``zmp_ref`` (.zmp, world when ``.waist`` exists, else ``frame="base_link"``),
        ``base`` (.waist), ``hip`` (.hip, r p y), ``imu/gsensor/acc`` (.gsens), ``tau`` (.torque),
        ``wrench/<sensor>`` (.wrenches) and ``optionaldata``.
    """
    if isinstance(path, str | os.PathLike):
        _, files = find_pattern(path)
    else:
        files = [Path(f) for f in path]
    notes: list[str] = []
    warned: set[str] = set()
    trial = Trial(role=names.ROLE_DESIGNED, robot=naming.robot, sources=[str(f) for f in files], notes=notes)
    trial.meta["format"] = "hrpsys-seq"
    raw: dict[str, tuple[np.ndarray, np.ndarray, Path]] = {}
    skipped = 0
    for f in files:
        ext = f.suffix.lstrip(".")
        r = read_numeric_text(f, lenient=lenient, width=WIDTH.get(ext), what="values")
        notes.extend(skipped_notes(f.name, r.skipped))
        skipped += len(r.skipped)
        raw[ext] = (r.t_ns, r.values, f)
    # one origin for the set (the earliest first time), kept in the metadata: a row skipped at the top of
    # a file (lenient) does not shift the times of the rows after it
    origin = min(int(t[0]) for t, _, _ in raw.values())
    raw = {ext: (t - np.int64(origin), v, f) for ext, (t, v, f) in raw.items()}
    trial.meta["time_origin_ns"] = origin
    trial.meta["skipped_rows"] = skipped
    if skipped:
        warn(notes, f"{skipped} row(s) skipped in the pattern files")
    base: Signal | None = None
    if "waist" in raw:
        t, v, _ = raw["waist"]
        base = Signal.canonical(
            names.BASE,
            t,
            np.hstack([v[:, 0:3], matrix_to_quat(rpy_to_matrix(v[:, 3:6]))]),
            names.POSE_COLUMNS,
            frame="world",
            attrs={"file": ".waist"},
        )
        trial.add(base)
    if "hip" in raw:
        t, v, _ = raw["hip"]
        trial.add(Signal("hip", t, v, ("r", "p", "y"), unit="rad", frame="world", attrs={"file": ".hip"}))
        if base is not None:
            trial.notes.append("both .hip and .waist exist: hrpsys loadPattern then ignores .waist")
    for ext, (t, v, f) in raw.items():
        attrs = {"file": f".{ext}"}
        if ext == "pos":
            cols = naming.columns(v.shape[1], source=f"'{f.name}'", notes=notes, warned=warned)
            trial.add(Signal.canonical(names.Q, t, v, cols, attrs=attrs))
        elif ext == "torque":
            cols = naming.columns(v.shape[1], source=f"'{f.name}'", notes=notes, warned=warned)
            trial.add(Signal.canonical(names.TAU, t, v, cols, attrs=attrs))
        elif ext == "zmp":
            if base is None:
                trial.add(Signal.canonical(names.ZMP_REF, t, v, names.XYZ, frame="base_link", attrs=attrs))
            else:
                world = point_to_world(v, base_at(base.t_ns, base.values, t))
                trial.add(
                    Signal.canonical(
                        names.ZMP_REF,
                        t,
                        world,
                        names.XYZ,
                        frame="world",
                        attrs={**attrs, "converted_from": "base_link"},
                    )
                )
        elif ext == "gsens":
            trial.add(
                Signal.canonical(
                    names.imu_acc(names.GSENSOR), t, v, ("ax", "ay", "az"), frame=names.GSENSOR, attrs=attrs
                )
            )
        elif ext == "wrenches":
            if v.shape[1] % 6:
                raise ParseError(f"expected 6 values per force sensor, found {v.shape[1]} columns: {f}")
            k = v.shape[1] // 6
            sens = list(sensors[:k]) + [f"fsensor{i}" for i in range(len(sensors), k)]
            for i, s in enumerate(sens):
                trial.add(
                    Signal.canonical(
                        names.wrench(s),
                        t,
                        v[:, 6 * i : 6 * i + 6],
                        names.WRENCH_COLUMNS,
                        frame=s,
                        attrs={**attrs, "block": i},
                    )
                )
        elif ext == "optionaldata":
            trial.add(Signal("optionaldata", t, v, tuple(f"v{j}" for j in range(v.shape[1])), attrs=attrs))
    return trial


def write_pattern(
    trial: Trial, basename: str | os.PathLike[str], *, sensors: Sequence[str] = names.FORCE_SENSORS
) -> list[Path]:
    """Write the pattern files ``loadPattern(basename, tm)`` reads.

    ``.pos`` from ``q`` (or ``q_ref``), ``.waist`` from ``base`` (x y z r p y), ``.zmp`` from ``zmp_ref``
    (or ``zmp``) in the base-link frame, ``.gsens`` from the gsensor acceleration, ``.torque`` from
    ``tau``, ``.wrenches`` from ``wrench/<sensor>`` in ``sensors`` order (they must share one clock),
    ``.hip`` from ``hip`` and ``.optionaldata`` from ``optionaldata``. Times are written exactly (decimal
    seconds of the int64 ns) and values with Python's shortest round-trip repr, so a read gives the same
    float64 back.

    Returns:
        The files written (renamed into place only when all were written).

    Raises:
        FormatError: nothing to write, or a world ZMP with no base pose to convert it.
    """
    base_path = Path(basename)
    plan: list[tuple[str, np.ndarray, np.ndarray]] = []
    q = trial.get(names.Q) or trial.get(names.Q_REF)
    if q is not None:
        plan.append(("pos", q.t_ns, q.values))
    base = trial.get(names.BASE)
    if base is not None:
        rpy = matrix_to_rpy(quat_to_matrix(base.values[:, 3:7]))
        plan.append(("waist", base.t_ns, np.hstack([base.values[:, 0:3], rpy])))
    zmp = trial.get(names.ZMP_REF) or trial.get(names.ZMP)
    if zmp is not None:
        if zmp.frame in ("base_link", "WAIST", "base"):
            v = zmp.values
        elif base is None:
            raise FormatError(
                f"signal '{zmp.name}' is in frame '{zmp.frame or 'world'}'; the .zmp file is in the "
                "base-link frame and the trial has no 'base' pose to convert it"
            )
        else:
            v = point_to_base(zmp.values, base_at(base.t_ns, base.values, zmp.t_ns))
        plan.append(("zmp", zmp.t_ns, v))
    acc = trial.get(names.imu_acc(names.GSENSOR)) or next(
        (s for s in trial if s.name.startswith(names.IMU_PREFIX) and s.name.endswith("/acc")), None
    )
    if acc is not None:
        plan.append(("gsens", acc.t_ns, acc.values))
    if names.TAU in trial:
        plan.append(("torque", trial[names.TAU].t_ns, trial[names.TAU].values))
    wr = [trial[names.wrench(s)] for s in sensors if names.wrench(s) in trial]
    if wr:
        if any(not np.array_equal(w.t_ns, wr[0].t_ns) for w in wr):
            raise FormatError(
                "the wrench signals have different clocks; .wrenches needs one row per time for all "
                f"sensors ({', '.join(w.name for w in wr)}): resample them onto one clock first"
            )
        plan.append(("wrenches", wr[0].t_ns, np.hstack([w.select(names.WRENCH_COLUMNS).values for w in wr])))
    for name in ("hip", "optionaldata"):
        if name in trial:
            plan.append((name, trial[name].t_ns, trial[name].values))
    if not plan:
        raise FormatError(
            f"nothing to write as a pattern: the trial has none of q, q_ref, base, zmp_ref, zmp, tau, "
            f"wrench/*, imu/*/acc (it has: {', '.join(trial.signals) or 'no signals'})"
        )
    old = [base_path.with_name(f"{base_path.name}.{e}") for e in EXTENSIONS]
    with AtomicOutput(group=base_path, replaces=old) as out:  # files of the old pattern not rewritten go
        for ext, t, v in plan:
            _write_rows(out.path(base_path.with_name(f"{base_path.name}.{ext}")), t, v)
    return out.finals


def _write_rows(path: Path, t_ns: np.ndarray, values: np.ndarray) -> None:
    times = format_time_s(t_ns)
    fmt = "%s" + " %r" * values.shape[1] + "\n"
    rows = values.tolist()
    with open(path, "w", encoding="ascii", newline="\n") as f:
        f.writelines(fmt % (tt, *row) for tt, row in zip(times, rows, strict=True))
