"""OpenHRP VRML97 robot models: read the ``Humanoid``/``Joint``/``Segment`` tree, export a URDF + meshes.

The OpenHRP model format (OpenHRP3, hrpsys-base, Choreonoid) is VRML97 with a few PROTOs:

- ``Humanoid``: the robot; ``humanoidBody`` holds the root ``Joint``.
- ``Joint``: a link frame (``translation`` + ``rotation`` in the parent's frame) and the joint that
  moves it: ``jointType`` ``free`` (root only), ``fixed``, ``rotate`` or ``slide`` about/along
  ``jointAxis`` (a vector, or ``"X"``/``"Y"``/``"Z"`` in old files), ``jointId`` (the joint's index in
  the controller's angle vector, i.e. the column of a ``.pos`` file), limits ``llimit ulimit`` [rad or m]
  and ``lvlimit uvlimit`` [rad/s or m/s].
- ``Segment``: a rigid body of the link: ``mass`` [kg], ``centerOfMass`` [m] and ``momentsOfInertia``
  [kg m^2] (about the CoM, 3x3 row-major), in the frame where the Segment sits (Transforms between a
  Joint and its Segments are applied); its ``children`` are the visual shapes.
- Sensors as frames on their link: ``ForceSensor``, ``Gyro``, ``AccelerationSensor``,
  ``VisionSensor`` (cameras), ``RangeSensor``, ``PressureSensor``.

OpenHRP semantics are followed where they differ from plain VRML: a Joint's frame is ``translation``
and ``rotation`` only (its ``center``, ``scale`` and ``scaleOrientation`` are ignored by OpenHRP and
Choreonoid; non-default values are reported in :attr:`VrmlModel.notes`). Joint and link names are the
Joint's ``DEF`` name, as in hrpsys and Choreonoid. Unbounded limits (empty ``llimit``...) are +-inf in
the model and ``+-1.7976931348623157e308`` (the largest double, Pinocchio's own "unbounded") in the URDF.

Usage::

    from impactlog.robot.vrml import read_vrml, export_urdf
    model = read_vrml("sample.wrl")        # VrmlModel: joints, sensors, visuals, masses
    model.joint_names                      # movable joints in jointId order (the .pos column order)
    poses = model.forward_kinematics(q)    # link name -> (n, 4, 4), numpy only
    urdf = export_urdf("sample.wrl", "out/")  # out/sample.urdf + out/meshes/*.obj
"""

from __future__ import annotations

import argparse
import hashlib
import math
import os
import shutil
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from xml.sax.saxutils import quoteattr

import numpy as np

from impactlog.errors import ImpactlogError, ModelError, ParseError
from impactlog.robot.model import RobotModel
from impactlog.robot.vrml_parser import Field, Node, Proto, new_loader, parse_file, resolve_url
from impactlog.spatial import axis_angle_to_matrix, matrix_to_rpy, quat_to_matrix

__all__ = [
    "JOINT_TYPES",
    "SENSOR_KINDS",
    "UNBOUNDED",
    "VrmlJoint",
    "VrmlSensor",
    "VrmlVisual",
    "VrmlModel",
    "read_vrml",
    "VrmlSole",
    "export_urdf",
    "find_soles",
    "load_vrml",
    "mapping_text",
    "urdf_text",
    "main",
]

JOINT_TYPES = ("free", "fixed", "rotate", "slide")
# OpenHRP sensor PROTO -> kind.
SENSOR_KINDS = {
    "ForceSensor": "force",
    "Gyro": "gyro",
    "AccelerationSensor": "acceleration",
    "VisionSensor": "vision",
    "RangeSensor": "range",
    "PressureSensor": "pressure",
}
# PROTOs that OpenHRP defines and that carry no frame or body (parsed, reported in notes, not converted).
_IGNORED_OPENHRP = ("ExtraJoint", "PhotoInterrupter")
_OPENHRP_PROTOS = frozenset({"Humanoid", "Joint", "Segment", *SENSOR_KINDS, *_IGNORED_OPENHRP})
# Standard nodes with no kinematic or visual meaning for a robot model.
_NO_GEOMETRY = frozenset(
    """AudioClip Background ColorInterpolator CoordinateInterpolator CylinderSensor DirectionalLight Fog
    NavigationInfo NormalInterpolator OrientationInterpolator PlaneSensor PointLight PositionInterpolator
    ProximitySensor ScalarInterpolator Script Sound SphereSensor SpotLight TimeSensor TouchSensor Viewpoint
    VisibilitySensor WorldInfo""".split()
)
# The largest double: Pinocchio's own bound for unlimited joints; URDF needs a finite number.
UNBOUNDED = float(np.finfo(np.float64).max)
_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}


@dataclass(frozen=True, eq=False)
class VrmlJoint:
    """One OpenHRP Joint: the link it moves and the joint itself.

    Attributes:
        name: The Joint's DEF name (the URDF joint name).
        type: ``free``, ``fixed``, ``rotate`` or ``slide``.
        parent: Name of the parent joint (None for the root).
        link: Name of the link (URDF link) the joint moves.
        origin: (4, 4) pose of the joint frame in the parent link's frame at q = 0 [m].
        axis: (3,) unit joint axis in the joint frame.
        joint_id: ``jointId`` (-1 if none).
        lower, upper: Position limits [rad or m]; +-inf when the file gives none.
        velocity_lower, velocity_upper: Velocity limits [rad/s or m/s]; +-inf when none.
        mass: Link mass [kg] (sum of its Segments).
        com: (3,) link centre of mass in the link frame [m].
        inertia: (3, 3) inertia about the CoM in the link frame [kg m^2].
        segments: DEF names of the Segments merged into the link.
        attrs: Other joint fields as read (gearRatio, rotorInertia, ...).
        where: Source location of the Joint node.
    """

    name: str
    type: str
    parent: str | None
    link: str
    origin: np.ndarray
    axis: np.ndarray
    joint_id: int
    lower: float
    upper: float
    velocity_lower: float
    velocity_upper: float
    mass: float
    com: np.ndarray
    inertia: np.ndarray
    segments: tuple[str, ...]
    attrs: dict[str, Any]
    where: str


@dataclass(frozen=True, eq=False)
class VrmlSensor:
    """A sensor frame fixed on a link.

    Attributes:
        name: The sensor's DEF name (hrpsys sensor names: ``rfsensor``, ``gsensor``, ...).
        kind: One of :data:`SENSOR_KINDS` values.
        joint: Joint whose link carries the sensor.
        link: That link's name.
        pose: (4, 4) sensor frame in the link frame.
        sensor_id: ``sensorId`` (-1 if none).
        attrs: Other fields (``maxForce``, ``fieldOfView``, ``name``, ``width``, ...).
    """

    name: str
    kind: str
    joint: str
    link: str
    pose: np.ndarray
    sensor_id: int
    attrs: dict[str, Any]


@dataclass(frozen=True, eq=False)
class VrmlVisual:
    """One visual shape of a link.

    Attributes:
        link: Link name.
        pose: (4, 4) shape frame in the link frame (may hold a scale from VRML Transforms).
        kind: ``box``, ``cylinder``, ``sphere``, ``cone`` or ``mesh``.
        size: Box (sx, sy, sz); cylinder (radius, height) along y; sphere (radius,); cone
            (bottom radius, height) along y; empty for meshes [m].
        vertices: (n, 3) mesh vertices in the shape frame (meshes only) [m].
        faces: (k, 3) triangles (meshes only).
        rgba: (4,) colour from the Material (``diffuseColor``, 1 - ``transparency``).
        vertex_colors: (n, 3) per-vertex colours of an IndexedFaceSet, or None.
        key: Identity of the geometry node (shapes shared by DEF/USE share one mesh file).
        where: Source location of the Shape.
    """

    link: str
    pose: np.ndarray
    kind: str
    size: tuple[float, ...]
    vertices: np.ndarray | None
    faces: np.ndarray | None
    rgba: tuple[float, float, float, float]
    vertex_colors: np.ndarray | None
    key: int
    where: str


@dataclass(frozen=True, eq=False)
class VrmlModel:
    """An OpenHRP robot model read from VRML.

    Attributes:
        name: The Humanoid's ``name`` (else the file stem).
        path: The main file.
        joints: Every Joint in depth-first tree order, the root first.
        sensors: Sensor frames.
        visuals: Visual shapes.
        root_pose: (4, 4) world pose of the root link at the file's initial configuration (the root
            Joint's translation/rotation under the Humanoid's transform).
        info: The Humanoid's ``info`` strings.
        files: Every file read (main, Inline and EXTERNPROTO targets).
        notes: What was read but not converted (ROUTEs, lights, Joint ``center``...), one line each.
    """

    name: str
    path: Path
    joints: tuple[VrmlJoint, ...]
    sensors: tuple[VrmlSensor, ...]
    visuals: tuple[VrmlVisual, ...]
    root_pose: np.ndarray
    info: tuple[str, ...]
    files: tuple[Path, ...]
    notes: tuple[str, ...] = field(default=())

    @property
    def root(self) -> VrmlJoint:
        """The root joint (``free`` for a humanoid)."""
        return self.joints[0]

    @property
    def movable(self) -> tuple[VrmlJoint, ...]:
        """Rotate and slide joints in canonical order: by ``jointId``, then id-less ones in tree order."""
        mov = [j for j in self.joints if j.type in ("rotate", "slide")]
        with_id = sorted((j for j in mov if j.joint_id >= 0), key=lambda j: j.joint_id)
        return tuple(with_id + [j for j in mov if j.joint_id < 0])

    @property
    def joint_names(self) -> list[str]:
        """Movable joint names in canonical order (the order of a ``.pos`` file's columns)."""
        return [j.name for j in self.movable]

    @property
    def link_names(self) -> list[str]:
        """Link names in tree order."""
        return [j.link for j in self.joints]

    @property
    def total_mass(self) -> float:
        """Sum of all Segment masses [kg]."""
        return float(sum(j.mass for j in self.joints))

    def joint(self, name: str) -> VrmlJoint:
        """The joint called ``name``.

        Raises:
            ModelError: No such joint; lists the joints.
        """
        for j in self.joints:
            if j.name == name:
                return j
        raise ModelError(f"unknown joint {name!r}; the model has: {', '.join(j.name for j in self.joints)}")

    def limits(self) -> dict[str, np.ndarray]:
        """Limits of the movable joints in canonical order: ``lower upper velocity_lower velocity_upper``."""
        mov = self.movable
        return {
            "lower": np.array([j.lower for j in mov]),
            "upper": np.array([j.upper for j in mov]),
            "velocity_lower": np.array([j.velocity_lower for j in mov]),
            "velocity_upper": np.array([j.velocity_upper for j in mov]),
        }

    def forward_kinematics(self, q: np.ndarray, base: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """World poses of every link and sensor frame, straight from the VRML joint tree (numpy only).

        Args:
            q: (n, nj) or (nj,) joint positions in :attr:`joint_names` order [rad or m].
            base: (n, 7) or (7,) root link pose ``x y z qx qy qz qw`` in the world; None uses
                :attr:`root_pose` (the file's initial pose).

        Returns:
            Link and sensor names -> (n, 4, 4) world poses.

        Raises:
            ModelError: Wrong array shapes.
        """
        q = np.atleast_2d(np.asarray(q, dtype=np.float64))
        names = self.joint_names
        if q.shape[1] != len(names):
            raise ModelError(f"q has {q.shape[1]} columns, expected {len(names)} joints: {', '.join(names)}")
        n = q.shape[0]
        if base is None:
            root = np.broadcast_to(self.root_pose, (n, 4, 4)).copy()
        else:
            base = np.atleast_2d(np.asarray(base, dtype=np.float64))
            if base.shape != (n, 7) and base.shape != (1, 7):
                raise ModelError(f"base has shape {base.shape}, expected ({n}, 7): x y z qx qy qz qw")
            root = np.broadcast_to(_pose_matrices(base), (n, 4, 4)).copy()
        col = {name: i for i, name in enumerate(names)}
        links = {j.name: j.link for j in self.joints}
        out: dict[str, np.ndarray] = {}
        for j in self.joints:
            if j.parent is None:
                out[j.link] = root
                continue
            t = out[links[j.parent]] @ j.origin
            if j.type in ("rotate", "slide"):
                t = t @ _joint_motion(j.type, j.axis, q[:, col[j.name]])
            out[j.link] = t
        for s in self.sensors:
            out[s.name] = out[s.link] @ s.pose
        return out

    def com(self, q: np.ndarray, base: np.ndarray | None = None) -> np.ndarray:
        """Whole-body centre of mass in the world, straight from the VRML tree (numpy only).

        Args:
            q, base: As for :meth:`forward_kinematics`.

        Returns:
            (n, 3) CoM [m].
        """
        poses = self.forward_kinematics(q, base)
        acc = 0.0
        for j in self.joints:
            if j.mass > 0:
                t = poses[j.link]
                acc = acc + j.mass * (t[:, :3, :3] @ j.com + t[:, :3, 3])
        return np.asarray(acc) / self.total_mass


# ---------------------------------------------------------------------------- geometry helpers


def _joint_motion(jtype: str, axis: np.ndarray, q: np.ndarray) -> np.ndarray:
    n = len(q)
    t = np.zeros((n, 4, 4))
    t[:, 3, 3] = 1.0
    if jtype == "rotate":
        t[:, :3, :3] = axis_angle_to_matrix(axis, q)
    else:
        t[:, :3, :3] = np.eye(3)
        t[:, :3, 3] = q[:, None] * axis
    return t


def _rotation(r: tuple[float, ...], what: str, where: str) -> np.ndarray:
    axis = np.asarray(r[:3], dtype=np.float64)
    norm = float(np.linalg.norm(axis))
    if norm == 0.0:
        if r[3] == 0.0:
            return np.eye(3)
        raise ParseError(f"malformed field {what}: rotation axis is 0 0 0 with angle {r[3]} at {where}")
    return axis_angle_to_matrix(axis / norm, np.array([r[3]]))[0]


def _homogeneous(rot: np.ndarray | None = None, trans: Any = None) -> np.ndarray:
    t = np.eye(4)
    if rot is not None:
        t[:3, :3] = rot
    if trans is not None:
        t[:3, 3] = trans
    return t


def _transform_node(node: Node) -> np.ndarray:
    """VRML Transform: T . C . R . SR . S . -SR . -C."""
    where = str(node.loc)
    t = node.opt("translation", (0.0, 0.0, 0.0))
    c = np.asarray(node.opt("center", (0.0, 0.0, 0.0)))
    r = _rotation(node.opt("rotation", (0.0, 0.0, 1.0, 0.0)), "rotation", where)
    sr = _rotation(node.opt("scaleOrientation", (0.0, 0.0, 1.0, 0.0)), "scaleOrientation", where)
    s = np.diag([*node.opt("scale", (1.0, 1.0, 1.0)), 1.0])
    return (
        _homogeneous(trans=np.asarray(t) + c)
        @ _homogeneous(r)
        @ _homogeneous(sr)
        @ s
        @ _homogeneous(sr.T)
        @ _homogeneous(trans=-c)
    )


def _pose_matrices(pose: np.ndarray) -> np.ndarray:
    """(n, 7) x y z qx qy qz qw -> (n, 4, 4)."""
    t = np.zeros((len(pose), 4, 4))
    t[:, :3, :3] = quat_to_matrix(pose[:, 3:7])
    t[:, :3, 3] = pose[:, :3]
    t[:, 3, 3] = 1.0
    return t


def _is_rigid(t: np.ndarray, tol: float = 1e-9) -> bool:
    r = t[:3, :3]
    return bool(np.allclose(r.T @ r, np.eye(3), atol=tol) and np.linalg.det(r) > 0)


# ---------------------------------------------------------------------------- the reader


@dataclass
class _Link:
    joint: str
    masses: list[tuple[float, np.ndarray, np.ndarray]] = field(default_factory=list)
    segments: list[str] = field(default_factory=list)
    visuals: list[tuple[np.ndarray, Node, str]] = field(default_factory=list)


class _Reader:
    def __init__(self, path: Path) -> None:
        self.path = path
        self.loader = new_loader()
        self.notes: list[str] = []
        self.files: list[Path] = []
        self.joints: list[dict[str, Any]] = []
        self.links: dict[str, _Link] = {}
        self.sensors: list[dict[str, Any]] = []
        self.keep: list[Node] = []
        self._expanding = 0

    def note(self, msg: str) -> None:
        if msg not in self.notes:
            self.notes.append(msg)

    # -- PROTO expansion for PROTOs that are not OpenHRP's: an instance stands for its body's first node
    def expand(self, node: Node) -> Node:
        while node.proto is not None and node.type not in _OPENHRP_PROTOS:
            self._expanding += 1
            if self._expanding > 100:
                raise ParseError(f"PROTO {node.type} expands into itself at {node.loc}")
            node = _instantiate(node.proto, node)
        self._expanding = 0
        return node

    def walk(self, node: Node, t: np.ndarray, link: _Link) -> None:
        node = self.expand(node)
        kind = node.type
        if node.proto is not None:
            if kind == "Joint":
                self.joint(node, t, link.joint)
            elif kind == "Segment":
                self.segment(node, t, link)
            elif kind in SENSOR_KINDS:
                self.sensor(node, t, link)
            elif kind == "Humanoid":
                raise ModelError(f"Humanoid nested inside joint {link.joint!r} at {node.loc}")
            else:
                self.note(f"{kind} at {node.loc} is not converted")
            return
        if kind == "Transform":
            m = t @ _transform_node(node)
            for c in node.get("children"):
                self.walk(c, m, link)
        elif kind in ("Group", "Collision", "Anchor", "Billboard"):
            if kind == "Billboard":
                self.note(f"Billboard at {node.loc} drawn as a Group (no view-dependent rotation)")
            for c in node.get("children"):
                self.walk(c, t, link)
        elif kind == "Switch":
            choice = node.get("choice")
            i = node.get("whichChoice")
            if 0 <= i < len(choice):
                self.walk(choice[i], t, link)
        elif kind == "LOD":
            levels = node.get("level")
            if levels:
                self.walk(levels[0], t, link)
        elif kind == "Inline":
            for top in self.inline(node):
                self.walk(top, t, link)
        elif kind == "Shape":
            link.visuals.append((t, node, str(node.loc)))
        elif kind not in _NO_GEOMETRY:
            self.note(f"{kind} at {node.loc} is not converted")

    def inline(self, node: Node) -> list[Node]:
        urls = node.get("url")
        tried = []
        for url in urls:
            p = resolve_url(url, node.base_dir)
            if p is None:
                tried.append(f"{url} (not a local file)")
                continue
            tried.append(str(p))
            if p.is_file():
                scene = parse_file(p, protos=_visible_protos(node), loader=self.loader)
                for f in scene.files:
                    if f not in self.files:
                        self.files.append(f)
                if scene.routes:
                    self.note(f"{scene.routes} ROUTE statement(s) in {p} ignored")
                return scene.nodes
        if not urls:
            raise ParseError(f"Inline without url at {node.loc}")
        raise ParseError(f"Inline file not found: tried {', '.join(tried)}; the Inline is at {node.loc}")

    def joint(self, node: Node, t_parent: np.ndarray, parent: str | None) -> None:
        where = str(node.loc)
        name = node.def_name
        if not name:
            label = node.get("name") if node.field_type("name") == "SFString" else ""
            if not label:
                raise ModelError(f"Joint without a DEF name at {where}; OpenHRP names joints by DEF")
            name = label
        if any(j["name"] == name for j in self.joints):
            raise ModelError(f"duplicate joint name {name!r} at {where} (a Joint USEd twice, or two DEFs)")
        jtype = str(node.get("jointType")).strip()
        if jtype not in JOINT_TYPES:
            raise ModelError(f"joint {name!r}: unknown jointType {jtype!r} at {where}; valid: {', '.join(JOINT_TYPES)}")
        if jtype == "free" and parent is not None:
            raise ModelError(f"joint {name!r}: jointType 'free' is only valid for the root joint, at {where}")
        for fname, default in (("center", (0.0, 0.0, 0.0)), ("scale", (1.0, 1.0, 1.0))):
            if node.field_type(fname) is not None and fname in node.fields and tuple(node.get(fname)) != default:
                self.note(f"joint {name!r}: {fname} {node.get(fname)} ignored (OpenHRP semantics) at {where}")
        if not _is_rigid(t_parent):
            raise ModelError(f"joint {name!r} sits under a scaled Transform at {where}; links must not scale")
        origin = t_parent @ _homogeneous(
            _rotation(node.opt("rotation", (0.0, 0.0, 1.0, 0.0)), f"rotation of joint {name!r}", where),
            node.opt("translation", (0.0, 0.0, 0.0)),
        )
        axis = self.axis(node, name, jtype)
        attrs: dict[str, Any] = {}
        for fname in ("gearRatio", "rotorInertia", "rotorResistor", "torqueConst", "encoderPulse", "climit"):
            if node.field_type(fname) is not None:
                v = node.get(fname)
                attrs[fname] = v.tolist() if isinstance(v, np.ndarray) else v
        jid = node.get("jointId") if node.field_type("jointId") == "SFInt32" else -1
        lo, hi = self.limit(node, "llimit", name, -math.inf), self.limit(node, "ulimit", name, math.inf)
        vlo, vhi = self.limit(node, "lvlimit", name, -math.inf), self.limit(node, "uvlimit", name, math.inf)
        if lo > hi:
            raise ModelError(f"joint {name!r}: llimit {lo} > ulimit {hi} at {where}")
        if vlo > vhi:
            raise ModelError(f"joint {name!r}: lvlimit {vlo} > uvlimit {vhi} at {where}")
        self.joints.append(
            dict(
                name=name,
                type=jtype,
                parent=parent,
                origin=origin,
                axis=axis,
                joint_id=jid,
                lower=lo,
                upper=hi,
                velocity_lower=vlo,
                velocity_upper=vhi,
                attrs=attrs,
                where=where,
            )
        )
        link = _Link(name)
        self.links[name] = link
        for c in node.opt("children", []):
            self.walk(c, np.eye(4), link)

    def axis(self, node: Node, name: str, jtype: str) -> np.ndarray:
        ftype = node.field_type("jointAxis")
        where = str(node.fields["jointAxis"].loc) if "jointAxis" in node.fields else str(node.loc)
        if ftype is None:
            return np.array([0.0, 0.0, 1.0])
        raw = node.get("jointAxis")
        if ftype == "SFString":
            key = raw.strip().upper()
            if key not in _AXES:
                if jtype in ("free", "fixed") and not key:
                    return np.array([0.0, 0.0, 1.0])
                raise ParseError(
                    f'malformed field \'jointAxis\' of joint {name!r}: expected "X", "Y" or "Z", '
                    f"found {raw!r} at {where}"
                )
            return np.array(_AXES[key])
        v = np.asarray(raw, dtype=np.float64)
        norm = float(np.linalg.norm(v))
        if norm == 0.0:
            if jtype in ("free", "fixed"):
                return np.array([0.0, 0.0, 1.0])
            raise ParseError(f"malformed field 'jointAxis' of joint {name!r}: the axis is 0 0 0 at {where}")
        return v / norm

    def limit(self, node: Node, fname: str, name: str, default: float) -> float:
        if node.field_type(fname) is None:
            return default
        v = np.atleast_1d(np.asarray(node.get(fname), dtype=np.float64))
        if v.size == 0:
            return default
        if v.size > 1:
            self.note(f"joint {name!r}: {fname} has {v.size} values, the first is used")
        return float(v[0])

    def segment(self, node: Node, t: np.ndarray, link: _Link) -> None:
        where = str(node.loc)
        if not _is_rigid(t):
            raise ModelError(f"Segment {node.def_name or ''} sits under a scaled Transform at {where}")
        mass = float(node.opt("mass", 0.0))
        if mass < 0:
            raise ParseError(f"malformed field 'mass' of Segment {node.def_name!r}: negative ({mass}) at {where}")
        com = np.asarray(node.opt("centerOfMass", (0.0, 0.0, 0.0)), dtype=np.float64)
        inertia = np.asarray(node.opt("momentsOfInertia", np.zeros(9)), dtype=np.float64)
        if inertia.size != 9:
            loc = node.fields["momentsOfInertia"].loc if "momentsOfInertia" in node.fields else node.loc
            raise ParseError(
                f"malformed field 'momentsOfInertia' of Segment {node.def_name!r}: expected 9 numbers "
                f"(3x3 row-major), found {inertia.size} at {loc}"
            )
        inertia = inertia.reshape(3, 3)
        if not np.allclose(inertia, inertia.T, rtol=0, atol=1e-12 * max(1.0, np.abs(inertia).max())):
            raise ParseError(
                f"malformed field 'momentsOfInertia' of Segment {node.def_name!r}: not symmetric "
                f"({inertia.tolist()}) at {node.fields['momentsOfInertia'].loc}"
            )
        r = t[:3, :3]
        link.masses.append((mass, t[:3, :3] @ com + t[:3, 3], r @ inertia @ r.T))
        link.segments.append(node.def_name or "")
        for c in node.opt("children", []):
            self.walk(c, t, link)

    def sensor(self, node: Node, t: np.ndarray, link: _Link) -> None:
        where = str(node.loc)
        name = node.def_name
        if not name:
            label = node.get("name") if node.field_type("name") == "SFString" else ""
            if not label:
                raise ModelError(f"{node.type} without a DEF name at {where}; OpenHRP names sensors by DEF")
            name = label
        if not _is_rigid(t):
            raise ModelError(f"sensor {name!r} sits under a scaled Transform at {where}")
        pose = t @ _homogeneous(
            _rotation(node.opt("rotation", (0.0, 0.0, 1.0, 0.0)), f"rotation of sensor {name!r}", where),
            node.opt("translation", (0.0, 0.0, 0.0)),
        )
        attrs: dict[str, Any] = {}
        for fname, decl in node.proto.fields.items() if node.proto else ():
            if fname in ("translation", "rotation", "children", "sensorId") or decl.access in ("eventIn", "eventOut"):
                continue
            v = node.get(fname)
            attrs[fname] = v.tolist() if isinstance(v, np.ndarray) else v
        sid = node.get("sensorId") if node.field_type("sensorId") == "SFInt32" else -1
        if any(s["name"] == name for s in self.sensors):
            raise ModelError(f"duplicate sensor name {name!r} at {where}")
        self.sensors.append(
            dict(name=name, kind=SENSOR_KINDS[node.type], joint=link.joint, pose=pose, sensor_id=sid, attrs=attrs)
        )
        if node.field_type("children") == "MFNode":
            for c in node.get("children"):
                self.walk(c, pose, link)


def _visible_protos(node: Node) -> dict[str, Proto]:
    """PROTOs an Inline'd file may use: those declared where the Inline node is (OpenHRP models split
    into part files use the main file's Joint/Segment declarations; strict VRML97 would not allow it)."""
    return dict(node.visible or {})


def _instantiate(proto: Proto, inst: Node) -> Node:
    """A copy of the PROTO body's first node with ``IS`` references replaced by the instance's values."""
    memo: dict[int, Node] = {}

    def sub(f: Field) -> Field | None:
        if f.kind == "is":
            given = inst.fields.get(f.value)
            if given is not None:
                return given
            decl = proto.fields[f.value]
            return decl.default
        if f.kind == "nodes":
            return Field("nodes", [copy(n) if n is not None else None for n in f.value], f.loc, f.bracketed)
        return f

    def copy(n: Node) -> Node:
        if id(n) in memo:
            return memo[id(n)]
        out = Node(n.type, {}, n.loc, n.def_name, n.proto, n.base_dir, n.visible)
        memo[id(n)] = out
        for k, f in n.fields.items():
            v = sub(f)
            if v is not None:
                out.fields[k] = v
        return out

    result = copy(proto.body[0])
    if inst.def_name and not result.def_name:
        result.def_name = inst.def_name
    result.base_dir = inst.base_dir
    return result


def _find_humanoid(nodes: list[Node], reader: _Reader) -> tuple[Node | None, list[Node], np.ndarray]:
    """The Humanoid (with the transform above it), else the top-level Joints."""
    joints: list[Node] = []

    def search(ns: list[Node], t: np.ndarray) -> tuple[Node, np.ndarray] | None:
        for n in ns:
            n = reader.expand(n)
            if n.proto is not None and n.type == "Humanoid":
                return n, t
            if n.proto is not None and n.type == "Joint":
                joints.append(n)
            elif n.proto is None and n.type == "Transform":
                found = search(n.get("children"), t @ _transform_node(n))
                if found:
                    return found
            elif n.proto is None and n.type in ("Group", "Collision", "Anchor"):
                found = search(n.get("children"), t)
                if found:
                    return found
            elif n.proto is None and n.type == "Inline":
                found = search(reader.inline(n), t)
                if found:
                    return found
        return None

    found = search(nodes, np.eye(4))
    if found is None:
        return None, joints, np.eye(4)
    return found[0], [], found[1]


def read_vrml(path: str | Path) -> VrmlModel:
    """Read an OpenHRP VRML97 robot model (and every file it Inlines).

    Args:
        path: The main ``.wrl`` file.

    Returns:
        The model: joint tree, masses, sensors, visuals.

    Raises:
        ParseError: Syntax error, unknown PROTO, missing Inline file, malformed field (with line and
            column).
        ModelError: The tree is not a valid OpenHRP model (no Humanoid or Joint, unknown jointType,
            duplicate jointId or name).
    """
    path = Path(path)
    if not path.is_file():
        raise ParseError(f"VRML file not found: {path}")
    reader = _Reader(path)
    scene = parse_file(path, loader=reader.loader)
    reader.files.extend(f for f in scene.files if f not in reader.files)
    if scene.routes:
        reader.note(f"{scene.routes} ROUTE statement(s) in {path} ignored")
    humanoid, top_joints, t_top = _find_humanoid(scene.nodes, reader)
    info: tuple[str, ...] = ()
    name = path.stem
    if humanoid is not None:
        where = str(humanoid.loc)
        t_top = t_top @ _transform_node(humanoid)
        name = humanoid.opt("name", "") or path.stem
        info = tuple(humanoid.opt("info", []))
        body = [reader.expand(n) for n in humanoid.get("humanoidBody")]
        roots = [n for n in body if n.proto is not None and n.type == "Joint"]
        if len(roots) != 1:
            raise ModelError(
                f"Humanoid {name!r}: humanoidBody must hold exactly one root Joint, found {len(roots)} at {where}"
            )
        root = roots[0]
    else:
        if len(top_joints) != 1:
            raise ModelError(
                f"no Humanoid node and {len(top_joints)} top-level Joint nodes (expected a Humanoid or one "
                f"root Joint) in {path}"
            )
        root = top_joints[0]
    if not _is_rigid(t_top):
        raise ModelError(f"the robot sits under a scaled Transform in {path}")
    reader.joint(root, t_top, None)
    # the root joint's origin is its world pose; its link is the URDF root
    first = reader.joints[0]
    root_pose = first["origin"]
    first["origin"] = np.eye(4)
    if first["type"] not in ("free", "fixed"):
        raise ModelError(
            f"root joint {first['name']!r} is {first['type']!r}; supported root joint types: free, fixed "
            f"({first['where']})"
        )
    ids: dict[int, str] = {}
    for j in reader.joints:
        if j["joint_id"] >= 0 and j["type"] in ("rotate", "slide"):
            if j["joint_id"] in ids:
                raise ModelError(
                    f"jointId {j['joint_id']} is used by both {ids[j['joint_id']]!r} and {j['name']!r} ({j['where']})"
                )
            ids[j["joint_id"]] = j["name"]
    if ids and sorted(ids) != list(range(len(ids))):
        missing = sorted(set(range(max(ids) + 1)) - set(ids))
        reader.note(f"jointIds are not contiguous from 0: missing {missing}")
    link_names = _link_names(reader)
    joints = []
    for j in reader.joints:
        link = reader.links[j["name"]]
        mass, com, inertia = _combine(link.masses)
        joints.append(
            VrmlJoint(
                link=link_names[j["name"]], mass=mass, com=com, inertia=inertia, segments=tuple(link.segments), **j
            )
        )
    sensors = tuple(VrmlSensor(link=link_names[s["joint"]], **s) for s in reader.sensors)
    visuals = tuple(v for jn, link in reader.links.items() for v in _visuals(link, link_names[jn], reader))
    _check_unique_names(joints, sensors, path)
    return VrmlModel(
        name=name,
        path=path,
        joints=tuple(joints),
        sensors=sensors,
        visuals=visuals,
        root_pose=root_pose,
        info=info,
        files=tuple(reader.files),
        notes=tuple(reader.notes),
    )


def _link_names(reader: _Reader) -> dict[str, str]:
    """URDF link names: the Segment's DEF name when the joint has exactly one named Segment, else
    ``<JOINT>_LINK`` (a link may not share its joint's name: Pinocchio frame names must be unique)."""
    out = {}
    for jname, link in reader.links.items():
        named = [s for s in link.segments if s]
        out[jname] = named[0] if len(link.segments) == 1 and len(named) == 1 else f"{jname}_LINK"
    return out


def _check_unique_names(joints: list[VrmlJoint], sensors: tuple[VrmlSensor, ...], path: Path) -> None:
    seen: dict[str, str] = {}
    items = [(j.name, "joint") for j in joints] + [(j.link, "link") for j in joints]
    items += [(s.name, "sensor") for s in sensors] + [(f"{s.name}_joint", "sensor joint") for s in sensors]
    for name, what in items:
        if name in seen:
            raise ModelError(
                f"name {name!r} is used by a {seen[name]} and a {what}; URDF frame names must be unique in {path}"
            )
        seen[name] = what


def _combine(masses: list[tuple[float, np.ndarray, np.ndarray]]) -> tuple[float, np.ndarray, np.ndarray]:
    """Total mass, CoM and inertia about the CoM of rigidly joined bodies (parallel-axis theorem)."""
    m = sum(x[0] for x in masses)
    if not masses or m == 0.0:
        return 0.0, np.zeros(3), np.zeros((3, 3))
    if len(masses) == 1:
        return float(m), masses[0][1], masses[0][2]
    c = sum(x[0] * x[1] for x in masses) / m
    inertia = np.zeros((3, 3))
    for mi, ci, ii in masses:
        d = ci - c
        inertia += ii + mi * (d @ d * np.eye(3) - np.outer(d, d))
    return float(m), np.asarray(c), inertia


def _rgba(shape: Node) -> tuple[float, float, float, float]:
    app = shape.get("appearance")
    mat = app.get("material") if app is not None and app.type == "Appearance" else None
    if mat is None or mat.type != "Material":
        return (1.0, 1.0, 1.0, 1.0)  # VRML97: no Material -> unlit white
    r, g, b = mat.get("diffuseColor")
    return (r, g, b, 1.0 - mat.get("transparency"))


def _visuals(link: _Link, link_name: str, reader: _Reader) -> list[VrmlVisual]:
    out = []
    for t, shape, where in link.visuals:
        geom = shape.get("geometry")
        if geom is None:
            continue
        geom = reader.expand(geom)
        reader.keep.append(geom)  # ids key shared meshes: keep expanded PROTO copies alive while reading
        rgba = _rgba(shape)
        kind = geom.type
        verts = faces = colors = None
        if kind == "Box":
            size = tuple(geom.get("size"))
            if min(size) <= 0:
                raise ParseError(f"malformed field 'size' of Box: expected positive sizes, found {size} at {geom.loc}")
            vk = "box"
        elif kind == "Cylinder":
            size = (geom.get("radius"), geom.get("height"))
            vk = "cylinder"
        elif kind == "Sphere":
            size = (geom.get("radius"),)
            vk = "sphere"
        elif kind == "Cone":
            size = (geom.get("bottomRadius"), geom.get("height"))
            vk = "cone"
        elif kind == "IndexedFaceSet":
            verts, faces, colors = _faceset(geom)
            if faces is None or len(faces) == 0:
                reader.note(f"IndexedFaceSet at {geom.loc} has no faces")
                continue
            size = ()
            vk = "mesh"
            if geom.get("color") is not None and colors is None:
                reader.note(f"IndexedFaceSet at {geom.loc}: fewer colours than points (Material colour used)")
        else:
            reader.note(f"geometry {kind} at {geom.loc} is not converted")
            continue
        if vk != "mesh" and min(size) <= 0:
            raise ParseError(f"malformed {kind} at {geom.loc}: sizes must be positive, found {size}")
        out.append(
            VrmlVisual(link_name, t, vk, tuple(float(s) for s in size), verts, faces, rgba, colors, id(geom), where)
        )
    return out


def _faceset(geom: Node) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    """Points, fan-triangulated faces and vertex colours of an IndexedFaceSet.

    Colours per point (``colorPerVertex`` without ``colorIndex``) keep the shared vertices; the other
    layouts (per corner through ``colorIndex``, per face with or without it) give each triangle its own
    three vertices so that OBJ vertex colours can carry them.
    """
    coord = geom.get("coord")
    if coord is None or coord.type != "Coordinate":
        return np.zeros((0, 3)), None, None
    pts = np.asarray(coord.get("point"), dtype=np.float64).reshape(-1, 3)
    idx = np.asarray(geom.get("coordIndex"), dtype=np.int64)
    where = geom.fields["coordIndex"].loc if "coordIndex" in geom.fields else geom.loc
    if idx.size == 0:
        return pts, None, None
    _check_index(idx, len(pts), "coordIndex", "points", where)
    n_given = len(idx)
    if idx[-1] != -1:
        idx = np.append(idx, -1)
    # fan-triangulate every polygon, vectorised: element j of a polygon starting at s (j - s >= 2)
    # gives the triangle (s, j-1, j); ``corner`` holds the positions in coordIndex of its corners
    ends = idx == -1
    poly = np.cumsum(ends) - ends  # polygon number of each element
    starts = np.flatnonzero(np.r_[True, ends[:-1]])  # first element of each polygon
    pos = np.arange(len(idx)) - starts[poly]
    j = np.flatnonzero((~ends) & (pos >= 2))
    corner = np.stack([starts[poly[j]], j - 1, j], axis=1)
    if not geom.get("ccw"):
        corner = corner[:, ::-1]
    tri = idx[corner]
    cnode = geom.get("color")
    if cnode is None or cnode.type != "Color":
        return pts, tri, None
    c = np.asarray(cnode.get("color"), dtype=np.float64).reshape(-1, 3)
    cidx = np.asarray(geom.get("colorIndex"), dtype=np.int64)
    cwhere = geom.fields["colorIndex"].loc if "colorIndex" in geom.fields else cnode.loc
    n_faces = int(ends.sum())
    if geom.get("colorPerVertex"):
        if cidx.size == 0:
            return (pts, tri, c) if len(c) >= len(pts) else (pts, tri, None)
        if len(cidx) not in (n_given, len(idx)):
            raise ParseError(
                f"malformed field 'colorIndex': per-vertex colour indices must follow coordIndex "
                f"({n_given} entries), found {len(cidx)} at {cwhere}"
            )
        cidx = np.append(cidx, -1) if len(cidx) < len(idx) else cidx
        per_corner = cidx[corner]
    else:
        per_face = np.arange(n_faces) if cidx.size == 0 else cidx
        if len(per_face) < n_faces:
            raise ParseError(
                f"malformed IndexedFaceSet: {n_faces} faces but {len(per_face)} "
                f"{'colours' if cidx.size == 0 else 'colorIndex entries'} (colorPerVertex FALSE) at {cwhere}"
            )
        per_corner = np.repeat(per_face[poly[j]][:, None], 3, axis=1)
    _check_index(per_corner.ravel(), len(c), "colorIndex", "colours", cwhere, allow_end=False)
    verts = pts[tri].reshape(-1, 3)
    return verts, np.arange(len(verts)).reshape(-1, 3), c[per_corner].reshape(-1, 3)


def _check_index(idx: np.ndarray, n: int, what: str, of: str, where: Any, *, allow_end: bool = True) -> None:
    low = -1 if allow_end else 0
    bad = idx[(idx < low) | (idx >= n)]
    if bad.size:
        end = ", -1 ends a face" if allow_end else ""
        raise ParseError(
            f"malformed field {what!r}: index {int(bad[0])} is out of range for {n} {of} "
            f"(valid 0..{n - 1}{end}) at {where}"
        )


# ---------------------------------------------------------------------------- URDF export


@dataclass(frozen=True, eq=False)
class VrmlSole:
    """A sole frame found from a foot link's geometry (OpenHRP files do not declare soles).

    Attributes:
        name: ``rsole`` or ``lsole``.
        link: The foot link.
        pose: (4, 4) sole frame in the link frame: at the centre of the foot's lowest face, axes of the link.
        corners: (4, 3) rectangle of that face in the sole frame, counter-clockwise seen from above [m].
        sensor: The foot's force sensor (``rfsensor``/``lfsensor`` or the one on that link), or None.
    """

    name: str
    link: str
    pose: np.ndarray
    corners: np.ndarray
    sensor: str | None


def find_soles(model: VrmlModel, *, tolerance_m: float = 1e-3) -> tuple[VrmlSole, ...]:
    """Sole frames of the two feet, from the geometry of the leaf links of the legs.

    The right (left) foot is the link carrying ``rfsensor`` (``lfsensor``) if the model has it, else the
    leaf of the joint chain whose names start with ``R``/``L`` and contain ``LEG``. The sole is the lowest
    face of the foot's visual shapes in the link frame (vertices within ``tolerance_m`` of the lowest one):
    its bounding rectangle gives the corners and its centre the frame origin. A heuristic: it assumes the
    foot link's z axis points up at q = 0, as in OpenHRP models.

    Returns:
        Zero, one or two soles (a foot without shapes has none).
    """
    children: dict[str, list[str]] = {}
    for j in model.joints:
        if j.parent is not None:
            children.setdefault(j.parent, []).append(j.name)
    out = []
    for side, sole_name, sensor_name in (("R", "rsole", "rfsensor"), ("L", "lsole", "lfsensor")):
        sensor = next((x for x in model.sensors if x.name == sensor_name), None)
        if sensor is not None:
            link = sensor.link
        else:
            legs = [
                j
                for j in model.joints
                if j.name.upper().startswith(side) and "LEG" in j.name.upper() and not children.get(j.name)
            ]
            if len(legs) != 1:
                continue
            link = legs[0].link
            sensor = next((x for x in model.sensors if x.link == link and x.kind == "force"), None)
        pts = [_shape_points(v) for v in model.visuals if v.link == link]
        if not pts:
            continue
        p = np.vstack(pts)
        low = p[p[:, 2] <= p[:, 2].min() + tolerance_m]
        (x0, y0), (x1, y1) = low[:, :2].min(axis=0), low[:, :2].max(axis=0)
        if x1 - x0 <= tolerance_m or y1 - y0 <= tolerance_m:
            continue
        c = np.array([(x0 + x1) / 2, (y0 + y1) / 2, float(p[:, 2].min())])
        hx, hy = (x1 - x0) / 2, (y1 - y0) / 2
        corners = np.array([[hx, -hy, 0.0], [hx, hy, 0.0], [-hx, hy, 0.0], [-hx, -hy, 0.0]])
        out.append(VrmlSole(sole_name, link, _homogeneous(trans=c), corners, sensor.name if sensor else None))
    return tuple(out)


def _shape_points(v: VrmlVisual) -> np.ndarray:
    """Vertices of a visual in its link frame (primitives tessellated)."""
    verts, _ = _primitive_mesh(v)
    return verts @ v.pose[:3, :3].T + v.pose[:3, 3]


def _f(x: float) -> str:
    x = float(x) + 0.0  # no "-0.0"
    return repr(x) if math.isfinite(x) else repr(math.copysign(UNBOUNDED, x))


def _origin(t: np.ndarray) -> str:
    r, p, y = matrix_to_rpy(t[:3, :3]).tolist()
    xyz = " ".join(_f(v) for v in t[:3, 3])
    return f'<origin xyz="{xyz}" rpy="{_f(r)} {_f(p)} {_f(y)}"/>'


def _primitive_mesh(v: VrmlVisual) -> tuple[np.ndarray, np.ndarray]:
    import trimesh

    if v.kind == "box":
        m = trimesh.creation.box(extents=v.size)
    elif v.kind == "sphere":
        m = trimesh.creation.icosphere(subdivisions=3, radius=v.size[0])
    elif v.kind == "cylinder":
        m = trimesh.creation.cylinder(radius=v.size[0], height=v.size[1], sections=32)
    elif v.kind == "cone":
        m = trimesh.creation.cone(radius=v.size[0], height=v.size[1], sections=32)
        m.apply_translation([0.0, 0.0, -v.size[1] / 2])
    else:
        assert v.vertices is not None and v.faces is not None
        return v.vertices, v.faces
    verts = np.asarray(m.vertices)
    if v.kind in ("cylinder", "cone"):  # trimesh: along z; VRML: along y. (x, y, z) -> (x, z, -y)
        verts = verts[:, [0, 2, 1]] * np.array([1.0, 1.0, -1.0])
    return verts, np.asarray(m.faces)


def urdf_text(model: VrmlModel, soles: tuple[VrmlSole, ...] = ()) -> tuple[str, dict[str, tuple]]:
    """The URDF of a model, and the meshes it refers to.

    Every shape is written as a ``<visual>`` and, since OpenHRP and Choreonoid collide with the shapes they
    draw, as a ``<collision>`` too. Links come in tree order; movable joints in canonical (jointId) order, so
    that a URDF reader that takes "document order" as the joint order gets the ``.pos`` column order; then
    fixed joints, sensor frames (``<sensor>`` links on ``<sensor>_joint`` fixed joints) and sole frames.

    Args:
        model: The model.
        soles: Sole frames to add (see :func:`find_soles`).

    Returns:
        The URDF text, and relative mesh path -> (vertices, faces, vertex colours or None) to write.
    """
    meshes: dict[str, tuple] = {}
    shared: dict[int, str] = {}
    by_link: dict[str, list[VrmlVisual]] = {}
    for v in model.visuals:
        by_link.setdefault(v.link, []).append(v)
    lines = [
        '<?xml version="1.0"?>',
        f"<!-- Generated by impactlog from the OpenHRP VRML model {model.path.name}."
        f" Root joint {model.root.name} ({model.root.type}):"
        f" {'load with a floating base' if model.root.type == 'free' else 'fixed to the world'}."
        f" Unbounded limits are written as +-{UNBOUNDED!r}. -->",
        f"<robot name={quoteattr(model.name)}>",
    ]
    for j in model.joints:
        lines.append(f"  <link name={quoteattr(j.link)}>")
        if j.mass > 0:
            i = j.inertia
            lines += [
                "    <inertial>",
                f'      <origin xyz="{_f(j.com[0])} {_f(j.com[1])} {_f(j.com[2])}" rpy="0 0 0"/>',
                f'      <mass value="{_f(j.mass)}"/>',
                f'      <inertia ixx="{_f(i[0, 0])}" ixy="{_f(i[0, 1])}" ixz="{_f(i[0, 2])}" '
                f'iyy="{_f(i[1, 1])}" iyz="{_f(i[1, 2])}" izz="{_f(i[2, 2])}"/>',
                "    </inertial>",
            ]
        for k, v in enumerate(by_link.get(j.link, [])):
            rigid = _is_rigid(v.pose)
            if rigid and v.kind in ("box", "sphere", "cylinder"):
                pose = v.pose
                if v.kind == "box":
                    geom = f'<box size="{" ".join(_f(s) for s in v.size)}"/>'
                elif v.kind == "sphere":
                    geom = f'<sphere radius="{_f(v.size[0])}"/>'
                else:  # URDF cylinders are along z, VRML's along y: turn by -90 deg about x
                    pose = v.pose @ _homogeneous(np.array([[1.0, 0, 0], [0, 0, 1.0], [0, -1.0, 0]]))
                    geom = f'<cylinder radius="{_f(v.size[0])}" length="{_f(v.size[1])}"/>'
            else:
                if rigid and v.key in shared:
                    rel = shared[v.key]
                    pose = v.pose
                else:
                    verts, faces = _primitive_mesh(v)
                    pose = v.pose
                    if not rigid:  # bake the scale: the mesh is written in the link frame
                        verts = verts @ pose[:3, :3].T + pose[:3, 3]
                        pose = np.eye(4)
                    rel = f"meshes/{_safe(j.link)}_{k}.obj"
                    meshes[rel] = (verts, faces, v.vertex_colors)
                    if rigid:
                        shared[v.key] = rel
                geom = f"<mesh filename={quoteattr(rel)}/>"
            rgba = " ".join(_f(c) for c in v.rgba)
            lines += [
                "    <visual>",
                f"      {_origin(pose)}",
                f"      <geometry>{geom}</geometry>",
                f'      <material name={quoteattr(f"{j.link}_{k}")}><color rgba="{rgba}"/></material>',
                "    </visual>",
                "    <collision>",  # OpenHRP collides with the same shapes it draws
                f"      {_origin(pose)}",
                f"      <geometry>{geom}</geometry>",
                "    </collision>",
            ]
        lines.append("  </link>")
    links = {j.name: j.link for j in model.joints}
    movable = model.movable
    moving = {j.name for j in movable}
    for j in [*movable, *(j for j in model.joints[1:] if j.name not in moving)]:
        utype = {"rotate": "revolute", "slide": "prismatic", "fixed": "fixed"}[j.type]
        assert j.parent is not None
        lines += [
            f"  <joint name={quoteattr(j.name)} type={quoteattr(utype)}>",
            f"    <parent link={quoteattr(links[j.parent])}/>",
            f"    <child link={quoteattr(j.link)}/>",
            f"    {_origin(j.origin)}",
        ]
        if utype != "fixed":
            vel = min(abs(j.velocity_lower), abs(j.velocity_upper))
            effort = _effort(j)
            lines += [
                f'    <axis xyz="{" ".join(_f(a) for a in j.axis)}"/>',
                f'    <limit lower="{_f(j.lower)}" upper="{_f(j.upper)}" velocity="{_f(vel)}" effort="{_f(effort)}"/>',
            ]
        lines.append("  </joint>")
    for s in model.sensors:
        lines += [
            f"  <link name={quoteattr(s.name)}/>",
            f'  <joint name={quoteattr(s.name + "_joint")} type="fixed">',
            f"    <parent link={quoteattr(s.link)}/>",
            f"    <child link={quoteattr(s.name)}/>",
            f"    {_origin(s.pose)}",
            "  </joint>",
        ]
    for sole in soles:
        lines += [
            f"  <link name={quoteattr(sole.name)}/>",
            f'  <joint name={quoteattr(sole.name + "_joint")} type="fixed">',
            f"    <parent link={quoteattr(sole.link)}/>",
            f"    <child link={quoteattr(sole.name)}/>",
            f"    {_origin(sole.pose)}",
            "  </joint>",
        ]
    lines.append("</robot>")
    return "\n".join(lines) + "\n", meshes


def _effort(j: VrmlJoint) -> float:
    """Torque/force bound [Nm or N] from ``climit`` x gearRatio x torqueConst when the file has climit."""
    climit = j.attrs.get("climit")
    if climit:
        return (
            abs(float(climit[0]))
            * abs(float(j.attrs.get("gearRatio", 1.0)))
            * abs(float(j.attrs.get("torqueConst", 1.0)))
        )
    return math.inf


def _safe(name: str) -> str:
    return "".join(c if c.isalnum() or c in "-_" else "_" for c in name)


def export_urdf(source: str | Path | VrmlModel, out_dir: str | Path) -> Path:
    """Convert an OpenHRP VRML model to a URDF and OBJ meshes that Pinocchio and yourdfpy load.

    Writes ``<out_dir>/<name>.urdf``, ``<out_dir>/meshes/*.obj`` (cones, IndexedFaceSets, scaled shapes;
    boxes, cylinders and spheres stay URDF primitives) and ``<out_dir>/<name>.toml``, the
    :class:`~impactlog.robot.RobotModel` mapping file (joint order, sensors, soles). Everything is built
    in memory and in a temporary directory first: a failed conversion leaves nothing behind.

    Args:
        source: A ``.wrl`` path or a model from :func:`read_vrml`.
        out_dir: Output directory (created if missing).

    Returns:
        Path of the URDF.

    Raises:
        ParseError, ModelError: The VRML cannot be read (see :func:`read_vrml`).
    """
    model = source if isinstance(source, VrmlModel) else read_vrml(source)
    soles = find_soles(model)
    text, meshes = urdf_text(model, soles)
    mapping = mapping_text(model, soles)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    name = _safe(model.name) or "robot"
    tmp = Path(tempfile.mkdtemp(prefix=".vrml-export-", dir=out_dir))
    try:
        (tmp / "meshes").mkdir()
        for rel, (verts, faces, colors) in meshes.items():
            (tmp / rel).write_text(_obj_text(verts, faces, colors))
        (tmp / f"{name}.urdf").write_text(text)
        (tmp / f"{name}.toml").write_text(mapping)
        if meshes:
            (out_dir / "meshes").mkdir(exist_ok=True)
        for rel in meshes:
            os.replace(tmp / rel, out_dir / rel)
        os.replace(tmp / f"{name}.toml", out_dir / f"{name}.toml")
        os.replace(tmp / f"{name}.urdf", out_dir / f"{name}.urdf")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return out_dir / f"{name}.urdf"


def _toml_str(x: str) -> str:
    return '"' + x.replace("\\", "\\\\").replace('"', '\\"') + '"'


def mapping_text(model: VrmlModel, soles: tuple[VrmlSole, ...] = ()) -> str:
    """The RobotModel mapping TOML of an exported model: name, joint order, sensors (force/imu), soles."""
    lines = [
        f"# RobotModel mapping written by impactlog from {model.path.name}",
        "[robot]",
        f"name = {_toml_str(model.name)}",
        f"base_link = {_toml_str(model.root.link)}",
        "",
        "[joints]",
        "order = [" + ", ".join(_toml_str(n) for n in model.joint_names) + "]",
    ]
    kinds = {"force": "force", "gyro": "imu", "acceleration": "imu"}
    sensors = [x for x in model.sensors if x.kind in kinds]
    if sensors:
        lines += ["", "[sensors]"]
        lines += [f'{_toml_str(x.name)} = {{ frame = {_toml_str(x.name)}, kind = "{kinds[x.kind]}" }}' for x in sensors]
    for sole in soles:
        corners = ", ".join("[" + ", ".join(_f(v) for v in row) + "]" for row in sole.corners)
        lines += ["", f"[soles.{sole.name}]", f"frame = {_toml_str(sole.name)}", f"corners = [{corners}]"]
        if sole.sensor:
            lines.append(f"sensor = {_toml_str(sole.sensor)}")
    return "\n".join(lines) + "\n"


EXPORT_VERSION = "1"  # bump when the URDF written for a given VRML changes
_LOADED: dict[tuple[str, str], Any] = {}


def cache_dir() -> Path:
    """Where :func:`load_vrml` keeps converted models: ``$IMPACTLOG_CACHE_DIR/vrml``, else
    ``$XDG_CACHE_HOME/impactlog/vrml``, else ``~/.cache/impactlog/vrml``."""
    env = os.environ.get("IMPACTLOG_CACHE_DIR")
    if env:
        return Path(env) / "vrml"
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "impactlog" / "vrml"


def load_vrml(path: str | Path, *, out_dir: str | Path | None = None) -> RobotModel:
    """Load an OpenHRP VRML model as a :class:`~impactlog.robot.RobotModel` (what ``load_robot("x.wrl")``
    returns).

    The model is converted with :func:`export_urdf` into ``out_dir``, by default a cache directory
    (:func:`cache_dir`) named after the model and a hash of every file it reads, so a changed file or
    Inline part gives a fresh conversion and an unchanged one is converted once.

    Raises:
        ParseError, ModelError: The VRML cannot be read or converted.
    """
    model = read_vrml(path)
    h = hashlib.sha256(EXPORT_VERSION.encode())
    for f in model.files:
        h.update(str(f.name).encode())
        h.update(Path(f).read_bytes())
    digest = h.hexdigest()[:16]
    target = Path(out_dir) if out_dir is not None else cache_dir() / f"{_safe(model.name) or 'robot'}-{digest}"
    key = (str(target.resolve()), digest)
    if key in _LOADED:
        return _LOADED[key]
    urdf = target / f"{_safe(model.name) or 'robot'}.urdf"
    if out_dir is not None or not urdf.is_file():
        urdf = export_urdf(model, target)
    robot = RobotModel(urdf)
    _LOADED[key] = robot
    return robot


def _obj_text(verts: np.ndarray, faces: np.ndarray, colors: np.ndarray | None) -> str:
    """Wavefront OBJ text: ``v x y z [r g b]`` (shortest round-trip floats) and 1-based ``f`` lines."""
    cols = np.asarray(verts, dtype=np.float64).T.tolist()
    vfmt = "v {!r} {!r} {!r}"
    if colors is not None:
        cols += np.asarray(colors, dtype=np.float64).T.tolist()
        vfmt += " {!r} {!r} {!r}"
    f = (np.asarray(faces, dtype=np.int64) + 1).T.tolist()
    return (
        "# written by impactlog from VRML\n"
        + "\n".join(map(vfmt.format, *cols))
        + "\n"
        + "\n".join(map("f {} {} {}".format, *f))
        + "\n"
    )


# ---------------------------------------------------------------------------- command line


def describe(model: VrmlModel) -> str:
    """A human-readable summary: joints, limits, masses, sensors."""
    lim = model.limits()
    out = [
        f"{model.name}: OpenHRP VRML model {model.path}",
        f"  root {model.root.name} ({model.root.type}) at z = {model.root_pose[2, 3]:.4f} m, "
        f"{len(model.joint_names)} joints, {len(model.joints)} links, total mass {model.total_mass:.3f} kg, "
        f"{len(model.visuals)} shapes, {len(model.files)} file(s)",
        "  id  joint                 type    axis              lower [deg]  upper [deg]",
    ]
    for k, j in enumerate(model.movable):
        ax = " ".join(f"{a:+.2f}" for a in j.axis)
        lo, hi = lim["lower"][k], lim["upper"][k]
        conv = 180 / math.pi if j.type == "rotate" else 1.0
        out.append(f"  {j.joint_id:>2}  {j.name:<20}  {j.type:<6}  {ax:<16}  {lo * conv:>11.1f}  {hi * conv:>11.1f}")
    for s in model.sensors:
        out.append(f"  sensor {s.name} ({s.kind}, id {s.sensor_id}) on {s.link}")
    for n in model.notes:
        out.append(f"  note: {n}")
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    """``python -m impactlog.robot.vrml MODEL.wrl [--export-urdf DIR]``: summary and URDF export."""
    p = argparse.ArgumentParser(prog="python -m impactlog.robot.vrml", description=main.__doc__)
    p.add_argument("model", help="OpenHRP VRML97 model (.wrl)")
    p.add_argument("--export-urdf", metavar="DIR", help="write DIR/<name>.urdf and DIR/meshes/")
    args = p.parse_args(argv)
    try:
        model = read_vrml(args.model)
        print(describe(model))
        if args.export_urdf:
            print(f"wrote {export_urdf(model, args.export_urdf)}")
    except ImpactlogError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
