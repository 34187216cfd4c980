"""The compiled frame velocity of the analysis (``analysis.velocities.frame_velocities``: the tool's speed
for both filter directions in one pass over the samples) against Pinocchio and the NumPy kinematics.

Pinocchio is the oracle: on a free-flyer chain with every joint kind the loop branches on (aligned axes
of both signs, an oblique axis, a fixed rotation, a prismatic joint) with a moving base, and on the
shipped humanoid feet flat, where the base twist is Pinocchio's own solution of "the sole does not
move". The NumPy route (``kinematics.frame_velocity``, which runs without a C compiler) must give the
same velocities for each base mode, C- and Fortran-order joints.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from checks import every_joint_kind_chain

from impactlog import _contacts_c, kinematics
from impactlog.analysis import velocities
from impactlog.errors import ModelError
from impactlog.robot import load_robot


@pytest.fixture(scope="module")
def robot():
    return load_robot()


def _loops():
    loops = _contacts_c.kernel()
    if loops is None:
        pytest.skip("no working C compiler here")
    return loops


def test_velocity_loop_on_every_joint_kind_equals_pinocchio() -> None:
    """The loop with given base poses and twists (and with the base still) against Pinocchio's
    LOCAL_WORLD_ALIGNED frame velocity of a free-flyer model (its base velocity in the base frame)."""
    loops = _loops()
    model, chain = every_joint_kind_chain(free_flyer=True)
    data = model.createData()
    fid = model.getFrameId("tip")
    rng = np.random.default_rng(11)
    n = 300
    q = rng.uniform(-1.5, 1.5, size=(n, 6))
    base = np.c_[rng.normal(size=(n, 3)), rng.normal(size=(n, 4))]
    base[:, 3:] /= np.linalg.norm(base[:, 3:], axis=1, keepdims=True)
    dqs = [rng.normal(size=(n, 6)) for _ in range(2)]
    twists = [rng.normal(size=(n, 6)) for _ in range(2)]
    for tw in (twists, None):
        outs = [np.empty((n, 6)) for _ in dqs]
        loops.velocities(q, chain, None, base, dqs, tw, outs)
        for s in range(2):
            for i in range(0, n, 7):
                r = pin.XYZQUATToSE3(base[i]).rotation
                t = np.zeros(6) if tw is None else tw[s][i]
                v = np.r_[r.T @ t[:3], r.T @ t[3:], dqs[s][i]]  # Pinocchio's base velocity: base axes
                pin.forwardKinematics(model, data, np.r_[base[i], q[i]], v)
                want = pin.getFrameVelocity(model, data, fid, pin.LOCAL_WORLD_ALIGNED).vector
                np.testing.assert_allclose(outs[s][i], want, rtol=0, atol=1e-12)


def test_feet_flat_velocities_equal_pinocchio_with_the_sole_held_still(robot) -> None:
    """Feet flat on the shipped humanoid: the tool's world velocity equals Pinocchio's J_tool [nu; dq] where
    nu is the base velocity that Pinocchio's sole Jacobian says holds the sole still (J_sole [nu; dq] = 0),
    at the feet-flat base; the sole itself then does not move."""
    rng = np.random.default_rng(12)
    n = max(velocities.COMPILED_MIN, 300)
    q = robot.half_sitting() + rng.normal(scale=0.25, size=(n, robot.nj))
    q = np.clip(q, robot.lower, robot.upper)
    dqs = [rng.normal(size=(n, robot.nj)) for _ in range(2)]
    tool = next(iter(robot.tools.values())).frame
    _loops()
    got = velocities.frame_velocities(robot, tool, q, dqs, foot="lsole")
    base = kinematics.base_from_feet(robot, q, foot="lsole")
    sole = robot.soles["lsole"].frame
    still = velocities.frame_velocities(robot, sole, q, dqs, foot="lsole")
    assert max(np.abs(s).max() for s in still) < 1e-12
    m, d = robot.model, robot.data
    tid, sid = m.getFrameId(tool), m.getFrameId(sole)
    for i in range(0, n, 37):
        cfg = robot.configuration(q[i], base[i])
        jt = pin.computeFrameJacobian(m, d, cfg, tid, pin.LOCAL_WORLD_ALIGNED)
        js = pin.computeFrameJacobian(m, d, cfg, sid, pin.LOCAL_WORLD_ALIGNED)
        for s in range(2):
            v = robot.velocity(dqs[s][i], np.zeros(6))
            v[:6] = np.linalg.solve(js[:, :6], -js[:, 6:] @ v[6:])
            np.testing.assert_allclose(got[s][i], jt @ v, rtol=0, atol=1e-10)


def test_compiled_and_numpy_routes_agree(robot, monkeypatch: pytest.MonkeyPatch) -> None:
    """The C loop and ``kinematics.frame_velocity`` (the route without a compiler, ``IMPACTLOG_KERNELS=numba``)
    for each base mode, C- and Fortran-order joints, to rounding; below COMPILED_MIN the NumPy route."""
    _loops()
    rng = np.random.default_rng(13)
    n = velocities.COMPILED_MIN + 501
    q = robot.half_sitting() + 0.4 * np.sin(np.linspace(0.0, 30.0, n)[:, None] + rng.uniform(0, 6, robot.nj))
    base = np.c_[rng.normal(0, 0.1, (n, 3)), rng.normal(0, 1, (n, 4))]
    base[:, 3:] /= np.linalg.norm(base[:, 3:], axis=1, keepdims=True)
    dqs = [rng.normal(size=(n, robot.nj)) for _ in range(2)]
    twists = [rng.normal(size=(n, 6)) for _ in range(2)]
    frame = robot.sensors["rhsensor"].frame
    for b, tw in ((None, None), (base, None), (base, twists)):
        want = [
            kinematics.frame_velocity(robot, frame, q, dq, b, None if tw is None else tw[s], foot="rsole")
            for s, dq in enumerate(dqs)
        ]
        for qq in (q, np.asfortranarray(q)):
            got = velocities.frame_velocities(robot, frame, qq, dqs, b, tw)
            for g, w in zip(got, want, strict=True):
                np.testing.assert_allclose(g, w, rtol=0, atol=1e-12)
        monkeypatch.setenv("IMPACTLOG_KERNELS", "numba")
        assert velocities.compiled() is None
        for g, w in zip(velocities.frame_velocities(robot, frame, q, dqs, b, tw), want, strict=True):
            np.testing.assert_array_equal(g, w)  # the NumPy route is kinematics.frame_velocity itself
        monkeypatch.delenv("IMPACTLOG_KERNELS")


def test_frame_velocities_errors(robot) -> None:
    """Wrong shapes and an unknown sole are ModelErrors that say what was expected."""
    _loops()
    n = velocities.COMPILED_MIN
    q = np.tile(robot.half_sitting(), (n, 1))
    dq = np.zeros((n, robot.nj))
    tool = next(iter(robot.tools.values())).frame
    with pytest.raises(ModelError, match="sole"):
        velocities.frame_velocities(robot, tool, q, [dq], foot="nosole")
    with pytest.raises(ModelError, match="dq has 3 samples"):
        velocities.frame_velocities(robot, tool, q, [dq[:3]])
    with pytest.raises(ModelError, match="base"):
        velocities.frame_velocities(robot, tool, q, [dq], np.zeros((n, 5)))
    with pytest.raises(ValueError, match="base twists"):
        velocities.frame_velocities(robot, tool, q, [dq], np.tile([0, 0, 0, 0, 0, 0, 1.0], (n, 1)), [dq[:, :6]] * 2)


def test_lowpass_by_columns_in_blocks_is_one_lowpass(monkeypatch: pytest.MonkeyPatch) -> None:
    """``lowpass2_columns`` (block by block, the state carried) gives the bits of ``lowpass2`` of the
    gathered columns, forward and backward, with the C loop and with the NumPy route."""
    from impactlog.analysis import filters

    rng = np.random.default_rng(15)
    x = np.asfortranarray(rng.normal(size=(30_011, 30)).cumsum(axis=0))
    cols = np.array([3, 5, 12, 29])
    for kernels in ("auto", "numba"):
        monkeypatch.setenv("IMPACTLOG_KERNELS", kernels)
        for backward in (False, True):
            got = filters.lowpass2_columns(x, cols, 1000.0, 50.0, backward=backward, block=777)
            want = filters.lowpass2(np.ascontiguousarray(x[:, cols]), 1000.0, 50.0, backward=backward)
            assert got.flags.c_contiguous and got.shape == (len(x), len(cols))
            if kernels == "auto" and filters._c_sos2() is not None:
                assert got.view(np.int64).tolist() == want.view(np.int64).tolist()
            else:
                np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
