"""Tests of impactlog.dynamics: CoM, momentum, multibody and F/T ZMP, support polygon, margin."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial import ConvexHull

from impactlog import dynamics, kinematics
from impactlog.errors import ModelError
from impactlog.robot import load_robot
from impactlog.robot.trial_samples import trial_on_robot_clock


@pytest.fixture(scope="module")
def robot():
    """The shipped humanoid."""
    return load_robot()


def smooth_motion(robot, n: int = 400, rate_hz: float = 1000.0):
    """A smooth whole-body motion about half-sitting (sines of a few Hz) and its exact derivatives."""
    t = np.arange(n) / rate_hz
    rng = np.random.default_rng(7)
    amp = rng.uniform(0.05, 0.2, robot.nj)
    freq = rng.uniform(0.5, 2.0, robot.nj)
    ph = rng.uniform(0, 2 * np.pi, robot.nj)
    arg = 2 * np.pi * freq * t[:, None] + ph
    q = robot.half_sitting() + amp * np.sin(arg)
    dq = amp * 2 * np.pi * freq * np.cos(arg)
    ddq = -amp * (2 * np.pi * freq) ** 2 * np.sin(arg)
    return t, q, dq, ddq


def test_com_matches_pinocchio(robot) -> None:
    """CoM over random configurations equals pinocchio.centerOfMass to 1e-12."""
    rng = np.random.default_rng(0)
    q = rng.uniform(robot.lower, robot.upper, (6, robot.nj))
    base = np.c_[rng.normal(size=(6, 3)), rng.normal(size=(6, 4))]  # quaternions normalised by both
    c = dynamics.com(robot, q, base)
    for i in range(6):
        want = pin.centerOfMass(robot.model, robot.data, robot.configuration(q[i], base[i]))
        np.testing.assert_allclose(c[i], want, atol=1e-12)


def test_static_zmp_equals_gcom(robot) -> None:
    """In a static pose the multibody ZMP is the GCoM to 1e-9 m (feet-flat and explicit base)."""
    rng = np.random.default_rng(1)
    pose = robot.half_sitting() + rng.uniform(-0.2, 0.2, robot.nj)
    q = np.tile(pose, (30, 1))
    t = np.arange(30) * 0.002
    base = np.tile(kinematics.base_from_feet(robot, pose), (30, 1))
    for b in (None, base):
        z = dynamics.zmp_multibody(robot, t, q, b)
        g = dynamics.gcom(robot, q, b)
        np.testing.assert_allclose(z, g, atol=1e-9)
        assert np.all(g[:, 2] == 0.0)


def test_momentum_and_zmp_match_pinocchio(robot) -> None:
    """Momentum and its rate equal Pinocchio's centroidal dynamics for random states (1e-10)."""
    rng = np.random.default_rng(2)
    n = 5
    q = rng.uniform(robot.lower, robot.upper, (n, robot.nj))
    base = np.c_[rng.normal(size=(n, 3)), rng.normal(size=(n, 4))]
    base[:, 3:] /= np.linalg.norm(base[:, 3:], axis=1, keepdims=True)
    dq, ddq = rng.normal(size=(n, robot.nj)), rng.normal(size=(n, robot.nj))
    bt, ba = rng.normal(size=(n, 6)), rng.normal(size=(n, 6))
    h = dynamics.momentum(robot, q, dq, base, bt)
    c = dynamics.centroidal(robot, np.arange(n) * 1.0, q, base, dq=dq, ddq=ddq, base_twist=bt, base_acc=ba)
    for i in range(n):
        r = pin.XYZQUATToSE3(base[i]).rotation  # Pinocchio as the oracle
        vl = np.r_[r.T @ bt[i, :3], r.T @ bt[i, 3:]]
        al = np.r_[r.T @ ba[i, :3] - np.cross(vl[3:], vl[:3]), r.T @ ba[i, 3:]]
        qp, v, a = robot.configuration(q[i], base[i]), robot.velocity(dq[i], vl), robot.velocity(ddq[i], al)
        np.testing.assert_allclose(
            h[i], pin.computeCentroidalMomentum(robot.model, robot.data, qp, v).vector, atol=1e-10
        )
        pin.computeCentroidalMomentumTimeVariation(robot.model, robot.data, qp, v, a)
        np.testing.assert_allclose(robot.mass * c["ddcom"][i], robot.data.dhg.linear, atol=1e-10)
        np.testing.assert_allclose(c["dL"][i], robot.data.dhg.angular, atol=1e-10)


def test_momentum_against_finite_differences(robot) -> None:
    """Linear momentum is M times the finite-difference CoM velocity; feet-flat base twist is consistent."""
    t, q, dq, _ = smooth_motion(robot, n=200, rate_hz=20000.0)
    base = kinematics.base_from_feet(robot, q)
    c = dynamics.com(robot, q, base)
    h = dynamics.momentum(robot, q, dq)  # feet-flat: analytic base twist
    fd = np.gradient(c, t, axis=0, edge_order=2)
    np.testing.assert_allclose(h[5:-5, :3] / robot.mass, fd[5:-5], atol=1e-7)


def test_angular_momentum_finite_differences(robot) -> None:
    """The rate of the angular momentum about the CoM equals the finite difference of the momentum."""
    t, q, dq, ddq = smooth_motion(robot, n=200, rate_hz=20000.0)
    c = dynamics.centroidal(robot, t, q, dq=dq, ddq=ddq)
    fd = np.gradient(c["L"], t, axis=0, edge_order=2)
    np.testing.assert_allclose(c["dL"][5:-5], fd[5:-5], atol=1e-5 * np.abs(c["dL"]).max())
    fd_c = np.gradient(c["dcom"], t, axis=0, edge_order=2)
    np.testing.assert_allclose(c["ddcom"][5:-5], fd_c[5:-5], atol=1e-5 * np.abs(c["ddcom"]).max())


def test_zmp_from_q_only_close_to_exact(robot) -> None:
    """ZMP from q alone (numerical derivatives) is within 0.1 mm of the ZMP from exact dq, ddq."""
    t, q, dq, ddq = smooth_motion(robot, n=300)
    exact = dynamics.zmp_multibody(robot, t, q, dq=dq, ddq=ddq)
    numeric = dynamics.zmp_multibody(robot, t, q)
    assert np.abs(exact - numeric)[3:-3].max() < 1e-4
    filtered = dynamics.zmp_multibody(robot, t, q, cutoff_hz=50.0)
    assert np.abs(exact - filtered)[60:-60].max() < 5e-4  # away from the filter's edge transients
    assert np.abs(exact[:, :2] - dynamics.gcom(robot, q)[:, :2]).max() > 1e-3  # dynamics matter


def test_zmp_with_base_signal(robot) -> None:
    """ZMP with a given base trajectory (differentiated) matches the feet-flat ZMP it came from."""
    t, q, dq, ddq = smooth_motion(robot, n=300)
    base = kinematics.base_from_feet(robot, q)
    a = dynamics.zmp_multibody(robot, t, q, dq=dq, ddq=ddq)
    b = dynamics.zmp_multibody(robot, t, q, base, dq=dq, ddq=ddq)
    assert np.abs(a - b)[5:-5].max() < 1e-4


def test_zmp_falling_is_nan(robot) -> None:
    """A robot in free fall (base accelerating down at g) has no ZMP: NaN."""
    q = np.tile(robot.half_sitting(), (3, 1))
    base = np.tile(robot.half_sitting_base(), (3, 1))
    acc = np.zeros((3, 6))
    acc[:, 2] = -dynamics.GRAVITY
    z = dynamics.zmp_multibody(robot, np.arange(3.0), q, base, dq=np.zeros_like(q), ddq=np.zeros_like(q),
                               base_twist=np.zeros((3, 6)), base_acc=acc)  # fmt: skip
    assert np.all(np.isnan(z[:, :2]))


# --- F/T ZMP -------------------------------------------------------------------------------------
def standing(robot, n: int = 1):
    """Half-sitting q and base for n samples; the ankle sensor positions."""
    q = np.tile(robot.half_sitting(), (n, 1))
    base = np.tile(robot.half_sitting_base(), (n, 1))
    o_r = kinematics.frame_pose(robot, "rfsensor", q[0], base[0])[:3, 3]
    o_l = kinematics.frame_pose(robot, "lfsensor", q[0], base[0])[:3, 3]
    return q, base, o_r, o_l


def test_ft_zmp_one_foot(robot) -> None:
    """One foot: fz = 500 N, tx = 5, ty = -10 N m at the sensor 0.105 - 0.07 m above the floor."""
    q, base, o_r, _ = standing(robot)
    w = np.array([[20.0, -10.0, 500.0, 5.0, -10.0, 0.3]])
    z = dynamics.zmp_from_wrenches(robot, q, base, {"rfsensor": w})
    h = o_r[2]
    assert h == pytest.approx(0.035, abs=1e-12)
    want_x = o_r[0] - (-10.0 + h * 20.0) / 500.0
    want_y = o_r[1] + (5.0 - h * -10.0) / 500.0
    np.testing.assert_allclose(z[0], (want_x, want_y, 0.0), atol=1e-12)


def test_ft_zmp_two_feet(robot) -> None:
    """Two feet, pure vertical forces 300 N and 100 N under the sensors: ZMP at their weighted mean."""
    q, base, o_r, o_l = standing(robot)
    wr = np.array([[0.0, 0.0, 300.0, 0.0, 0.0, 0.0]])
    wl = np.array([[0.0, 0.0, 100.0, 0.0, 0.0, 0.0]])
    z = dynamics.zmp_from_wrenches(robot, q, base, {"rfsensor": wr, "lfsensor": wl})
    np.testing.assert_allclose(z[0, :2], 0.75 * o_r[:2] + 0.25 * o_l[:2], atol=1e-12)
    assert z[0, 1] == pytest.approx(-0.095 * 0.5, abs=1e-12)


def test_ft_zmp_foot_in_the_air(robot) -> None:
    """A foot below the contact threshold is ignored; no contact at all gives NaN."""
    q, base, o_r, _ = standing(robot, n=2)
    wr = np.array([[0.0, 0.0, 400.0, 0.0, -4.0, 0.0], [0.0, 0.0, 5.0, 0.0, 0.0, 0.0]])
    wl = np.array([[0.0, 0.0, 5.0, 1.0, 1.0, 0.0], [0.0, 0.0, -3.0, 0.0, 0.0, 0.0]])
    z = dynamics.zmp_from_wrenches(robot, q, base, {"rfsensor": wr, "lfsensor": wl})
    np.testing.assert_allclose(z[0], (o_r[0] + 4.0 / 400.0, o_r[1], 0.0), atol=1e-12)
    assert np.all(np.isnan(z[1]))
    cops = dynamics.foot_cops(robot, q, base, {"rfsensor": wr, "lfsensor": wl})
    assert np.isnan(cops["lsole"][0, 0]) and cops["rsole/fz"][0] == pytest.approx(400.0)


def test_ft_zmp_tilted_sensor(robot) -> None:
    """A wrench expressed in a rotated sensor frame is rotated to the world: the standing base pitched
    by 90° turns a sensor-frame fx into a world fz."""
    q, base, o_r, _ = standing(robot)
    pose = kinematics.frame_pose(robot, "rfsensor", q, base)[0]
    f_world = np.array([0.0, 0.0, 500.0])
    w = np.r_[pose[:3, :3].T @ f_world, 0.0, 0.0, 0.0][None]
    z = dynamics.zmp_from_wrenches(robot, q, base, {"rfsensor": w})
    np.testing.assert_allclose(z[0, :2], o_r[:2], atol=1e-12)


def test_ft_zmp_errors(robot) -> None:
    """Wrong wrench shapes and missing foot sensors give clear messages."""
    q, base, _, _ = standing(robot, n=3)
    with pytest.raises(ModelError, match=r"wrench 'rfsensor': expected shape \(3, 6\).*found \(3, 5\)"):
        dynamics.zmp_from_wrenches(robot, q, base, {"rfsensor": np.zeros((3, 5))})
    with pytest.raises(
        ModelError, match="no foot wrench among \\['rhsensor'\\]; expected at least one of: rfsensor, lfsensor"
    ):
        dynamics.zmp_from_wrenches(robot, q, base, {"rhsensor": np.zeros((3, 6))})


# --- support polygon and margin ------------------------------------------------------------------
SQUARE = np.array([[0.0, 0.0], [0.2, 0.0], [0.2, 0.1], [0.0, 0.1]])


@pytest.mark.parametrize(
    ("point", "want"),
    [
        ((0.1, 0.05), 0.05),  # centre: nearest edges 0.05 away
        ((0.05, 0.02), 0.02),  # inside, nearest the bottom edge
        ((0.2, 0.05), 0.0),  # on an edge
        ((0.0, 0.0), 0.0),  # on a corner
        ((0.25, 0.05), -0.05),  # outside, right
        ((0.23, 0.14), -0.05),  # outside a corner: 3-4-5 triangle
        ((0.1, -0.01), -0.01),
    ],
)
def test_margin_known_polygon(point, want) -> None:
    """Signed margin for points inside, on and outside a rectangle."""
    got = dynamics.zmp_margin(np.array([point]), SQUARE[::-1])  # given clockwise: hull fixes it
    assert got[0] == pytest.approx(want, abs=1e-12)


def test_margin_triangle_and_degenerate() -> None:
    """Triangle inside distance; a segment polygon gives minus the distance; NaN points stay NaN."""
    tri = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    m = dynamics.zmp_margin(np.array([[0.25, 0.25], [1.0, 1.0], [np.nan, 0.0]]), tri)
    assert m[0] == pytest.approx(0.25, abs=1e-12)
    assert m[1] == pytest.approx(-np.sqrt(0.5), abs=1e-12)
    assert np.isnan(m[2])
    seg = dynamics.zmp_margin(np.array([[0.5, 0.5], [0.5, 0.0]]), np.array([[0.0, 0.0], [1.0, 0.0]]))
    np.testing.assert_allclose(seg, (-0.5, 0.0), atol=1e-12)


def test_support_polygon_half_sitting(robot) -> None:
    """Two flat feet: the hull is the 4-corner rectangle spanning both soles; margin of the GCoM."""
    q = np.tile(robot.half_sitting(), (2, 1))
    poly = dynamics.support_polygon(robot, q)
    assert list(poly.counts) == [4, 4]
    hull = poly[0]
    x0 = kinematics.frame_pose(robot, "rsole", q[0])[0, 3]
    np.testing.assert_allclose(np.sort(np.unique(hull[:, 0].round(12))), [x0 - 0.12, x0 + 0.12], atol=1e-12)
    np.testing.assert_allclose(np.sort(np.unique(hull[:, 1].round(12))), [-0.095 - 0.068, 0.095 + 0.068], atol=1e-12)
    area = 0.5 * np.sum(hull[:, 0] * np.roll(hull[:, 1], -1) - np.roll(hull[:, 0], -1) * hull[:, 1])
    assert area == pytest.approx(0.24 * (2 * 0.163), abs=1e-12)  # positive: counter-clockwise
    g = dynamics.gcom(robot, q)
    m = dynamics.zmp_margin(g, poly)
    assert m[0] == pytest.approx(min(g[0, 0] - (x0 - 0.12), x0 + 0.12 - g[0, 0]), abs=1e-12)


def test_support_polygon_contact_by_force_and_height(robot) -> None:
    """With F/T the unloaded foot drops out; by height a lifted foot drops out."""
    q = np.tile(robot.half_sitting(), (2, 1))
    wr = np.tile([0.0, 0.0, 500.0, 0.0, 0.0, 0.0], (2, 1))
    wl = np.array([[0.0, 0.0, 300.0, 0, 0, 0], [0.0, 0.0, 2.0, 0, 0, 0]])
    poly = dynamics.support_polygon(robot, q, None, {"rfsensor": wr, "lfsensor": wl})
    assert list(poly.counts) == [4, 4]
    assert poly.contact["lsole"].tolist() == [True, False]
    assert np.all(poly[1][:, 1] < 0)  # only the right foot
    lifted = q.copy()
    j = robot.joint_index(["LLEG_JOINT2", "LLEG_JOINT3", "LLEG_JOINT4"])
    lifted[1, j] += np.radians([-20.0, 40.0, -20.0])  # knee up, foot kept parallel
    poly = dynamics.support_polygon(robot, lifted)
    assert poly.contact["lsole"].tolist() == [True, False]
    assert poly.counts[1] == 4 and np.all(poly[1][:, 1] < 0)


def test_given_poses_are_used(robot) -> None:
    """Poses passed in (one link_poses pass) are used as given: same results, a moved frame moves the CoP."""
    t, q, _, _ = smooth_motion(robot, n=50)
    base = kinematics.base_from_feet(robot, q)
    rng = np.random.default_rng(3)
    wr = {
        s: np.tile([5.0, -3.0, 300.0, 2.0, -1.0, 0.5], (50, 1)) + rng.normal(size=(50, 6))
        for s in ("rfsensor", "lfsensor")
    }
    frames = ["rsole", "lsole", "rfsensor", "lfsensor"]
    poses = kinematics.link_poses(robot, q, base, links=frames)
    np.testing.assert_array_equal(
        dynamics.zmp_from_wrenches(robot, q, base, wr, poses=poses), dynamics.zmp_from_wrenches(robot, q, base, wr)
    )
    a, b = dynamics.support_polygon(robot, q, base, wr, poses=poses), dynamics.support_polygon(robot, q, base, wr)
    np.testing.assert_array_equal(a.vertices, b.vertices)
    shifted = dict(poses, rfsensor=poses["rfsensor"].copy())
    shifted["rfsensor"][:, 1, 3] += 0.01  # the right sensor 1 cm to the left: its CoP follows
    cops = dynamics.foot_cops(robot, q, base, wr, poses=shifted)
    np.testing.assert_allclose(cops["rsole"][:, 1] - dynamics.foot_cops(robot, q, base, wr)["rsole"][:, 1], 0.01)
    with pytest.raises(ModelError, match=r"poses\['lsole'\]: expected shape \(50, 4, 4\) .* found \(3, 4, 4\)"):
        dynamics.support_polygon(robot, q, base, poses={"lsole": poses["lsole"][:3]})


def test_support_polygon_tilted_foot_edge(robot) -> None:
    """A left foot pitched toe-down by its ankle contributes only its two toe corners to the hull."""
    q = robot.half_sitting()[None].copy()
    q[0, robot.joint_index(["LLEG_JOINT4"])[0]] += np.radians(10.0)  # toe down, heel up
    base = kinematics.base_from_feet(robot, q, foot="rsole")
    poly = dynamics.support_polygon(robot, q, base, height_tol=0.002)
    world = kinematics.frame_pose(robot, "lsole", q, base)[0]
    corners = robot.soles["lsole"].corners @ world[:3, :3].T + world[:3, 3]
    touching = corners[:, 2] < 0.002
    assert touching.tolist() == [True, True, False, False]  # the two front corners
    right = kinematics.frame_pose(robot, "rsole", q, base)[0]
    pts = np.r_[(robot.soles["rsole"].corners @ right[:3, :3].T + right[:3, 3])[:, :2], corners[touching, :2]]
    want = ConvexHull(pts)
    hull = poly[0]
    area = 0.5 * np.sum(hull[:, 0] * np.roll(hull[:, 1], -1) - np.roll(hull[:, 0], -1) * hull[:, 1])
    assert area == pytest.approx(want.volume, abs=1e-12)
    assert len(hull) == len(want.vertices)


def test_convex_hulls_against_scipy() -> None:
    """Vectorised hulls of random 8-point sets (some points absent) equal scipy's ConvexHull."""
    rng = np.random.default_rng(5)
    pts = rng.normal(size=(300, 8, 2))
    pts[rng.random((300, 8)) < 0.2] = np.nan
    verts, counts = dynamics.convex_hulls(pts)
    for i in range(300):
        p = pts[i][np.isfinite(pts[i, :, 0])]
        if len(p) < 3:
            continue
        want = ConvexHull(p)
        hull = verts[i, : counts[i]]
        area = 0.5 * np.sum(hull[:, 0] * np.roll(hull[:, 1], -1) - np.roll(hull[:, 0], -1) * hull[:, 1])
        assert area == pytest.approx(want.volume, rel=1e-12), i
        assert counts[i] == len(want.vertices), i


def test_convex_hulls_repeated_point_sets() -> None:
    """Runs of repeated point sets (still feet) get exactly the hulls computed sample by sample."""
    rng = np.random.default_rng(6)
    distinct = rng.normal(size=(40, 8, 2))
    distinct[rng.random((40, 8)) < 0.2] = np.nan
    pts = np.repeat(distinct, rng.integers(1, 6, size=40), axis=0)
    verts, counts = dynamics.convex_hulls(pts)
    one_by_one = [dynamics.convex_hulls(pts[i : i + 1]) for i in range(len(pts))]
    np.testing.assert_array_equal(verts, np.concatenate([v for v, _ in one_by_one]))
    np.testing.assert_array_equal(counts, np.concatenate([c for _, c in one_by_one]))
    assert len(pts) > 80 and counts.min() >= 3


# --- whole trials --------------------------------------------------------------------------------
def test_trial_dynamics(robot) -> None:
    """Derived signals of a Trial: q by column name (other order, a missing joint), F/T ZMP, margins."""
    from impactlog import names
    from impactlog.store import Signal, Trial

    t, q, dq, _ = smooth_motion(robot, n=200)
    t_ns = (t * names.NS_PER_S).round().astype(np.int64)
    cols = list(robot.joint_names[::-1][:-1])  # reversed order, RLEG_JOINT0 missing
    order = robot.joint_index(cols)
    legs = [i for i, j in enumerate(robot.joint_names) if "LEG" in j]
    q[:, legs] = robot.half_sitting()[legs]  # feet planted: the contact rule's base is feet-flat on rsole
    dq[:, legs] = 0.0
    weight = robot.mass * dynamics.GRAVITY
    w = np.zeros((200, 6))
    w[:, 2] = weight / 2
    trial = Trial(
        {
            "q": Signal.canonical("q", t_ns, q[:, order], cols),
            "dq": Signal.canonical("dq", t_ns, dq[:, order], cols),
            "wrench/rfsensor": Signal.canonical("wrench/rfsensor", t_ns[::2], w[::2], names.WRENCH_COLUMNS),
            "wrench/lfsensor": Signal.canonical("wrench/lfsensor", t_ns, w, names.WRENCH_COLUMNS),
        }
    )
    inp = trial_on_robot_clock(robot, trial)
    np.testing.assert_array_equal(inp.q, q)
    np.testing.assert_array_equal(inp.dq, dq)
    assert inp.missing == ("RLEG_JOINT0",) and inp.base is None
    out = {s.name: s for s in dynamics.trial_dynamics(robot, trial)}
    assert set(out) == {
        f"derived/{k}" for k in ("com", "gcom", "zmp_multibody", "margin_multibody", "zmp_ft", "margin_ft")
    }
    np.testing.assert_allclose(out["derived/com"].values, dynamics.com(robot, q), atol=1e-15)
    want = dynamics.zmp_multibody(robot, t, q, dq=dq)
    np.testing.assert_allclose(out["derived/zmp_multibody"].values, want, atol=1e-12)
    ft = dynamics.zmp_from_wrenches(robot, q, None, {"rfsensor": w, "lfsensor": w})  # 100 Hz one resampled
    np.testing.assert_allclose(out["derived/zmp_ft"].values, ft, atol=1e-12)
    assert np.all(out["derived/margin_ft"].values > 0.05)
    assert out["derived/zmp_multibody"].attrs["method"] == "dq logged, feet-flat on rsole"
    trial2 = trial.with_signals(out.values())
    assert "derived/zmp_ft" in trial2


def test_no_soles_errors(tmp_path) -> None:
    """A robot without soles: CoM works; the feet-flat assumption and the support polygon say what is missing."""
    from impactlog.robot import RobotModel

    urdf = tmp_path / "m.urdf"
    inertia = '<inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>'
    urdf.write_text(
        f'<robot name="m"><link name="b"><inertial><mass value="1"/>{inertia}</inertial></link>'
        f'<link name="c"><inertial><origin xyz="0 0 0.5"/><mass value="1"/>{inertia}</inertial></link>'
        '<joint name="j" type="revolute"><parent link="b"/><child link="c"/><axis xyz="0 1 0"/>'
        '<limit lower="-1" upper="1" velocity="1" effort="1"/></joint></robot>'
    )
    robot = RobotModel(urdf)
    q, base = np.zeros((2, 1)), np.tile([0, 0, 1.0, 0, 0, 0, 1], (2, 1))
    np.testing.assert_allclose(dynamics.com(robot, q, base), [[0, 0, 1.25]] * 2, atol=1e-15)
    with pytest.raises(
        ModelError,
        match=r"the feet-flat base \(no base signal\) needs the robot.s soles, and robot m has none .*\[soles.rsole\]",
    ):
        dynamics.com(robot, q)
    with pytest.raises(
        ModelError, match=r"the support polygon \(ZMP margin\) needs the robot's soles, and robot m has none"
    ):
        dynamics.support_polygon(robot, q, base)
    with pytest.raises(ModelError, match=r"convex_hulls: expected \(n, P, 2\) points, found shape \(3, 2\)"):
        dynamics.convex_hulls(np.zeros((3, 2)))


def _margin_reference(p: np.ndarray, hull: np.ndarray) -> float:
    """Signed distance of one point to a convex polygon, the slow obvious way."""
    dists = []
    inside = True
    for a, b in zip(hull, np.roll(hull, -1, axis=0), strict=True):
        e = b - a
        side = e[0] * (p[1] - a[1]) - e[1] * (p[0] - a[0])
        inside &= side >= 0
        t = np.clip(np.dot(p - a, e) / np.dot(e, e), 0, 1)
        dists.append(np.linalg.norm(p - (a + t * e)))
    return min(dists) if inside else -min(dists)


def test_margin_random_polygons_against_reference() -> None:
    """Margins of random points to random convex hulls equal a per-point reference (1e-12)."""
    rng = np.random.default_rng(12)
    pts = rng.normal(size=(200, 8, 2))
    verts, counts = dynamics.convex_hulls(pts)
    poly = dynamics.SupportPolygon(verts, counts)
    query = rng.normal(scale=1.2, size=(200, 2))
    got = dynamics.zmp_margin(query, poly)
    want = [_margin_reference(query[i], poly[i]) for i in range(200)]
    np.testing.assert_allclose(got, want, atol=1e-12)
    assert (got > 0).sum() > 20 and (got < 0).sum() > 20  # both cases exercised
