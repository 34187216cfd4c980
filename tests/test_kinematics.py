"""Tests of impactlog.kinematics against Pinocchio and finite differences."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from impactlog import kinematics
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


def test_quaternion_round_trip() -> None:
    """rot_to_quat inverts quat_to_rot (up to sign, qw >= 0) including 180° turns."""
    rng = np.random.default_rng(3)
    quat = rng.normal(size=(200, 4))
    quat = np.r_[quat, [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]]]
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    back = kinematics.rot_to_quat(kinematics.quat_to_rot(quat))
    same = np.minimum(np.abs(back - quat).max(axis=1), np.abs(back + quat).max(axis=1))
    assert same.max() < 1e-12
