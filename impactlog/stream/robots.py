"""Robot copies in the recording: the meshes once, the kinematic tree as a transform row per sample.

Each copy (``measured``, ``torque_model``, ``designed``) is drawn from the robot's URDF: meshes by
Rerun's own URDF importer (static), and one nested entity per joint
(``/<copy>/kin/<root>/<joint>/<joint>/...``) carrying its joint transform (origin times joint motion;
fixed joints static), so that the viewer chains the transforms on the entity-path frames.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import rerun as rr
from rerun.urdf import UrdfTree

from impactlog import entities as E
from impactlog import names, spatial
from impactlog.errors import ViewerError
from impactlog.robot.meshes import MeshWarning
from impactlog.stream.columns import transform_columns, vec_column
from impactlog.stream.context import StreamContext
from impactlog.stream.motion import Motion

if TYPE_CHECKING:
    from impactlog.robot import RobotModel


GHOST_RGBA = (255, 150, 30, 120)
"""Colour of the designed robot beside a measured one: orange, see-through (alpha 120/255), so it stands
out from the grey measured robot however close the tracking."""
TORQUE_MODEL_RGBA = (200, 200, 200, 110)
"""Colour of the torque model: see-through, so that the torque arrows at the ankle and wrist sensors,
which sit inside the foot and forearm meshes, show."""


@dataclass(frozen=True)
class RobotEntities:
    """Where one robot copy lives in the recording.

    Args:
        copy: ``measured``, ``torque_model`` or ``designed``.
        links: link name -> entity path of its kinematic frame.
        visuals: link name -> entity paths of its visual geometry.
        joints: joint name -> entity path carrying its transform (movable joints only).
        rows: number of temporal transform rows per movable joint (= samples streamed).
        rgba: the override colour of the meshes (None: the URDF's colours).
    """

    copy: str
    links: Mapping[str, str]
    visuals: Mapping[str, tuple[str, ...]]
    joints: Mapping[str, str]
    rows: int
    rgba: tuple[int, int, int, int] | None


def _origin_quat(rpy: Sequence[float]) -> np.ndarray:
    """xyzw quaternion of a URDF origin's roll-pitch-yaw (R = Rz(y) Ry(p) Rx(r))."""
    r, p, y = (np.array([float(v)]) for v in rpy)
    qx = spatial.axis_angle_to_quat(np.array([1.0, 0.0, 0.0]), r)
    qy = spatial.axis_angle_to_quat(np.array([0.0, 1.0, 0.0]), p)
    qz = spatial.axis_angle_to_quat(np.array([0.0, 0.0, 1.0]), y)
    return spatial.quat_multiply(qz, spatial.quat_multiply(qy, qx))[0]


def _urdf_tree(robot: RobotModel, copy: str) -> UrdfTree:
    """Rerun's importer on the model's resolved URDF copy (``RobotModel.resolved_urdf_path``): every mesh
    reference already an absolute path found by the one resolver, undrawable geometry removed (with
    the loader's warning), so the importer resolves nothing itself."""
    return UrdfTree.from_file_path(
        str(robot.resolved_urdf_path),
        entity_path_prefix=copy,
        frame_prefix=f"{copy}/",
        static_transform_entity_path=f"{copy}/tf_static",
    )


def stream_robot(
    ctx: StreamContext,
    copy: str,
    m: Motion,
    rgba: tuple[int, int, int, int] | None,
    *,
    moved_by: RobotEntities | None = None,
) -> RobotEntities:
    """One robot copy: its meshes (static) and its kinematic tree (a transform row per sample), or,
    with ``moved_by``, meshes that ride on another copy's kinematic frames (no transforms of its own)."""
    rec, robot = ctx.rec, ctx.robot
    tree = _urdf_tree(robot, copy)
    root = tree.root_link().name
    kin = E.kinematic_root(copy)
    links = {root: f"{kin}/{root}"} if moved_by is None else dict(moved_by.links)
    pending = list(tree.joints()) if moved_by is None else []
    while pending:  # parents before children, whatever the URDF's order
        rest = [j for j in pending if j.parent_link not in links]
        for j in pending:
            if j.parent_link in links:
                links[j.child_link] = f"{links[j.parent_link]}/{j.name}"
        if len(rest) == len(pending):
            raise ViewerError(
                f"URDF {robot.urdf_path}: joints {', '.join(j.name for j in rest)} hang from links "
                f"not connected to the root '{root}'"
            )
        pending = rest

    # meshes once (static), without the importer's joint transforms and without collision shapes
    chunks = [c for c in tree.stream(include_joint_transforms=False) if "/collision_geometries" not in c.entity_path]
    rec.send_chunks(chunks)  # (a windowed conversion's later windows drop static data)
    geometry_kinds: dict[str, str] = {}
    for c in chunks:
        for n in c.to_record_batch().schema.names:
            arch = n.split(":", 1)[0]
            if arch in ("Asset3D", "Boxes3D", "Ellipsoids3D", "Cylinders3D", "Capsules3D", "Mesh3D"):
                geometry_kinds[c.entity_path] = arch
    rec.log(f"/{copy}/{tree.name}", rr.CoordinateFrame("tf#" + links[root]), static=True)
    visuals: dict[str, tuple[str, ...]] = {}
    unread = []
    for link, path in links.items():
        vis = tuple(tree.get_visual_geometry_paths(link))
        visuals[link] = vis
        unread += [g for g in vis if g not in geometry_kinds]
        for g in vis:
            rec.log(g, rr.CoordinateFrame("tf#" + path), static=True)
            if rgba is not None:
                rec.log(g, _recolor(geometry_kinds.get(g, "Asset3D"), rgba), static=True)

    if unread and moved_by is None:  # resolved and checked by the loader, yet the importer made nothing of it
        warnings.warn(
            MeshWarning(
                f"robot {robot.name}: Rerun's URDF importer drew nothing for {len(unread)} visual(s): "
                f"{', '.join(unread[:6])}{'...' if len(unread) > 6 else ''}: {robot.urdf_path}"
            ),
            stacklevel=2,
        )
    if moved_by is not None:
        return RobotEntities(
            copy=copy, links=links, visuals=visuals, joints=dict(moved_by.joints), rows=moved_by.rows, rgba=rgba
        )

    # the floating base
    t = m.t_ns
    ctx.send(
        links[root],
        t,
        transform_columns,
        tr=np.ascontiguousarray(m.base[:, :3]),
        qu=np.ascontiguousarray(m.base[:, 3:]),
    )

    # one entity per joint: static origin, temporal motion
    index = {n: i for i, n in enumerate(robot.joint_names)}
    joints: dict[str, str] = {}
    for j in tree.joints():
        path = links[j.child_link]
        xyz = np.asarray(j.origin_xyz, dtype=np.float64)
        q0 = _origin_quat(j.origin_rpy)
        value = _joint_value(j, index, m)
        if j.joint_type in ("revolute", "continuous") and value is not None:
            axis = np.asarray(j.axis, dtype=np.float64)
            axis = axis / np.linalg.norm(axis)
            # every temporal row carries the whole transform: the viewer does not combine a temporal
            # rotation with a static translation of the same entity (checked in the 0.41 transform graph)
            # q0 (x) (sin(h) axis, cos(h)) = cos(h) q0 + sin(h) (q0 (x) (axis, 0)): two columns of products
            # (in float32, what Rerun stores: no float64 rows to build and convert)
            h = 0.5 * np.asarray(value, dtype=np.float64)
            u = spatial.quat_multiply(q0, np.append(axis, 0.0)).astype(np.float32)
            cos_h, sin_h = np.cos(h).astype(np.float32)[:, None], np.sin(h).astype(np.float32)[:, None]
            tr, quat = np.tile(xyz.astype(np.float32), (t.shape[0], 1)), cos_h * q0.astype(np.float32) + sin_h * u
            ctx.send(path, t, transform_columns, tr=tr, qu=quat)
            joints[j.name] = path
        elif j.joint_type == "prismatic" and value is not None:
            axis = np.asarray(j.axis, dtype=np.float64)
            axis = axis / np.linalg.norm(axis)
            rot = spatial.rotate_rows(q0[None, :], axis[None, :])[0]
            ctx.send(
                path,
                t,
                transform_columns,
                tr=xyz[None, :] + value[:, None] * rot,
                qu=np.tile(q0, (t.shape[0], 1)),
            )
            joints[j.name] = path
        else:  # fixed (or a movable joint the trial does not drive): its origin only
            rec.log(path, rr.Transform3D.from_fields(translation=xyz, quaternion=rr.Quaternion(xyzw=q0)), static=True)
    return RobotEntities(copy=copy, links=links, visuals=visuals, joints=joints, rows=int(t.shape[0]), rgba=rgba)


HIDDEN_SCALE = 1e-5
"""Scale of a hidden robot copy (a 1.6 m robot becomes 16 um: nothing is drawn); not 0: the 0.41 viewer
rejects a singular transform ("invalid transform for component Transform3D:scale")."""


def hide_outside(
    ctx: StreamContext,
    copy: RobotEntities,
    m: Motion,
    clock_ns: np.ndarray,
    spans: Sequence[tuple[int, int]] | None = None,
) -> None:
    """Hide robot ``copy`` (moving as ``m``) where the recording's ``clock_ns`` runs outside its motion.

    Its kinematic root (``/<copy>/kin``, the parent of the base link's frame, which has no transform
    of its own) is scaled to ``HIDDEN_SCALE`` before its first and after its last sample (and between
    ``spans``: (first, last) sample times [ns] of the copies of a design repeated at every blow), and
    back to 1 at the start of each span: a designed motion shorter than the measured trial would
    otherwise hold its last pose to the end (or stand at the origin in the zero pose before it starts).
    """
    if m.t_ns.shape[0] == 0 or clock_ns.shape[0] == 0:
        return
    spans = sorted(spans) if spans else [(int(m.t_ns[0]), int(m.t_ns[-1]))]
    rows: list[tuple[int, float]] = []
    if int(clock_ns[0]) < spans[0][0]:
        rows.append((int(clock_ns[0]), HIDDEN_SCALE))
    for k, (t0, t1) in enumerate(spans):
        rows.append((int(t0), 1.0))
        nxt = spans[k + 1][0] if k + 1 < len(spans) else int(clock_ns[-1]) + 1
        if t1 + 1 < nxt:
            rows.append((int(t1) + 1, HIDDEN_SCALE))
    if len(rows) == 1:
        return
    t = np.array([r[0] for r in rows], dtype=np.int64)
    scale = np.repeat(np.array([r[1] for r in rows])[:, None], 3, axis=1)
    path = E.kinematic_root(copy.copy)
    ctx.rec.send_columns(path, indexes=ctx.index(t), columns=[vec_column(rr.Transform3D.descriptor_scale(), scale)])
    ctx.entities[path] = len(rows)
    shown = ", ".join(f"{a / names.NS_PER_S:.3f} .. {b / names.NS_PER_S:.3f}" for a, b in spans)
    ctx.notes.append(f"{copy.copy} robot shown only during its motion ({shown} s)")


def _joint_value(j: Any, index: Mapping[str, int], m: Motion) -> np.ndarray | None:
    if j.joint_type not in ("revolute", "continuous", "prismatic"):
        return None
    mimic = j.mimic
    if mimic is not None and mimic.joint in index:
        return m.q[:, index[mimic.joint]] * mimic.multiplier + mimic.offset
    if j.name in index:
        return m.q[:, index[j.name]]
    return None


def _recolor(kind: str, rgba: tuple[int, int, int, int]) -> Any:
    if kind == "Asset3D":
        return rr.Asset3D.from_fields(albedo_factor=list(rgba))
    if kind == "Mesh3D":
        return rr.Mesh3D.from_fields(albedo_factor=list(rgba))
    cls = getattr(rr, kind)
    return cls.from_fields(colors=[list(rgba)])
