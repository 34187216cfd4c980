"""Legacy HRP-2 logs: writing a trial as ``<name>-astate.log`` and ``<name>-rstate.log``."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from impactlog.parsers._common import (
    NS_PER_S,
    AtomicOutput,
    format_time_s,
)
from impactlog.parsers._legacy_layout import (
    ACC_SENSORS,
    ASTATE,
    DEFAULT_FORCE_SENSORS,
    GYRO_SENSORS,
    RSTATE,
    SLOTS,
    SUFFIX,
    _matrix_labels,
    _xyz,
    layout_labels,
)

from impactlog import names
from impactlog.errors import FormatError
from impactlog.spatial import quat_to_matrix
from impactlog.store import Signal, Trial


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
