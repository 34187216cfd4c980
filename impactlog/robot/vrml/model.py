"""An OpenHRP VRML robot as read: joints, sensors, visual shapes, masses; forward kinematics."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from impactlog.errors import ModelError
from impactlog.robot.vrml.geometry import _joint_motion, _pose_matrices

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
