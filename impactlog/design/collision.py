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

import threading
import warnings
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from impactlog import kinematics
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


def history_free(gdata: Any) -> Any:
    """``gdata`` (a Pinocchio GeometryData) with every distance query started from coal's default guess,
    not from the pair's last answer (Pinocchio turns that cache on): a query's answer then depends on the
    posture only, not on what was asked before (with the cache, an overlap's depth moves by up to 1e-5 m
    with the history), so a design gives the same answers whatever was designed before it."""
    with warnings.catch_warnings():  # coal 3 deprecates the flag in favour of gjk_initial_guess; both are read
        warnings.simplefilter("ignore", DeprecationWarning)
        for req in gdata.distanceRequests:
            req.gjk_initial_guess = type(req.gjk_initial_guess).DefaultGuess  # coal's enum, without importing coal
            req.enable_cached_gjk_guess = False
    return gdata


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
        self.bounds = _Bounds(geom)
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
        self._slot: np.ndarray | None = None
        self._scratch = threading.local()

    def scratch(self, model: Any) -> tuple[Any, Any]:
        """This thread's Pinocchio data and coal working data for the shapes (history-free queries:
        :func:`history_free`, so sharing them between checks changes no answer)."""
        pair = getattr(self._scratch, "pair", None)
        if pair is None:
            pair = self._scratch.pair = (model.createData(), history_free(pin.GeometryData(self.geom)))
        return pair

    def motion_slot(self, robot: Any) -> np.ndarray:
        """(nshapes,) index of each shape's joint in ``kinematics.motion``'s frames (0: the floating base)."""
        if self._slot is None:
            pin_ids = [int(j) for j in robot.tree.pin_ids]
            slot = []
            for j in self.bounds.joint.tolist():
                if j == 1:  # the free flyer: the base
                    slot.append(0)
                elif j in pin_ids:
                    slot.append(pin_ids.index(j) + 1)
                else:
                    raise DesignError(
                        f"self-collision check: a collision shape hangs on joint {j}, not one of the robot's"
                    )
            self._slot = np.asarray(slot, dtype=np.int64)
        return self._slot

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

    The shape tables are the robot's (:func:`shape_table`, built once per robot and pair list), and so is
    the working data (one per thread; coal's queries on it are history-free, :func:`history_free`): a
    check gives the same answers whatever ran before it.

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
            data, gdata = shapes.scratch(ctx.model)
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
        near = self._shape_pairs[self._shapes.bounds.lower_bounds(data, self._shape_pairs, target_m) < target_m]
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

    def _place(self, q: np.ndarray, base: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Place the shapes at one posture (for coal) and give their world bounding volumes (:meth:`_Bounds.placed`)."""
        model = self.ctx.model
        pin.forwardKinematics(model, self.data, self.ctx.ix.to_pin(q, base))
        pin.updateGeometryPlacements(model, self.data, self.geom, self.gdata)
        centre, ends = self._shapes.bounds.placed(self.data)
        return centre[0], ends[0]

    def _exact(self, k: int) -> float:
        """coal's signed distance of this check's shape pair ``k`` where the shapes are placed."""
        return float(pin.computeDistance(self.geom, self.gdata, int(self._shape_pairs[k])).min_distance)

    def near(self, q: np.ndarray, base: np.ndarray, upto_m: float) -> tuple[np.ndarray, Closest]:
        """(npairs,) signed distance of each link pair closer than ``upto_m`` at one posture (exact; +inf
        for the pairs at ``upto_m`` or more), and the closest pair (exact).

        coal runs only on the shape pairs whose bound is below ``upto_m`` or below the closest found
        (a branch and bound on :class:`_Bounds`): the answer is that of :meth:`distances`."""
        b, pairs = self._shapes.bounds, self._shape_pairs
        centre, ends = self._place(q, base)
        lb = b.spheres(centre, pairs)
        tightened = np.zeros(len(lb), dtype=bool)

        def tighten(below: float) -> None:
            idx = np.flatnonzero((lb < below) & ~tightened)
            lb[idx] = np.maximum(lb[idx], b.capsules(ends, pairs[idx]))
            tightened[idx] = True

        tighten(upto_m)
        exact = np.full(len(lb), np.inf)
        for k in np.flatnonzero(lb < upto_m).tolist():
            exact[k] = self._exact(k)
        best = int(np.argmin(exact))
        if not np.isfinite(exact[best]):  # none closer than upto_m: start from the smallest bound
            best = int(np.argmin(lb))
            exact[best] = self._exact(best)
        tighten(exact[best])
        for k in np.argsort(lb, kind="stable").tolist():  # the closest, if it is not closer than upto_m
            if lb[k] >= exact[best]:
                break
            if not np.isfinite(exact[k]):
                exact[k] = self._exact(k)
                if exact[k] < exact[best]:
                    best = k
        out = np.full(len(self.link_pairs), np.inf)
        np.minimum.at(out, self.owner, exact)
        closest = Closest(*self.link_pairs[int(self.owner[best])], float(exact[best]))
        out[out >= upto_m] = np.inf
        return out, closest

    def closest(self, q: np.ndarray, base: np.ndarray) -> Closest:
        """The closest link pair at one posture (exact: coal on the shape pairs the bounds cannot rule out)."""
        return self.near(q, base, -np.inf)[1]

    def clear(self, q: np.ndarray, base: np.ndarray, clearance_m: float) -> bool:
        """Every link pair at least ``clearance_m`` apart at one posture (``closest(q, base).distance_m >=
        clearance_m``; coal on the shape pairs whose bound is below it, the nearest first, until one is)."""
        b, pairs = self._shapes.bounds, self._shape_pairs
        centre, ends = self._place(q, base)
        lb = b.spheres(centre, pairs)
        close = np.flatnonzero(lb < clearance_m)
        lb[close] = np.maximum(lb[close], b.capsules(ends, pairs[close]))
        close = close[lb[close] < clearance_m]
        return all(self._exact(k) >= clearance_m for k in close[np.argsort(lb[close], kind="stable")].tolist())

    def first_clear(self, qs: np.ndarray, base: np.ndarray, clearance_m: float) -> int | None:
        """The index of the first posture of ``qs`` (m, nj), all on the base ``base`` (7,), that is
        :meth:`clear` by ``clearance_m``, or None: the bounds of a block of ``CLEAR_BLOCK`` postures at
        once, coal on the pairs they cannot clear, posture by posture in order."""
        b, pairs = self._shapes.bounds, self._shape_pairs
        model = self.ctx.model
        for lo in range(0, len(qs), CLEAR_BLOCK):
            block = qs[lo : lo + CLEAR_BLOCK]
            centre, ends = self._motion_world(block, np.tile(base, (len(block), 1)))
            lb = b.spheres(centre, pairs)
            r, k = np.nonzero(lb < clearance_m)
            lb[r, k] = np.maximum(lb[r, k], b.capsules(ends, (r, pairs[k])))
            for i in range(len(block)):
                close = np.flatnonzero(lb[i] < clearance_m)
                if close.size:
                    pin.forwardKinematics(model, self.data, self.ctx.ix.to_pin(block[i], base))
                    pin.updateGeometryPlacements(model, self.data, self.geom, self.gdata)
                    order = close[np.argsort(lb[i, close], kind="stable")].tolist()
                    if not all(self._exact(j) >= clearance_m for j in order):
                        continue
                return lo + i
        return None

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

    def _motion_world(self, q: np.ndarray, base: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Sphere centres (n, nshapes, 3) and segment ends (n, nshapes, 2, 3) in the world at the samples
        ``q``, ``base`` (n, nj), (n, 7): the joints placed for all samples at once (``kinematics.motion``)."""

        shapes = self._shapes
        slot = shapes.motion_slot(self.ctx.robot)
        m = kinematics.motion(self.ctx.robot, q, base)
        rot = np.stack([np.moveaxis(m.R[i], -1, 0) for i in slot], axis=1)  # (n, nshapes, 3, 3)
        pos = np.stack([m.p[i].T for i in slot], axis=1)
        return shapes.bounds.world(rot, pos)

    def _motion_bounds(self, q: np.ndarray, base: np.ndarray) -> np.ndarray:
        """(n, npairs) bounds (spheres' and capsules') of this check's shape pairs at the samples ``q``,
        ``base``."""
        b = self._shapes.bounds
        centre, ends = self._motion_world(q, base)
        out = b.spheres(centre, self._shape_pairs)
        rows, k = np.indices(out.shape)
        out = np.maximum(out, b.capsules(ends, (rows.reshape(-1), self._shape_pairs[k.reshape(-1)])).reshape(out.shape))
        return out

    def _motion_distances(self, q: np.ndarray, base: np.ndarray, rows: list[int]) -> np.ndarray:
        """(len(rows), npairs) distance of each link pair at the samples ``rows`` of the motion, exact
        wherever it is negative (a contact) and at the motion's closest approach; +inf where it is known
        to be positive and larger than the closest approach (the pairs that do not move relative to each
        other: at the first row only).

        A branch and bound on :class:`_Bounds` (coal's exact distance is >= the bounds, for overlaps too;
        the spheres' bound on every sample and pair, the capsules' where the spheres' cannot rule a pair
        out): every shape pair whose bound is below 0 is computed, then the rest in increasing bound until
        the bound exceeds the smallest distance found. The result equals the brute force over every pair
        and row in every contact and in the closest approach (tests/test_design_collision.py), for a
        fraction of coal's calls.
        """
        model, ix = self.ctx.model, self.ctx.ix
        shape_pairs = self._shape_pairs
        npairs = len(shape_pairs)
        moving = np.zeros(len(self.link_pairs), dtype=bool)
        moving[self.moving_pairs(q)] = True
        geom_moving = moving[self.owner]
        configs = [ix.to_pin(q[i], base[i]) for i in rows]
        b = self._shapes.bounds
        centre, ends = self._motion_world(q[rows], base[rows])
        bounds = b.spheres(centre, shape_pairs)
        bounds[1:, ~geom_moving] = np.inf  # a fixed pair: measured once
        flat_bounds = bounds.reshape(-1)
        tightened = np.zeros(flat_bounds.shape, dtype=bool)

        def tighten(below: float) -> None:
            """The capsules' bound too, on every sample and pair whose spheres' bound is below ``below``."""
            idx = np.flatnonzero((flat_bounds < below) & ~tightened)
            r, k = np.divmod(idx, npairs)
            flat_bounds[idx] = np.maximum(flat_bounds[idx], b.capsules(ends, (r, shape_pairs[k])))
            tightened[idx] = True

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

        tighten(0.0)  # the pairs that may be in contact
        first = int(np.argmin(flat_bounds))
        best = measure(first) if np.isfinite(flat_bounds[first]) else np.inf
        tighten(best)  # and those that may be closer than it (the rest are pruned by their spheres)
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


class _Bounds:
    """Two bounding volumes per collision shape, in its joint's frame: a sphere (centre, radius) and a
    capsule (a segment and a radius) holding the shape, and the lower bound they give on each shape
    pair's signed distance: the larger of ``|c1 - c2| - R1 - R2`` and ``segdist(s1, s2) - r1 - r2``,
    less ``BOUND_SLACK_M``.

    Both are below the distance of the shapes inside (a positive distance is at least that of the
    volumes), and below minus the overlap's depth (a translation separating the volumes separates the
    shapes; two capsules are separated by moving one ``r1 + r2 - segdist`` along the segments' common
    normal): coal's signed distance is never below them (tests/test_design_collision.py). The capsule
    is what makes the bound tight on the long limbs (a cylinder's capsule is the cylinder with its two
    caps; its sphere reaches far past its sides)."""

    def __init__(self, geom: Any) -> None:
        objs = geom.geometryObjects
        self.joint = np.array([int(g.parentJoint) for g in objs], dtype=np.int64)
        centres, radii, ends, seg_r = [], [], [], []
        for g in objs:
            shape = g.geometry
            shape.computeLocalAABB()
            rot, pos = np.asarray(g.placement.rotation), np.asarray(g.placement.translation)
            local = np.asarray(shape.aabb_center, dtype=float)
            radius = _primitive_radius(shape)
            if radius is None:  # a mesh or convex: the sphere around its local AABB
                radius = float(shape.aabb_radius)
            centres.append(rot @ local + pos)
            radii.append(radius)
            half_axis, r = _capsule(shape)
            ends.append(np.stack([rot @ (local - half_axis) + pos, rot @ (local + half_axis) + pos]))
            seg_r.append(r)
        self.centre = np.array(centres).reshape(-1, 3)
        self.radius = np.array(radii)
        self.ends = np.array(ends).reshape(-1, 2, 3)
        self.seg_radius = np.array(seg_r)
        self.joints = np.unique(self.joint)
        self.joint_ids = [int(j) for j in self.joints]
        self.slot = np.searchsorted(self.joints, self.joint)
        self.first = np.array([int(cp.first) for cp in geom.collisionPairs], dtype=np.int64)
        self.second = np.array([int(cp.second) for cp in geom.collisionPairs], dtype=np.int64)
        self.reach = self.radius[self.first] + self.radius[self.second] + BOUND_SLACK_M
        self.seg_reach = self.seg_radius[self.first] + self.seg_radius[self.second] + BOUND_SLACK_M

    def placed(self, data: Any) -> tuple[np.ndarray, np.ndarray]:
        """(sphere centres (nshapes, 3), segment ends (nshapes, 2, 3)) in the world at the joint placements
        of ``data``."""
        m = np.array([data.oMi[j].homogeneous for j in self.joint_ids])[self.slot]
        return self.world(m[None, :, :3, :3], m[None, :, :3, 3])

    def world(self, rot: np.ndarray, pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Sphere centres (..., nshapes, 3) and segment ends (..., nshapes, 2, 3) in the world for the shapes'
        joints at ``rot`` (..., nshapes, 3, 3), ``pos`` (..., nshapes, 3)."""
        centre = np.einsum("...sij,sj->...si", rot, self.centre) + pos
        ends = np.einsum("...sij,skj->...ski", rot, self.ends) + pos[..., None, :]
        return centre, ends

    def spheres(self, centre: np.ndarray, pairs: np.ndarray) -> np.ndarray:
        """The spheres' bound of the shape pairs ``pairs`` (centres (..., nshapes, 3) -> (..., len(pairs)))."""
        return (
            np.linalg.norm(centre[..., self.first[pairs], :] - centre[..., self.second[pairs], :], axis=-1)
            - self.reach[pairs]
        )

    def capsules(self, ends: np.ndarray, pairs: np.ndarray | tuple[np.ndarray, np.ndarray]) -> np.ndarray:
        """The capsules' bound of the shape pairs ``pairs`` (ends (nshapes, 2, 3) -> (len(pairs),)); ``ends``
        may be (n, nshapes, 2, 3) with ``pairs`` a tuple (rows, pairs) of index arrays."""
        if isinstance(pairs, tuple):
            rows, k = pairs
            a, b = ends[rows, self.first[k]], ends[rows, self.second[k]]
        else:
            k = pairs
            a, b = ends[self.first[k]], ends[self.second[k]]
        return segment_distance(a[..., 0, :], a[..., 1, :], b[..., 0, :], b[..., 1, :]) - self.seg_reach[k]

    def lower_bounds(self, data: Any, pairs: np.ndarray | None = None, upto: float = np.inf) -> np.ndarray:
        """(npairs,) lower bound of each shape pair's signed distance at the joint placements of ``data``
        (``pairs``: only those shape pairs): the larger of the spheres' and the capsules' bounds where the
        spheres' is below ``upto`` (the capsules cost more; a bound at ``upto`` or above is left as it is)."""
        pairs = np.arange(len(self.first)) if pairs is None else pairs
        centre, ends = self.placed(data)
        out = self.spheres(centre[0], pairs)
        tight = np.flatnonzero(out < upto)
        out[tight] = np.maximum(out[tight], self.capsules(ends[0], pairs[tight]))
        return out


CLEAR_BLOCK = 64
"""Postures whose bounds :meth:`SelfCollision.first_clear` computes together."""
BOUND_SLACK_M = 1e-5
"""Taken off the bounds: coal's GJK stops within its tolerance (1e-6 m) of the exact distance."""


def _capsule(shape: Any) -> tuple[np.ndarray, float]:
    """(half the segment (3,) in the shape's frame, radius) of a capsule about the shape's AABB centre
    holding it: along a cylinder's or capsule's axis, a box's (or a mesh's AABB's) longest side."""
    kind = type(shape).__name__
    if kind == "Sphere":
        return np.zeros(3), float(shape.radius)
    if kind in ("Cylinder", "Capsule"):
        return np.array([0.0, 0.0, float(shape.halfLength)]), float(shape.radius)
    if kind == "Box":
        half = np.asarray(shape.halfSide, dtype=float)
    else:
        box = shape.aabb_local
        half = (np.asarray(box.max_, dtype=float) - np.asarray(box.min_, dtype=float)) / 2.0
    i = int(np.argmax(half))
    axis = np.zeros(3)
    axis[i] = half[i]
    return axis, float(np.linalg.norm(np.delete(half, i)))


def segment_distance(p1: np.ndarray, q1: np.ndarray, p2: np.ndarray, q2: np.ndarray) -> np.ndarray:
    """Distance between the segments [p1, q1] and [p2, q2] (arrays (..., 3); a segment may be a point):
    the closest points' parameters by Ericson's clamping (Real-Time Collision Detection, 5.1.9)."""
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a = np.einsum("...i,...i->...", d1, d1)
    e = np.einsum("...i,...i->...", d2, d2)
    f = np.einsum("...i,...i->...", d2, r)
    c = np.einsum("...i,...i->...", d1, r)
    b = np.einsum("...i,...i->...", d1, d2)
    tiny = 1e-18
    pa, pe = a > tiny, e > tiny
    sa, se = np.where(pa, a, 1.0), np.where(pe, e, 1.0)
    denom = a * e - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(
            denom > tiny * np.maximum(a * e, tiny),
            np.clip((b * f - c * e) / np.where(denom > 0, denom, 1.0), 0.0, 1.0),
            0.0,
        )
        t = (b * s + f) / se
        s = np.where(t < 0.0, np.clip(-c / sa, 0.0, 1.0), np.where(t > 1.0, np.clip((b - c) / sa, 0.0, 1.0), s))
        t = np.clip(t, 0.0, 1.0)
    # a point segment: the other's parameter alone
    s = np.where(pa, s, 0.0)
    t = np.where(pe, np.where(pa, t, np.clip(f / se, 0.0, 1.0)), 0.0)
    s = np.where(pa & ~pe, np.clip(-c / sa, 0.0, 1.0), s)
    gap = (p1 + d1 * s[..., None]) - (p2 + d2 * t[..., None])
    return np.linalg.norm(gap, axis=-1)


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
    d, closest = sc.near(q, base, clearance_m)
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
    return closest
