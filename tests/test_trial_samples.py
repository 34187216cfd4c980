"""The one 'trial on a robot clock' adapter: joints by name, missing joints, holding the last sample."""

from __future__ import annotations

import numpy as np
import pytest

from impactlog import names
from impactlog.analysis.trial_arrays import trial_arrays
from impactlog.errors import ModelError
from impactlog.robot import load_robot
from impactlog.robot.trial_samples import base_on_clock, joints_on_clock, trial_on_robot_clock
from impactlog.store import Signal, Trial

NS = names.NS_PER_S


@pytest.fixture(scope="module")
def robot():
    return load_robot()


def _base(t_s, z, yaw_rad) -> Signal:
    yaw = np.asarray(yaw_rad, dtype=float)
    v = np.c_[np.zeros((len(t_s), 2)), z, np.zeros((len(t_s), 2)), np.sin(yaw / 2), np.cos(yaw / 2)]
    return Signal.canonical(names.BASE, (np.asarray(t_s) * NS).astype(np.int64), v, names.POSE_COLUMNS)


def test_base_holds_its_last_sample_after_it_ends() -> None:
    """Base z 0.6 -> 0.8 over its first second gives 0.6, 0.8, 0.8 at 0, 1, 2 s (and 0.6 before it starts)."""
    trial = Trial({names.BASE: _base([0.0, 1.0], [0.6, 0.8], [0.0, 0.0])})
    t = np.array([-1.0, 0.0, 0.5, 1.0, 2.0]) * NS
    base = base_on_clock(trial, t.astype(np.int64))
    np.testing.assert_allclose(base[:, 2], [0.6, 0.6, 0.7, 0.8, 0.8], atol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(base[:, 3:], axis=1), 1.0, atol=1e-15)
    assert base_on_clock(Trial({}), t.astype(np.int64)) is None


def test_missing_joints_half_sitting_or_zero(robot) -> None:
    """Positions the signal lacks are half-sitting, velocities 0; given joints land in canonical order."""
    cols = ("RARM_JOINT3", "RLEG_JOINT2")
    t = np.array([0, 10, 20], dtype=np.int64)
    vals = np.array([[0.1, 0.2], [0.3, 0.4], [0.5, 0.6]])
    q = joints_on_clock(robot, Signal.canonical(names.Q, t, vals, cols), t)
    dq = joints_on_clock(robot, Signal.canonical(names.DQ, t, vals, cols), t)
    i = robot.joint_index(list(cols))
    others = np.setdiff1d(np.arange(robot.nj), i)
    np.testing.assert_array_equal(q[:, i], vals)
    np.testing.assert_array_equal(dq[:, i], vals)
    np.testing.assert_array_equal(q[:, others], np.tile(robot.half_sitting()[others], (3, 1)))
    np.testing.assert_array_equal(dq[:, others], 0.0)
    later = joints_on_clock(robot, Signal.canonical(names.Q, t, vals, cols), np.array([5, 30], dtype=np.int64))
    np.testing.assert_allclose(later[:, i], [[0.2, 0.3], [0.5, 0.6]], atol=1e-15)  # linear, then last held


def test_unknown_joint_is_a_model_error(robot) -> None:
    """A column that names no joint of the robot is a ModelError naming it."""
    sig = Signal.canonical(names.Q, np.array([0], dtype=np.int64), np.zeros((1, 1)), ("NOPE",))
    with pytest.raises(ModelError, match="NOPE"):
        joints_on_clock(robot, sig, sig.t_ns)


def test_trial_on_robot_clock_holds_base_and_wrenches(robot) -> None:
    """On the joints' clock, a base and a foot wrench that end early hold their last samples."""
    t = np.arange(0, 5) * NS // 2  # 0 .. 2 s
    q = Signal.canonical(names.Q, t, np.tile(robot.half_sitting(), (5, 1)), robot.joint_names)
    w = Signal.canonical(
        names.wrench("rfsensor"),
        t[:3],
        np.c_[np.zeros((3, 2)), [100.0, 200.0, 300.0], np.zeros((3, 3))],
        names.WRENCH_COLUMNS,
    )
    trial = Trial({names.Q: q, names.BASE: _base([0.0, 1.0], [0.6, 0.8], [0.0, 0.0]), w.name: w})
    s = trial_on_robot_clock(robot, trial)
    np.testing.assert_allclose(s.base[:, 2], [0.6, 0.7, 0.8, 0.8, 0.8], atol=1e-15)
    np.testing.assert_array_equal(s.wrenches["rfsensor"][:, 2], [100.0, 200.0, 300.0, 300.0, 300.0])
    assert s.missing == () and s.dq is None


def test_analysis_holds_the_last_base_pose(robot) -> None:
    """The analysis rotates the wrist force by the base pose held after the base ends, not by its first pose."""
    n = 201
    t = np.arange(n) * (NS // 100)  # 0 .. 2 s at 100 Hz
    q = Signal.canonical(names.Q, t, np.tile(robot.half_sitting(), (n, 1)), robot.joint_names)
    w = Signal.canonical(names.wrench("rhsensor"), t, np.tile([10.0, 0, 0, 0, 0, 0], (n, 1)), names.WRENCH_COLUMNS)
    base = _base([0.0, 1.0], [0.6, 0.6], [0.0, np.pi / 2])  # turns 90 deg about z, then ends
    arr = trial_arrays(Trial({names.Q: q, w.name: w, names.BASE: base}), robot=robot, sensor="rhsensor")
    assert arr.force_frame == "world"
    f = arr.force
    np.testing.assert_allclose(f[150], f[100], atol=1e-12)  # held: the pose at 1 s
    np.testing.assert_allclose(f[200], f[100], atol=1e-12)
    rz = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    np.testing.assert_allclose(f[100], rz @ f[0], atol=1e-9)  # a 90 deg turn of the same world force
