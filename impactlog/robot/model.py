"""RobotModel: one URDF with a floating base, its canonical joint order, sensors, soles and tools.

Pinocchio holds the kinematic tree and inertias; yourdfpy/trimesh give the visual meshes. The canonical
joint order is the order in which the movable joints appear in the URDF file (for the shipped humanoid,
HRP-2's ids 0–29), or ``[joints] order`` of the mapping file; Pinocchio's internal order (depth-first,
children sorted by name) is hidden behind :meth:`RobotModel.configuration`.

A mapping file (TOML, next to the URDF as ``<stem>.toml``, or passed explicitly) names the frames
impactlog needs when a robot's own names differ::

    [robot]
    name = "myrobot"
    [sensors]                      # sensor name -> frame of the URDF, kind "force" or "imu"
    rfsensor = { frame = "r_ankle_ft", kind = "force" }
    [soles.rsole]                  # sole name -> frame (sole centre, z up), its F/T sensor, rectangle
    frame = "r_sole"
    sensor = "rfsensor"
    corners = [[0.1, -0.05, 0], [0.1, 0.05, 0], [-0.1, 0.05, 0], [-0.1, -0.05, 0]]   # or size = [0.2, 0.1]
    [soles.lsole]                  # or a sole the URDF has no frame for: a frame on a link, at an offset
    link = "l_ankle"               # the link the sole is fixed on (frame "lsole" is added to the model)
    offset = [0.02, 0.0, -0.105]   # [m] sole centre in that link's frame (rpy = [r, p, y] optional)
    points = [[0.1, 0.05, 0], [-0.1, 0.05, 0], [-0.1, -0.05, 0], [0.1, -0.05, 0]]  # contact points, or size/corners
    [tools.hammer]
    frame = "tool0"
    [joints]
    order = ["j1", "j2"]           # optional canonical order (default: URDF document order)
    [joints.aliases]               # optional other names (e.g. a log's) -> URDF joint name
    RLEG_JOINT0 = "r_hip_yaw"
    [half_sitting_deg]             # optional standard pose; missing joints are 0
    j2 = 30.0

Without a mapping, frames named like the hrpsys sensors (``rfsensor lfsensor rhsensor lhsensor
gsensor gyrometer``), ``rsole``/``lsole`` (0.24 x 0.136 m rectangle) and ``hammer_head`` are found by name.
A URDF without sole frames gets its soles from its feet's geometry (lowest faces,
:mod:`impactlog.robot.soles`) with a note; a robot with none is refused for what needs soles
(:meth:`RobotModel.require_soles` names what to add). The mesh references resolve by the one resolver
(:mod:`impactlog.robot.meshes`).
"""

from __future__ import annotations

import atexit
import math
import shutil
import tempfile
import tomllib
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from impactlog.errors import ModelError, check_not_lfs_pointer
from impactlog.names import FORCE_SENSORS, GSENSOR, GYROMETER
from impactlog.robot.meshes import MeshResolver, MeshWarning, Visual, resolve_visuals, resolved_urdf_text
from impactlog.robot.soles import Sole, read_soles
from impactlog.spatial import as_poses, as_samples


@dataclass(frozen=True)
class Sensor:
    """A sensor frame: ``kind`` "force" (6-axis F/T) or "imu"; ``link`` the URDF link it is fixed on."""

    name: str
    frame: str
    kind: str
    link: str


@dataclass(frozen=True)
class Tool:
    """A tool frame (e.g. the hammer's striking face) on ``link``."""

    name: str
    frame: str
    link: str


@dataclass(frozen=True, eq=False)
class _JointTree:
    """The movable joints of the Pinocchio model in its order (root free-flyer excluded), for numpy FK.

    ``parent[k]`` is the index k' of the parent joint in these arrays, -1 for the root (floating base).
    """

    pin_ids: np.ndarray  # (nj,) pinocchio joint ids
    parent: np.ndarray  # (nj,) index into these arrays, -1 = base
    rot: np.ndarray  # (nj, 3, 3) joint placement rotation in the parent joint frame
    trans: np.ndarray  # (nj, 3) joint placement translation
    axis: np.ndarray  # (nj, 3) unit axis in the joint frame
    prismatic: np.ndarray  # (nj,) bool
    column: np.ndarray  # (nj,) column of the canonical joint vector
    aligned: np.ndarray  # (nj,) i when axis = ±e_i (revolute), else -1
    sign: np.ndarray  # (nj,) +1 / -1 sign of that unit axis
    plain: np.ndarray  # (nj,) bool: placement rotation is the identity
    mass: np.ndarray  # (nj+1,) body masses: [base, joints...]
    lever: np.ndarray  # (nj+1, 3) body CoM in its joint frame
    inertia: np.ndarray  # (nj+1, 3, 3) rotational inertia about the body CoM, joint frame


def _valid(names: Iterable[str]) -> str:
    return ", ".join(names)


class RobotModel:
    """A robot loaded from a URDF with a floating base (see the module docstring for the mapping file).

    Args:
        urdf_path: the URDF file.
        mapping: a mapping file path, an already parsed mapping dict, or None to use ``<stem>.toml``
            beside the URDF when it exists.
        strict: a visual that cannot be resolved or read is an error (else a :class:`MeshWarning`).
        allow_outside_paths: meshes may lie outside the model's folder and package roots
            (:mod:`impactlog.robot.meshes`).

    Raises:
        ModelError: missing or malformed file, unknown frame or joint in the mapping; with ``strict``, a
            visual that cannot be drawn.
    """

    def __init__(
        self,
        urdf_path: str | Path,
        mapping: str | Path | dict[str, Any] | None = None,
        *,
        strict: bool = False,
        allow_outside_paths: bool = False,
    ) -> None:
        # pinocchio here and in the methods below, not at the top: importing it takes 0.3 s (-X importtime)
        # and the parsers import this module for joint names without building a model
        import pinocchio as pin

        path = Path(urdf_path)
        if not path.is_file():
            raise ModelError(f"robot model file not found (expected a URDF file): {path}")
        self.urdf_path = path.resolve()
        self._root = _parse_urdf_xml(self.urdf_path)
        self.mapping_path: Path | None = None
        if mapping is None:
            side = self.urdf_path.with_suffix(".toml")
            mapping = side if side.is_file() else {}
        if isinstance(mapping, (str, Path)):
            self.mapping_path = Path(mapping)
            mapping = _read_mapping(self.mapping_path)
        self._mapping: dict[str, Any] = dict(mapping)
        where = f" (mapping {self.mapping_path})" if self.mapping_path else ""

        try:
            self.model = pin.buildModelFromUrdf(str(self.urdf_path), pin.JointModelFreeFlyer())
        except Exception as exc:  # pinocchio raises ValueError/RuntimeError with its own text
            raise ModelError(f"cannot build a Pinocchio model: {exc}: {self.urdf_path}") from exc
        self.data = self.model.createData()
        #: remarks on how the model was completed (soles found from geometry...), also issued as warnings
        self.notes: list[str] = []
        #: why the robot has no soles (set when none was found), for :meth:`require_soles`
        self.no_soles_reason: str | None = None

        robot_tbl = self._mapping.get("robot", {})
        self.name: str = str(robot_tbl.get("name", self._root.get("name") or self.urdf_path.stem))

        # links and joints as written in the file
        self.link_names: tuple[str, ...] = tuple(e.get("name", "") for e in self._root.findall("link"))
        urdf_joints = [
            e for e in self._root.findall("joint") if e.get("type") in ("revolute", "continuous", "prismatic")
        ]
        children = {c.get("link") for e in self._root.findall("joint") if (c := e.find("child")) is not None}
        roots = [n for n in self.link_names if n not in children]
        self.base_link: str = roots[0] if roots else self.link_names[0]
        if "base_link" in robot_tbl and robot_tbl["base_link"] != self.base_link:
            raise ModelError(
                f"mapping says base_link = {robot_tbl['base_link']!r} but the URDF's root link is "
                f"{self.base_link!r}{where}: {self.urdf_path}"
            )

        pin_names = [self.model.names[i] for i in range(2, self.model.njoints)]
        for i in range(2, self.model.njoints):
            if self.model.joints[i].nv != 1:
                raise ModelError(
                    f"joint {self.model.names[i]!r} has {self.model.joints[i].nv} DOF; only 1-DOF joints "
                    f"(revolute, continuous, prismatic) are supported: {self.urdf_path}"
                )
        order = self._mapping.get("joints", {}).get("order")
        if order is None:
            order = [e.get("name") for e in urdf_joints]
        else:
            unknown = [n for n in order if n not in pin_names]
            missing = [n for n in pin_names if n not in order]
            if unknown or missing:
                raise ModelError(
                    f"[joints] order must list every movable joint once; unknown: {unknown}, missing: "
                    f"{missing}; the model has: {_valid(pin_names)}{where}"
                )
        self.joint_names: tuple[str, ...] = tuple(order)
        self._index = {n: i for i, n in enumerate(self.joint_names)}
        aliases = self._mapping.get("joints", {}).get("aliases", {})
        for alias, target in aliases.items():
            if target not in self._index:
                raise ModelError(
                    f"[joints.aliases] {alias} = {target!r}: no such joint; the model has: "
                    f"{_valid(self.joint_names)}{where}"
                )
            self._index.setdefault(alias, self._index[target])
        self.aliases: dict[str, str] = dict(aliases)

        # limits in canonical order
        pin_pos = {self.model.names[i]: i for i in range(2, self.model.njoints)}
        qidx = np.array([self.model.joints[pin_pos[n]].idx_q for n in self.joint_names])
        vidx = np.array([self.model.joints[pin_pos[n]].idx_v for n in self.joint_names])
        self._continuous = np.array([self.model.joints[pin_pos[n]].nq == 2 for n in self.joint_names])
        self._qidx, self._vidx = qidx, vidx
        lo = np.array(self.model.lowerPositionLimit)[qidx]
        hi = np.array(self.model.upperPositionLimit)[qidx]
        lo[self._continuous], hi[self._continuous] = -np.inf, np.inf
        big = 1e300  # Pinocchio's "no limit" is the largest float: call it infinite
        lo[lo <= -big], hi[hi >= big] = -np.inf, np.inf
        self.lower: np.ndarray = lo
        self.upper: np.ndarray = hi
        vel = np.array(self.model.velocityLimit)[vidx]
        eff = np.array(self.model.effortLimit)[vidx]
        vel[vel >= big], eff[eff >= big] = np.inf, np.inf
        self.velocity_limit: np.ndarray = vel
        self.effort_limit: np.ndarray = eff
        for a in (self.lower, self.upper, self.velocity_limit, self.effort_limit):
            a.setflags(write=False)

        self._meshes = MeshResolver(
            self.urdf_path,
            tuple(e.get("filename", "") for e in self._root.iter("mesh")),
            allow_outside=allow_outside_paths,
        )
        #: every ``<visual>`` of the URDF, its mesh resolved by the one resolver (:mod:`impactlog.robot.meshes`)
        self.visuals: tuple[Visual, ...] = resolve_visuals(self._meshes, self._root)
        #: every ``<collision>`` geometry, resolved the same way
        self.collisions: tuple[Visual, ...] = resolve_visuals(self._meshes, self._root, "collision")
        self._report_meshes(strict)

        hs = self._mapping.get("half_sitting_deg", {})
        #: what :meth:`half_sitting` is: "half-sitting" when the mapping defines it, else "zero pose"
        self.standard_pose: str = "half-sitting" if hs else "zero pose"
        self._half = np.zeros(len(self.joint_names))
        for n, deg in hs.items():
            self._half[self.joint_index([n])[0]] = math.radians(float(deg))
        self._half.setflags(write=False)
        self.sensors: dict[str, Sensor] = self._read_sensors(where)
        self.soles: dict[str, Sole] = self._read_soles(where)
        self.tools: dict[str, Tool] = self._read_tools(where)

    # --- names ------------------------------------------------------------------------------------
    @property
    def nj(self) -> int:
        """Number of actuated joints."""
        return len(self.joint_names)

    @property
    def nq(self) -> int:
        """Size of a Pinocchio configuration (7 + joints, continuous joints count 2)."""
        return int(self.model.nq)

    @property
    def nv(self) -> int:
        """Size of a Pinocchio velocity (6 + joints)."""
        return int(self.model.nv)

    @cached_property
    def mass(self) -> float:
        """Total mass [kg]."""
        return float(sum(self.model.inertias[i].mass for i in range(self.model.njoints)))

    @cached_property
    def frame_names(self) -> tuple[str, ...]:
        """Every Pinocchio frame name (links, joints, fixed frames)."""
        return tuple(f.name for f in self.model.frames)

    def joint_index(self, names: Sequence[str]) -> np.ndarray:
        """Canonical indices of ``names`` (joint names or mapping aliases).

        Raises:
            ModelError: an unknown name (the message lists the valid ones).
        """
        out = np.empty(len(names), dtype=np.int64)
        for k, n in enumerate(names):
            i = self._index.get(n)
            if i is None:
                raise ModelError(
                    f"unknown joint {n!r} for robot {self.name}; the model has: {_valid(self.joint_names)}"
                )
            out[k] = i
        return out

    def frame_id(self, frame: str) -> int:
        """Pinocchio id of a frame (link, joint, sensor, sole or tool frame).

        Raises:
            ModelError: unknown frame (lists the sensor, sole and tool frames and the links).
        """
        if frame in self.sensors:
            frame = self.sensors[frame].frame
        elif frame in self.soles:
            frame = self.soles[frame].frame
        elif frame in self.tools:
            frame = self.tools[frame].frame
        fid = self.model.getFrameId(frame)
        if fid >= self.model.nframes:
            special = [*self.sensors, *self.soles, *self.tools]
            raise ModelError(
                f"unknown frame {frame!r} for robot {self.name}; sensors/soles/tools: {_valid(special)}; "
                f"links: {_valid(self.link_names)}"
            )
        return int(fid)

    # --- poses --------------------------------------------------------------------------------------
    def half_sitting(self) -> np.ndarray:
        """The standard pose (nj,) [rad] (zeros for joints the mapping does not set)."""
        return self._half.copy()

    def half_sitting_base(self) -> np.ndarray:
        """Base pose (7,) x y z qx qy qz qw in half-sitting: waist above the origin, soles on z = 0.

        The base is upright at x = y = 0 and at the height that puts the lowest sole frame on the floor.

        Raises:
            ModelError: the robot has no soles (:meth:`require_soles` names what to add).
        """
        self.require_soles("standing on the floor (the half-sitting base)")
        return self._half_base.copy()

    @cached_property
    def _half_base(self) -> np.ndarray:
        # pinocchio (~0.3 s): not at import (see __init__)
        import pinocchio as pin

        base = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])
        if self.soles:  # (checked by half_sitting_base)
            data = self.model.createData()
            pin.framesForwardKinematics(self.model, data, self.configuration(self._half, base))
            z = min(float(data.oMf[self.frame_id(s.frame)].translation[2]) for s in self.soles.values())
            base[2] = -z
        base.setflags(write=False)
        return base

    def configuration(self, q: np.ndarray, base: np.ndarray) -> np.ndarray:
        """Pinocchio configurations (n, nq) from canonical joints (n, nj) and base poses (n, 7) (one pose
        (7,) serves every sample).

        The base quaternion is normalised; continuous joints become (cos, sin) pairs. A 1-D ``q`` gives
        a 1-D result. The feet-flat base of a motion is :func:`impactlog.kinematics.base_from_feet`.
        """
        q2, single = as_samples(q, self.nj, "q")
        b2 = as_poses(base, len(q2))
        out = np.zeros((len(q2), self.nq))
        out[:, :7] = b2
        norm = np.linalg.norm(b2[:, 3:7], axis=1)
        if np.any(norm < 1e-12):
            raise ModelError(f"base quaternion of zero norm at sample {int(np.argmin(norm))} (expected qx qy qz qw)")
        out[:, 3:7] /= norm[:, None]
        plain = ~self._continuous
        out[:, self._qidx[plain]] = q2[:, plain]
        if self._continuous.any():
            out[:, self._qidx[self._continuous]] = np.cos(q2[:, self._continuous])
            out[:, self._qidx[self._continuous] + 1] = np.sin(q2[:, self._continuous])
        return out[0] if single else out

    def velocity(self, dq: np.ndarray, base_twist: np.ndarray | None = None) -> np.ndarray:
        """Pinocchio velocities (n, nv): base part as given (Pinocchio's local free-flyer convention)."""
        d2, single = as_samples(dq, self.nj, "dq")
        out = np.zeros((len(d2), self.nv))
        if base_twist is not None:
            out[:, :6] = np.asarray(base_twist, dtype=float).reshape(-1, 6)
        out[:, self._vidx] = d2
        return out[0] if single else out

    # --- tree for numpy kinematics ----------------------------------------------------------------------
    @cached_property
    def tree(self) -> _JointTree:
        """Joint placements, axes and body inertias in Pinocchio order (used by kinematics/dynamics)."""
        # pinocchio (~0.3 s): not at import (see __init__)
        import pinocchio as pin

        m = self.model
        ids = np.arange(2, m.njoints)
        pos = {int(j): k for k, j in enumerate(ids)}
        q0 = pin.neutral(m)
        d = m.createData()
        axis = np.zeros((len(ids), 3))
        prism = np.zeros(len(ids), dtype=bool)
        for k, j in enumerate(ids):
            jac = pin.computeJointJacobian(m, d, q0, int(j))[:, m.joints[int(j)].idx_v]
            if np.linalg.norm(jac[3:]) > 1e-12:
                axis[k] = jac[3:] / np.linalg.norm(jac[3:])
            else:
                axis[k] = jac[:3] / np.linalg.norm(jac[:3])
                prism[k] = True
        name_col = {n: i for i, n in enumerate(self.joint_names)}
        rots = np.array([m.jointPlacements[int(j)].rotation for j in ids]).reshape(-1, 3, 3)
        aligned = np.full(len(ids), -1, dtype=np.int64)
        sign = np.ones(len(ids))
        for k in range(len(ids)):
            i = int(np.argmax(np.abs(axis[k])))
            if not prism[k] and abs(abs(axis[k, i]) - 1.0) < 1e-15 and np.count_nonzero(axis[k]) == 1:
                aligned[k], sign[k] = i, np.sign(axis[k, i])
        inert = [m.inertias[1], *[m.inertias[int(j)] for j in ids]]
        return _JointTree(
            pin_ids=ids,
            parent=np.array([pos.get(int(m.parents[int(j)]), -1) for j in ids], dtype=np.int64),
            rot=rots,
            trans=np.array([m.jointPlacements[int(j)].translation for j in ids]).reshape(-1, 3),
            axis=axis,
            prismatic=prism,
            column=np.array([name_col[m.names[int(j)]] for j in ids], dtype=np.int64),
            aligned=aligned,
            sign=sign,
            plain=np.array([np.array_equal(r, np.eye(3)) for r in rots], dtype=bool),
            mass=np.array([i.mass for i in inert]),
            lever=np.array([i.lever for i in inert]).reshape(-1, 3),
            inertia=np.array([i.inertia for i in inert]).reshape(-1, 3, 3),
        )

    def frame_placement(self, frame: str) -> tuple[int, np.ndarray]:
        """(index in :attr:`tree` of the parent joint, -1 for the base; 4x4 placement in that joint frame)."""
        f = self.model.frames[self.frame_id(frame)]
        pj = int(f.parentJoint)
        k = -1 if pj <= 1 else int(np.nonzero(self.tree.pin_ids == pj)[0][0])
        return k, np.array(f.placement.homogeneous)

    # --- meshes -----------------------------------------------------------------------------------------
    def _report_meshes(self, strict: bool) -> None:
        """Warn about (``strict``: refuse) each visual that cannot be drawn, and each refused collision mesh."""
        bad = [(v, "visual") for v in self.visuals if v.problem is not None]
        bad += [(c, "collision") for c in self.collisions if c.problem is not None and c.problem.startswith("refused")]
        texts = [
            f"robot {self.name}: {what} {v.index} of link {v.link!r}"
            f"{f' ({v.reference})' if v.reference is not None else ''} {v.problem}: {self.urdf_path}"
            for v, what in bad
        ]
        if strict and texts:
            more = f" (and {len(texts) - 1} more)" if len(texts) > 1 else ""
            raise ModelError(f"{texts[0]}{more} [--strict]")
        for text in texts:
            warnings.warn(MeshWarning(text), stacklevel=3)
            self.notes.append(text)

    @cached_property
    def mesh_dir(self) -> Path:
        """Directory of the visual meshes (that of the first resolved mesh, or ``<urdf dir>/meshes``)."""
        for v in self.visuals:
            if v.path is not None:
                return v.path.parent
        return self.urdf_path.parent / "meshes"

    @property
    def mesh_resolver(self) -> MeshResolver:
        """The resolver of this model's mesh references (:mod:`impactlog.robot.meshes`)."""
        return self._meshes

    @cached_property
    def resolved_urdf_path(self) -> Path:
        """A copy of the URDF whose mesh references are the resolved absolute paths, without the geometry
        that cannot be drawn (what Rerun's URDF importer and yourdfpy read: they resolve nothing
        themselves). Written once per model into a temporary folder removed at exit."""
        folder = Path(tempfile.mkdtemp(prefix="impactlog-urdf-"))
        atexit.register(shutil.rmtree, folder, True)
        out = folder / self.urdf_path.name
        out.write_text(resolved_urdf_text(self._root, self.visuals, self.collisions))
        return out

    def resolve_mesh(self, filename: str) -> Path:
        """Path on disk of a URDF mesh reference (``package://``, ``package:///``, ``file://``, relative or
        absolute), by the one resolver (:mod:`impactlog.robot.meshes`: search order and confinement).

        Raises:
            ModelError: the file is not found (names the reference, the places searched and the URDF),
                or lies outside the model's folder and package roots.
        """
        found = self._meshes.lookup(filename)
        if found.path is None:
            raise ModelError(f"mesh {filename!r} {found.why()}: {self.urdf_path}")
        return found.path

    def urdf(self):  # -> yourdfpy.URDF
        """The URDF as a ``yourdfpy.URDF`` with meshes loaded (those :attr:`visuals` resolved)."""
        # yourdfpy (~1.7 s with trimesh): only for the visual meshes
        import yourdfpy

        return yourdfpy.URDF.load(
            str(self.resolved_urdf_path),
            build_collision_scene_graph=False,
            load_collision_meshes=False,
        )

    # --- mapping ------------------------------------------------------------------------------------
    def _check_frame(self, frame: str, what: str, where: str) -> None:
        if self.model.getFrameId(frame) >= self.model.nframes:
            raise ModelError(
                f"{what}: frame {frame!r} not in the URDF; its links: {_valid(self.link_names)}{where}: "
                f"{self.urdf_path}"
            )

    def _link_of(self, frame: str) -> str:
        """The URDF link carrying ``frame``: massless links fixed on others resolve to the massive one."""
        name = frame
        if name not in self.link_names:
            fr = self.model.frames[self.model.getFrameId(frame)]
            name = str(self.model.frames[fr.parentFrame].name)
        while self._is_massless(name) and name in self._parent_link:
            name = self._parent_link[name]
        return name

    @cached_property
    def _parent_link(self) -> dict[str, str]:
        out = {}
        for e in self._root.findall("joint"):
            c, p = e.find("child"), e.find("parent")
            if c is not None and p is not None:
                out[c.get("link", "")] = p.get("link", "")
        return out

    def link_mass(self, link: str) -> float | None:
        """Mass [kg] of one URDF link (its ``<inertial><mass>``), None when the link has none or it is not a number."""
        for e in self._root.findall("link"):
            if e.get("name") == link:
                m = e.find("inertial/mass")
                try:
                    return float(m.get("value", "")) if m is not None else None
                except ValueError:
                    return None
        return None

    def _is_massless(self, link: str) -> bool:
        for e in self._root.findall("link"):
            if e.get("name") == link:
                return e.find("inertial") is None
        return True

    def _read_sensors(self, where: str) -> dict[str, Sensor]:
        tbl = self._mapping.get("sensors")
        out: dict[str, Sensor] = {}
        if tbl is None:
            for n in (*FORCE_SENSORS, GSENSOR, GYROMETER):
                if self.model.getFrameId(n) < self.model.nframes:
                    kind = "force" if n in FORCE_SENSORS else "imu"
                    out[n] = Sensor(n, n, kind, self._link_of(n))
            return out
        for n, spec in tbl.items():
            spec = spec if isinstance(spec, dict) else {"frame": spec}
            frame = str(spec.get("frame", n))
            kind = str(spec.get("kind", "imu" if n in (GSENSOR, GYROMETER) else "force"))
            if kind not in ("force", "imu"):
                raise ModelError(f"[sensors] {n}: kind {kind!r}; expected 'force' or 'imu'{where}")
            self._check_frame(frame, f"[sensors] {n}", where)
            out[n] = Sensor(n, frame, kind, self._link_of(frame))
        return out

    def _read_soles(self, where: str) -> dict[str, Sole]:
        return read_soles(self, self._mapping.get("soles"), where)

    def add_frame(self, frame: str, link: str, place: np.ndarray) -> None:
        """Add an operational frame ``frame`` at ``place`` (4, 4) in ``link``'s frame to the Pinocchio model
        (sole frames defined by a mapping offset or found from geometry)."""
        # pinocchio (~0.3 s): not at import (see __init__)
        import pinocchio as pin

        body = self.model.getFrameId(link, pin.BODY)
        f = self.model.frames[body]
        placement = f.placement * pin.SE3(place[:3, :3].copy(), place[:3, 3].copy())
        self.model.addFrame(pin.Frame(frame, f.parentJoint, body, placement, pin.FrameType.OP_FRAME))
        self.data = self.model.createData()

    def require_soles(self, what: str) -> None:
        """Refuse ``what`` (e.g. "the ZMP margin") for a robot without soles, naming what to add.

        Raises:
            ModelError: the robot has no soles.
        """
        if self.soles:
            return
        why = self.no_soles_reason or "its mapping's [soles] table is empty"
        raise ModelError(
            f"{what} needs the robot's soles, and robot {self.name} has none ({why}); add them to the mapping: "
            '[soles.rsole] link = "<right foot link>", offset = [x, y, z] (sole centre in that link\'s frame), '
            f"size = [length, width] (or corners / points), the same for lsole (--robot-mapping FILE): {self.urdf_path}"
        )

    def _read_tools(self, where: str) -> dict[str, Tool]:
        tbl = self._mapping.get("tools")
        if tbl is None:
            tbl = (
                {"hammer": {"frame": "hammer_head"}}
                if self.model.getFrameId("hammer_head") < self.model.nframes
                else {}
            )
        out: dict[str, Tool] = {}
        for n, spec in tbl.items():
            frame = str(spec.get("frame", n))
            self._check_frame(frame, f"[tools.{n}]", where)
            out[n] = Tool(n, frame, self._link_of(frame))
        return out

    def __repr__(self) -> str:
        return f"RobotModel({self.name!r}, {self.nj} joints, {self.mass:.2f} kg, {self.urdf_path})"


def _parse_urdf_xml(path: Path) -> ET.Element:
    check_not_lfs_pointer(path, error=ModelError)
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        line, col = exc.position
        raise ModelError(f"malformed URDF at line {line}, column {col}: {str(exc).split(': line')[0]}: {path}") from exc
    if root.tag != "robot":
        raise ModelError(f"not a URDF: root element is <{root.tag}>, expected <robot>: {path}")
    if not root.findall("link"):
        raise ModelError(f"URDF has no <link>: {path}")
    return root


def _read_mapping(path: Path) -> dict[str, Any]:
    if not path.is_file():
        raise ModelError(f"mapping file not found (expected a TOML file): {path}")
    check_not_lfs_pointer(path, error=ModelError)
    try:
        return tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ModelError(f"malformed mapping TOML: {exc}: {path}") from exc
