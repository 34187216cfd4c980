"""Self-collision: which link pairs of the robot can meet, as contact in MuJoCo and as a list for others.

The shapes are the URDF's collision primitives (boxes, cylinders, spheres: tetsu's are generated with its
meshes), one MuJoCo geom each on its link's body. The pairs that collide are every pair of links with
shapes except
- links rigidly fixed together (one MuJoCo weld group: a hand and the hammer it holds when welded);
- adjacent links (a joint between their weld groups: MuJoCo's parent filter, ``filterparent``);
- links whose shapes already touch or overlap in half-sitting (the shoulder sphere in the chest box):
  a permanent overlap of the approximate shapes, not a collision (the SRDF "default" rule of MoveIt).

What is left are the pairs that can meet: hammer and arm links against torso, head, legs and the other
arm, arm against arm, leg against leg. ``simulate.model.self_collision_pairs(robot)`` lists them by link so
that a designer's check (coal / hpp-fcl on the same URDF) uses the same pairs; the simulator reports
each contact of such a pair as a ``self_collision`` event (start, duration, deepest penetration).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from impactlog.errors import SimulationError

if TYPE_CHECKING:
    from impactlog.robot import RobotModel

SELF_COLLISION_MODES = ("contact", "report", "off")
TOUCH_AT_HALF_SITTING_M = 0.0  # shapes closer than this in half-sitting are a permanent overlap [m]


@dataclass(frozen=True)
class CollisionPair:
    """A pair of links that can collide.

    Args:
        link_a, link_b: URDF link names (a hand cut at its wrist sensor is named after its URDF link).
        body_a, body_b: MuJoCo body names (``<link>_hand`` for the hand side of a wrist sensor).
        clearance_m: smallest distance between their shapes in half-sitting [m].
    """

    link_a: str
    link_b: str
    body_a: str
    body_b: str
    clearance_m: float

    @property
    def label(self) -> str:
        """``A|B`` with the MuJoCo body names (what an event names)."""
        return f"{self.body_a}|{self.body_b}"


def _half_sitting_data(robot: RobotModel, model: mujoco.MjModel) -> mujoco.MjData:
    d = mujoco.MjData(model)
    q = robot.half_sitting()
    for k, name in enumerate(robot.joint_names):
        d.qpos[model.joint(name).qposadr[0]] = q[k]
    mujoco.mj_kinematics(model, d)
    return d


def configure_self_collision(
    robot: RobotModel,
    spec: mujoco.MjSpec,
    model: mujoco.MjModel,
    robot_bodies: list[str],
    hand_links: dict[str, str],
) -> tuple[mujoco.MjModel, tuple[CollisionPair, ...]]:
    """Exclude the pairs that touch in half-sitting (see the module docstring) in ``spec``, recompile, and
    return the model and the pairs that collide."""
    d = _half_sitting_data(robot, model)
    weld = model.body_weldid
    parent = model.body_parentid

    def geoms(b: str) -> list[int]:
        adr, num = int(model.body(b).geomadr[0]), int(model.body(b).geomnum[0])
        return [g for g in range(adr, adr + num) if "/" in model.geom(g).name]

    shaped = [b for b in robot_bodies if geoms(b)]

    def link(b: str) -> str:
        if b in hand_links:
            return str(spec.body(b).parent.name)
        return b

    pairs: list[CollisionPair] = []
    for i, a in enumerate(shaped):
        ia = model.body(a).id
        for b in shaped[i + 1 :]:
            ib = model.body(b).id
            wa, wb = weld[ia], weld[ib]
            if wa == wb or weld[parent[wa]] == wb or weld[parent[wb]] == wa:
                continue
            dist = min(mujoco.mj_geomDistance(model, d, ga, gb, 0.05, None) for ga in geoms(a) for gb in geoms(b))
            if dist <= TOUCH_AT_HALF_SITTING_M:
                e = spec.add_exclude()
                e.bodyname1, e.bodyname2 = a, b
                continue
            pairs.append(CollisionPair(link(a), link(b), a, b, float(dist)))
    try:
        model = spec.compile()
    except ValueError as exc:
        raise SimulationError(f"MuJoCo cannot compile the model of '{robot.name}' with its exclusions: {exc}") from exc
    return model, tuple(pairs)


def pair_lookup(model: mujoco.MjModel, pairs: tuple[CollisionPair, ...]) -> np.ndarray:
    """(ngeom, ngeom) index into ``pairs`` of each geom pair, -1 where the geoms are not a self pair."""
    out = np.full((model.ngeom, model.ngeom), -1, dtype=np.int64)
    body_of = model.geom_bodyid
    self_geom = np.array(["/" in model.geom(g).name for g in range(model.ngeom)])
    index = {}
    for k, p in enumerate(pairs):
        index[(model.body(p.body_a).id, model.body(p.body_b).id)] = k
        index[(model.body(p.body_b).id, model.body(p.body_a).id)] = k
    for g1 in np.flatnonzero(self_geom):
        for g2 in np.flatnonzero(self_geom):
            pair = index.get((int(body_of[g1]), int(body_of[g2])))
            if pair is not None:
                out[g1, g2] = pair
    return out
