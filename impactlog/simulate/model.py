"""A MuJoCo model of a RobotModel: floating base, sole contacts, joint position servos, F/T and IMU.

Built from the robot's URDF (any URDF MuJoCo can take), with the robot's own description of its
sensors, soles and tools:

- the URDF's links become MuJoCo bodies one to one (``fusestatic`` off, so fixed links keep their
  frames); visual and collision meshes are dropped: the only contact shapes are a box under each sole
  (the sole rectangle of ``robot.soles``) and the hammer head (a cylinder at the tool frame);
- a free joint on the root link (MuJoCo order: x y z qw qx qy qz);
- one position servo per joint, ``tau = kp (q_ref - q) + kd (dq_ref - dq)`` clipped to the effort
  limit, with a reflected rotor inertia (``armature``) per joint; see ``hrpsys_gains``;
- a force + torque sensor pair at every force sensor frame and an accelerometer + gyro at every IMU
  frame of ``robot.sensors``.

Where a sensor frame is a massless leaf link (tetsu's ``rfsensor``, ``rhsensor``...), the site goes on a
body whose subtree is the sensor's distal side: for a foot, the sensor's own body, which carries the sole
box (so the reading is the floor's wrench exactly); for a hand, the wrist link that carries it, so the
reading is the wrench through the wrist pitch joint expressed at the sensor point (it includes that
link's own 0.9 kg with the hand and the hammer; a real sensor would exclude the part above it).

Sign convention of the wrenches: MuJoCo's force/torque sensor gives the force that the parent side
exerts on the distal side (hand, foot). ``SimModel.wrenches`` returns the opposite, the wrench that
the distal side (and through it the environment) exerts on the robot, expressed in the sensor frame
at its origin: a foot carrying the robot's weight reads ``fz > 0``, a hammer blow along +Xb reads a
force along -Xb, as a real hrpsys F/T sensor log does.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import mujoco
import numpy as np
import pinocchio as pin

from impactlog import names
from impactlog.errors import SimulationError
from impactlog.simulate.collision import SELF_COLLISION_MODES, CollisionPair, configure_self_collision
from impactlog.simulate.scene import (
    FOOT_BIT,
    HAMMER_BIT,
    IMPACT_SOLIMP,
    IMPACT_SOLREF,
    NAIL_DEPTH_SENSOR,
    NAIL_JOINT,
    NAIL_TOUCH_SENSOR,
    SELF_BIT,
    NailScene,
    add_floor,
    add_scene,
)
from impactlog.simulate.urdf_edit import split_at_sensor

if TYPE_CHECKING:
    from impactlog.robot import RobotModel

HAMMER_HEAD_GEOM = "hammer_head"
HAMMER_TOUCH_SITE = "hammer_touch"
HAMMER_TOUCH_SENSOR = "hammer_touch"
GRIP_JOINT = "grip"
SOLE_THICKNESS_M = 0.01
SOLE_SOLREF = (0.005, 1.0)  # stiff rubber sole: 5 ms time constant, critically damped


@dataclass(frozen=True)
class ServoGains:
    """Joint servo parameters, arrays in the robot's joint order.

    Args:
        kp: proportional gains [N m/rad].
        kd: derivative gains [N m s/rad].
        armature: reflected rotor inertia of each joint [kg m^2].
    """

    kp: np.ndarray
    kd: np.ndarray
    armature: np.ndarray

    def __post_init__(self) -> None:
        for name in ("kp", "kd", "armature"):
            a = np.asarray(getattr(self, name), dtype=np.float64)
            if a.ndim != 1 or not np.all(np.isfinite(a)) or np.any(a < 0):
                raise SimulationError(f"servo {name} must be a 1-D array of finite values >= 0, found {a!r}")
            object.__setattr__(self, name, a)
        if not (self.kp.shape == self.kd.shape == self.armature.shape):
            raise SimulationError(
                f"servo gains of different lengths: kp {self.kp.shape}, kd {self.kd.shape}, "
                f"armature {self.armature.shape}"
            )


# (kp [N m/rad], kd [N m s/rad], armature [kg m^2]) by joint group. The P/D values are of the class
# that the OpenHRP/hrpsys PD controllers use for a 1.5 m, 58 kg humanoid (P ~ 10^3-10^4.5,
# D ~ 10-10^2.5); the armatures are rotor inertia x gear ratio^2 of harmonic-drive joints of that size.
# Approximations, not HRP-2 data (which is not public). The legs and chest must be stiff: at 8000 N m/rad
# the nailing swing's reaction pitched the whole body back by 0.5 deg, and the hammer stopped 2 mm short
# of the nail (the 0.5 m arm of a 1.5 m tall lever); at 30000 it reaches the nail at the designed time.
# The arms are calibrated on the paper's measured blow (docs/simulate.md): 1500 N m/rad is 5960 N/m at the
# hammer head, which with the grip (9800 N/m there) holds the arm's 1.41 kg (at the head) for a half period
# pi sqrt(m / k) of 30 ms: the long impact phase; at 3000 it was 23 ms and the arm's hump, not the head's, peaked.
_GROUP_GAINS: dict[str, tuple[float, float, float]] = {
    "LEG": (30000.0, 300.0, 0.5),
    "CHEST": (30000.0, 300.0, 0.5),
    "HEAD": (500.0, 5.0, 0.02),
    "ARM": (1500.0, 15.0, 0.1),
    "HAND": (300.0, 3.0, 0.01),
}


def _group(joint: str) -> str:
    j = joint.upper()
    if "LEG" in j or "HIP" in j or "KNEE" in j or "ANKLE" in j:
        return "LEG"
    if "CHEST" in j or "WAIST" in j or "TORSO" in j:
        return "CHEST"
    if "HEAD" in j or "NECK" in j:
        return "HEAD"
    if j.endswith("JOINT6") or "GRIP" in j or "HAND" in j or "FINGER" in j:
        return "HAND"
    return "ARM"


def hrpsys_gains(robot: RobotModel) -> ServoGains:
    """Servo gains of the hrpsys class for ``robot``'s joints, chosen by joint group (leg, chest, head,
    arm, hand) from the joint names; unknown names get the arm values."""
    rows = np.array([_GROUP_GAINS[_group(n)] for n in robot.joint_names], dtype=np.float64)
    return ServoGains(kp=rows[:, 0], kd=rows[:, 1], armature=rows[:, 2])


@dataclass(eq=False)
class SimModel:
    """A compiled MuJoCo model of a robot in a scene, with the index maps the recorder needs.

    Index arrays are in the robot's canonical joint order. Build it with ``build_model``.
    """

    robot: RobotModel
    scene: NailScene | None
    model: mujoco.MjModel
    gains: ServoGains
    joint_qpos: np.ndarray  # (nj,) qpos address of each joint
    joint_dof: np.ndarray  # (nj,) dof address of each joint
    actuator: np.ndarray  # (nj,) actuator index of each joint's servo
    force_sensors: dict[str, tuple[int, int]] = field(default_factory=dict)  # name -> (force adr, torque adr)
    imu_sensors: dict[str, tuple[int, int]] = field(default_factory=dict)  # name -> (acc adr, gyro adr)
    base_qpos: int = 0
    base_dof: int = 0
    hammer_touch_adr: int | None = None
    nail_depth_adr: int | None = None
    nail_touch_adr: int | None = None
    nail_dof: int | None = None
    compliance: Compliance | None = None
    self_pairs: tuple[CollisionPair, ...] = ()  # link pairs that collide (collision.configure_self_collision)
    hand_links: dict[str, str] = field(default_factory=dict)  # hand link cut at a wrist sensor -> sensor frame
    self_collision: str = "contact"  # contact, report or off (build_model)
    checker: SimModel | None = None  # report: the kinematic copy with self-collision that checks the motion

    @property
    def timestep_s(self) -> float:
        """Physics step [s]."""
        return float(self.model.opt.timestep)

    @property
    def nj(self) -> int:
        """Number of robot joints."""
        return int(self.joint_qpos.shape[0])

    def make_data(self, q: np.ndarray, base: np.ndarray) -> mujoco.MjData:
        """A MuJoCo state at rest in configuration ``q`` (nj,) [rad] with the base pose ``base`` (7,)
        (x y z qx qy qz qw, world), servos holding ``q``; forward dynamics evaluated."""
        q = np.asarray(q, dtype=np.float64).reshape(-1)
        base = np.asarray(base, dtype=np.float64).reshape(-1)
        if q.shape[0] != self.nj or base.shape[0] != 7:
            raise SimulationError(f"expected q ({self.nj},) and base (7,), found {q.shape} and {base.shape}")
        data = mujoco.MjData(self.model)
        b = self.base_qpos
        data.qpos[b : b + 3] = base[:3]
        data.qpos[b + 3 : b + 7] = base[[6, 3, 4, 5]]
        data.qpos[self.joint_qpos] = q
        data.ctrl[self.actuator] = q
        mujoco.mj_forward(self.model, data)
        return data

    def ctrl_from_reference(self, q_ref: np.ndarray, dq_ref: np.ndarray) -> np.ndarray:
        """Actuator controls (n, nu) realising ``kp (q_ref - q) + kd (dq_ref - dq)`` with MuJoCo's
        position actuators (``kp (ctrl - q) - kd dq``): ``ctrl = q_ref + kd/kp dq_ref``.

        Args:
            q_ref: (n, nj) joint references [rad].
            dq_ref: (n, nj) joint velocity references [rad/s].
        """
        ratio = np.divide(self.gains.kd, self.gains.kp, out=np.zeros_like(self.gains.kd), where=self.gains.kp > 0)
        ctrl = np.zeros((q_ref.shape[0], self.model.nu))
        ctrl[:, self.actuator] = q_ref + ratio * dq_ref
        return ctrl

    def wrenches(self, sensordata: np.ndarray) -> dict[str, np.ndarray]:
        """Wrenches (n, 6) ``fx fy fz tx ty tz`` exerted on the robot at each F/T sensor, in the sensor
        frame [N, N m], from rows of MuJoCo ``sensordata`` (see the module docstring for the sign)."""
        out = {}
        for name, (fa, ta) in self.force_sensors.items():
            out[name] = -np.concatenate([sensordata[:, fa : fa + 3], sensordata[:, ta : ta + 3]], axis=1)
        return out

    def base_pose(self, qpos: np.ndarray) -> np.ndarray:
        """Base poses (n, 7) x y z qx qy qz qw from rows of MuJoCo ``qpos``."""
        b = self.base_qpos
        return np.concatenate([qpos[:, b : b + 3], qpos[:, [b + 4, b + 5, b + 6, b + 3]]], axis=1)


def _urdf_for_mujoco(robot: RobotModel, hand_sensors: list[str]) -> tuple[str, dict[str, str]]:
    """The URDF text with visuals dropped (collision primitives kept, for self-collision; meshes
    dropped), each hand F/T sensor's link cut at the sensor (``urdf_edit.split_at_sensor``), and MuJoCo's
    compiler told to keep fixed links as bodies. Returns the text and {hand link: sensor frame}."""
    urdf_path = Path(robot.urdf_path)
    try:
        root = ET.parse(urdf_path).getroot()
    except (OSError, ET.ParseError) as exc:
        raise SimulationError(f"cannot read the robot URDF ({exc}): {urdf_path}") from exc
    for link in root.iter("link"):
        for e in link.findall("visual"):
            link.remove(e)
        for e in link.findall("collision"):
            g = e.find("geometry")
            if g is None or g.find("mesh") is not None or len(g) == 0:
                link.remove(e)
    split = {}
    for name in hand_sensors:
        hand = split_at_sensor(root, robot.sensors[name].frame)
        if hand is not None:
            split[hand] = robot.sensors[name].frame
    for e in root.findall("mujoco"):
        root.remove(e)
    mj = ET.SubElement(root, "mujoco")
    ET.SubElement(
        mj,
        "compiler",
        fusestatic="false",
        discardvisual="true",
        strippath="false",
        boundmass="1e-4",
        boundinertia="1e-8",
        balanceinertia="true",
    )
    return ET.tostring(root, encoding="unicode"), split


def _frame_in_body(robot: RobotModel, frame: str, body: str) -> pin.SE3:
    """Placement of pinocchio frame ``frame`` relative to the frame of link ``body`` (fixed, so any
    configuration gives it; the neutral one is used)."""
    model = robot.model
    for name in (frame, body):
        if not model.existFrame(name):
            raise SimulationError(f"robot '{robot.name}' has no frame '{name}' (needed by the simulation model)")
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    return data.oMf[model.getFrameId(body)].actInv(data.oMf[model.getFrameId(frame)])


def _body_of_frame(robot: RobotModel, spec: mujoco.MjSpec, frame: str) -> str:
    """The MuJoCo body (= URDF link) that carries pinocchio frame ``frame``."""
    names = {b.name for b in spec.bodies}
    if frame in names:
        return frame
    model = robot.model
    if not model.existFrame(frame):
        raise SimulationError(f"robot '{robot.name}' has no frame '{frame}'")
    f = model.frames[model.getFrameId(frame)]
    # walk up the frame tree to the first frame that is a link
    while f.name not in names:
        if f.parentFrame == 0 and f.name != model.frames[0].name:
            break
        f = model.frames[f.parentFrame]
    if f.name not in names:
        raise SimulationError(f"no MuJoCo body carries frame '{frame}' of robot '{robot.name}'")
    return f.name


def _quat_wxyz(rot: np.ndarray) -> list[float]:
    q = pin.Quaternion(rot)
    return [q.w, q.x, q.y, q.z]


def _is_massless_leaf(spec: mujoco.MjSpec, body: str) -> bool:
    b = spec.body(body)
    return b.first_body() is None and b.first_geom() is None and float(b.mass) < 1e-6


@dataclass(frozen=True)
class Compliance:
    """Passive compliances of the robot where HRP-2 has them (approximations, see docs/simulate.md).

    Args:
        sole_stiffness_nm_per_rad: rotational stiffness of each foot's rubber bush about the sole's x
            and y axes (between the ankle F/T sensor and the sole, as on HRP-2) [N m/rad]; 0 = rigid.
        sole_damping_nms_per_rad: its damping [N m s/rad].
        grip_stiffness_nm_per_rad: rotational stiffness of the hand's grip on the hammer handle about
            the swing axis (the hand frame's y) [N m/rad]; 0 = the hammer is welded to the hand.
        grip_damping_nms_per_rad: its damping [N m s/rad].
        grip_point: the grip axis's point in the tool link's frame [m] (where the fingers hold it).
    """

    sole_stiffness_nm_per_rad: float = 6000.0
    sole_damping_nms_per_rad: float = 150.0
    grip_stiffness_nm_per_rad: float = 300.0
    grip_damping_nms_per_rad: float = 1.5
    grip_point: tuple[float, float, float] = (0.055, 0.0, 0.0)

    def __post_init__(self) -> None:
        for name in (
            "sole_stiffness_nm_per_rad",
            "sole_damping_nms_per_rad",
            "grip_stiffness_nm_per_rad",
            "grip_damping_nms_per_rad",
        ):
            v = float(getattr(self, name))
            if not np.isfinite(v) or v < 0:
                raise SimulationError(f"compliance {name} must be >= 0, found {getattr(self, name)!r}")


RIGID = Compliance(0.0, 0.0, 0.0, 0.0)
BUSH_ARMATURE = 0.02  # [kg m^2] reflected inertia of a sole bush (keeps its mode near 90 Hz: stable at 1 kHz)
GRIP_ARMATURE = 1e-4  # [kg m^2] of the grip hinge (the hammer about its grip: ~0.01 kg m^2 of its own)
SELF_SOLREF = (0.005, 1.0)  # self-collision contacts: 5 ms, critically damped (links are hard shells)


def _placement(robot: RobotModel, frame: str, body: str, split: dict[str, str]) -> pin.SE3:
    """Placement of frame ``frame`` in MuJoCo body ``body`` (a URDF link, or a hand link cut at a sensor)."""
    if body in split:
        return _frame_in_body(robot, frame, split[body])
    return _frame_in_body(robot, frame, body)


def build_model(
    robot: RobotModel,
    scene: NailScene | None = None,
    *,
    gains: ServoGains | None = None,
    compliance: Compliance | None = None,
    self_collision: bool | str = True,
    timestep_s: float = 0.001,
    hammer_radius_m: float = 0.017,
    hammer_length_m: float = 0.075,
    hammer_strike_axis: tuple[float, float, float] = (0.0, 0.0, 1.0),
) -> SimModel:
    """The MuJoCo model of ``robot`` standing in ``scene`` (floor only when None).

    Args:
        robot: a ``RobotModel`` (URDF, joint names, effort limits, sensors, soles, tools, pinocchio model).
        scene: the nailing scene; None for a floor only.
        gains: servo gains; default ``hrpsys_gains(robot)``.
        compliance: passive sole and grip compliance; default ``Compliance()``, ``RIGID`` for none.
        self_collision: ``contact`` (or True): the links' collision solids collide with each other
            (``collision.py``); ``report``: they do not collide, but the recorded motion is checked
            against the same pairs after the run (a kinematic copy of the model with self-collision, every
            recorded sample) and each penetration reported, to see where a motion passes through the
            robot; ``off`` (False).
        timestep_s: physics step [s] (1 ms is the reference rate).
        hammer_radius_m: radius of the hammer head's contact cylinder [m].
        hammer_length_m: length of the hammer head's contact cylinder [m].
        hammer_strike_axis: outward normal of the striking face in the tool frame. The tool frame's
            origin is the centre of the striking face; the head's cylinder lies behind it.
    """

    if isinstance(self_collision, bool):
        mode = "contact" if self_collision else "off"
    else:
        mode = self_collision
    if mode not in SELF_COLLISION_MODES:
        raise SimulationError(
            f"self_collision must be one of {', '.join(SELF_COLLISION_MODES)}, found {self_collision!r}"
        )
    gains = hrpsys_gains(robot) if gains is None else gains
    compliance = Compliance() if compliance is None else compliance
    nj = len(robot.joint_names)
    if gains.kp.shape[0] != nj:
        raise SimulationError(f"servo gains for {gains.kp.shape[0]} joints, robot '{robot.name}' has {nj}")
    sole_sensors = {s.sensor for s in robot.soles.values() if s.sensor is not None}
    hand_sensors = [n for n, s in robot.sensors.items() if s.kind == "force" and n not in sole_sensors]
    text, split = _urdf_for_mujoco(robot, hand_sensors)
    try:
        spec = mujoco.MjSpec.from_string(text)
    except ValueError as exc:
        raise SimulationError(f"MuJoCo cannot load the URDF ({exc}): {robot.urdf_path}") from exc
    spec.option.timestep = timestep_s
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_PYRAMIDAL
    spec.option.gravity = [0.0, 0.0, -names.GRAVITY]

    root = spec.worldbody.first_body()
    if root is None:
        raise SimulationError(f"the URDF has no links: {robot.urdf_path}")
    root.add_freejoint(name="base")
    robot_bodies = [b.name for b in spec.bodies if b.name != "world"]
    # the links' collision solids: self-collision only (their own bit; the floor and the scene do not see them)
    for bname in robot_bodies:
        for k, g in enumerate(spec.body(bname).geoms):
            g.name = f"{bname}/{k}"
            g.contype = SELF_BIT if mode == "contact" else 0
            g.conaffinity = SELF_BIT if mode == "contact" else 0
            g.condim = 3
            g.solref = list(SELF_SOLREF)
            g.mass = 0.0
            g.density = 0.0
            g.group = 3

    mj_joints = {j.name: j for j in spec.joints}
    missing = [n for n in robot.joint_names if n not in mj_joints]
    if missing:
        raise SimulationError(
            f"MuJoCo's model of {robot.urdf_path} lacks joints {', '.join(missing)}; it has: "
            f"{', '.join(sorted(mj_joints))}"
        )
    effort = np.asarray(robot.effort_limit, dtype=np.float64)
    for k, name in enumerate(robot.joint_names):
        j = mj_joints[name]
        j.armature = float(gains.armature[k])
        a = spec.add_actuator()
        a.name = f"servo_{name}"
        a.target = name
        a.trntype = mujoco.mjtTrn.mjTRN_JOINT
        a.set_to_position(kp=float(gains.kp[k]), kv=float(gains.kd[k]))
        if np.isfinite(effort[k]) and effort[k] > 0:
            a.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
            a.forcerange = [-float(effort[k]), float(effort[k])]
        j.actfrclimited = mujoco.mjtLimited.mjLIMITED_FALSE

    # soles: a box under each sole rectangle, bottom face on the sole plane. It goes on the body of the
    # foot's F/T sensor frame when that is a leaf link fixed to the foot, so that the sensor's subtree
    # is the sole and the sensor measures the floor's wrench, as a sensor between ankle and sole does.
    # The rubber bush (HRP-2's foot compliance) is two hinges (sole x, y) on that body at the sensor.
    for sole in robot.soles.values():
        body = _body_of_frame(robot, spec, sole.frame)
        on_sensor = False
        if sole.sensor is not None and sole.sensor in robot.sensors:
            sensor_body = _body_of_frame(robot, spec, robot.sensors[sole.sensor].frame)
            sb = spec.body(sensor_body)
            if sb.first_body() is None and float(sb.mass) < 1e-6 and sb.parent.name == spec.body(body).parent.name:
                body, on_sensor = sensor_body, True
        placement = _frame_in_body(robot, sole.frame, body)
        corners = np.asarray(sole.corners, dtype=np.float64)
        lo, hi = corners[:, :2].min(axis=0), corners[:, :2].max(axis=0)
        centre = np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, SOLE_THICKNESS_M / 2])
        g = spec.body(body).add_geom()
        g.name = f"sole_{sole.name}"
        g.type = mujoco.mjtGeom.mjGEOM_BOX
        g.size = [(hi[0] - lo[0]) / 2, (hi[1] - lo[1]) / 2, SOLE_THICKNESS_M / 2]
        g.pos = (placement.translation + placement.rotation @ centre).tolist()
        g.quat = _quat_wxyz(placement.rotation)
        g.contype = FOOT_BIT
        g.conaffinity = 0
        g.condim = 3
        g.solref = list(SOLE_SOLREF)
        g.mass = 0.0
        g.density = 0.0
        if on_sensor and compliance.sole_stiffness_nm_per_rad > 0:
            for ax, axis in (("x", placement.rotation[:, 0]), ("y", placement.rotation[:, 1])):
                j = spec.body(body).add_joint()
                j.name = f"bush_{sole.name}_{ax}"
                j.type = mujoco.mjtJoint.mjJNT_HINGE
                j.axis = axis.tolist()
                j.stiffness = [compliance.sole_stiffness_nm_per_rad, 0.0, 0.0]
                j.damping = [compliance.sole_damping_nms_per_rad, 0.0, 0.0]
                j.armature = BUSH_ARMATURE

    # hammer head
    tool = robot.tools.get("hammer") if getattr(robot, "tools", None) else None
    if tool is not None:
        body = _body_of_frame(robot, spec, tool.frame)
        placement = _frame_in_body(robot, tool.frame, body)
        axis = np.asarray(hammer_strike_axis, dtype=np.float64)
        axis = axis / np.linalg.norm(axis)
        # rotation taking the cylinder's local z onto `axis` (in the tool frame)
        r_axis = pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), axis).matrix()
        rot = placement.rotation @ r_axis
        centre = placement.translation - placement.rotation @ axis * (hammer_length_m / 2)
        g = spec.body(body).add_geom()
        g.name = HAMMER_HEAD_GEOM
        g.type = mujoco.mjtGeom.mjGEOM_CYLINDER
        g.size = [hammer_radius_m, hammer_length_m / 2, 0.0]
        g.pos = centre.tolist()
        g.quat = _quat_wxyz(rot)
        g.contype = HAMMER_BIT
        g.conaffinity = 0
        g.solref = [scene.contact_timeconst_s, 1.0] if scene is not None else list(IMPACT_SOLREF)
        g.solimp = list(IMPACT_SOLIMP)
        g.mass = 0.0
        g.density = 0.0
        site = spec.body(body).add_site()
        site.name = HAMMER_TOUCH_SITE
        site.type = mujoco.mjtGeom.mjGEOM_CYLINDER
        site.size = [hammer_radius_m * 1.3, hammer_length_m / 2 * 1.2, 0.0]
        site.pos = centre.tolist()
        site.quat = _quat_wxyz(rot)
        s = spec.add_sensor()
        s.name = HAMMER_TOUCH_SENSOR
        s.type = mujoco.mjtSensor.mjSENS_TOUCH
        s.objtype = mujoco.mjtObj.mjOBJ_SITE
        s.objname = HAMMER_TOUCH_SITE
        # the grip: the tool link turns on a compliant hinge about the hand's y axis at the grip point
        link = spec.body(tool.link) if tool.link in robot_bodies else None
        if link is not None and compliance.grip_stiffness_nm_per_rad > 0 and link.first_joint() is None:
            j = link.add_joint()
            j.name = GRIP_JOINT
            j.type = mujoco.mjtJoint.mjJNT_HINGE
            j.axis = [0.0, 1.0, 0.0]
            j.pos = list(compliance.grip_point)
            j.stiffness = [compliance.grip_stiffness_nm_per_rad, 0.0, 0.0]
            j.damping = [compliance.grip_damping_nms_per_rad, 0.0, 0.0]
            j.armature = GRIP_ARMATURE

    # F/T and IMU sensors
    for sensor in robot.sensors.values():
        body = _body_of_frame(robot, spec, sensor.frame)
        if sensor.kind == "force":
            # a sensor frame on a massless leaf link measures nothing: put the site on the link that
            # carries it, whose subtree is the distal side of the sensor (a hand link cut at the sensor)
            while _is_massless_leaf(spec, body) and spec.body(body).parent.name != "world":
                body = spec.body(body).parent.name
        site = spec.body(body).add_site()
        site.name = f"site_{sensor.name}"
        placement = _placement(robot, sensor.frame, body, split)
        site.pos = placement.translation.tolist()
        site.quat = _quat_wxyz(placement.rotation)
        channels = ((mujoco.mjtSensor.mjSENS_FORCE, "force"), (mujoco.mjtSensor.mjSENS_TORQUE, "torque"))
        if sensor.kind != "force":
            channels = ((mujoco.mjtSensor.mjSENS_ACCELEROMETER, "acc"), (mujoco.mjtSensor.mjSENS_GYRO, "gyro"))
        for typ, suffix in channels:
            s = spec.add_sensor()
            s.name = f"{sensor.name}_{suffix}"
            s.type = typ
            s.objtype = mujoco.mjtObj.mjOBJ_SITE
            s.objname = site.name

    if scene is None:
        add_floor(spec)
    else:
        add_scene(spec, scene)
    try:
        model = spec.compile()
    except ValueError as exc:
        raise SimulationError(f"MuJoCo cannot compile the model of '{robot.name}': {exc}") from exc
    pairs: tuple[CollisionPair, ...] = ()
    checker = None
    if mode == "contact":
        model, pairs = configure_self_collision(robot, spec, model, robot_bodies, split)
    elif mode == "report":
        checker = build_model(robot, None, gains=gains, compliance=compliance, timestep_s=timestep_s)
        pairs = checker.self_pairs

    joint_qpos = np.array([model.joint(n).qposadr[0] for n in robot.joint_names], dtype=np.intp)
    joint_dof = np.array([model.joint(n).dofadr[0] for n in robot.joint_names], dtype=np.intp)
    actuator = np.array([model.actuator(f"servo_{n}").id for n in robot.joint_names], dtype=np.intp)
    base = model.joint("base")
    force, imu = {}, {}
    for sensor in robot.sensors.values():
        if sensor.kind == "force":
            force[sensor.name] = (
                int(model.sensor(f"{sensor.name}_force").adr[0]),
                int(model.sensor(f"{sensor.name}_torque").adr[0]),
            )
        else:
            imu[sensor.name] = (
                int(model.sensor(f"{sensor.name}_acc").adr[0]),
                int(model.sensor(f"{sensor.name}_gyro").adr[0]),
            )

    def adr(name: str) -> int | None:
        try:
            return int(model.sensor(name).adr[0])
        except KeyError:
            return None

    try:
        nail_dof = int(model.joint(NAIL_JOINT).dofadr[0])
    except KeyError:
        nail_dof = None
    return SimModel(
        robot=robot,
        scene=scene,
        model=model,
        gains=gains,
        joint_qpos=joint_qpos,
        joint_dof=joint_dof,
        actuator=actuator,
        force_sensors=force,
        imu_sensors=imu,
        base_qpos=int(base.qposadr[0]),
        base_dof=int(base.dofadr[0]),
        hammer_touch_adr=adr(HAMMER_TOUCH_SENSOR),
        nail_depth_adr=adr(NAIL_DEPTH_SENSOR),
        nail_touch_adr=adr(NAIL_TOUCH_SENSOR),
        nail_dof=nail_dof,
        compliance=compliance,
        self_pairs=pairs,
        hand_links=dict(split),
        self_collision=mode,
        checker=checker,
    )


_PAIRS: dict[int, tuple[RobotModel, tuple[CollisionPair, ...]]] = {}
PAIR_CACHE = 4
"""Robots whose pair list is kept (the designer asks for it once per design)."""


def self_collision_pairs(robot: RobotModel) -> tuple[CollisionPair, ...]:
    """The robot's link pairs that can collide (``impactlog.simulate.collision``), as the simulator uses
    them (here, beside ``build_model``, so that collision.py need not import this module back).

    Built once per robot object (the MuJoCo model of the robot alone) and kept."""
    hit = _PAIRS.get(id(robot))
    if hit is not None and hit[0] is robot:
        return hit[1]
    pairs = build_model(robot, None).self_pairs
    if len(_PAIRS) >= PAIR_CACHE:
        _PAIRS.pop(next(iter(_PAIRS)))
    _PAIRS[id(robot)] = (robot, pairs)  # the robot is held: its id is not reused while the entry lives
    return pairs
