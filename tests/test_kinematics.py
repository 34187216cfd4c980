"""Tests of impactlog.kinematics against Pinocchio and finite differences."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from impactlog import kinematics
from impactlog.errors import ModelError
from impactlog.robot import load_robot


@pytest.fixture(scope="module")
def robot():
    """The shipped humanoid."""
    return load_robot()


def random_states(robot, n: int, seed: int = 0):
    """Random joints within limits and random base poses."""
    rng = np.random.default_rng(seed)
    q = rng.uniform(robot.lower, robot.upper, (n, robot.nj))
    base = np.c_[rng.normal(size=(n, 3)), rng.normal(size=(n, 4))]
    base[:, 3:] /= np.linalg.norm(base[:, 3:], axis=1, keepdims=True)
    return q, base


def test_frame_pose_matches_pinocchio(robot) -> None:
    """World poses of sensor, sole and tool frames equal Pinocchio's to 1e-12."""
    q, base = random_states(robot, 7)
    for frame in ("hammer_head", "rfsensor", "lsole", "gsensor", "LARM_LINK6", "HEAD_LINK1"):
        poses = kinematics.frame_pose(robot, frame, q, base)
        fid = robot.model.getFrameId(frame)
        for i in range(len(q)):
            pin.framesForwardKinematics(robot.model, robot.data, robot.configuration(q[i], base[i]))
            np.testing.assert_allclose(poses[i], robot.data.oMf[fid].homogeneous, atol=1e-12, err_msg=frame)


def test_one_sample_shape(robot) -> None:
    """A 1-D q gives a single (4, 4) pose."""
    pose = kinematics.frame_pose(robot, "rsole", robot.half_sitting())
    assert pose.shape == (4, 4)


def test_base_from_feet_keeps_sole(robot) -> None:
    """The feet-flat base keeps the chosen sole at its half-sitting pose for any joints."""
    q, _ = random_states(robot, 5, seed=1)
    home = kinematics.frame_pose(robot, "lsole", robot.half_sitting(), robot.half_sitting_base())
    for foot, ref in (("rsole", None), ("lsole", home)):
        base = kinematics.base_from_feet(robot, q, foot=foot)
        poses = kinematics.frame_pose(robot, foot, q, base)
        want = (
            ref
            if ref is not None
            else kinematics.frame_pose(robot, foot, robot.half_sitting(), robot.half_sitting_base())
        )
        for p in poses:
            np.testing.assert_allclose(p, want, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(base[:, 3:], axis=1), 1.0, atol=1e-12)


def smooth(robot, n: int = 100, rate_hz: float = 20000.0):
    """A smooth joint and base motion with exact derivatives."""
    t = np.arange(n) / rate_hz
    rng = np.random.default_rng(11)
    amp, freq, ph = rng.uniform(0.1, 0.5, robot.nj), rng.uniform(0.5, 3.0, robot.nj), rng.uniform(0, 6, robot.nj)
    arg = 2 * np.pi * freq * t[:, None] + ph
    q = robot.half_sitting() + amp * np.sin(arg)
    dq = amp * 2 * np.pi * freq * np.cos(arg)
    # base: translating and turning about a fixed tilted axis at a constant rate
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    rate = 1.7  # rad/s
    ang = rate * t
    base = np.c_[0.1 + 0.3 * t, -0.2 * t, 0.65 + 0.1 * t**2, np.sin(ang / 2)[:, None] * axis, np.cos(ang / 2)]
    twist = np.c_[np.full(n, 0.3), np.full(n, -0.2), 0.2 * t, np.tile(rate * axis, (n, 1))]
    return t, q, dq, base, twist


def test_frame_velocity_against_finite_differences(robot) -> None:
    """Hammer-head velocity equals the finite differences of its FK (to 1e-6 of about 2 m/s)."""
    t, q, dq, base, twist = smooth(robot)
    v = kinematics.frame_velocity(robot, "hammer_head", q, dq, base, twist)
    pose = kinematics.frame_pose(robot, "hammer_head", q, base)
    lin = np.gradient(pose[:, :3, 3], t, axis=0, edge_order=2)
    rd = np.gradient(pose[:, :3, :3], t, axis=0, edge_order=2)
    s = rd @ np.transpose(pose[:, :3, :3], (0, 2, 1))
    ang = 0.5 * np.stack([s[:, 2, 1] - s[:, 1, 2], s[:, 0, 2] - s[:, 2, 0], s[:, 1, 0] - s[:, 0, 1]], 1)
    np.testing.assert_allclose(v[2:-2, :3], lin[2:-2], atol=1e-6)  # O(h^2) of the differences
    np.testing.assert_allclose(v[2:-2, 3:], ang[2:-2], atol=2e-6)


def test_frame_velocity_matches_pinocchio(robot) -> None:
    """Frame velocities equal Pinocchio's LOCAL_WORLD_ALIGNED velocities for random states."""
    q, base = random_states(robot, 4, seed=9)
    rng = np.random.default_rng(9)
    dq, twist = rng.normal(size=(4, robot.nj)), rng.normal(size=(4, 6))
    v = kinematics.frame_velocity(robot, "lhsensor", q, dq, base, twist)
    fid = robot.model.getFrameId("lhsensor")
    for i in range(4):
        r = pin.XYZQUATToSE3(base[i]).rotation  # Pinocchio as the oracle
        vel = robot.velocity(dq[i], np.r_[r.T @ twist[i, :3], r.T @ twist[i, 3:]])
        pin.forwardKinematics(robot.model, robot.data, robot.configuration(q[i], base[i]), vel)
        want = pin.getFrameVelocity(robot.model, robot.data, fid, pin.LOCAL_WORLD_ALIGNED).vector
        np.testing.assert_allclose(v[i], want, atol=1e-12)


def test_jacobian_consistent_with_velocity(robot) -> None:
    """J @ [base twist, dq] is the frame velocity; the arm block matches Pinocchio's frame Jacobian."""
    q, base = random_states(robot, 3, seed=4)
    rng = np.random.default_rng(4)
    dq, twist = rng.normal(size=(3, robot.nj)), rng.normal(size=(3, 6))
    jac = kinematics.frame_jacobian(robot, "RARM_JOINT5", q, base)
    v = kinematics.frame_velocity(robot, "RARM_JOINT5", q, dq, base, twist)
    np.testing.assert_allclose(np.einsum("nij,nj->ni", jac, np.c_[twist, dq]), v, atol=1e-12)
    arm = robot.joint_index([f"RARM_JOINT{i}" for i in range(6)])
    fid = robot.model.getFrameId("RARM_JOINT5")
    for i in range(3):
        want = pin.computeFrameJacobian(
            robot.model, robot.data, robot.configuration(q[i], base[i]), fid, pin.LOCAL_WORLD_ALIGNED
        )
        np.testing.assert_allclose(jac[i][:, 6 + arm], want[:, robot._vidx[arm]], atol=1e-12)
    assert np.all(jac[:, :, 6 + robot.joint_index(["LLEG_JOINT3"])[0]] == 0.0)  # the left knee does not move it


def test_feet_flat_velocity_keeps_sole_still(robot) -> None:
    """With base=None the right sole does not move and the base twist matches its finite difference."""
    t, q, dq, _, _ = smooth(robot)
    v = kinematics.frame_velocity(robot, "rsole", q, dq)
    assert np.abs(v).max() < 1e-12
    base = kinematics.base_from_feet(robot, q)
    bt = kinematics.base_twist_from_feet(robot, q, dq, base)
    fd = kinematics.base_twist_from_poses(t, base)
    np.testing.assert_allclose(bt[2:-2], fd[2:-2], atol=1e-6)


def test_link_poses_all_links(robot) -> None:
    """link_poses returns every URDF link; each equals frame_pose of that link."""
    q, base = random_states(robot, 3, seed=6)
    poses = kinematics.link_poses(robot, q, base)
    assert set(poses) == set(robot.link_names)
    assert "HAMMER_LINK" in poses and "WAIST_LINK" in poses
    for name in ("WAIST_LINK", "RARM_LINK6", "hammer_head", "lsole"):
        np.testing.assert_allclose(poses[name], kinematics.frame_pose(robot, name, q, base), atol=1e-15)
    np.testing.assert_allclose(poses["WAIST_LINK"][:, :3, 3], base[:, :3], atol=1e-15)


def test_link_poses_subset_only_needed_chains(robot) -> None:
    """link_poses of a few frames (only their chains computed) equals the full pass and frame_pose."""
    q, base = random_states(robot, 5, seed=7)
    few = ["rsole", "lfsensor", "RARM_LINK6", "WAIST_LINK"]
    poses = kinematics.link_poses(robot, q, base, links=few)
    full = kinematics.link_poses(robot, q, base)
    assert set(poses) == set(few)
    for name in few:
        np.testing.assert_array_equal(poses[name], kinematics.frame_pose(robot, name, q, base))
        if name in full:
            np.testing.assert_array_equal(poses[name], full[name])


def test_chunking_gives_same_result(robot, monkeypatch) -> None:
    """Results do not depend on the chunk size."""
    q, base = random_states(robot, 50, seed=8)
    whole = kinematics.frame_pose(robot, "hammer_head", q, base)
    monkeypatch.setattr(kinematics, "CHUNK", 7)
    np.testing.assert_array_equal(kinematics.frame_pose(robot, "hammer_head", q, base), whole)


def test_kinematics_errors(robot) -> None:
    """Unknown frames and soles and wrong shapes give messages that list the valid choices."""
    q = robot.half_sitting()
    with pytest.raises(ModelError, match="unknown frame 'hamer_head' for robot tetsu; sensors/soles/tools: rfsensor"):
        kinematics.frame_pose(robot, "hamer_head", q)
    with pytest.raises(
        ModelError, match="unknown sole 'csole' for the feet-flat assumption; robot tetsu has: rsole, lsole"
    ):
        kinematics.base_from_feet(robot, q, foot="csole")
    with pytest.raises(ModelError, match=r"q: expected shape \(n, 30\) or \(30,\), found \(4, 29\)"):
        kinematics.frame_pose(robot, "rsole", np.zeros((4, 29)))
    with pytest.raises(ModelError, match="base has 2 samples but q has 3"):
        kinematics.frame_pose(robot, "rsole", np.zeros((3, 30)), np.zeros((2, 7)))


def test_frame_velocity_from_q_only(robot) -> None:
    """Velocity from q alone (differentiated, with and without a base signal) matches the exact one."""
    t, q, dq, base, twist = smooth(robot, n=200, rate_hz=2000.0)
    exact = kinematics.frame_velocity(robot, "hammer_head", q, dq, base, twist)
    numeric = kinematics.frame_velocity_from_q(robot, "hammer_head", t, q, base)
    assert np.abs(exact - numeric)[2:-2].max() < 1e-3 * np.abs(exact).max()
    flat = kinematics.frame_velocity_from_q(robot, "hammer_head", t, q, cutoff_hz=100.0)
    want = kinematics.frame_velocity(robot, "hammer_head", q, dq)
    assert np.abs(flat - want)[40:-40].max() < 1e-3 * np.abs(want).max()
