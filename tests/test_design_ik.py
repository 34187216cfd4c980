"""Tests of impactlog.design.ik: whole-body IK with the feet fixed (real Pinocchio, the shipped robot)."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from impactlog.design import ik
from impactlog.errors import DesignError
from impactlog.robot import load_robot


@pytest.fixture(scope="module")
def robot():
    """The shipped humanoid."""
    return load_robot()


def _feet(robot, q, base):
    """Targets that hold both soles where they are in posture (q, base)."""
    data = robot.model.createData()
    qp = robot.configuration(q, base)
    pin.framesForwardKinematics(robot.model, data, qp)
    out = []
    for name in ("rsole", "lsole"):
        m = data.oMf[robot.model.getFrameId(robot.soles[name].frame)]
        out.append(ik.FrameTarget(name, robot.soles[name].frame, m.translation.copy(), m.rotation.copy(), 100.0))
    return out


def _free(robot):
    return [n for n in robot.joint_names if n.startswith(("RLEG", "LLEG", "CHEST", "RARM")) and n != "RARM_JOINT6"]


def test_reaches_a_reachable_target(robot):
    """A hand pose taken from a known posture is reached to < 0.1 mm / 0.05 deg with the feet fixed."""
    hs, base = robot.half_sitting(), robot.half_sitting_base()
    q_true = hs.copy()
    for name, deg in {"RARM_JOINT0": -60.0, "RARM_JOINT1": -20.0, "RARM_JOINT3": -70.0, "RARM_JOINT5": 20.0,
                      "CHEST_JOINT1": 10.0}.items():  # fmt: skip
        q_true[robot.joint_names.index(name)] = math.radians(deg)
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.configuration(q_true, base))
    m = data.oMf[robot.model.getFrameId("RARM_JOINT5")]
    feet = _feet(robot, hs, base)
    hand = ik.FrameTarget("hand", "RARM_JOINT5", m.translation.copy(), m.rotation.copy())
    res = ik.solve_ik(robot, [*feet, hand], q_init=hs, base_init=base, free_joints=_free(robot), name="reach")
    assert res.converged
    assert res.max_position_error_m < 1e-4 and res.max_orientation_error_deg < 0.05
    pin.framesForwardKinematics(robot.model, data, robot.configuration(res.q, res.base))
    got = data.oMf[robot.model.getFrameId("RARM_JOINT5")]
    assert np.linalg.norm(got.translation - m.translation) < 1e-4
    for f in feet:  # the feet did not move
        assert np.linalg.norm(data.oMf[robot.model.getFrameId(f.frame)].translation - f.position) < 1e-6
    assert np.all(res.q >= robot.lower - 1e-12) and np.all(res.q <= robot.upper + 1e-12)


def test_com_target_is_met(robot):
    """With a CoM target the ground projection of the CoM ends within its tolerance."""
    hs, base = robot.half_sitting(), robot.half_sitting_base()
    feet = _feet(robot, hs, base)
    target = np.array([0.03, 0.0])
    res = ik.solve_ik(robot, feet, q_init=hs, base_init=base, free_joints=_free(robot), com_xy=target)
    com = [r for r in res.residuals if r.label == "com"][0]
    assert com.position_error_m < 1e-3
    assert abs(com.reached[0] - 0.03) < 1e-3


def test_unreachable_target_is_reported(robot):
    """A target 2 m away fails with the residual, the target and the joints at their limits."""
    hs, base = robot.half_sitting(), robot.half_sitting_base()
    feet = _feet(robot, hs, base)
    hand = ik.FrameTarget("hand", "RARM_JOINT5", np.array([2.0, -0.3, 1.0]))
    with pytest.raises(DesignError) as exc:
        ik.solve_ik(robot, [*feet, hand], q_init=hs, base_init=base, free_joints=_free(robot), name="far",
                    max_iterations=60)  # fmt: skip
    msg = str(exc.value)
    assert msg.startswith("IK failed for posture 'far' after 60 iterations (tolerance 0.0001 m, 0.05 deg): ")
    assert "target 'hand' (frame RARM_JOINT5) at position (2.0000, -0.3000, 1.0000) m: residual " in msg
    assert "joints at their limits: " in msg and "deg" in msg.split("joints at their limits: ")[1]
    assert "out of reach" in msg
    res = ik.solve_ik(robot, [*feet, hand], q_init=hs, base_init=base, free_joints=_free(robot),
                      max_iterations=60, raise_on_failure=False)  # fmt: skip
    assert not res.converged and res.max_position_error_m > 0.5
    assert res.limiting_joints  # the arm is stretched against its limits
    assert np.all(res.q >= robot.lower - 1e-12) and np.all(res.q <= robot.upper + 1e-12)


def test_bounds_override_limits(robot):
    """Per-joint bounds narrow the limits for one solve (used for the feasible bands)."""
    hs, base = robot.half_sitting(), robot.half_sitting_base()
    feet = _feet(robot, hs, base)
    hand = ik.FrameTarget("hand", "RARM_JOINT5", np.array([0.35, -0.25, 1.2]))
    lo, hi = math.radians(-40.0), math.radians(-30.0)
    res = ik.solve_ik(robot, [*feet, hand], q_init=hs, base_init=base, free_joints=_free(robot),
                      bounds={"RARM_JOINT0": (lo, hi)}, raise_on_failure=False)  # fmt: skip
    j = robot.joint_names.index("RARM_JOINT0")
    assert lo - 1e-12 <= res.q[j] <= hi + 1e-12


def test_unknown_frame_and_joint(robot):
    """Unknown frames and joints are reported with the valid choices."""
    from impactlog.errors import ModelError

    hs, base = robot.half_sitting(), robot.half_sitting_base()
    with pytest.raises(ModelError, match=r"unknown frame 'nope'; the model has \d+ frames, e\.g\. universe"):
        ik.solve_ik(robot, [ik.FrameTarget("x", "nope", np.zeros(3))], q_init=hs, base_init=base, free_joints=[])
    with pytest.raises(ModelError, match=r"unknown joint 'ELBOW'; the model has: RLEG_JOINT0, "):
        ik.solve_ik(robot, [], q_init=hs, base_init=base, free_joints=["ELBOW"])
    with pytest.raises(DesignError, match=r"joint RARM_JOINT3 = 10 deg is outside its limits \[-137\.0, 2\.0\] deg"):
        ik.locked_values(robot, hs, {"RARM_JOINT3": 10.0})
