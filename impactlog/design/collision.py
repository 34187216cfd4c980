"""Self-collision of a designed motion: coal (through Pinocchio) on the model's collision geometry, on the
link pairs the simulator collides.

The pair list is NOT made here: it is the simulator's (``impactlog.simulate.model.self_collision_pairs``,
links rigidly fixed together, adjacent links and links touching in half-sitting left out). The simulator
imports the designer (it simulates designed tasks), so the designer cannot import it back: the caller
passes the simulator's function (``design(task, collision_pairs=self_collision_pairs)``). Each link pair
is expanded to every pair of its links' collision shapes in the URDF; a pair's distance is the smallest
signed distance of its shapes (negative: the depth of the overlap).

:class:`SelfCollision` gives the distances at one posture (:meth:`SelfCollision.closest`) and checks a
whole motion (:meth:`SelfCollision.check_motion`): every contact is a violation naming the two links,
the time it starts and ends and the deepest overlap.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from impactlog.design.checks import Violation
from impactlog.design.posture import TaskContext
from impactlog.errors import DesignError

PairSource = Callable[[Any], Iterable[Any]]
"""robot -> its link pairs that can collide (objects with ``link_a`` / ``link_b``, or (a, b) tuples)."""

DEFAULT_CLEARANCE_M = 0.005
"""Smallest distance the designer keeps between two links of a pair in its key postures [m]."""


@dataclass(frozen=True)
class Closest:
    """The closest link pair at one posture: the two links and their signed distance [m] (< 0: overlap)."""

    link_a: str
    link_b: str
    distance_m: float


def _link_pair(p: Any) -> tuple[str, str]:
    if isinstance(p, tuple | list) and len(p) == 2:
        return str(p[0]), str(p[1])
    return str(p.link_a), str(p.link_b)


def _sorted_pair(p: Any) -> tuple[str, str]:
    a, b = _link_pair(p)
    return (a, b) if a <= b else (b, a)


class _Shapes:
    """What the check needs of one robot and one pair list, built once (``shape_table``): the collision
    shapes (a Pinocchio GeometryModel with every shape pair of the link pairs), each shape pair's link
    pair, the bounds' tables, the parent joints and the joint chains; and the link pairs a set of joints
    moves (:meth:`SelfCollision.moved_by`), kept by joint set."""

    def __init__(self, robot: Any, pairs: Iterable[Any]):
        model = robot.model
        urdf = getattr(robot, "urdf_path", None)
        if urdf is None:
            raise DesignError(
                f"self-collision check: the robot '{robot.name}' has no URDF with collision shapes; "
                "turn the check off with self_collision = false under [checks]"
            )
        try:
            geom = pin.buildGeomFromUrdf(model, str(urdf), pin.GeometryType.COLLISION)
        except ValueError as exc:  # Pinocchio (coal) cannot load a collision shape: say so, never skip the check
            lines = str(exc).splitlines() or ["no reason given"]
            why = next((ln.removeprefix("message: ") for ln in lines if ln.startswith("message: ")), lines[0])
            raise DesignError(
                f"self-collision check: the robot's collision shapes cannot be loaded ({why}); fix the model's "
                f"<collision> elements, or turn the check off with self_collision = false under [checks]: {urdf}"
            ) from exc
        by_link: dict[str, list[int]] = {}
        for i, g in enumerate(geom.geometryObjects):
            by_link.setdefault(model.frames[g.parentFrame].name, []).append(i)
        self.link_pairs: list[tuple[str, str]] = []
        owner: list[int] = []  # geometry pair -> link pair
        unique = dict.fromkeys(_sorted_pair(p) for p in pairs)  # a hand cut at its sensor: twice
        for a, b in unique:
            missing = [x for x in (a, b) if x not in by_link]
            if missing:
                raise DesignError(
                    f"self-collision check: the pair {a} / {b} names a link without collision shapes in {urdf} "
                    f"({', '.join(missing)}); the links with shapes: {', '.join(sorted(by_link))}"
                )
            k = len(self.link_pairs)
            self.link_pairs.append((a, b))
            for ga in by_link[a]:
                for gb in by_link[b]:
                    geom.addCollisionPair(pin.CollisionPair(ga, gb))
                    owner.append(k)
        if len(geom.collisionPairs) != len(owner):
            raise DesignError(f"self-collision check: a shape pair is listed twice in {urdf}")
        self.geom = geom
        self.owner = np.asarray(owner, dtype=np.int64)
        self.spheres = _BoundingSpheres(geom)
        chains = []
        for j in range(model.njoints):
            s = set()
            while j > 0:
                s.add(j)
                j = model.parents[j]
            chains.append(s)
        self.chains = chains

        def joint_of(link: str) -> int:
            return int(model.frames[model.getFrameId(link)].parentJoint)

        self.pair_joints = [(joint_of(a), joint_of(b)) for a, b in self.link_pairs]  # parent joints of the links
        self.moved: dict[frozenset[int], np.ndarray] = {}

    def moved_by(self, jids: frozenset[int]) -> np.ndarray:
        """Indices of the link pairs whose relative pose the joints ``jids`` change."""
        hit = self.moved.get(jids)
        if hit is None:
            hit = np.array(
                [k for k, (ja, jb) in enumerate(self.pair_joints) if (self.chains[ja] ^ self.chains[jb]) & jids],
                dtype=np.int64,
            )
            self.moved[jids] = hit
        return hit


_SHAPES: dict[tuple[int, tuple[tuple[str, str], ...]], tuple[Any, _Shapes]] = {}
SHAPE_CACHE = 4
"""Robots (and pair lists) whose shape tables are kept: a design builds them once per process, not once
per design (the optimiser designs hundreds of candidates of one robot)."""


def shape_table(robot: Any, pairs: Iterable[Any]) -> _Shapes:
    """The shape tables of ``robot`` and the link pairs ``pairs``, built on first use and kept (by the
    robot object and the pair list: another robot, or the same robot with other pairs, gets its own)."""
    links = tuple(dict.fromkeys(_sorted_pair(p) for p in pairs))
    key = (id(robot), links)
    hit = _SHAPES.get(key)
    if hit is not None and hit[0] is robot:
        return hit[1]
    table = _Shapes(robot, links)
    if len(_SHAPES) >= SHAPE_CACHE:
        _SHAPES.pop(next(iter(_SHAPES)))
    _SHAPES[key] = (robot, table)  # the robot is held: its id is not reused while the entry lives
    return table


class SelfCollision:
    """The robot's collision shapes and the simulator's link pairs, for distance queries.

    The shape tables are the robot's (:func:`shape_table`, built once per robot and pair list); each
    SelfCollision has its own Pinocchio/coal working data (coal warm-starts a pair's query from its last
    one on that data: a fresh check gives the same answers whatever ran before it), shared with the
    checks :meth:`moved_by` derives from it.

    Args:
        ctx: the task's context (robot, joint indexer).
        pairs: the link pairs (``CollisionPair`` objects or (link_a, link_b) tuples).

    Raises:
        DesignError: the collision shapes cannot be loaded, or a pair names a link without shapes.
    """

    def __init__(self, ctx: TaskContext, pairs: Iterable[Any], *, _view: tuple[Any, ...] | None = None):
        self.ctx = ctx
        if _view is None:
            shapes = shape_table(ctx.robot, pairs)
            links = np.arange(len(shapes.link_pairs), dtype=np.int64)
            data, gdata = ctx.model.createData(), pin.GeometryData(shapes.geom)
        else:
            shapes, links, data, gdata = _view
        self._shapes = shapes
        self._links = links  # this check's link pairs, indices into shapes.link_pairs
        self.link_pairs = [shapes.link_pairs[k] for k in links]
        local = np.full(len(shapes.link_pairs), -1, dtype=np.int64)
        local[links] = np.arange(len(links))
        self._shape_pairs = np.flatnonzero(local[shapes.owner] >= 0)  # its shape pairs, indices into geom
        self.owner = local[shapes.owner[self._shape_pairs]]  # shape pair -> its link pair (in self.link_pairs)
        self._pair_joints = [shapes.pair_joints[k] for k in links]
        self.geom = shapes.geom
        self.data = data
        self.gdata = gdata

    def moved_by(self, joints: Sequence[str]) -> SelfCollision:
        """The same check on the pairs whose relative pose ``joints`` change (one link below one of them,
        the other not below it): what a posture search over those joints needs to look at."""
        jids = frozenset(int(self.ctx.model.getJointId(j)) for j in joints)
        keep = np.intersect1d(self._links, self._shapes.moved_by(jids))
        return SelfCollision(self.ctx, (), _view=(self._shapes, keep, self.data, self.gdata))

    def ik_rows(
        self, data: Any, cols: np.ndarray, target_m: float, weight: float, movable: np.ndarray | None = None
    ) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """Least-squares rows that push apart every shape pair closer than ``target_m`` (for the IK's
        Gauss-Newton step; ``data`` holds the IK's forward kinematics and joint Jacobians): the distance's
        rate ``n . (v2 - v1)`` at coal's nearest points, asked to close the gap to ``target_m``, through
        the velocity columns ``movable`` (nv booleans; None: all) only."""
        model = self.ctx.model
        pin.updateGeometryPlacements(model, data, self.geom, self.gdata)
        rows: list[np.ndarray] = []
        rhs: list[np.ndarray] = []
        # only the shape pairs whose bounds are closer than the target can be (exact distance >= the
        # lower bound): the others add no row
        near = self._shape_pairs[self._shapes.spheres.lower_bounds(data, self._shape_pairs) < target_m]
        for k in near.tolist():
            r = pin.computeDistance(self.geom, self.gdata, k)
            d = r.min_distance
            if d >= target_m:
                continue
            cp = self.geom.collisionPairs[k]
            n = np.asarray(r.normal)  # from shape 1 to shape 2
            jd = np.zeros(model.nv)
            for g, p, sign in ((cp.first, r.getNearestPoint1(), -1.0), (cp.second, r.getNearestPoint2(), 1.0)):
                jid = int(self.geom.geometryObjects[g].parentJoint)
                jac = pin.getJointJacobian(model, data, jid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
                arm = np.asarray(p) - data.oMi[jid].translation
                jd += sign * (n @ (jac[:3] - pin.skew(arm) @ jac[3:]))
            if movable is not None:
                jd[~movable] = 0.0
            rows.append(weight * jd[cols][None, :])
            rhs.append(np.array([weight * (target_m - d)]))
        return rows, rhs

    def distances(self, q: np.ndarray, base: np.ndarray) -> np.ndarray:
        """(npairs,) signed distance of each link pair at one posture [m] (< 0: the overlap's depth)."""
        qp = self.ctx.ix.to_pin(q, base)
        if len(self._shape_pairs) == len(self.geom.collisionPairs):  # every shape pair: coal's loop
            pin.computeDistances(self.ctx.model, self.data, self.geom, self.gdata, qp)
            d = np.array([r.min_distance for r in self.gdata.distanceResults])
        else:
            pin.updateGeometryPlacements(self.ctx.model, self.data, self.geom, self.gdata, qp)
            d = np.array(
                [pin.computeDistance(self.geom, self.gdata, k).min_distance for k in self._shape_pairs.tolist()]
            )
        out = np.full(len(self.link_pairs), np.inf)
        np.minimum.at(out, self.owner, d)
        return out

    def closest(self, q: np.ndarray, base: np.ndarray) -> Closest:
        """The closest link pair at one posture."""
        d = self.distances(q, base)
        k = int(np.argmin(d))
        return Closest(*self.link_pairs[k], float(d[k]))

    def moving_pairs(self, q: np.ndarray) -> np.ndarray:
        """Indices of the link pairs whose relative pose changes in the motion ``q`` (n, nj): a joint that
        moves lies between the two links."""
        model = self.ctx.model
        moving = {int(model.getJointId(n)) for j, n in enumerate(self.ctx.names) if np.ptp(q[:, j]) > 1e-9}
        chains = self._shapes.chains
        return np.array(
            [k for k, (ja, jb) in enumerate(self._pair_joints) if (chains[ja] ^ chains[jb]) & moving],
            dtype=np.int64,
        )

    def check_motion(
        self, t_s: np.ndarray, q: np.ndarray, base: np.ndarray, *, stride: int = 1
    ) -> tuple[list[Violation], Closest]:
        """Every contact of a pair in the motion (every ``stride``-th sample, the last one included; the
        pairs that do not move relative to each other at the first sample only).

        Returns:
            (one ``collision`` Violation per contact interval: the two links, from/to, the deepest
            overlap [m] and when, the closest approach of the whole motion).
        """
        n = len(t_s)
        rows = sorted(set(range(0, n, max(1, stride))) | {n - 1})
        dist = self._motion_distances(q, base, rows)
        t_rows = np.asarray(t_s)[rows]
        out: list[Violation] = []
        for k, (a, b) in enumerate(self.link_pairs):
            col = dist[:, k]
            for lo, hi in _runs(col < 0.0):
                deepest = lo + int(np.argmin(col[lo:hi]))
                depth = -float(col[deepest])
                t0, t1, td = float(t_rows[lo]), float(t_rows[hi - 1]), float(t_rows[deepest])
                out.append(
                    Violation(
                        "collision",
                        f"{a} / {b}",
                        t0,
                        depth,
                        0.0,
                        f"self-collision: {a} and {b} overlap from t = {t0:.3f} s to {t1:.3f} s, "
                        f"{depth * 1000:.1f} mm deep at t = {td:.3f} s",
                    )
                )
        i_min, k_min = np.unravel_index(int(np.argmin(dist)), dist.shape)
        closest = Closest(*self.link_pairs[int(k_min)], float(dist[i_min, k_min]))
        return sorted(out, key=lambda v: v.time_s), closest

    def _motion_distances(self, q: np.ndarray, base: np.ndarray, rows: list[int]) -> np.ndarray:
        """(len(rows), npairs) distance of each link pair at the samples ``rows`` of the motion, exact
        wherever it is negative (a contact) and at the motion's closest approach; +inf where it is known
        to be positive and larger than the closest approach (the pairs that do not move relative to each
        other: at the first row only).

        A branch and bound on bounding spheres (coal's exact distance is >= the spheres' lower bound
        ``|c1 - c2| - r1 - r2``, for overlaps too): every shape pair whose bound is below 0 is computed,
        then the rest in increasing bound until the bound exceeds the smallest distance found. The
        result equals the brute force over every pair and row in every contact and in the closest
        approach (tests/test_design_collision.py), for a fraction of coal's calls.
        """
        model, ix = self.ctx.model, self.ctx.ix
        shape_pairs = self._shape_pairs
        npairs = len(shape_pairs)
        moving = np.zeros(len(self.link_pairs), dtype=bool)
        moving[self.moving_pairs(q)] = True
        geom_moving = moving[self.owner]
        configs = [ix.to_pin(q[i], base[i]) for i in rows]
        bounds = np.empty((len(rows), npairs))
        for r, qp in enumerate(configs):
            pin.forwardKinematics(model, self.data, qp)
            bounds[r] = self._shapes.spheres.lower_bounds(self.data, shape_pairs)
            if r > 0:
                bounds[r, ~geom_moving] = np.inf  # a fixed pair: measured once
        exact = np.full((len(rows), npairs), np.inf)
        placed = -1

        def measure(flat: int) -> float:
            nonlocal placed
            r, k = divmod(flat, npairs)
            if r != placed:
                pin.updateGeometryPlacements(model, self.data, self.geom, self.gdata, configs[r])
                placed = r
            d = float(pin.computeDistance(self.geom, self.gdata, int(shape_pairs[k])).min_distance)
            exact[r, k] = d
            return d

        flat_bounds = bounds.reshape(-1)
        first = int(np.argmin(flat_bounds))
        best = measure(first) if np.isfinite(flat_bounds[first]) else np.inf
        # every pair that may be in contact or closer than the closest found: in increasing bound
        candidates = np.flatnonzero(flat_bounds < max(best, 0.0))
        for flat in candidates[np.argsort(flat_bounds[candidates], kind="stable")].tolist():
            lb = flat_bounds[flat]
            if lb >= 0.0 and lb >= best:
                break
            if flat != first:
                best = min(best, measure(flat))
        dist = np.full((len(rows), len(self.link_pairs)), np.inf)
        for r in range(len(rows)):
            np.minimum.at(dist[r], self.owner, exact[r])
        return dist


class _BoundingSpheres:
    """A bounding sphere per collision shape (centre in its joint's frame, radius) and the lower bound
    they give on each shape pair's signed distance."""

    def __init__(self, geom: Any) -> None:
        objs = geom.geometryObjects
        self.joint = np.array([int(g.parentJoint) for g in objs], dtype=np.int64)
        centres, radii = [], []
        for g in objs:
            shape = g.geometry
            shape.computeLocalAABB()
            local = np.asarray(shape.aabb_center, dtype=float)
            radius = _primitive_radius(shape)
            if radius is None:  # a mesh or convex: the sphere around its local AABB
                radius = float(shape.aabb_radius)
            centres.append(g.placement.rotation @ local + g.placement.translation)
            radii.append(radius)
        self.centre = np.array(centres).reshape(-1, 3)
        self.radius = np.array(radii)
        self.joints = np.unique(self.joint)
        self.joint_ids = [int(j) for j in self.joints]
        self.slot = np.searchsorted(self.joints, self.joint)
        self.first = np.array([int(cp.first) for cp in geom.collisionPairs], dtype=np.int64)
        self.second = np.array([int(cp.second) for cp in geom.collisionPairs], dtype=np.int64)
        self.reach = self.radius[self.first] + self.radius[self.second] + 1e-9  # float round-off

    def lower_bounds(self, data: Any, pairs: np.ndarray | None = None) -> np.ndarray:
        """(npairs,) lower bound of each shape pair's signed distance at the joint placements of ``data``
        (``pairs``: only those shape pairs)."""
        m = np.array([data.oMi[j].homogeneous for j in self.joint_ids])[self.slot]
        world = np.einsum("gij,gj->gi", m[:, :3, :3], self.centre) + m[:, :3, 3]
        first, second, reach = (
            (self.first, self.second, self.reach)
            if pairs is None
            else (self.first[pairs], self.second[pairs], self.reach[pairs])
        )
        return np.linalg.norm(world[first] - world[second], axis=1) - reach


def _primitive_radius(shape: Any) -> float | None:
    """The smallest sphere about a centred primitive's origin holding it (None: not a known primitive)."""
    kind = type(shape).__name__
    if kind == "Sphere":
        return float(shape.radius)
    if kind == "Box":
        return float(np.linalg.norm(shape.halfSide))
    if kind == "Cylinder":
        return float(np.hypot(shape.radius, shape.halfLength))
    if kind == "Capsule":
        return float(shape.radius + shape.halfLength)
    return None


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """[lo, hi) index ranges where ``mask`` is true."""
    m = np.concatenate([[False], np.asarray(mask, dtype=bool), [False]])
    edges = np.flatnonzero(np.diff(m.astype(np.int8)))
    return [(int(edges[i]), int(edges[i + 1])) for i in range(0, len(edges), 2)]


def self_collision_model(ctx: TaskContext, source: PairSource | Sequence[Any] | None) -> SelfCollision | None:
    """The self-collision model of the task, or None when the task turns the check off.

    Raises:
        DesignError: the check is on but no pair source was given (the designer never skips it silently).
    """
    if not ctx.task.checks.self_collision:
        return None
    if source is None:
        raise DesignError(
            f"task '{ctx.task.name}': the self-collision check needs the simulator's link pairs: call "
            "design(task, collision_pairs=impactlog.simulate.self_collision_pairs), or set "
            "self_collision = false under [checks] to design without it"
        )
    pairs = source(ctx.robot) if callable(source) else source
    return SelfCollision(ctx, pairs)


def check_clearance(
    sc: SelfCollision | None, name: str, q: np.ndarray, base: np.ndarray, clearance_m: float
) -> Closest | None:
    """A key posture keeps ``clearance_m`` between the links of every pair, else a DesignError naming every
    pair closer than that (the deepest first) and by how much.

    Returns:
        the closest pair (None without a self-collision model)."""
    if sc is None:
        return None
    d = sc.distances(q, base)
    close = np.flatnonzero(d < clearance_m)
    if close.size:
        parts = []
        for k in close[np.argsort(d[close])]:
            a, b = sc.link_pairs[int(k)]
            x = float(d[k])
            parts.append(
                f"{a} and {b} overlap by {-x * 1000:.1f} mm" if x < 0 else f"{a} and {b} are {x * 1000:.1f} mm apart"
            )
        raise DesignError(
            f"posture '{name}': {'; '.join(parts)} (self-collision; the designer keeps {clearance_m * 1000:.1f} mm, "
            "checks.min_clearance_m): move the posture's hand or tool target away from the body"
        )
    k = int(np.argmin(d))
    return Closest(*sc.link_pairs[k], float(d[k]))
