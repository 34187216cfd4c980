"""The task's scene of a simulated trial: the wall, the balsa block and the nail (moving as it is driven)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Literal

import numpy as np
import rerun as rr

from impactlog import entities as E
from impactlog import kinematics, names
from impactlog.analysis.events import event_labels
from impactlog.contacts import contact_base_of_trial
from impactlog.robot.trial_samples import base_on_clock, joints_on_clock
from impactlog.store import Trial
from impactlog.stream.columns import vec_column
from impactlog.stream.context import StreamContext
from impactlog.stream.motion import joint_signal

if TYPE_CHECKING:
    from impactlog.robot import RobotModel

WALL_RGB = (200, 200, 185)
BLOCK_RGB = (222, 184, 135)
NAIL_RGB = (170, 175, 185)
TARGET_RGB = (255, 60, 200)
NAIL_LENGTH_M = 0.045
"""Length of the drawn nail, head included [m] (2.5 x 45 mm, as ``impactlog.simulate.scene``)."""
WALL_PANEL_M = 0.6
"""Side of the piece of wall drawn around the nail [m] (the simulated wall is 3 m x 2.4 m: drawn whole,
it stands between the camera and the robot and shows only as two stray edges)."""
NAIL_DEPTH_SIGNAL = "nail_depth"
"""The simulator's signal of how far the nail was driven [m] (``simulate.scene.NAIL_DEPTH_SENSOR``)."""


IMPACT_EVENTS = ("impact", "designed_impact")
"""Event codes of a design's instant of impact (where the tool meets the nail), in order of preference."""


def designed_impact_point(robot: RobotModel, trial: Trial) -> tuple[float, float, float] | None:
    """Where a designed motion's tool is at its first impact event (``IMPACT_EVENTS``): the nail point of
    its task (the designer puts the tool on the task's target at that instant). None: not a design, no
    such event, or a robot without a tool."""
    ev = trial.get(names.EVENTS)
    if trial.role != names.ROLE_DESIGNED or ev is None or not ev.rows or not robot.tools:
        return None
    labels = event_labels(ev)
    for code in IMPACT_EVENTS:
        hits = [int(t) for t, c in zip(ev.t_ns, labels, strict=True) if c == code]
        if hits:
            break
    else:
        return None
    sig = trial.get(joint_signal(trial))
    if sig is None or not sig.rows:
        return None
    t = np.array([hits[0]], dtype=np.int64)
    q = joints_on_clock(robot, sig, t, velocity=False)
    base = base_on_clock(trial, t)
    if base is None:
        base = contact_base_of_trial(robot, trial, t, q).base
    tool = next(iter(robot.tools.values()))
    p = np.asarray(kinematics.frame_pose(robot, tool.frame, q, base))[0, :3, 3]
    if not np.isfinite(p).all():
        return None
    return float(p[0]), float(p[1]), float(p[2])


def _box(
    rec: rr.RecordingStream,
    path: str,
    label: str,
    centre: tuple[float, float, float],
    half_size: tuple[float, float, float],
    rgb: tuple[int, int, int],
    *,
    fill_mode: Literal["majorwireframe", "solid"],
    radii: float | None = None,
) -> None:
    """One static box of the task scene [m], its label hidden (the views name it on hover); ``fill_mode``
    and ``radii`` (of its edges, None: the viewer's) as in ``rr.Boxes3D``."""
    rec.log(
        path,
        rr.Boxes3D(
            centers=[list(centre)],
            half_sizes=[list(half_size)],
            colors=[rgb],
            labels=[label],
            show_labels=False,
            fill_mode=fill_mode,
            radii=radii,
        ),
        static=True,
    )


def stream_task_scene(ctx: StreamContext, trial: Trial) -> bool:
    """The wall, balsa block, nail and the nail target a trial states in ``meta["scene"]`` (``NailScene``'s
    fields: a simulated trial, a designed task) or ``meta["nail_point"]``, else for a design that states
    neither (a trial directory, a motion file) at its tool's point at its impact (``designed_impact_point``);
    the nail moves by the trial's ``nail_depth`` signal. Returns whether a scene was drawn.

    The geometry follows ``impactlog.simulate.scene.add_scene`` (block face = nail point + head
    thickness + protrusion, wall behind the block); it is recomputed here rather than imported
    because importing ``impactlog.simulate`` loads MuJoCo (0.8 s before the viewer shows anything).
    """
    spec = trial.meta.get("scene") if isinstance(trial.meta, Mapping) else None
    if not isinstance(spec, Mapping) and isinstance(trial.meta, Mapping) and trial.meta.get("nail_point") is not None:
        spec = {"nail_point": trial.meta["nail_point"]}  # a motion file's meta (as ``simulate`` reads it)
    if not isinstance(spec, Mapping) or spec.get("nail_point") is None:
        point = designed_impact_point(ctx.robot, trial)  # a design saved as a trial directory, a .pos...
        if point is None:
            return False
        spec = {"nail_point": point}
        ctx.notes.append(
            f"task scene: the nail at the designed tool's point at its first impact event "
            f"({point[0]:.3f}, {point[1]:.3f}, {point[2]:.3f}) m (the design states no scene)"
        )
    try:
        px, py, pz = (float(v) for v in spec["nail_point"])
        head_t = float(spec.get("head_thickness_m", 0.0015))
        head_d = float(spec.get("head_diameter_m", 0.006))
        shank_d = float(spec.get("shank_diameter_m", 0.0025))
        protrusion = float(spec.get("protrusion_m", 0.010))
        wall_t = float(spec.get("wall_thickness_m", 0.02))
        bx, by, bz = (float(v) for v in spec.get("block_size_m", (0.05, 0.10, 0.10)))
    except (TypeError, ValueError) as exc:
        ctx.notes.append(f"scene in the trial's meta not drawn: {exc} (found {dict(spec)})")
        return False
    has_nail = bool(spec.get("nail", True))
    ctx.rec.log(
        E.SCENE_TARGET,
        rr.Points3D([[px, py, pz]], colors=[TARGET_RGB], radii=0.012, labels=["nail target"], show_labels=True),
        static=True,
    )
    block_face_x = px + head_t + protrusion
    wall_face_x = block_face_x + bx  # the wall stays where the block's back is, with or without the nail
    rec = ctx.rec
    wall = ((wall_face_x + wall_t / 2, py, pz), (wall_t / 2, WALL_PANEL_M / 2, WALL_PANEL_M / 2))  # centre, half size
    _box(rec, E.SCENE_WALL, "wall", *wall, WALL_RGB, fill_mode="majorwireframe", radii=0.002)
    if not has_nail:
        return True
    block = ((block_face_x + bx / 2, py, pz), (bx / 2, by / 2, bz / 2))
    _box(rec, E.SCENE_BLOCK, "balsa block", *block, BLOCK_RGB, fill_mode="solid")
    # head then shank, along +x (cylinders lie along their local z: +90 deg about y)
    shank = NAIL_LENGTH_M - head_t
    rec.log(
        f"{E.SCENE_NAIL}/parts",
        rr.Cylinders3D(
            lengths=[head_t, shank],
            radii=[head_d / 2, shank_d / 2],
            centers=[[px + head_t / 2, py, pz], [px + head_t + shank / 2, py, pz]],
            rotation_axis_angles=[rr.RotationAxisAngle(axis=[0.0, 1.0, 0.0], degrees=90.0)] * 2,
            colors=[NAIL_RGB],
            fill_mode="solid",
            labels=["nail head", "nail"],
            show_labels=False,
        ),
        static=True,
    )
    depth = trial.get(NAIL_DEPTH_SIGNAL)
    if depth is not None and depth.rows and depth.values.shape[1] >= 1:
        tr = np.zeros((depth.rows, 3))
        tr[:, 0] = np.nan_to_num(depth.values[:, 0])
        ctx.send(E.SCENE_NAIL, depth.t_ns, lambda tr: [vec_column(rr.Transform3D.descriptor_translation(), tr)], tr=tr)
    return True
