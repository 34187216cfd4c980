"""The designer's self-collision check with its bounding-sphere broad phase gives what the brute force
gives: every shape pair at every sample through coal (``pinocchio.computeDistances``, a second route
that skips nothing), on motions that touch and one that does not.

- the spheres' bound is below coal's signed distance for every shape pair, at random postures;
- ``check_motion``: the same contacts (links, start, end, depth) and the same closest approach;
- ``ik_rows``: one row for each shape pair that coal finds closer than the target, as before.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from impactlog.design import load_task
from impactlog.design.collision import SelfCollision, _runs
from impactlog.design.posture import TaskContext
from impactlog.robot import load_robot
from impactlog.simulate import self_collision_pairs

EXAMPLES = Path(__file__).parents[1] / "examples"


@pytest.fixture(scope="module")
def sc() -> SelfCollision:
    robot = load_robot("tetsu")
    return SelfCollision(TaskContext(load_task(EXAMPLES / "nailing.toml"), robot), self_collision_pairs(robot))


def _random_postures(sc: SelfCollision, n: int, seed: int) -> np.ndarray:
    """(n, nj) joint angles drawn uniformly within the model's limits (±2 rad where it has none)."""
    robot = sc.ctx.robot
    lo = np.nan_to_num(np.asarray(robot.lower, dtype=float), neginf=-2.0)
    hi = np.nan_to_num(np.asarray(robot.upper, dtype=float), posinf=2.0)
    return np.random.default_rng(seed).uniform(np.maximum(lo, -2.0), np.minimum(hi, 2.0), size=(n, len(lo)))


BASE = np.array([0.0, 0.0, 0.7, 0.0, 0.0, 0.0, 1.0])


def _brute(sc: SelfCollision, q: np.ndarray) -> np.ndarray:
    """(n, nlinkpairs) distance of every link pair at every row: coal on every shape pair."""
    out = np.full((len(q), len(sc.link_pairs)), np.inf)
    data, gdata = sc.ctx.model.createData(), pin.GeometryData(sc.geom)
    for i, qi in enumerate(q):
        pin.computeDistances(sc.ctx.model, data, sc.geom, gdata, sc.ctx.ix.to_pin(qi, BASE))
        d = np.array([r.min_distance for r in gdata.distanceResults])
        np.minimum.at(out[i], sc.owner, d)
    return out


def test_bound_is_below_coal_distance(sc: SelfCollision) -> None:
    """The capsule/sphere bound is below coal's signed distance of every shape pair at random postures
    (overlaps included), and tighter than the spheres' alone."""
    data, gdata = sc.ctx.model.createData(), pin.GeometryData(sc.geom)
    b = sc._shapes.bounds
    overlaps = tighter = 0
    for qi in _random_postures(sc, 25, seed=1):
        qp = sc.ctx.ix.to_pin(qi, BASE)
        pin.computeDistances(sc.ctx.model, data, sc.geom, gdata, qp)
        exact = np.array([r.min_distance for r in gdata.distanceResults])
        bound = b.lower_bounds(data)
        assert np.all(bound <= exact), float(np.max(bound - exact))
        overlaps += int(np.sum(exact < 0))
        m = np.array([data.oMi[int(j)].homogeneous for j in b.joint])
        spheres = np.linalg.norm(
            (np.einsum("gij,gj->gi", m[:, :3, :3], b.centre) + m[:, :3, 3])[b.first]
            - (np.einsum("gij,gj->gi", m[:, :3, :3], b.centre) + m[:, :3, 3])[b.second],
            axis=1,
        ) - (b.radius[b.first] + b.radius[b.second])
        tighter += int(np.sum((spheres < 0) & (bound >= 0)))  # the spheres overlap, the capsules do not
    assert overlaps > 0  # random postures do overlap: the bound is checked for overlaps too
    assert tighter > 100


def test_segment_distance_against_a_dense_search() -> None:
    """Segment to segment distance (points, parallel and crossing segments included) equals the minimum
    over a fine sampling of both segments, within its spacing (and is never above it)."""
    from impactlog.design.collision import segment_distance

    rng = np.random.default_rng(3)
    n = 600
    p1, q1, p2, q2 = (rng.normal(size=(n, 3)) for _ in range(4))
    q1[:100] = p1[:100]  # a point and a segment
    q2[100:200] = p2[100:200]
    q1[200:250], q2[200:250] = p1[200:250], p2[200:250]  # two points
    q2[250:350] = p2[250:350] + (q1[250:350] - p1[250:350]) * rng.uniform(-2, 2, (100, 1))  # parallel
    d = segment_distance(p1, q1, p2, q2)
    s = np.linspace(0.0, 1.0, 401)
    for i in range(n):
        a = p1[i] + np.outer(s, q1[i] - p1[i])
        c = p2[i] + np.outer(s, q2[i] - p2[i])
        dense = float(np.sqrt(((a[:, None] - c[None]) ** 2).sum(-1)).min())
        spacing = (np.linalg.norm(q1[i] - p1[i]) + np.linalg.norm(q2[i] - p2[i])) / 400
        assert dense - spacing <= d[i] <= dense + 1e-12


def test_motion_bounds_equal_the_posture_bounds(sc: SelfCollision) -> None:
    """The bounds of a whole motion (joints placed by kinematics.motion for all samples at once) are those
    of each posture placed by Pinocchio."""
    q = _random_postures(sc, 7, seed=8)
    base = np.tile(BASE, (len(q), 1))
    base[:, 0] = np.linspace(-0.2, 0.3, len(q))
    got = sc._motion_bounds(q, base)
    for i in range(len(q)):
        pin.forwardKinematics(sc.ctx.model, sc.data, sc.ctx.ix.to_pin(q[i], base[i]))
        np.testing.assert_allclose(got[i], sc._shapes.bounds.lower_bounds(sc.data), rtol=0, atol=1e-12)


def test_near_closest_and_clear_equal_the_brute_force(sc: SelfCollision) -> None:
    """The branch and bound queries of one posture give what coal on every shape pair gives."""
    arm = sc.moved_by(["RARM_JOINT0", "RARM_JOINT1", "RARM_JOINT2", "RARM_JOINT3"])
    for check in (sc, arm):
        for qi in _random_postures(sc, 12, seed=9):
            full = check.distances(qi, BASE)
            k = int(np.argmin(full))
            near = check.closest(qi, BASE)
            assert near.distance_m == pytest.approx(float(full[k]), abs=1e-6)
            assert check.distances(qi, BASE)[check.link_pairs.index((near.link_a, near.link_b))] == pytest.approx(
                near.distance_m, abs=1e-6
            )
            for upto in (-0.01, 0.0, 0.02, 0.1):
                d, c = check.near(qi, BASE, upto)
                want = np.where(full < upto, full, np.inf)
                assert np.array_equal(np.isfinite(d), np.isfinite(want))
                np.testing.assert_allclose(d[np.isfinite(d)], want[np.isfinite(want)], rtol=0, atol=1e-6)
                assert c.distance_m == pytest.approx(near.distance_m, abs=1e-6)
                assert check.clear(qi, BASE, upto) == bool(full.min() >= upto)


def _motion(sc: SelfCollision, goal: np.ndarray, n: int = 120) -> np.ndarray:
    hs = np.asarray(sc.ctx.robot.half_sitting(), dtype=float)
    s = np.linspace(0.0, 1.0, n)[:, None]
    return hs + s * (goal - hs)


@pytest.mark.parametrize("seed", [3, 4, 5])
def test_check_motion_equals_the_brute_force(sc: SelfCollision, seed: int) -> None:
    """From half-sitting to a random posture (most of them put an arm through the body or the legs
    through each other): the contacts and the closest approach are those of every pair at every row."""
    q = _motion(sc, _random_postures(sc, 1, seed)[0])
    t = np.arange(len(q)) * 0.01
    hits, near = sc.check_motion(t, q, np.tile(BASE, (len(q), 1)))
    dist = _brute(sc, q)
    moving = set(sc.moving_pairs(q).tolist())
    dist[1:, [k for k in range(len(sc.link_pairs)) if k not in moving]] = np.inf  # fixed pairs: the first row
    expected = []
    for k, (a, b) in enumerate(sc.link_pairs):
        for lo, hi in _runs(dist[:, k] < 0):
            expected.append((f"{a} / {b}", t[lo], -float(np.min(dist[lo:hi, k]))))
    got = sorted((v.what, v.time_s, v.value) for v in hits)
    expected.sort()
    assert [g[:2] for g in got] == [e[:2] for e in expected] and len(expected) > 0
    # coal's GJK/EPA is warm-started from its last call on a pair: the same overlap agrees to its tolerance
    assert [g[2] for g in got] == pytest.approx([e[2] for e in expected], abs=1e-6)
    i, k = np.unravel_index(int(np.argmin(dist)), dist.shape)
    assert (near.link_a, near.link_b) == sc.link_pairs[int(k)]
    assert near.distance_m == pytest.approx(float(dist[i, k]), abs=1e-6)


def test_check_motion_of_a_motion_without_contact(sc: SelfCollision) -> None:
    """Half-sitting to a posture without contact: no violation, and the closest approach is exact."""
    rng = np.random.default_rng(7)
    hs = np.asarray(sc.ctx.robot.half_sitting(), dtype=float)
    for _ in range(200):  # a small random move of the arms that stays clear
        goal = hs + rng.normal(0.0, 0.15, size=hs.shape)
        q = _motion(sc, goal, 60)
        dist = _brute(sc, q)
        if np.all(dist > 0):
            break
    else:
        pytest.fail("no contact-free motion found")
    t = np.arange(len(q)) * 0.01
    hits, near = sc.check_motion(t, q, np.tile(BASE, (len(q), 1)))
    moving = set(sc.moving_pairs(q).tolist())
    dist[1:, [k for k in range(len(sc.link_pairs)) if k not in moving]] = np.inf
    assert hits == []
    assert near.distance_m == pytest.approx(float(np.min(dist)), abs=1e-6)


def test_ik_rows_one_per_pair_closer_than_the_target(sc: SelfCollision) -> None:
    model = sc.ctx.model
    data = model.createData()
    gdata = pin.GeometryData(sc.geom)
    cols = np.arange(model.nv)
    for qi in _random_postures(sc, 10, seed=11):
        qp = sc.ctx.ix.to_pin(qi, BASE)
        pin.forwardKinematics(model, data, qp)
        pin.computeJointJacobians(model, data, qp)
        rows, rhs = sc.ik_rows(data, cols, 0.02, 1.0)
        pin.computeDistances(model, model.createData(), sc.geom, gdata, qp)
        exact = np.array([r.min_distance for r in gdata.distanceResults])
        assert len(rows) == int(np.sum(exact < 0.02))
        assert sorted(float(b[0]) for b in rhs) == pytest.approx(sorted(0.02 - exact[exact < 0.02]), abs=1e-6)


def test_shape_tables_are_kept_per_robot_and_pair_list() -> None:
    """The shape tables (and the simulator's pair list) are built once per robot object and pair list:
    the same robot gets the same tables, another robot object or another pair list its own; a check built
    on kept tables answers as one built on fresh ones."""
    from impactlog.design.collision import _Shapes, shape_table
    from impactlog.robot import RobotModel

    robot = load_robot("tetsu")
    pairs = self_collision_pairs(robot)
    assert self_collision_pairs(robot) is pairs
    other = RobotModel(robot.urdf_path)  # the same robot, another object (load_robot keeps its robots)
    assert other is not robot and self_collision_pairs(other) is not pairs
    assert [p.label for p in self_collision_pairs(other)] == [p.label for p in pairs]
    table = shape_table(robot, pairs)
    assert shape_table(robot, list(pairs)) is table
    assert shape_table(other, pairs) is not table
    fewer = shape_table(robot, pairs[:10])
    assert fewer is not table and len(fewer.link_pairs) < len(table.link_pairs)
    task = load_task(EXAMPLES / "nailing.toml")
    kept = SelfCollision(TaskContext(task, robot), pairs)
    assert kept._shapes is table
    fresh = SelfCollision.__new__(SelfCollision)  # the same check on tables built now, not taken from the cache
    fresh.__init__(TaskContext(task, robot), (), _view=_fresh_view(robot, pairs))
    for qi in _random_postures(kept, 5, seed=21):
        np.testing.assert_array_equal(kept.distances(qi, BASE), fresh.distances(qi, BASE))
    q = _motion(kept, _random_postures(kept, 1, seed=4)[0], 40)
    t = np.arange(len(q)) * 0.01
    assert kept.check_motion(t, q, np.tile(BASE, (len(q), 1))) == fresh.check_motion(t, q, np.tile(BASE, (len(q), 1)))
    assert isinstance(table, _Shapes)


def _fresh_view(robot, pairs):
    from impactlog.design.collision import _Shapes, history_free

    shapes = _Shapes(robot, pairs)
    data, gdata = robot.model.createData(), history_free(pin.GeometryData(shapes.geom))
    return shapes, np.arange(len(shapes.link_pairs)), data, gdata


def test_a_check_answers_the_same_whatever_ran_before(sc: SelfCollision) -> None:
    """coal's queries are history-free (Pinocchio's default warm-starts each pair's query from its last
    answer, which moves an overlap's depth by up to 1e-5 m): the checks of one thread share their working
    data and a motion checked after other queries gives what a check on new working data gives, bit for
    bit (a design's answers do not depend on what was designed before it)."""

    robot = sc.ctx.robot
    q = _motion(sc, _random_postures(sc, 1, seed=5)[0], 60)
    t = np.arange(len(q)) * 0.01
    base = np.tile(BASE, (len(q), 1))
    fresh = SelfCollision(sc.ctx, (), _view=_fresh_view(robot, self_collision_pairs(robot)))
    expected = fresh.check_motion(t, q, base)
    used = SelfCollision(sc.ctx, self_collision_pairs(robot))
    arm = used.moved_by(["RARM_JOINT0", "RARM_JOINT3"])
    assert arm.gdata is used.gdata and 0 < len(arm.link_pairs) < len(used.link_pairs)
    for qi in _random_postures(sc, 8, seed=22):  # other queries on the shared working data first
        used.distances(qi, BASE)
        arm.closest(qi, BASE)
    assert used.check_motion(t, q, base) == expected
    # without history_free the same queries do depend on the history (what the setting is for)
    model, data = robot.model, robot.model.createData()
    last = _random_postures(sc, 1, seed=23)[0]
    answers = []
    for history in (0, 6):
        gdata = pin.GeometryData(used.geom)
        for qi in _random_postures(sc, history, seed=24):
            pin.computeDistances(model, data, used.geom, gdata, used.ctx.ix.to_pin(qi, BASE))
        pin.computeDistances(model, data, used.geom, gdata, used.ctx.ix.to_pin(last, BASE))
        answers.append(np.array([r.min_distance for r in gdata.distanceResults]))
    assert np.max(np.abs(answers[0] - answers[1])) > 1e-9


def test_first_clear_is_the_first_posture_the_brute_force_clears(sc: SelfCollision) -> None:
    """first_clear (bounds of a block of postures at once) picks the posture a loop over coal's distance
    of every shape pair picks: the first one at least the clearance from the body, or None."""
    rng = np.random.default_rng(12)
    hs = np.asarray(sc.ctx.robot.half_sitting(), dtype=float)
    qs = np.vstack([_random_postures(sc, 90, seed=13), hs + rng.normal(0.0, 0.05, size=(40, len(hs)))])
    for clearance in (0.0, 0.005, 0.0095):
        brute = [i for i, qi in enumerate(qs) if sc.distances(qi, BASE).min() >= clearance]
        assert brute and brute[0] > 0  # the first postures overlap: the search goes past them
        assert sc.first_clear(qs, BASE, clearance) == brute[0]
        assert sc.first_clear(qs[: brute[0]], BASE, clearance) is None
