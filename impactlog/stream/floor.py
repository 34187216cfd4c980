"""The floor: GCoM, the ZMPs (F/T, multibody, logged, designed), footprints and the support polygon,
on the 3-D floor and as plots with the ZMP's margin. Computed by ``impactlog.dynamics``."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import rerun as rr

from impactlog import dynamics, kinematics, names, spatial
from impactlog import entities as E
from impactlog.errors import ViewerError
from impactlog.robot.trial_samples import hold_on_clock
from impactlog.store import Trial
from impactlog.stream.columns import vec_column
from impactlog.stream.context import SCENE_CLOCK, StreamContext
from impactlog.stream.motion import Motion
from impactlog.stream.scene_rate import scene_samples, scene_step
from impactlog.stream.wrenches import wrench_values

if TYPE_CHECKING:
    from impactlog.robot import RobotModel


ZMP_CUTOFF_HZ = 15.0
"""Low-pass cutoff before differentiating measured joints for the multibody ZMP [Hz]."""

ZMP_COLORS = {"ft": (255, 60, 60), "multibody": (255, 200, 0), "logged": (190, 120, 255), "designed": (90, 160, 255)}
GCOM_COLOR = (60, 220, 120)
POLYGON_COLOR = (240, 240, 240)
FOOTPRINT_COLOR = (150, 150, 150)


def _foot_wrenches(trial: Trial, robot: RobotModel, t_ns: np.ndarray) -> dict[str, np.ndarray]:
    """The soles' sensor wrenches (n, 6) at ``t_ns``: their own rows where the clocks meet, else the
    adapter's rule (``robot.trial_samples.hold_on_clock``: linear, ends held)."""
    out: dict[str, np.ndarray] = {}
    for sole in robot.soles.values():
        sig = trial.get(names.wrench(sole.sensor)) if sole.sensor else None
        if sig is not None and sole.sensor:
            if np.array_equal(sig.t_ns, t_ns):
                out[sole.sensor] = wrench_values(sig)
            else:
                out[sole.sensor] = hold_on_clock(sig.select(names.WRENCH_COLUMNS), t_ns)
    return out


LABEL_OFFSETS_M = {
    E.GCOM: (0.075, -0.11),
    E.ZMP_FT: (0.035, -0.11),
    E.ZMP_MULTIBODY: (-0.005, -0.11),
    E.ZMP_LOGGED: (-0.045, -0.11),
    E.ZMP_DESIGNED: (-0.085, -0.11),
}
"""Where each floor marker's label is drawn (dx, dy) [m] from the GCoM (the top-down camera follows it):
a column to the right of the points in the top-down view (x up, y to the left), one row per kind 4 cm
apart (a label is about 2.5 cm high there), so the labels stay put in the picture and never overlap,
however the points move; a leader line joins each label to its point."""


def _points(
    ctx: StreamContext,
    path: str,
    t_ns: np.ndarray,
    xyz: np.ndarray,
    color: Sequence[int],
    radius: float,
    label: str,
    *,
    lift_m: float = 0.0,
    label_ref: np.ndarray | None = None,
) -> None:
    """A marker moving over the floor (the current point), its label at ``LABEL_OFFSETS_M`` from
    ``label_ref`` (the GCoM on the same samples; None: the point itself) with a leader line to the
    point, and its fading trail (``_trail``)."""
    ok = np.isfinite(xyz).all(axis=1)
    pts = np.ascontiguousarray(xyz[ok])
    if lift_m:
        pts = pts.copy()
        pts[:, 2] += lift_m
    ctx.rec.log(
        path, rr.Points3D.from_fields(colors=[color], radii=radius, labels=[label], show_labels=False), static=True
    )
    ctx.send(path, t_ns[ok], lambda p: [vec_column(rr.Points3D.descriptor_positions(), p)], p=pts)
    dx, dy = LABEL_OFFSETS_M.get(path, (0.0, -0.11))
    ref = pts if label_ref is None else np.asarray(label_ref, dtype=np.float64)[ok]
    anchor = np.column_stack([ref[:, 0] + dx, ref[:, 1] + dy, pts[:, 2]])
    anchor[~np.isfinite(anchor).all(axis=1)] = pts[~np.isfinite(anchor).all(axis=1)]
    ctx.rec.log(
        E.floor_label(path),
        rr.Points3D.from_fields(colors=[color], radii=0.002, labels=[label], show_labels=True),
        static=True,
    )
    ctx.send(E.floor_label(path), t_ns[ok], lambda p: [vec_column(rr.Points3D.descriptor_positions(), p)], p=anchor)
    ctx.rec.log(E.floor_leader(path), rr.LineStrips3D.from_fields(colors=[(*color[:3], 150)], radii=0.001), static=True)
    ctx.send(
        E.floor_leader(path),
        t_ns[ok],
        lambda s: rr.LineStrips3D.columns(strips=s),
        s=np.ascontiguousarray(np.stack([pts, anchor], axis=1)),
    )
    _trail(ctx, E.trail(path), t_ns[ok], pts, color)


TRAIL_RATE_HZ = 50.0
"""Rate of the trail rows (each row: the last ``E.TRAIL_S`` of the point as a fading line)."""
TRAIL_SEGMENTS = (40, 90, 160, 230)
"""Alpha of the trail's segments, oldest first: the line fades out behind the point."""


def _trail(ctx: StreamContext, path: str, t_ns: np.ndarray, xyz: np.ndarray, color: Sequence[int]) -> None:
    """The last ``E.TRAIL_S`` of a moving point as a line in ``len(TRAIL_SEGMENTS)`` segments of rising
    opacity, one row per 1/``TRAIL_RATE_HZ`` s (the samples themselves, no resampling)."""
    n = t_ns.shape[0]
    if n < 2:
        return
    clock = ctx.clocks.get(SCENE_CLOCK)  # a window: the rows the whole scene clock gives
    step = float(np.median(np.diff(t_ns))) if clock is None else clock[1]
    k = scene_step(t_ns, TRAIL_RATE_HZ, step_ns=step)
    h = step * k
    per = max(2, int(round(E.TRAIL_S * names.NS_PER_S / h / len(TRAIL_SEGMENTS))))  # points per segment - 1
    rows = np.arange(n)[scene_samples(t_ns, TRAIL_RATE_HZ, clock=clock)]  # by time: every k-th on exact clocks
    total = per * len(TRAIL_SEGMENTS) + 1
    back = (np.arange(total)[::-1] * k)[None, :]  # oldest first
    idx = np.clip(rows[:, None] - back, 0, n - 1)  # before the start: the first sample (a point, nothing drawn)
    line = xyz[idx]  # (rows, total, 3)
    segs = np.stack([line[:, s * per : s * per + per + 1] for s in range(len(TRAIL_SEGMENTS))], axis=1)
    ctx.rec.log(
        path,
        rr.LineStrips3D.from_fields(colors=[(*color[:3], a) for a in TRAIL_SEGMENTS], radii=0.003),
        static=True,
    )
    nseg = len(TRAIL_SEGMENTS)
    ctx.send(
        path,
        t_ns[rows],
        lambda s: rr.LineStrips3D.columns(strips=s.reshape(-1, per + 1, 3)).partition(np.full(s.shape[0], nseg)),
        s=np.ascontiguousarray(segs, dtype=np.float32),
    )


def _padded_polygons(polygon: Any, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(n, K, 2) NaN-padded vertices and (n,) counts of ``dynamics.support_polygon``'s result (or of one
    (k, 2) hull for every sample)."""
    if hasattr(polygon, "vertices") and hasattr(polygon, "counts"):
        verts, counts = np.asarray(polygon.vertices, dtype=np.float64), np.asarray(polygon.counts, dtype=np.int64)
    else:
        one = np.asarray(polygon, dtype=np.float64)[:, :2]
        verts, counts = np.broadcast_to(one, (n, *one.shape)), np.full(n, one.shape[0])
    if verts.shape[0] != n:
        raise ViewerError(f"support_polygon returned {verts.shape[0]} hulls for {n} samples")
    return verts, counts


def _send_polygons(
    ctx: StreamContext, path: str, t_ns: np.ndarray, verts: np.ndarray, counts: np.ndarray, z: float = 0.002
) -> None:
    """Closed polygons on the floor, one per row, sent only where they change (latest-at holds them).

    Every polygon is closed and padded to the longest one by repeating its first vertex (which draws
    nothing more), so that the strips go to Rerun as one (rows, points, 3) array; a sample without a
    polygon is an all-NaN strip (nothing drawn).
    """
    n, kmax = verts.shape[0], max(int(verts.shape[1]), 1)
    if n == 0:
        return
    width = int(counts.max(initial=0)) + 1
    j = np.arange(width)[None, :]
    src = np.where(j < counts[:, None], j, 0).clip(0, kmax - 1)
    pts = np.full((n, width, 3), z)
    pts[..., :2] = np.take_along_axis(verts, src[..., None], axis=1) if verts.shape[1] else np.nan
    pts[counts == 0] = np.nan
    keep = np.ones(n, dtype=bool)
    if n > 1:
        v = np.nan_to_num(pts, nan=1e9)
        keep[1:] = np.abs(np.diff(v, axis=0)).max(axis=(1, 2)) > 1e-6
    inside = ctx.rows(t_ns)  # a window's rows only (what changed is judged on its margin too)
    keep[: inside.start or 0] = False
    if inside.stop is not None:
        keep[inside.stop :] = False
    rows = np.flatnonzero(keep)
    for a in range(0, rows.shape[0], ctx.chunk_rows):
        r = rows[a : a + ctx.chunk_rows]
        ctx.rec.send_columns(path, indexes=ctx.index(t_ns[r]), columns=rr.LineStrips3D.columns(strips=pts[r]))
    ctx.entities[path] = ctx.entities.get(path, 0) + int(rows.shape[0])


def _polygon_bounds(verts: np.ndarray, counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(n, 2) minimum and maximum x, y of each polygon (NaN where there is none)."""
    lo, hi = np.full((verts.shape[0], 2), np.nan), np.full((verts.shape[0], 2), np.nan)
    ok = counts > 0
    if ok.any():
        with np.errstate(invalid="ignore"):
            lo[ok] = np.nanmin(verts[ok], axis=1)
            hi[ok] = np.nanmax(verts[ok], axis=1)
    return lo, hi


@dataclass(frozen=True)
class Floor:
    """What the floor views show, computed from the motion (``compute_floor``) before anything is sent."""

    t_ns: np.ndarray
    gcom: np.ndarray  # (n, 3)
    zmps: dict[str, np.ndarray]  # kind -> (n, 3)
    margins: dict[str, np.ndarray]  # kind -> (n,)
    footprints: tuple[np.ndarray, np.ndarray, np.ndarray, list[np.ndarray]] | None  # rows, centres, quats, halves
    verts: np.ndarray  # (n, K, 2) support polygon
    counts: np.ndarray  # (n,)
    notes: tuple[str, ...]


def compute_floor(robot: RobotModel, trial: Trial, m: Motion) -> Floor:
    """GCoM, the ZMPs, footprints and support polygon of ``m`` (pure numpy: runs in a worker thread
    while the plots are sent)."""
    t = m.t_ns
    notes: list[str] = []
    wrenches = _foot_wrenches(trial, robot, t)
    # the sole and foot-sensor frames in one pass over the legs, shared by the F/T ZMP, the footprints
    # and the support polygon
    soles = list(robot.soles.values())
    frames = [s.frame for s in soles]
    frames += [robot.sensors[s.sensor].frame for s in soles if s.sensor in wrenches and s.sensor in robot.sensors]
    poses = kinematics.link_poses(robot, m.q, m.base, links=frames) if frames else {}
    gcom = np.asarray(dynamics.gcom(robot, m.q, m.base))
    zmps: dict[str, np.ndarray] = {}
    foot_sensors = [s.sensor for s in robot.soles.values() if s.sensor]
    if wrenches and len(wrenches) == len(foot_sensors):
        zmps["ft"] = np.asarray(dynamics.zmp_from_wrenches(robot, m.q, m.base, wrenches, poses=poses))
    elif wrenches and len(wrenches) != len(foot_sensors):
        notes.append(f"ZMP from F/T needs every foot sensor ({', '.join(foot_sensors)}); found {', '.join(wrenches)}")
    own = designer_zmp(trial, t)
    if own is not None:  # a design: its own ZMP, so the preview's margin is the designer's (see designer_zmp)
        zmps["designed"] = own
        notes.append(designer_zmp_note(trial))
    elif t.shape[0] > 4:
        zmps["multibody"] = np.asarray(
            dynamics.zmp_multibody(robot, m.t_ns / names.NS_PER_S, m.q, m.base, cutoff_hz=_cutoff(m))
        )
    logged = trial.get(names.ZMP)
    if logged is not None and logged.frame in ("", "world") and all(c in logged.columns for c in names.XYZ):
        zmps["logged"] = logged.select(names.XYZ).resample(t, method="previous").values
    elif logged is not None:
        notes.append(
            f"logged zmp is in frame '{logged.frame}' with columns {', '.join(logged.columns)}, "
            f"not world x y z: plotted under {E.signal_plot(logged.name)}, not drawn on the floor"
        )

    # footprints: the sole rectangles (flat wireframe boxes) where the feet are, kept where they move
    footprints = None
    if soles:
        centers, quats = [], []
        half = []
        for sole in soles:
            corners = np.asarray(sole.corners, dtype=np.float64)
            pose = poses[sole.frame]
            centers.append(pose[:, :3, 3] + pose[:, :3, :3] @ corners.mean(axis=0))
            quats.append(spatial.matrix_to_quat(pose[:, :3, :3]))
            half.append(np.append(0.5 * (corners.max(axis=0) - corners.min(axis=0))[:2], 0.0005))
        c, qu = np.stack(centers, axis=1), np.stack(quats, axis=1)  # (n, S, 3), (n, S, 4)
        c[..., 2] = np.maximum(c[..., 2], 0.0) + 0.001
        keep = np.ones(c.shape[0], dtype=bool)
        keep[1:] = (np.abs(np.diff(c, axis=0)).max(axis=(1, 2)) > 1e-6) | (
            np.abs(np.diff(qu, axis=0)).max(axis=(1, 2)) > 1e-6
        )
        rows = np.flatnonzero(keep)
        footprints = (rows, c[rows], qu[rows], half)

    # support polygon and the ZMP against it
    hull = designer_polygon(trial)
    if hull is not None:  # a design: the polygon it was checked against, so the preview's margin is its own
        polygon: Any = hull
        notes.append("support polygon: the design's own (the feet it keeps flat), as the designer checked the ZMP")
    else:
        polygon = dynamics.support_polygon(robot, m.q, m.base, wrenches or None, poses=poses)
    verts, counts = _padded_polygons(polygon, t.shape[0])
    margins = {key: np.asarray(dynamics.zmp_margin(z[:, :2], polygon)) for key, z in zmps.items()}
    return Floor(t, gcom, zmps, margins, footprints, verts, counts, tuple(notes))


ZMP_LOOK = {
    "ft": (E.ZMP_FT, 0.012, "ZMP F/T"),
    "multibody": (E.ZMP_MULTIBODY, 0.010, "ZMP multibody"),
    "logged": (E.ZMP_LOGGED, 0.009, "ZMP log"),
    "designed": (E.ZMP_DESIGNED, 0.010, "ZMP designed"),
}
"""Entity, point radius [m] and label of each kind of ZMP on the floor."""


def stream_floor(ctx: StreamContext, f: Floor) -> None:
    """Send what ``compute_floor`` computed: GCoM, ZMPs, footprints, polygon, the ZMP plots and margins."""
    rec, t = ctx.rec, f.t_ns
    ctx.notes.extend(f.notes)
    _points(ctx, E.GCOM, t, f.gcom, GCOM_COLOR, 0.016, "GCoM", lift_m=0.004)  # above the ZMPs: never hidden
    _floor_scale(ctx, f)
    for key, z in f.zmps.items():
        path, radius, label = ZMP_LOOK[key]
        _points(ctx, path, t, z, ZMP_COLORS[key], radius, label, label_ref=f.gcom)
    if f.footprints is not None:
        rows, c, qu, half = f.footprints
        ns = c.shape[1]
        rec.log(
            E.FOOTPRINTS,
            rr.Boxes3D.from_fields(half_sizes=half, colors=[FOOTPRINT_COLOR], radii=0.002, fill_mode="majorwireframe"),
            static=True,
        )
        ctx.send(
            E.FOOTPRINTS,
            t[rows],
            lambda c, q: rr.Boxes3D.columns(centers=c.reshape(-1, 3), quaternions=q.reshape(-1, 4)).partition(
                np.full(c.shape[0], ns)
            ),
            c=c,
            q=qu,
        )
    rec.log(E.SUPPORT_POLYGON, rr.LineStrips3D.from_fields(colors=[POLYGON_COLOR], radii=0.003), static=True)
    _send_polygons(ctx, E.SUPPORT_POLYGON, t, f.verts, f.counts)
    lo, hi = _polygon_bounds(f.verts, f.counts)
    for a, axis in enumerate("xy"):
        base = E.zmp_plot(axis)
        ctx.scalars(f"{base}/polygon_min", t, lo[:, a], [f"polygon min {axis}"], [POLYGON_COLOR])
        ctx.scalars(f"{base}/polygon_max", t, hi[:, a], [f"polygon max {axis}"], [POLYGON_COLOR])
        ctx.scalars(f"{base}/gcom", t, f.gcom[:, a], [f"GCoM {axis}"], [GCOM_COLOR])
        for key, z in f.zmps.items():
            ctx.scalars(f"{base}/{key}", t, z[:, a], [f"ZMP {key} {axis}"], [ZMP_COLORS[key]])
    for key, margin in f.margins.items():
        ctx.scalars(f"{E.ZMP_MARGIN}/{key}", t, margin, [f"margin ZMP {key}"], [ZMP_COLORS[key]])


SCALE_BAR_M = 0.1
"""Length of the scale bar drawn on the floor [m]."""


def _floor_scale(ctx: StreamContext, f: Floor) -> None:
    """A 10 cm bar with end and middle ticks on the floor behind the feet, labelled, and a legend of the markers."""
    x0, y0, z = -0.25, 0.0, 0.002
    if f.footprints is not None and f.footprints[1].shape[0]:
        c = f.footprints[1][0]  # (soles, 3) where the feet stand first
        x0, y0 = float(c[:, 0].min()) - 0.22, float(c[:, 1].mean()) - SCALE_BAR_M / 2
    # along y (across the view from above, x up): the bar lies left to right in the top-down picture
    bar = [[x0, y0, z], [x0, y0 + SCALE_BAR_M, z]]
    ticks = [[[x0 - 0.01, y, z], [x0 + 0.01, y, z]] for y in (y0, y0 + SCALE_BAR_M / 2, y0 + SCALE_BAR_M)]
    ctx.rec.log(
        E.FLOOR_SCALE,
        rr.LineStrips3D(
            [bar, *ticks],
            colors=[(230, 230, 230)],
            radii=0.002,
            labels=[f"{SCALE_BAR_M * 100:g} cm", "", "", ""],
            show_labels=True,
        ),
        static=True,
    )
    legend = ["GCoM (green)", "ZMP F/T (red)", "ZMP multibody (yellow)", "ZMP log (violet)", "ZMP designed (blue)"]
    ctx.rec.log(E.FLOOR_LEGEND, rr.TextDocument("floor markers: " + ", ".join(legend)), static=True)


def _cutoff(m: Motion) -> float | None:
    """The low-pass cutoff for a measured motion's multibody ZMP (None for a designed one, or when the
    sampling is not uniform enough or too slow to filter)."""
    if m.label != "measured" or m.t_ns.shape[0] < 16:
        return None
    dt = np.diff(m.t_ns)
    h = float(np.median(dt))
    if np.max(np.abs(dt - h)) > 0.01 * h or 0.5 * names.NS_PER_S / h <= ZMP_CUTOFF_HZ:
        return None
    return ZMP_CUTOFF_HZ


def designer_zmp(trial: Trial, t_ns: np.ndarray) -> np.ndarray | None:
    """(n, 3) the ZMP a designed trial carries (``zmp_ref``, world x y z: what the designer computed from
    its own joint accelerations and checked), on the samples ``t_ns``; None for any other trial.

    The preview draws and checks this one rather than differentiating the joints again: at the impact
    instant the designed joint velocity steps (the impact profile ends at the target velocity, the
    swing-back starts from rest), and a numerical second derivative across that step put the preview's
    multibody ZMP 0.1 m outside the polygon where the designer reported a 66.6 mm margin.
    """
    sig = trial.get(names.ZMP_REF) if trial.role == names.ROLE_DESIGNED else None
    if sig is None or sig.frame not in ("", "world") or not all(c in sig.columns for c in names.XYZ):
        return None
    xyz = sig.select(names.XYZ)
    if xyz.rows == t_ns.shape[0] and np.array_equal(xyz.t_ns, t_ns):
        return np.asarray(xyz.values, dtype=np.float64)
    return np.asarray(xyz.resample(t_ns, method="previous").values, dtype=np.float64)


def designer_polygon(trial: Trial) -> np.ndarray | None:
    """(k, 2) the support polygon a designed trial was checked against (``meta["support_polygon"]``, the
    hull of the feet it keeps flat); None for any other trial or when it states none. The preview draws and
    checks this one: the polygon found again from the designed feet's heights flickered between one and
    two feet, and put the preview's minimum margin at 54 mm where the designer reported 79 mm."""
    if trial.role != names.ROLE_DESIGNED or not isinstance(trial.meta, dict):
        return None
    hull = trial.meta.get("support_polygon")
    try:
        arr = np.asarray(hull, dtype=np.float64)
    except (TypeError, ValueError):
        return None
    if arr.ndim != 2 or arr.shape[0] < 3 or arr.shape[1] != 2 or not np.isfinite(arr).all():
        return None
    return arr


def designer_zmp_note(trial: Trial) -> str:
    """What the preview's designed ZMP is, and how the impact instant is handled."""
    t_imp = trial.meta.get("impact_time_s") if isinstance(trial.meta, dict) else None
    at = f" at t = {float(t_imp):.3f} s" if isinstance(t_imp, int | float) else ""
    return (
        f"designed ZMP and margin: the design's own '{names.ZMP_REF}' (the designer's accelerations), on the "
        f"samples shown; the joint-velocity step of the impact{at} is not differentiated again"
    )


def stream_designed_zmp(ctx: StreamContext, d: Motion, trial: Trial | None = None) -> None:
    """The designed ZMP beside a measured trial: the design's ``zmp_ref`` (``designer_zmp``), else the
    multibody ZMP of its motion."""
    if d.t_ns.shape[0] <= 4:
        return
    own = designer_zmp(trial, d.t_ns) if trial is not None else None
    if own is not None:
        z = own
        ctx.notes.append(designer_zmp_note(trial))  # type: ignore[arg-type]
    else:
        z = np.asarray(dynamics.zmp_multibody(ctx.robot, d.t_ns / names.NS_PER_S, d.q, d.base))
    _points(ctx, E.ZMP_DESIGNED, d.t_ns, z, ZMP_COLORS["designed"], 0.010, "ZMP designed")
    for a, axis in enumerate("xy"):
        ctx.scalars(f"{E.zmp_plot(axis)}/designed", d.t_ns, z[:, a], [f"ZMP designed {axis}"], [ZMP_COLORS["designed"]])
