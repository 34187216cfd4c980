"""impactlog.stream.motion: a robot copy's joints and base follow the one trial-on-a-clock rule."""

from __future__ import annotations

import numpy as np
import pytest
import rerun as rr

from impactlog import names
from impactlog.robot import load_robot
from impactlog.store import Signal, Trial
from impactlog.stream.context import StreamContext
from impactlog.stream.motion import motion_at, prepare_motion

DT_NS = 10_000_000  # 100 Hz


@pytest.fixture(scope="module")
def robot():
    return load_robot()


def _ctx(robot) -> StreamContext:
    return StreamContext(rr.RecordingStream("test_stream_motion"), robot, None, 1000)


def _trial(robot, *, drop: str | None = None, base_z: tuple[float, ...] | None = None) -> Trial:
    n = 6
    t = np.arange(n, dtype=np.int64) * DT_NS
    cols = [j for j in robot.joint_names if j != drop]
    q = np.tile(np.linspace(0.0, 0.5, n)[:, None], (1, len(cols)))
    sigs = [Signal.canonical(names.Q, t, q, cols)]
    if base_z is not None:
        tb = np.arange(len(base_z), dtype=np.int64) * DT_NS
        pose = np.zeros((len(base_z), 7))
        pose[:, 2], pose[:, 6] = base_z, 1.0
        sigs.append(Signal.canonical(names.BASE, tb, pose, names.POSE_COLUMNS))
    return Trial(sigs, role=names.ROLE_MEASURED, robot="tetsu")


def test_a_missing_joint_is_held_at_half_sitting(robot):
    """A joint the log does not have stands at its half-sitting angle (as in dynamics and the analysis)."""
    ctx = _ctx(robot)
    joint = robot.joint_names[3]
    full, scene = prepare_motion(ctx, _trial(robot, drop=joint), "measured")
    k = list(robot.joint_names).index(joint)
    assert np.all(full.q[:, k] == robot.half_sitting()[k]) and robot.half_sitting()[k] != 0.0
    assert not full.present[k] and sum(full.present) == robot.nj - 1
    assert any("held at half-sitting" in n and joint in n for n in ctx.notes)


def test_the_base_holds_its_last_pose_after_its_signal_ends(robot):
    """Base z 0.6 -> 0.8 over the first two samples gives 0.6, 0.8 and then 0.8 to the end (not 0.6 again)."""
    _, scene = prepare_motion(_ctx(robot), _trial(robot, base_z=(0.6, 0.8)), "measured", scene_rate_hz=None)
    assert scene.base[:, 2].tolist() == [0.6, 0.8, 0.8, 0.8, 0.8, 0.8]
    assert np.allclose(np.linalg.norm(scene.base[:, 3:], axis=1), 1.0)


def test_poses_between_samples_are_interpolated(robot):
    """On another clock (an F/T sensor, an event) the joints are linear between samples, ends held."""
    trial = _trial(robot, base_z=(0.6, 0.8, 0.8, 0.8, 0.8, 0.8))
    _, scene = prepare_motion(_ctx(robot), trial, "measured", scene_rate_hz=None)
    t = np.array([DT_NS // 2, 5 * DT_NS + DT_NS], dtype=np.int64)  # halfway between 0 and 1; after the end
    q, base = motion_at(robot, trial, scene, t)
    assert q[0, 0] == pytest.approx(0.05) and q[1, 0] == pytest.approx(0.5)
    assert base[0, 2] == pytest.approx(0.7) and base[1, 2] == pytest.approx(0.8)
