"""The nailing scene: floor, wall, a balsa block at the nail point and a nail that slides into it.

World frame = the task frame Σb of the nailing study: Xb forward (towards the wall), Zb up. The nail
points along +Xb; its head's striking face is centred on the nail point P_t, which is where the
designed motion puts the hammer head at impact.

The balsa is modelled by the nail's slide joint: a Coulomb resistance (MuJoCo ``frictionloss``), a
viscous one (``damping``, integrated implicitly) and an effective inertia (``armature``: the nail and
the wood it drags along). The defaults are calibrated on the paper's measured blow (0.49 m/s at the head,
docs/simulate.md): the resistance is the point's 31.5 N plus 100 N/m of sliding shank, 35 N pre-driven 35 mm
and 36 N fully driven; the hammer alone (0.226 kg at the head about its grip, 27 mJ at 0.49 m/s) drives a free
nail 0.46 mm (``free_strike``), the arm behind it 0.80 mm in the first blow and 9.8 mm in 13, the nail home
(the study: the last 10 mm in 13). The head contact's 3 ms time
constant puts the wrist force's peak 6 ms after contact. A free 0.44 kg head at 1.3 m/s drives 4.4 mm
(``tests/test_simulate_scene.py``).

Collision groups (MuJoCo ``contype``/``conaffinity`` bits), so that only the contacts that matter are
computed: bit 0 feet <-> floor, bit 1 hammer head <-> nail head, block, wall, floor. The robot's other
links do not collide (no self-collision, no arm-wall contact).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

import mujoco
import numpy as np

from impactlog.errors import SimulationError

FOOT_BIT = 1
HAMMER_BIT = 2
SELF_BIT = 4  # the robot's link shapes, with each other only (self-collision)

# names of the scene's MuJoCo elements (the recorder looks them up)
FLOOR = "floor"
WALL = "wall"
BLOCK = "block"
NAIL_BODY = "nail"
NAIL_JOINT = "nail_slide"
NAIL_HEAD = "nail_head"
NAIL_DEPTH_SENSOR = "nail_depth"
NAIL_TOUCH_SITE = "nail_touch"
NAIL_TOUCH_SENSOR = "nail_touch"

# stiff contacts for the hammer blow: time constant 2 ms (>= 2 physics steps at 1 kHz), near-rigid
IMPACT_SOLREF = (0.002, 1.0)
IMPACT_SOLIMP = (0.95, 0.99, 0.001, 0.5, 2.0)
FRICTION_SOLIMP = (0.9999, 0.9999, 0.001, 0.5, 2.0)


@dataclass(frozen=True)
class NailScene:
    """Geometry and material of the nailing task (SI units, world = Σb).

    Args:
        nail_point: P_t, centre of the nail head's striking face [m].
        nail: False for the swing in the air (no nail, no block: the paper's "without collision").
        protrusion_m: length of nail still out of the block, i.e. how far it can be driven [m].
        resistance_n_per_m: Coulomb resistance of the balsa on the sliding shank per metre of embedded shank
            [N/m]: the part of the driving force that grows with how deep the nail is (friction along the
            shank while it slides; 100 N/m, a tenth of the static withdrawal resistance of balsa, see
            docs/simulate.md: the paper's 13 identical blows allow no more than ~200 N/m).
        tip_resistance_n: Coulomb resistance of the nail's point cutting and crushing fresh balsa [N]: the
            part that does not grow with depth (the point always meets fresh wood in the 50 mm block).
        embedded_m: shank already in the wood at the start (the study pre-drove the nail 35 mm by hand) [m].
        damping_ns_per_m: viscous resistance of the balsa [N s/m].
        nail_inertia_kg: effective inertia of the driven nail along its axis [kg].
        nail_mass_kg: mass of the nail (2.5 x 45 mm steel) [kg].
        head_diameter_m: nail head diameter [m].
        head_thickness_m: nail head thickness [m].
        shank_diameter_m: nail shank diameter [m].
        block_size_m: balsa block (depth along Xb, width along Yb, height along Zb) [m].
        wall_thickness_m: the wall behind the block [m].
        floor_friction: sliding friction coefficient of the soles on the floor.
        contact_timeconst_s: time constant of the hammer head / nail head contact (MuJoCo ``solref``,
            critically damped) [s]: the compliance of the head, the nail and the wood under it; it sets how
            fast the head stops, i.e. the wrist force's first peak (6 ms after contact at 3 ms).
        balsa_timeconst_s: time constant of a contact with the balsa block's face [s] (soft wood).
    """

    nail_point: tuple[float, float, float] = (0.53, 0.23, 1.5)
    nail: bool = True
    protrusion_m: float = 0.010
    resistance_n_per_m: float = 100.0
    tip_resistance_n: float = 31.5
    embedded_m: float = 0.035
    damping_ns_per_m: float = 300.0
    nail_inertia_kg: float = 0.02
    nail_mass_kg: float = 0.0017
    head_diameter_m: float = 0.006
    head_thickness_m: float = 0.0015
    shank_diameter_m: float = 0.0025
    block_size_m: tuple[float, float, float] = (0.05, 0.10, 0.10)
    wall_thickness_m: float = 0.02
    floor_friction: float = 1.0
    contact_timeconst_s: float = 0.003
    balsa_timeconst_s: float = 0.01

    def __post_init__(self) -> None:
        p = tuple(float(v) for v in self.nail_point)
        if len(p) != 3 or not np.all(np.isfinite(p)):
            raise SimulationError(f"nail_point must be three finite numbers [m], found {self.nail_point!r}")
        object.__setattr__(self, "nail_point", p)
        for name in (
            "protrusion_m",
            "resistance_n_per_m",
            "nail_inertia_kg",
            "nail_mass_kg",
            "head_diameter_m",
            "head_thickness_m",
            "shank_diameter_m",
            "wall_thickness_m",
            "floor_friction",
            "contact_timeconst_s",
            "balsa_timeconst_s",
        ):
            v = float(getattr(self, name))
            if not np.isfinite(v) or v <= 0:
                raise SimulationError(f"scene parameter {name} must be > 0, found {getattr(self, name)!r}")
        if p[2] <= 0:
            raise SimulationError(f"nail_point must be above the floor (z > 0), found z = {p[2]} m")
        for name in ("embedded_m", "damping_ns_per_m", "tip_resistance_n"):
            v = float(getattr(self, name))
            if not np.isfinite(v) or v < 0:
                raise SimulationError(f"scene parameter {name} must be >= 0, found {getattr(self, name)!r}")

    def resistance_at(self, depth_m: float) -> float:
        """Coulomb resistance [N] of the balsa when the nail has been driven ``depth_m`` [m]."""
        return self.tip_resistance_n + self.resistance_n_per_m * (self.embedded_m + max(depth_m, 0.0))

    @property
    def resistance_n(self) -> float:
        """Resistance at the start [N]."""
        return self.resistance_at(0.0)

    @property
    def block_face_x(self) -> float:
        """Xb of the block's front face [m] (the nail head stands ``protrusion_m`` in front of it)."""
        return self.nail_point[0] + self.head_thickness_m + self.protrusion_m

    @property
    def wall_face_x(self) -> float:
        """Xb of the wall's face [m] (the block's back)."""
        return self.block_face_x + self.block_size_m[0]

    def without_nail(self) -> NailScene:
        """The same scene with the nail and its block removed."""
        return replace(self, nail=False)

    @classmethod
    def from_task(cls, task: Mapping[str, Any] | Any, *, nail: bool = True) -> NailScene:
        """The scene a task states: its nail point (``nail_point``/``target``) and ``scene`` table.

        Args:
            task: a task mapping (the parsed TOML) or an object with a ``nail_point`` attribute.
            nail: False for the swing in the air.
        """
        kw: dict[str, Any] = {"nail": nail}
        if isinstance(task, Mapping):
            section = task.get("scene", {}) or {}
            point = section.get("nail_point", task.get("nail_point", task.get("target")))
            for key in (
                "protrusion_m",
                "resistance_n_per_m",
                "tip_resistance_n",
                "embedded_m",
                "damping_ns_per_m",
                "nail_inertia_kg",
                "block_size_m",
                "floor_friction",
            ):
                if key in section:
                    kw[key] = section[key]
        else:
            point = getattr(task, "nail_point", None)
        if point is not None:
            kw["nail_point"] = tuple(point)
        return cls(**kw)


def add_floor(spec: mujoco.MjSpec, *, friction: float = 1.0) -> None:
    """Add the floor plane z = 0 (contacts with the feet and the hammer)."""
    g = spec.worldbody.add_geom()
    g.name = FLOOR
    g.type = mujoco.mjtGeom.mjGEOM_PLANE
    g.size = [0.0, 0.0, 0.05]  # infinite plane; 0.05 is the rendering grid
    g.contype = 0
    g.conaffinity = FOOT_BIT | HAMMER_BIT
    g.friction = [friction, 0.005, 0.0001]
    g.rgba = [0.8, 0.8, 0.8, 1.0]


def add_scene(spec: mujoco.MjSpec, scene: NailScene) -> None:
    """Add the floor, the wall and, when ``scene.nail``, the balsa block and the nail to ``spec``.

    The nail is a body on a slide joint along +Xb (``NAIL_JOINT``, 0 = as placed, range up to
    ``protrusion_m``); a ``jointpos`` sensor ``NAIL_DEPTH_SENSOR`` reports how far it was driven [m]
    and a touch sensor ``NAIL_TOUCH_SENSOR`` the normal force on its head [N].
    """
    add_floor(spec, friction=scene.floor_friction)
    px, py, pz = scene.nail_point
    wall = spec.worldbody.add_geom()
    wall.name = WALL
    wall.type = mujoco.mjtGeom.mjGEOM_BOX
    wall.size = [scene.wall_thickness_m / 2, 1.5, 1.2]
    wall.pos = [scene.wall_face_x + scene.wall_thickness_m / 2, py, 1.2]
    wall.contype = 0
    wall.conaffinity = HAMMER_BIT
    wall.rgba = [0.9, 0.9, 0.85, 1.0]
    if not scene.nail:
        return
    bx, by, bz = scene.block_size_m
    block = spec.worldbody.add_geom()
    block.name = BLOCK
    block.type = mujoco.mjtGeom.mjGEOM_BOX
    block.size = [bx / 2, by / 2, bz / 2]
    block.pos = [scene.block_face_x + bx / 2, py, pz]
    block.contype = 0
    block.conaffinity = HAMMER_BIT
    block.rgba = [0.87, 0.72, 0.53, 1.0]
    block.solref = [scene.balsa_timeconst_s, 1.0]
    block.solimp = list(IMPACT_SOLIMP)

    # nail body origin = centre of the head's striking face; cylinders lie along their local z,
    # so turn local z onto +Xb (rotation of +90 deg about y)
    body = spec.worldbody.add_body()
    body.name = NAIL_BODY
    body.pos = [px, py, pz]
    body.quat = [np.cos(np.pi / 4), 0.0, np.sin(np.pi / 4), 0.0]
    j = body.add_joint()
    j.name = NAIL_JOINT
    j.type = mujoco.mjtJoint.mjJNT_SLIDE
    j.axis = [0.0, 0.0, 1.0]
    j.range = [0.0, scene.protrusion_m]
    j.limited = mujoco.mjtLimited.mjLIMITED_TRUE
    j.frictionloss = scene.resistance_at(0.0)  # the run updates it as the nail goes in
    j.damping = [scene.damping_ns_per_m, 0.0, 0.0]
    j.armature = scene.nail_inertia_kg
    # a hard dry friction: the impedance near 1 (MuJoCo's default 0.9 lets a light body creep through its
    # frictionloss under a fraction of it: the 1.7 g nail slid under 50 N against 315 N)
    j.solref_friction = list(IMPACT_SOLREF)
    j.solimp_friction = list(FRICTION_SOLIMP)
    j.solref_limit = list(IMPACT_SOLREF)
    j.solimp_limit = list(FRICTION_SOLIMP)
    head = body.add_geom()
    head.name = NAIL_HEAD
    head.type = mujoco.mjtGeom.mjGEOM_CYLINDER
    # the head's contact shape reaches 10 mm behind its face (into the wood, where nothing else
    # touches it), so that a hammer moving several millimetres per step cannot tunnel through it
    r_head, h_half = scene.head_diameter_m / 2, scene.head_thickness_m / 2
    c_half = max(h_half, 0.005)
    head.size = [r_head, c_half, 0.0]
    head.pos = [0.0, 0.0, c_half]
    head.mass = scene.nail_mass_kg * 0.1
    head.contype = 0
    head.conaffinity = HAMMER_BIT
    head.solref = [scene.contact_timeconst_s, 1.0]
    head.solimp = list(IMPACT_SOLIMP)
    head.rgba = [0.6, 0.6, 0.65, 1.0]
    shank_len = 0.045
    shank = body.add_geom()
    shank.name = "nail_shank"
    shank.type = mujoco.mjtGeom.mjGEOM_CYLINDER
    shank.size = [scene.shank_diameter_m / 2, shank_len / 2, 0.0]
    shank.pos = [0.0, 0.0, 2 * h_half + shank_len / 2]
    shank.mass = scene.nail_mass_kg * 0.9
    shank.contype = 0
    shank.conaffinity = 0
    shank.rgba = [0.6, 0.6, 0.65, 1.0]
    site = body.add_site()
    site.name = NAIL_TOUCH_SITE
    site.type = mujoco.mjtGeom.mjGEOM_CYLINDER
    site.size = [r_head * 1.5, h_half * 3, 0.0]
    site.pos = [0.0, 0.0, h_half]
    s = spec.add_sensor()
    s.name = NAIL_DEPTH_SENSOR
    s.type = mujoco.mjtSensor.mjSENS_JOINTPOS
    s.objtype = mujoco.mjtObj.mjOBJ_JOINT
    s.objname = NAIL_JOINT
    s = spec.add_sensor()
    s.name = NAIL_TOUCH_SENSOR
    s.type = mujoco.mjtSensor.mjSENS_TOUCH
    s.objtype = mujoco.mjtObj.mjOBJ_SITE
    s.objname = NAIL_TOUCH_SITE


@dataclass(frozen=True)
class StrikeResult:
    """What one free strike on the nail did.

    Args:
        depth_m: how far the nail was driven [m].
        peak_force_n: peak normal force on the nail head [N].
        contact_s: time the hammer touched the nail [s].
        rebound_mps: hammer velocity along Xb after the blow [m/s] (negative = bounced back).
    """

    depth_m: float
    peak_force_n: float
    contact_s: float
    rebound_mps: float


def free_strike(
    scene: NailScene,
    *,
    speed_mps: float = 1.3,
    hammer_mass_kg: float = 0.44,
    timestep_s: float = 0.001,
    duration_s: float = 0.1,
) -> StrikeResult:
    """Strike the nail with a free hammer head (a 30 mm cylinder on a slide along Xb, no gravity).

    A calibration experiment of the balsa model without the arm behind the hammer: the defaults drive
    the nail about 0.25 mm (the robot's arm-driven blow at the same speed, about 1 mm).

    Args:
        scene: the scene whose nail is struck (must have ``nail=True``).
        speed_mps: hammer speed along +Xb at contact [m/s].
        hammer_mass_kg: mass of the hammer head [kg].
        timestep_s: physics step [s].
        duration_s: simulated time after contact [s].
    """
    if not scene.nail:
        raise SimulationError("free_strike needs a scene with a nail (nail=True)")
    spec = mujoco.MjSpec()
    spec.option.timestep = timestep_s
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.gravity = [0.0, 0.0, 0.0]
    add_scene(spec, scene)
    half = 0.05
    body = spec.worldbody.add_body()
    body.name = "free_hammer"
    body.pos = [scene.nail_point[0] - half - 1e-4, scene.nail_point[1], scene.nail_point[2]]
    j = body.add_joint()
    j.type = mujoco.mjtJoint.mjJNT_SLIDE
    j.axis = [1.0, 0.0, 0.0]
    g = body.add_geom()
    g.type = mujoco.mjtGeom.mjGEOM_CYLINDER
    g.size = [0.015, half, 0.0]
    g.quat = [np.cos(np.pi / 4), 0.0, np.sin(np.pi / 4), 0.0]
    g.mass = hammer_mass_kg
    g.contype = HAMMER_BIT
    g.conaffinity = 0
    g.solref = list(IMPACT_SOLREF)
    g.solimp = list(IMPACT_SOLIMP)
    model = spec.compile()
    data = mujoco.MjData(model)
    jh = model.joint(model.njnt - 1)
    dof_h = int(jh.dofadr[0])
    data.qvel[dof_h] = speed_mps
    n = int(round(duration_s / timestep_s))
    depth_adr = int(model.sensor(NAIL_DEPTH_SENSOR).adr[0])
    touch_adr = int(model.sensor(NAIL_TOUCH_SENSOR).adr[0])
    touch = np.empty(n)
    dof_n = int(model.joint(NAIL_JOINT).dofadr[0])
    for i in range(n):  # a calibration experiment of 100 steps, not a hot path
        model.dof_frictionloss[dof_n] = scene.resistance_at(float(data.sensordata[depth_adr]))
        mujoco.mj_step(model, data)
        touch[i] = data.sensordata[touch_adr]
    return StrikeResult(
        depth_m=float(data.sensordata[depth_adr]),
        peak_force_n=float(touch.max()),
        contact_s=float(np.count_nonzero(touch > 0) * timestep_s),
        rebound_mps=float(data.qvel[dof_h]),
    )
