"""Soles of a URDF robot that declares none: the lowest faces of its feet, from their geometry.

Used by :class:`~impactlog.robot.RobotModel` when the mapping has no ``[soles]`` table and the URDF no
``rsole``/``lsole`` frame. The rule (stated in the model's note):

1. Every link's collision geometry (its visual geometry when it has no collision geometry) is placed at
   the standard pose (half-sitting, else the zero pose) with the base at the origin: boxes by their 8
   corners, cylinders by 2 x 32 rim points, meshes by their vertices (spheres and capsules have no
   flat face; they only count for the lowest point).
2. The feet are the links whose lowest point is within :data:`FOOT_BAND_M` of the robot's lowest point;
   the right foot is the lowest such link whose name says right (``r_``, ``right``, ``RLEG``...), else
   whose face centre is at y < 0 in the base frame; the left likewise (``l_``, ``left``, y > 0).
3. A foot's sole is its lowest face: the points within :data:`FACE_TOL_M` of its lowest one; the sole
   frame sits at the centre of their bounding rectangle (axes of the base frame at the standard pose,
   z up) and the rectangle is the sole. A face narrower than :data:`MIN_SIDE_M` is no sole.
"""

from __future__ import annotations

import re
import warnings
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from typing import Any

import numpy as np

from impactlog.errors import ModelError
from impactlog.robot.meshes import Visual, link_geometries
from impactlog.spatial import rpy_to_matrix


class SoleWarning(UserWarning):
    """The soles of a robot were found from its geometry (a note saying how)."""


DEFAULT_SOLE_HALF = (0.12, 0.068)  # [m] half length/width of a named sole frame without a mapping
FOOT_BAND_M = 0.01
FACE_TOL_M = 1e-3
MIN_SIDE_M = 0.01


@dataclass(frozen=True, eq=False)
class Sole:
    """A foot sole: ``frame`` at the sole centre (z up), ``corners`` (k, 3) [m] in that frame, CCW seen
    from above (4 for a rectangle, or the mapping's contact points); ``sensor`` the F/T sensor of that
    foot (or None). A sole frame impactlog added to the model (mapping ``link`` + ``offset``, or found
    from geometry) has ``link`` and ``placement`` (4, 4) in that link's frame; ``source`` says where the
    sole comes from: "frame" (found by name), "mapping", "collision geometry" or "visual geometry"."""

    name: str
    frame: str
    corners: np.ndarray
    sensor: str | None
    link: str | None = None
    placement: np.ndarray | None = None
    source: str = "frame"


@dataclass(frozen=True)
class FoundSole:
    """A sole found from geometry: ``placement`` (4, 4) of the sole frame in the ``link`` frame,
    ``corners`` (4, 3) in the sole frame (CCW from above), ``source`` "collision" or "visual"."""

    name: str
    link: str
    placement: np.ndarray
    corners: np.ndarray
    source: str


def _origin(el: ET.Element) -> np.ndarray:
    t = np.eye(4)
    o = el.find("origin")
    if o is not None:
        t[:3, 3] = [float(v) for v in o.get("xyz", "0 0 0").split()]
        t[:3, :3] = rpy_to_matrix(np.array([float(v) for v in o.get("rpy", "0 0 0").split()]))
    return t


def shape_points(shape: ET.Element, item: Visual) -> np.ndarray | None:
    """Points (k, 3) of one URDF geometry in its own frame; None when it has no usable geometry."""
    if shape.tag == "box":
        s = np.array([float(v) for v in shape.get("size", "0 0 0").split()]) / 2
        return np.array([[x, y, z] for x in (-s[0], s[0]) for y in (-s[1], s[1]) for z in (-s[2], s[2])])
    if shape.tag in ("cylinder", "capsule"):
        r, half = float(shape.get("radius", 0)), float(shape.get("length", 0)) / 2
        a = np.linspace(0, 2 * np.pi, 32, endpoint=False)
        rim = np.column_stack([r * np.cos(a), r * np.sin(a)])
        if shape.tag == "capsule":  # rounded ends: only the lowest point counts
            return np.array([[0, 0, -half - r], [0, 0, half + r], *np.c_[rim, np.zeros(32)]])
        return np.vstack([np.c_[rim, np.full(32, -half)], np.c_[rim, np.full(32, half)]])
    if shape.tag == "sphere":
        r = float(shape.get("radius", 0))
        return np.array([[0, 0, -r], [0, 0, r]])
    if shape.tag == "mesh" and item.path is not None and item.problem is None:
        # trimesh (~1.2 s): only when a sole is measured from its mesh
        import trimesh

        try:
            mesh = trimesh.load(str(item.path), force="mesh", process=False)
        except Exception:  # an unreadable mesh: no points (the loader has warned about the file)
            return None
        scale = np.array([float(v) for v in shape.get("scale", "1 1 1").split()])
        return np.asarray(getattr(mesh, "vertices", np.zeros((0, 3))), dtype=np.float64) * scale
    return None


def _side_by_name(link: str) -> str | None:
    """``rsole``/``lsole`` when the link's name says right or left (``r_foot``, ``RightFoot``,
    ``leg_left_6_link``, ``RLEG_LINK5``...), else None."""
    words = [w.lower() for w in re.findall(r"[A-Z]+(?![a-z])|[A-Z]?[a-z]+|\d+", link)]
    for w in words:
        if w in ("r", "right", "rleg", "rfoot", "rankle"):
            return "rsole"
        if w in ("l", "left", "lleg", "lfoot", "lankle"):
            return "lsole"
    return None


def find_soles(
    root: ET.Element,
    visuals: tuple[Visual, ...],
    collisions: tuple[Visual, ...],
    link_pose: dict[str, np.ndarray],
) -> tuple[list[FoundSole], str]:
    """The soles by the module's rule, and a note saying how they were found (or why none was).

    Args:
        root: the URDF's root element.
        visuals, collisions: the model's resolved geometry (``RobotModel.visuals``, ``.collisions``).
        link_pose: link name -> (4, 4) pose in the base frame at the standard pose.
    """
    items = {("visual", v.link, v.index): v for v in visuals} | {("collision", c.link, c.index): c for c in collisions}
    per_link: dict[str, tuple[str, np.ndarray]] = {}
    for tag in ("collision", "visual"):
        for link, k, el, shape in link_geometries(root, tag):
            if shape is None or link not in link_pose or (link in per_link and per_link[link][0] != tag):
                continue
            pts = shape_points(shape, items[(tag, link, k)])
            if pts is None or len(pts) == 0:
                continue
            t = link_pose[link] @ _origin(el)
            world = pts @ t[:3, :3].T + t[:3, 3]
            old = per_link.get(link, (tag, np.zeros((0, 3))))[1]
            per_link[link] = (tag, np.vstack([old, world]))
    if not per_link:
        return [], "no link has collision or visual geometry to find soles from"
    lowest = min(float(p[:, 2].min()) for _, p in per_link.values())
    feet: dict[str, tuple[float, str]] = {}
    faces: dict[str, np.ndarray] = {}
    for link, (_, p) in per_link.items():
        z0 = float(p[:, 2].min())
        if z0 > lowest + FOOT_BAND_M:
            continue
        face = p[p[:, 2] <= z0 + FACE_TOL_M]
        faces[link] = face
        side = _side_by_name(link) or ("rsole" if float(face[:, 1].mean()) < 0 else "lsole")
        if side not in feet or z0 < feet[side][0]:
            feet[side] = (z0, link)
    out: list[FoundSole] = []
    said: list[str] = []
    for name in ("rsole", "lsole"):
        if name not in feet:
            continue
        link = feet[name][1]
        face = faces[link]
        (x0, y0), (x1, y1) = face[:, :2].min(axis=0), face[:, :2].max(axis=0)
        if x1 - x0 < MIN_SIDE_M or y1 - y0 < MIN_SIDE_M:
            said.append(f"{link}'s lowest face is {x1 - x0:.3f} x {y1 - y0:.3f} m (a point or an edge): no sole")
            continue
        centre = np.array([(x0 + x1) / 2, (y0 + y1) / 2, float(face[:, 2].min())])
        pose = link_pose[link]
        place = np.eye(4)
        place[:3, :3] = pose[:3, :3].T  # base axes at the standard pose
        place[:3, 3] = pose[:3, :3].T @ (centre - pose[:3, 3])
        hx, hy = (x1 - x0) / 2, (y1 - y0) / 2
        corners = np.array([[hx, -hy, 0.0], [hx, hy, 0.0], [-hx, hy, 0.0], [-hx, -hy, 0.0]])
        src = per_link[link][0]
        out.append(FoundSole(name, link, place, corners, src))
        said.append(f"{name} on {link} ({src} geometry, {2 * hx:.3f} x {2 * hy:.3f} m)")
    return out, "; ".join(said)


# --- the soles of a RobotModel: the mapping's, the URDF's named frames, or found from geometry ----------
def read_soles(robot: Any, tbl: dict[str, Any] | None, where: str) -> dict[str, Sole]:
    """The soles of ``robot`` from its mapping's ``[soles]`` table ``tbl`` (a ``frame`` of the URDF, or a
    ``link`` + ``offset`` [+ ``rpy``] adding a frame; ``corners``, ``size`` or contact ``points``),
    else the URDF's ``rsole``/``lsole`` frames, else the feet's lowest faces (:func:`find_soles`, with a
    :class:`SoleWarning`).

    Raises:
        ModelError: an unknown frame, link or sensor, or a malformed entry (names the table and the mapping).
    """
    hx, hy = DEFAULT_SOLE_HALF
    rect = np.array([[hx, -hy, 0.0], [hx, hy, 0.0], [-hx, hy, 0.0], [-hx, -hy, 0.0]])
    mapped = tbl is not None
    if tbl is None:
        tbl = {
            n: {"frame": n, "sensor": s}
            for n, s in (("rsole", "rfsensor"), ("lsole", "lfsensor"))
            if robot.model.getFrameId(n) < robot.model.nframes
        }
        if not tbl:
            return _soles_from_geometry(robot)
    out: dict[str, Sole] = {}
    for n, spec in tbl.items():
        if not isinstance(spec, dict):
            raise ModelError(f"[soles.{n}]: expected a table (frame or link, offset, size...), found {spec!r}{where}")
        frame = str(spec.get("frame", n))
        link, placement = None, None
        if "link" in spec:
            link = str(spec["link"])
            placement = _offset_frame(robot, n, frame, link, spec, where)
        else:
            robot._check_frame(frame, f"[soles.{n}]", where)
        sensor = spec.get("sensor")
        if sensor is not None and sensor not in robot.sensors:
            if not mapped:
                sensor = None
            else:
                raise ModelError(
                    f"[soles.{n}] sensor {sensor!r} is not a sensor of the model; sensors: "
                    f"{', '.join(robot.sensors)}{where}"
                )
        out[n] = Sole(
            n, frame, _outline(n, spec, rect, where), sensor, link, placement, "mapping" if mapped else "frame"
        )
    return out


def _offset_frame(robot: Any, n: str, frame: str, link: str, spec: dict[str, Any], where: str) -> np.ndarray:
    """Add sole frame ``frame`` at ``offset`` (+ ``rpy``) on ``link``; its placement (4, 4) in the link frame."""
    if link not in robot.link_names:
        raise ModelError(
            f"[soles.{n}] link {link!r} is not a link of the URDF; its links: {', '.join(robot.link_names)}{where}"
        )
    if robot.model.getFrameId(frame) < robot.model.nframes:
        raise ModelError(
            f"[soles.{n}] frame {frame!r} already exists in the URDF: give either frame = {frame!r} or link + "
            f"offset with a new frame name{where}"
        )
    place = np.eye(4)
    for key in ("offset", "rpy"):
        val = spec.get(key, [0.0, 0.0, 0.0])
        try:
            arr = np.asarray(val, dtype=float)
        except (TypeError, ValueError):
            arr = np.zeros(0)
        if arr.shape != (3,) or not np.isfinite(arr).all():
            raise ModelError(f"[soles.{n}] {key}: expected 3 finite numbers, found {val!r}{where}")
        if key == "offset":
            place[:3, 3] = arr
        else:
            place[:3, :3] = rpy_to_matrix(arr)
    robot.add_frame(frame, link, place)
    return place


def _outline(n: str, spec: dict[str, Any], rect: np.ndarray, where: str) -> np.ndarray:
    """The sole's outline (k, 3) in its frame: ``corners`` (4 points), ``size`` [l, w], or contact
    ``points`` (3 or more, ordered counter-clockwise around their centre); else the default rectangle."""
    if "corners" in spec:
        c = np.asarray(spec["corners"], dtype=float)
        if c.shape != (4, 3):
            raise ModelError(f"[soles.{n}] corners: expected 4 points x y z, found shape {c.shape}{where}")
    elif "points" in spec:
        c = np.asarray(spec["points"], dtype=float)
        if c.ndim != 2 or c.shape[1] != 3 or len(c) < 3 or not np.isfinite(c).all():
            raise ModelError(
                f"[soles.{n}] points: expected 3 or more contact points x y z, found {spec['points']!r}{where}"
            )
        mid = c[:, :2].mean(axis=0)
        c = c[np.argsort(np.arctan2(c[:, 1] - mid[1], c[:, 0] - mid[0]))]
    elif "size" in spec:
        sx, sy = (float(v) / 2 for v in spec["size"])
        c = np.array([[sx, -sy, 0.0], [sx, sy, 0.0], [-sx, sy, 0.0], [-sx, -sy, 0.0]])
    else:
        c = rect.copy()
    c.setflags(write=False)
    return c


def _soles_from_geometry(robot: Any) -> dict[str, Sole]:
    """Soles from the feet's lowest faces (the module's rule), with a note; {} when none (noted why)."""
    # pinocchio (~0.3 s): as in RobotModel, not at import
    import pinocchio as pin

    data = robot.model.createData()
    ident = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])
    pin.framesForwardKinematics(robot.model, data, robot.configuration(robot.half_sitting(), ident))
    poses = {}
    for link in robot.link_names:
        fid = robot.model.getFrameId(link, pin.BODY)
        if fid < robot.model.nframes:
            poses[link] = np.array(data.oMf[fid].homogeneous)
    found, how = find_soles(robot._root, robot.visuals, robot.collisions, poses)
    if not found:
        robot.no_soles_reason = (
            f"no rsole/lsole frame, no [soles] in its mapping, and none found from its geometry ({how})"
        )
        robot.notes.append(f"robot {robot.name} has no soles: {robot.no_soles_reason}")
        return {}
    out: dict[str, Sole] = {}
    for f in found:
        robot.add_frame(f.name, f.link, f.placement)
        want = "rfsensor" if f.name == "rsole" else "lfsensor"
        sensor = want if want in robot.sensors else None
        if sensor is None:
            sensor = next((s.name for s in robot.sensors.values() if s.kind == "force" and s.link == f.link), None)
        c = f.corners.copy()
        c.setflags(write=False)
        out[f.name] = Sole(f.name, f.name, c, sensor, f.link, f.placement, f"{f.source} geometry")
    text = (
        f"robot {robot.name}: no sole frames (rsole/lsole) and no [soles] in its mapping: soles found from the "
        f"lowest face of the feet at the {robot.standard_pose}: {how}; to set them, give the mapping "
        "[soles.rsole] and [soles.lsole] tables with link = ..., offset = [x, y, z] and size = [length, width] "
        f"(--robot-mapping FILE): {robot.urdf_path}"
    )
    warnings.warn(SoleWarning(text), stacklevel=5)
    robot.notes.append(text)
    return out
