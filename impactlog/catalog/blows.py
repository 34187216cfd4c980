"""Blows of a catalog side by side: the impacts an SQL condition selects, each cut around its contact
and shifted so that time 0 is the contact (what ``impactlog view --catalog`` overlays).

>>> from impactlog.catalog.blows import select_blows
>>> sel = select_blows("catalog", "i.tool_speed_before_mps > 1 AND t.role = 'measured'")
>>> [(b.label, b.peak_force_n) for b in sel.blows]

Each blow carries the arrays the analysis measured it on (``analysis.trial_arrays`` with the options
the catalog was built with): the wrist force, the tool speed and the ZMP, and its trial cut to the
window (for the robot).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

import impactlog.parsers as parsers
from impactlog.analysis.source import SourceOptions, choose_robot
from impactlog.analysis.trial_arrays import trial_arrays
from impactlog.catalog.query import query
from impactlog.catalog.storage import read_manifest
from impactlog.errors import CatalogError, ImpactlogError
from impactlog.store import Trial, is_trial_dir

#: blows shown when no limit is given (each is a robot, three plots and its trial in the viewer)
DEFAULT_MAX_BLOWS = 12
#: the window around each contact [s] (before, after)
DEFAULT_WINDOW_S = (0.4, 0.6)


@dataclass(frozen=True)
class Blow:
    """One selected impact, on a clock whose 0 is its contact.

    Args:
        key: short entity-safe name (``b01`` ...), in selection order.
        label: what the viewer shows (``b01 measured nailing #2``).
        trial_id, blow, source, role: the impact's catalog row.
        t_contact_s: contact start on the trial's own clock [s].
        peak_force_n, tool_speed_before_mps: two of its metrics, for the label and the legend.
        t_s: (n,) time from the contact [s] (the force's samples inside the window).
        force_n: (n,) magnitude of the wrist force [N] (as measured, baseline included).
        tool_speed_mps: (n,) tool speed [m/s] (causally filtered, as the analysis), or None.
        zmp_xy: (n, 2) ZMP [m], or None.
        trial: the trial cut to the window and shifted so that the contact is at 0.
        robot: the robot model the analysis used (None: analysed without one).
    """

    key: str
    label: str
    trial_id: str
    blow: int
    source: str
    role: str
    t_contact_s: float
    peak_force_n: float
    tool_speed_before_mps: float | None
    t_s: np.ndarray
    force_n: np.ndarray
    tool_speed_mps: np.ndarray | None
    zmp_xy: np.ndarray | None
    trial: Trial
    robot: Any


@dataclass(frozen=True)
class BlowSelection:
    """The blows shown and how many matched (``matched > len(blows)``: the limit cut the rest)."""

    blows: tuple[Blow, ...]
    matched: int
    limit: int
    where: str


def _options(catalog: str | os.PathLike[str]) -> SourceOptions:
    saved = read_manifest(catalog).get("analysis", {})
    known = {f.name for f in fields(SourceOptions)}
    return SourceOptions(**{k: v for k, v in saved.items() if k in known})


def _open_trial(row: dict[str, Any], o: SourceOptions) -> Trial:
    path = row["trial_path"]
    if path and is_trial_dir(path):
        return Trial.load(path)
    # built with --no-store: read the source again
    return parsers.read(
        row["source"], format=row["format"], robot=o.robot, lenient=o.lenient, clock=o.clock_for(row["format"])
    )


def select_blows(
    catalog: str | os.PathLike[str],
    where: str | None = None,
    *,
    limit: int = DEFAULT_MAX_BLOWS,
    window_s: tuple[float, float] = DEFAULT_WINDOW_S,
) -> BlowSelection:
    """The impacts matching ``where`` (an SQL condition on ``i`` impacts and ``t`` trials), the first
    ``limit`` of them (by source and blow) loaded and aligned at their contact.

    Raises:
        CatalogError: bad SQL, no impact matches, a trial that cannot be opened any more.
    """
    if limit < 1:
        raise CatalogError(f"the number of blows to show must be at least 1, got {limit}")
    cond = f" WHERE {where}" if where else ""
    base = f"FROM impacts i JOIN trials t USING (trial_id){cond}"
    matched = int(query(catalog, f"SELECT count(*) AS n {base}").column("n")[0].as_py())
    if matched == 0:
        n_all = int(query(catalog, "SELECT count(*) AS n FROM impacts").column("n")[0].as_py())
        raise CatalogError(f"no impact matches {where!r} (the catalog has {n_all} impacts): {catalog}")
    rows = query(
        catalog,
        "SELECT i.trial_id, i.blow, i.source, t.role, t.format, t.trial_path, i.sensor, i.tool, i.t_contact_s, "
        f"i.peak_force_n, i.tool_speed_before_mps {base} ORDER BY i.source, i.blow LIMIT {int(limit)}",
    ).to_pylist()
    o = _options(catalog)
    before, after = window_s
    blows = []
    trials: dict[str, tuple[Trial, Any, Any]] = {}
    for k, row in enumerate(rows, start=1):
        tid = row["trial_id"]
        if tid not in trials:
            try:
                trial = _open_trial(row, o)
            except ImpactlogError as exc:
                raise CatalogError(f"cannot open the trial of blow {row['blow']} of {row['source']}: {exc}") from exc
            robot = None if o.no_robot else choose_robot(o.robot, trial)
            arr = trial_arrays(trial, robot=robot, sensor=row["sensor"], tool=row["tool"] or None, params=o.params())
            trials[tid] = (trial, robot, arr)
        trial, robot, arr = trials[tid]
        t0 = float(row["t_contact_s"])
        t_rel = arr.t_s - t0
        m = (t_rel >= -before) & (t_rel <= after)
        t0_ns = int(round(t0 * 1e9))  # the analysis clock is the trial's own (Signal.t_s)
        cut = trial.window(t0_ns - int(before * 1e9), t0_ns + int(after * 1e9) + 1).shifted(-t0_ns)
        speed = None if arr.tool_velocity is None else np.linalg.norm(arr.tool_velocity[m], axis=1)
        key = f"b{k:02d}"
        blows.append(
            Blow(
                key=key,
                label=f"{key} {row['role']} {Path(row['source']).name} #{row['blow']}",
                trial_id=tid,
                blow=int(row["blow"]),
                source=row["source"],
                role=row["role"],
                t_contact_s=t0,
                peak_force_n=float(row["peak_force_n"]),
                tool_speed_before_mps=row["tool_speed_before_mps"],
                t_s=t_rel[m],
                force_n=np.linalg.norm(arr.force[m], axis=1),
                tool_speed_mps=speed,
                zmp_xy=None if arr.zmp_xy is None else arr.zmp_xy[m],
                trial=cut,
                robot=robot,
            )
        )
    return BlowSelection(blows=tuple(blows), matched=matched, limit=limit, where=where or "")
