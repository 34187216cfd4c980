"""The shipped HRP-2-class humanoid "tetsu": one parameter table and the generator of its URDF and meshes.

Everything about the robot is in the tables below; :func:`generate` writes
``impactlog/robot/data/tetsu/tetsu.urdf``, ``meshes/*.stl`` and the frame mapping ``tetsu.toml`` from them.
Run ``python -m impactlog.robot.humanoid`` after editing a table; ``tests/test_robot_humanoid.py``
regenerates into a temporary directory and compares with the committed files.

What is public about the HRP-2 class (REFERENCE.md §3) is used as is and marked ``public``: the joint
names, order, axes and position limits, the thigh and shank lengths (0.30 m), the ankle-to-sole height
(0.105 m), the hip/foot lateral offset (±0.095 m), the wrist F/T sensor offset and the IMU position.
Every other number (link masses, solids, shoulder/chest/head offsets, velocity and torque limits) is an
approximation of ours, marked ``approx``, chosen so that the robot is 1.54 m tall, 0.62 m wide and
weighs 58 kg (hammer included) with its CoM near 0.81 m in half-sitting.

Conventions: every link frame is parallel to the waist frame in the zero pose (x forward, y left, z up),
so a joint origin is a pure translation from its parent's joint; yaw joints turn about +z, roll about +x,
pitch about +y on both sides (the left side mirrors roll/yaw limits instead of axes, as HRP-2 does).
Inertias, CoMs and collision shapes come from the same solids as the visual meshes (uniform density
per link).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from impactlog.spatial import matrix_to_rpy

ROBOT_NAME = "tetsu"
DATA_DIR = Path(__file__).parent / "data" / ROBOT_NAME

GRAY = (0.72, 0.74, 0.78, 1.0)
DARK = (0.25, 0.27, 0.32, 1.0)
BLUE = (0.20, 0.36, 0.70, 1.0)
WOOD = (0.62, 0.43, 0.24, 1.0)
STEEL = (0.45, 0.46, 0.50, 1.0)


@dataclass(frozen=True)
class Solid:
    """One primitive of a link, in the link frame [m].

    ``kind`` is "box" (``a`` = centre, ``size`` = extents), "capsule" (segment ``a``→``b``, ``radius``),
    "sphere" (``a`` = centre, ``radius``) or "cylinder" (segment ``a``→``b``, ``radius``).
    """

    kind: str
    a: tuple[float, float, float]
    b: tuple[float, float, float] = (0.0, 0.0, 0.0)
    size: tuple[float, float, float] = (0.0, 0.0, 0.0)
    radius: float = 0.0


@dataclass(frozen=True)
class LinkSpec:
    """A link: mass [kg] (``approx`` unless noted), the solids its shape and inertia come from, a colour."""

    name: str
    mass: float
    solids: tuple[Solid, ...]
    color: tuple[float, float, float, float] = GRAY
    note: str = "approx"


@dataclass(frozen=True)
class JointSpec:
    """A joint: origin in the parent link frame [m], axis letter, limits [deg], velocity [rad/s], effort [N m].

    ``kind`` "revolute" or "fixed". ``note`` says which numbers are public and which approximate.
    """

    name: str
    parent: str
    child: str
    origin: tuple[float, float, float]
    axis: str = "y"
    lower_deg: float = 0.0
    upper_deg: float = 0.0
    velocity: float = 0.0
    effort: float = 0.0
    kind: str = "revolute"
    note: str = "limits public; origin, velocity, effort approx"


@dataclass(frozen=True)
class FrameSpec:
    """A massless frame fixed on a link (sensor, sole, tool face): offset [m], roll-pitch-yaw [rad]."""

    name: str
    link: str
    origin: tuple[float, float, float]
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    note: str = "approx"


def _box(c: tuple[float, float, float], s: tuple[float, float, float]) -> Solid:
    return Solid("box", c, size=s)


def _cap(a: tuple[float, float, float], b: tuple[float, float, float], r: float) -> Solid:
    return Solid("capsule", a, b, radius=r)


def _sph(c: tuple[float, float, float], r: float) -> Solid:
    return Solid("sphere", c, radius=r)


def _cyl(a: tuple[float, float, float], b: tuple[float, float, float], r: float) -> Solid:
    return Solid("cylinder", a, b, radius=r)


# --- dimensions ---------------------------------------------------------------------------------
THIGH = 0.30  # public
SHANK = 0.30  # public
ANKLE_TO_SOLE = 0.105  # public
HIP_Y = 0.095  # public: hips and feet at y = ±0.095
CHEST_OFFSET = (0.032, 0.0, 0.3507)  # approx: waist -> CHEST_JOINT0
SHOULDER = (0.0, 0.25, 0.19)  # approx: CHEST_JOINT1 -> RARM_JOINT0 (y mirrored); gives the 0.62 m width
NECK = (-0.007, 0.0, 0.2837)  # approx: CHEST_JOINT1 -> HEAD_JOINT0; gives the 1.54 m height
UPPER_ARM = 0.25  # approx
FOREARM = 0.25  # approx
WRIST_FT = (0.005, 0.0, -0.05925)  # public: wrist F/T sensor below the wrist-pitch axis
IMU = (-0.13, 0.0, 0.118)  # public: IMU from CHEST_JOINT1
ANKLE_FT_Z = -0.07  # approx: ankle F/T between ankle axis and sole
SOLE_CENTER_X = 0.02  # approx: sole centre ahead of the ankle axis
SOLE_HALF = (0.12, 0.068)  # approx: sole rectangle 0.24 x 0.136 m
HAMMER_REACH = 0.23  # REFERENCE §2: striking face 0.23 m out along the wrist x axis
HAMMER_MASS = 0.44  # REFERENCE §2

# half-sitting pose [deg] (public), in joint order
HALF_SITTING_DEG: dict[str, float] = {
    "RLEG_JOINT2": -26.0, "RLEG_JOINT3": 50.0, "RLEG_JOINT4": -24.0,
    "LLEG_JOINT2": -26.0, "LLEG_JOINT3": 50.0, "LLEG_JOINT4": -24.0,
    "RARM_JOINT0": 15.0, "RARM_JOINT1": -10.0, "RARM_JOINT3": -30.0, "RARM_JOINT6": 10.0,
    "LARM_JOINT0": 15.0, "LARM_JOINT1": 10.0, "LARM_JOINT3": -30.0, "LARM_JOINT6": 10.0,
}  # fmt: skip


def _leg(side: str) -> tuple[list[JointSpec], list[LinkSpec], list[FrameSpec]]:
    """Joints, links and frames of one leg; ``side`` "R" or "L" (y and roll/yaw limits mirrored)."""
    s = -1.0 if side == "R" else 1.0
    p = f"{side}LEG"

    def lim(lo: float, hi: float, mirror: bool) -> tuple[float, float]:
        return (lo, hi) if (side == "R" or not mirror) else (-hi, -lo)

    j = [
        JointSpec(f"{p}_JOINT0", "WAIST_LINK", f"{p}_LINK0", (0.0, s * HIP_Y, 0.0), "z",
                  *lim(-45, 30, True), 3.0, 150.0),
        JointSpec(f"{p}_JOINT1", f"{p}_LINK0", f"{p}_LINK1", (0.0, 0.0, 0.0), "x",
                  *lim(-35, 20, True), 3.0, 200.0),
        JointSpec(f"{p}_JOINT2", f"{p}_LINK1", f"{p}_LINK2", (0.0, 0.0, 0.0), "y",
                  *lim(-125, 42, False), 4.0, 250.0),
        JointSpec(f"{p}_JOINT3", f"{p}_LINK2", f"{p}_LINK3", (0.0, 0.0, -THIGH), "y",
                  *lim(-2, 150, False), 4.5, 300.0, note="limits and thigh length public; rest approx"),
        JointSpec(f"{p}_JOINT4", f"{p}_LINK3", f"{p}_LINK4", (0.0, 0.0, -SHANK), "y",
                  *lim(-75, 42, False), 4.0, 200.0, note="limits and shank length public; rest approx"),
        JointSpec(f"{p}_JOINT5", f"{p}_LINK4", f"{p}_LINK5", (0.0, 0.0, 0.0), "x",
                  *lim(-20, 35, True), 3.0, 150.0),
    ]  # fmt: skip
    z_sole = -ANKLE_TO_SOLE
    links = [
        LinkSpec(f"{p}_LINK0", 0.6, (_cyl((0.0, 0.0, 0.06), (0.0, 0.0, 0.01), 0.045),), BLUE),
        LinkSpec(f"{p}_LINK1", 0.9, (_cyl((-0.05, 0.0, 0.0), (0.05, 0.0, 0.0), 0.05),), DARK),
        LinkSpec(
            f"{p}_LINK2",
            4.0,
            (_cap((0.0, 0.0, -0.03), (0.0, 0.0, -THIGH + 0.04), 0.058), _cyl((0, -0.05, 0), (0, 0.05, 0), 0.045)),
            GRAY,
        ),
        LinkSpec(
            f"{p}_LINK3",
            2.6,
            (_cyl((0, -0.05, 0), (0, 0.05, 0), 0.05), _cap((0.0, 0.0, -0.04), (0.0, 0.0, -SHANK + 0.04), 0.05)),
            GRAY,
        ),
        LinkSpec(f"{p}_LINK4", 0.5, (_cyl((0, -0.04, 0), (0, 0.04, 0), 0.04),), BLUE),
        LinkSpec(
            f"{p}_LINK5",
            1.5,
            (
                _box((0.0, 0.0, -0.035), (0.10, 0.08, 0.07)),  # ankle block with the F/T sensor
                _box((SOLE_CENTER_X, 0.0, z_sole + 0.0175), (2 * SOLE_HALF[0], 2 * SOLE_HALF[1], 0.035)),
            ),
            DARK,
        ),
    ]
    sensor = "rfsensor" if side == "R" else "lfsensor"
    sole = "rsole" if side == "R" else "lsole"
    frames = [
        FrameSpec(sensor, f"{p}_LINK5", (0.0, 0.0, ANKLE_FT_Z)),
        FrameSpec(sole, f"{p}_LINK5", (SOLE_CENTER_X, 0.0, z_sole), note="height public, x offset approx"),
    ]
    return j, links, frames


def _arm(side: str) -> tuple[list[JointSpec], list[LinkSpec], list[FrameSpec]]:
    """Joints, links and frames of one arm; the right arm holds the hammer."""
    s = -1.0 if side == "R" else 1.0
    p = f"{side}ARM"

    def lim(lo: float, hi: float, mirror: bool) -> tuple[float, float]:
        return (lo, hi) if (side == "R" or not mirror) else (-hi, -lo)

    sh = (SHOULDER[0], s * SHOULDER[1], SHOULDER[2])
    j = [
        JointSpec(f"{p}_JOINT0", "CHEST_LINK1", f"{p}_LINK0", sh, "y", *lim(-180, 60, False), 4.5, 80.0),
        JointSpec(f"{p}_JOINT1", f"{p}_LINK0", f"{p}_LINK1", (0.0, 0.0, 0.0), "x", *lim(-95, 10, True), 4.5, 80.0),
        JointSpec(f"{p}_JOINT2", f"{p}_LINK1", f"{p}_LINK2", (0.0, 0.0, 0.0), "z", *lim(-92, 92, True), 5.0, 50.0),
        JointSpec(f"{p}_JOINT3", f"{p}_LINK2", f"{p}_LINK3", (0.0, 0.0, -UPPER_ARM), "y",
                  *lim(-137, 2, False), 5.0, 60.0),
        JointSpec(f"{p}_JOINT4", f"{p}_LINK3", f"{p}_LINK4", (0.0, 0.0, 0.0), "z", *lim(-92, 92, True), 5.5, 30.0),
        JointSpec(f"{p}_JOINT5", f"{p}_LINK4", f"{p}_LINK5", (0.0, 0.0, -FOREARM), "y",
                  *lim(-92, 92, False), 5.5, 30.0),
        JointSpec(f"{p}_JOINT6", f"{p}_LINK5", f"{p}_LINK6", (0.045, 0.0, -0.09), "y",
                  *lim(-57.2958, 57.2958, False), 3.0, 10.0, note="limits public (±1 rad), axis approx"),
    ]  # fmt: skip
    links = [
        LinkSpec(f"{p}_LINK0", 0.7, (_cyl((0.0, -0.05, 0.0), (0.0, 0.05, 0.0), 0.055),), BLUE),
        LinkSpec(f"{p}_LINK1", 0.8, (_sph((0.0, 0.0, 0.0), 0.06),), DARK),
        LinkSpec(f"{p}_LINK2", 1.2, (_cap((0.0, 0.0, -0.04), (0.0, 0.0, -UPPER_ARM + 0.04), 0.05),), GRAY),
        LinkSpec(
            f"{p}_LINK3",
            0.8,
            (_cyl((0, -0.045, 0), (0, 0.045, 0), 0.045), _cap((0, 0, -0.03), (0, 0, -0.12), 0.042)),
            GRAY,
        ),
        LinkSpec(f"{p}_LINK4", 0.7, (_cap((0.0, 0.0, 0.0), (0.0, 0.0, -FOREARM + 0.05), 0.04),), GRAY),
        LinkSpec(
            f"{p}_LINK5",
            0.9,
            (
                _cyl((0, -0.035, 0), (0, 0.035, 0), 0.035),  # wrist pitch drive
                _cyl((0.005, 0, -0.045), (0.005, 0, -0.075), 0.038),  # F/T sensor
                _box((0.0, 0.0, -0.125), (0.07, 0.05, 0.09)),  # palm
            ),
            DARK,
        ),
        LinkSpec(f"{p}_LINK6", 0.15, (_box((0.0, 0.0, -0.045), (0.02, 0.04, 0.09)),), BLUE),
    ]
    sensor = "rhsensor" if side == "R" else "lhsensor"
    frames = [FrameSpec(sensor, f"{p}_LINK5", WRIST_FT, note="public")]
    return j, links, frames


def _hammer() -> tuple[list[JointSpec], list[LinkSpec], list[FrameSpec]]:
    """The 0.44 kg hammer fixed to the right wrist link: handle along the wrist frame's x axis (REFERENCE §2),
    head 0.23 m out, striking face towards the wrist frame's -z, held by a bracket from the palm."""
    face = HAMMER_REACH
    j = [JointSpec("HAMMER_JOINT", "RARM_LINK5", "HAMMER_LINK", (0.0, 0.0, 0.0), kind="fixed", note="approx")]
    links = [
        LinkSpec(
            "HAMMER_LINK",
            HAMMER_MASS,
            (
                _cyl((0.04, 0.0, 0.0), (face, 0.0, 0.0), 0.011),  # handle (wood)
                _cyl((face, 0.0, 0.075), (face, 0.0, 0.0), 0.017),  # head, face at z = 0 pointing -z
                _box((0.055, 0.0, -0.05), (0.03, 0.02, 0.10)),  # bracket to the palm
            ),
            STEEL,
            note="mass REFERENCE §2; shape approx",
        )
    ]
    # striking face: origin on the face, its z axis = the face normal = wrist -z (rotated pi about x)
    frames = [FrameSpec("hammer_head", "HAMMER_LINK", (face, 0.0, 0.0), (math.pi, 0.0, 0.0), note="REFERENCE §2")]
    return j, links, frames


def tables() -> tuple[list[JointSpec], list[LinkSpec], list[FrameSpec]]:
    """The whole parameter table: joints (in HRP-2 id order, fixed joints after), links, frames."""
    joints: list[JointSpec] = []
    links: list[LinkSpec] = [
        LinkSpec(
            "WAIST_LINK",
            7.36,
            (
                _box((0.0, 0.0, 0.05), (0.20, 0.30, 0.10)),  # pelvis with the hip drives
                _box((0.01, 0.0, 0.22), (0.16, 0.22, 0.24)),  # lower torso
            ),
            GRAY,
        )
    ]
    frames: list[FrameSpec] = []
    for part in (_leg("R"), _leg("L")):
        joints += part[0]
        links += part[1]
        frames += part[2]
    joints += [
        JointSpec("CHEST_JOINT0", "WAIST_LINK", "CHEST_LINK0", CHEST_OFFSET, "z", -45, 45, 3.0, 150.0),
        JointSpec("CHEST_JOINT1", "CHEST_LINK0", "CHEST_LINK1", (0.0, 0.0, 0.0), "y", -5, 60, 3.0, 200.0),
        JointSpec("HEAD_JOINT0", "CHEST_LINK1", "HEAD_LINK0", NECK, "z", -45, 45, 4.0, 20.0),
        JointSpec("HEAD_JOINT1", "HEAD_LINK0", "HEAD_LINK1", (0.0, 0.0, 0.0), "y", -30, 45, 4.0, 20.0),
    ]
    links += [
        LinkSpec("CHEST_LINK0", 1.0, (_cyl((0.0, 0.0, -0.03), (0.0, 0.0, 0.03), 0.07),), BLUE),
        LinkSpec(
            "CHEST_LINK1",
            16.2,
            (
                _box((-0.01, 0.0, 0.14), (0.26, 0.36, 0.28)),  # chest with computers and batteries
                _box((-0.13, 0.0, 0.14), (0.10, 0.30, 0.24)),  # backpack
                _cyl((0.0, -0.25, 0.19), (0.0, 0.25, 0.19), 0.05),  # shoulder girdle
            ),
            GRAY,
        ),
        LinkSpec("HEAD_LINK0", 0.3, (_cyl((0.0, 0.0, 0.0), (0.0, 0.0, 0.05), 0.04),), DARK),
        LinkSpec(
            "HEAD_LINK1",
            2.0,
            (_box((0.01, 0.0, 0.11), (0.18, 0.16, 0.18)), _box((0.09, 0.0, 0.12), (0.03, 0.13, 0.05))),
            GRAY,
        ),
    ]
    for part in (_arm("R"), _arm("L"), _hammer()):
        joints += part[0]
        links += part[1]
        frames += part[2]
    frames += [
        FrameSpec("gsensor", "CHEST_LINK1", IMU, note="public"),
        FrameSpec("gyrometer", "CHEST_LINK1", IMU, note="public"),
    ]
    return joints, links, frames


# --- geometry -----------------------------------------------------------------------------------
def _segment_transform(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """4x4 transform whose z axis runs from ``a`` to ``b``, origin at their midpoint."""
    d = b - a
    z = d / np.linalg.norm(d)
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    t = np.eye(4)
    t[:3, 0], t[:3, 1], t[:3, 2], t[:3, 3] = x, y, z, (a + b) / 2.0
    return t


def solid_mesh(s: Solid):  # -> trimesh.Trimesh
    """The closed triangle mesh of one solid, in the link frame."""
    # trimesh (~1.2 s): only when the shipped robot's meshes are generated
    import trimesh

    a = np.asarray(s.a, dtype=float)
    if s.kind == "box":
        m = trimesh.creation.box(extents=s.size)
        m.apply_translation(a)
        return m
    if s.kind == "sphere":
        m = trimesh.creation.icosphere(subdivisions=2, radius=s.radius)
        m.apply_translation(a)
        return m
    b = np.asarray(s.b, dtype=float)
    length = float(np.linalg.norm(b - a))
    if s.kind == "capsule":
        m = _capsule(length, s.radius)
    elif s.kind == "cylinder":
        m = trimesh.creation.cylinder(radius=s.radius, height=length, sections=20)
    else:
        raise ValueError(f"unknown solid kind {s.kind!r}; expected box, sphere, capsule or cylinder")
    m.apply_transform(_segment_transform(a, b))
    return m


def _capsule(height: float, radius: float, latitude: int = 14, sections: int = 14):  # -> trimesh.Trimesh
    """A capsule along z centred at the origin (hemispheres at +-height/2), the profile revolved: the same
    mesh on every trimesh version (``trimesh.creation.capsule``'s ``count`` meant other vertex counts
    before 4.5, which moved the shipped model's inertias by up to 1 %)."""
    # trimesh (~1.2 s): only when the shipped robot's meshes are generated
    import trimesh

    theta = np.concatenate(
        (np.linspace(-np.pi / 2.0, 0.0, latitude // 2 + 1), np.linspace(0.0, np.pi / 2.0, latitude // 2 + 1))
    )
    profile = np.column_stack((np.cos(theta), np.sin(theta))) * radius
    half = len(profile) // 2
    profile[:half, 1] -= height / 2.0
    profile[half:, 1] += height / 2.0
    return trimesh.creation.revolve(profile, sections=sections)


def link_mesh(link: LinkSpec):  # -> trimesh.Trimesh
    """All solids of a link as one mesh."""
    # trimesh (~1.2 s): only when the shipped robot's meshes are generated
    import trimesh

    return trimesh.util.concatenate([solid_mesh(s) for s in link.solids])


def link_inertia(link: LinkSpec) -> tuple[np.ndarray, np.ndarray]:
    """CoM (3,) [m] and inertia about the CoM (3, 3) [kg m^2] of a link of uniform density."""
    meshes = [solid_mesh(s) for s in link.solids]
    vols = np.array([m.volume for m in meshes])
    density = link.mass / vols.sum()
    com = sum(m.volume * m.center_mass for m in meshes) / vols.sum()
    inertia = np.zeros((3, 3))
    for m in meshes:
        mi = density * m.volume
        d = m.center_mass - com
        inertia += density * m.moment_inertia + mi * (d @ d * np.eye(3) - np.outer(d, d))
    return com, inertia


# --- writers ------------------------------------------------------------------------------------
def _f(x: float, exact: bool = False) -> str:
    """A number as the URDF writes it: no '-0', no '.0'; derived numbers (inertias) rounded to 1e-10 so
    that float noise does not change the file, table numbers (``exact``) written exactly."""
    v = float(x) if exact else round(float(x), 10)
    if v == 0.0:  # also -0.0, and a derived -1e-12 rounded to -0.0 (its sign moves with NumPy's summation order)
        v = 0.0
    r = repr(v)
    return r[:-2] if r.endswith(".0") else r


def _v(xs, exact: bool = False) -> str:
    return " ".join(_f(x, exact) for x in xs)


def _collision_xml(s: Solid) -> str:
    """URDF <collision> for one solid: box, sphere, or cylinder (capsules as cylinders + end spheres)."""
    if s.kind == "box":
        return f'    <collision><origin xyz="{_v(s.a)}"/><geometry><box size="{_v(s.size)}"/></geometry></collision>\n'
    if s.kind == "sphere":
        return (
            f'    <collision><origin xyz="{_v(s.a)}"/><geometry><sphere radius="{_f(s.radius)}"/>'
            "</geometry></collision>\n"
        )
    a, b = np.asarray(s.a, float), np.asarray(s.b, float)
    t = _segment_transform(a, b)
    length = float(np.linalg.norm(b - a))
    out = (
        f'    <collision><origin xyz="{_v(t[:3, 3])}" rpy="{_v(matrix_to_rpy(t[:3, :3]))}"/>'
        f'<geometry><cylinder radius="{_f(s.radius)}" length="{_f(length)}"/></geometry></collision>\n'
    )
    if s.kind == "capsule":
        for p in (a, b):
            out += (
                f'    <collision><origin xyz="{_v(p)}"/><geometry><sphere radius="{_f(s.radius)}"/>'
                "</geometry></collision>\n"
            )
    return out


def urdf_text(mesh_prefix: str = "meshes/") -> str:
    """The URDF of the shipped humanoid (meshes referenced relative to the URDF)."""
    joints, links, frames = tables()
    out = [
        '<?xml version="1.0"?>\n',
        f"<!-- {ROBOT_NAME}: generated by impactlog/robot/humanoid.py from its parameter table; do not edit. -->\n",
        f'<robot name="{ROBOT_NAME}">\n',
    ]
    colors = sorted({lk.color for lk in links})
    for i, c in enumerate(colors):
        out.append(f'  <material name="m{i}"><color rgba="{_v(c)}"/></material>\n')
    for lk in links:
        com, inertia = link_inertia(lk)
        out.append(f'  <link name="{lk.name}">\n')
        out.append(
            f'    <inertial><origin xyz="{_v(com)}"/><mass value="{_f(lk.mass)}"/>'
            f'<inertia ixx="{_f(inertia[0, 0])}" ixy="{_f(inertia[0, 1])}" ixz="{_f(inertia[0, 2])}" '
            f'iyy="{_f(inertia[1, 1])}" iyz="{_f(inertia[1, 2])}" izz="{_f(inertia[2, 2])}"/></inertial>\n'
        )
        out.append(
            f'    <visual><geometry><mesh filename="{mesh_prefix}{lk.name}.stl"/></geometry>'
            f'<material name="m{colors.index(lk.color)}"/></visual>\n'
        )
        for s in lk.solids:
            out.append(_collision_xml(s))
        out.append("  </link>\n")
    for fr in frames:
        out.append(f'  <link name="{fr.name}"/>\n')
    for jt in joints:
        out.append(f'  <joint name="{jt.name}" type="{jt.kind}">\n')
        out.append(f'    <parent link="{jt.parent}"/><child link="{jt.child}"/>\n')
        out.append(f'    <origin xyz="{_v(jt.origin, True)}" rpy="0 0 0"/>\n')
        if jt.kind != "fixed":
            axis = {"x": (1, 0, 0), "y": (0, 1, 0), "z": (0, 0, 1)}[jt.axis]
            out.append(f'    <axis xyz="{_v(axis)}"/>\n')
            lo, hi = _f(math.radians(jt.lower_deg), True), _f(math.radians(jt.upper_deg), True)
            out.append(
                f'    <limit lower="{lo}" upper="{hi}" velocity="{_f(jt.velocity)}" effort="{_f(jt.effort)}"/>\n'
            )
        out.append("  </joint>\n")
    for fr in frames:
        out.append(f'  <joint name="{fr.name}_joint" type="fixed">\n')
        out.append(f'    <parent link="{fr.link}"/><child link="{fr.name}"/>\n')
        out.append(f'    <origin xyz="{_v(fr.origin, True)}" rpy="{_v(fr.rpy, True)}"/>\n')
        out.append("  </joint>\n")
    out.append("</robot>\n")
    return "".join(out)


def mapping_text() -> str:
    """The frame mapping (TOML) of the shipped humanoid: sensors, soles, tools, half-sitting."""
    joints, _, _ = tables()
    hx, hy = SOLE_HALF
    pts = ((hx, -hy), (hx, hy), (-hx, hy), (-hx, -hy))  # CCW seen from above
    corners = "[" + ", ".join(f"[{_f(x)}, {_f(y)}, 0.0]" for x, y in pts) + "]"
    lines = [
        f"# {ROBOT_NAME}: generated by impactlog/robot/humanoid.py; do not edit.",
        "[robot]",
        f'name = "{ROBOT_NAME}"',
        'base_link = "WAIST_LINK"',
        "",
        "[sensors]",
        'rfsensor = { frame = "rfsensor", kind = "force" }',
        'lfsensor = { frame = "lfsensor", kind = "force" }',
        'rhsensor = { frame = "rhsensor", kind = "force" }',
        'lhsensor = { frame = "lhsensor", kind = "force" }',
        'gsensor = { frame = "gsensor", kind = "imu" }',
        'gyrometer = { frame = "gyrometer", kind = "imu" }',
        "",
        "[soles.rsole]",
        'frame = "rsole"',
        'sensor = "rfsensor"',
        f"corners = {corners}",
        "",
        "[soles.lsole]",
        'frame = "lsole"',
        'sensor = "lfsensor"',
        f"corners = {corners}",
        "",
        "[tools.hammer]",
        'frame = "hammer_head"',
        "",
        "[half_sitting_deg]",
    ]
    for jt in joints:
        if jt.kind != "fixed" and jt.name in HALF_SITTING_DEG:
            lines.append(f"{jt.name} = {_f(HALF_SITTING_DEG[jt.name])}")
    return "\n".join(lines) + "\n"


def generate(out_dir: str | Path = DATA_DIR) -> Path:
    """Write ``tetsu.urdf``, ``tetsu.toml`` and ``meshes/<link>.stl`` into ``out_dir``; returns the URDF path."""
    out = Path(out_dir)
    (out / "meshes").mkdir(parents=True, exist_ok=True)
    _, links, _ = tables()
    for lk in links:
        mesh = link_mesh(lk)
        (out / "meshes" / f"{lk.name}.stl").write_bytes(mesh.export(file_type="stl"))
    urdf = out / f"{ROBOT_NAME}.urdf"
    urdf.write_text(urdf_text())
    (out / f"{ROBOT_NAME}.toml").write_text(mapping_text())
    init = out / "__init__.py"
    if not init.exists():
        init.write_text('"""Generated model files of the shipped humanoid (package data)."""\n')
    return urdf


if __name__ == "__main__":
    print(generate())
