"""Tests of the designer's torque check (inverse dynamics), the impact velocity step report and the report
of what the designer changed from the task (issue 19, items 3 and 4)."""

from __future__ import annotations

import dataclasses as dc
import functools
import json
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from impactlog import kinematics, names
from impactlog.design import design as _design
from impactlog.design import load_task
from impactlog.design.checks import base_velocity_acceleration, joint_torques
from impactlog.design.posture import TaskContext
from impactlog.design.task import task_robot
from impactlog.simulate import self_collision_pairs

design = functools.partial(_design, collision_pairs=self_collision_pairs)

EXAMPLES = Path(__file__).parents[1] / "examples"


def _fast(task, **checks):
    return dc.replace(task, checks=dc.replace(task.checks, self_collision=False, **checks))


@pytest.fixture(scope="module")
def nailing():
    task = _fast(load_task(EXAMPLES / "nailing.toml"))
    return design(task)


def _motion(d):
    tr = d.trial
    return (
        tr[names.Q].t_s,
        tr[names.Q].values,
        tr[names.DQ].values,
        tr[names.DDQ].values,
        tr[names.BASE].values,
        int(round(d.impact_time_s * d.task.rate_hz)),
    )


def test_base_twist_of_a_constant_body_twist():
    """Poses M(t) = M0 exp(t xi): the body twist is xi at every sample and its derivative zero."""
    xi = np.array([0.2, -0.1, 0.05, 0.3, 0.1, -0.2])
    m0 = pin.SE3(pin.rpy.rpyToMatrix(0.1, 0.2, 0.3), np.array([0.1, 0.2, 0.7]))
    t = np.arange(50) * 0.005
    base = np.array([pin.SE3ToXYZQUAT(m0 * pin.exp6(pin.Motion(ti * xi))) for ti in t])
    v, a = base_velocity_acceleration(t, base, split=20)
    np.testing.assert_allclose(v, np.tile(xi, (len(t), 1)), atol=1e-9)
    np.testing.assert_allclose(a, 0.0, atol=1e-6)


def _inverse_dynamics(d):
    """The designer's context, Pinocchio's model and data, the motion ``_motion(d)``, its joint torques and
    floor wrench (``joint_torques``) and the base velocity and acceleration they used."""
    robot = task_robot(d.task)
    ctx = TaskContext(d.task, robot)
    t, q, dq, ddq, base, i_imp = _motion(d)
    torques = joint_torques(ctx, t, q, dq, ddq, base, split=i_imp)
    base_rates = base_velocity_acceleration(t, base, i_imp)
    return ctx, robot.model, robot.model.createData(), (t, q, dq, ddq, base, i_imp), torques, base_rates


def _pin_state(ctx, nv, i, motion, base_rates):
    """Sample ``i`` of ``motion`` (q, dq, ddq, base) and of the base rates (v, a) as Pinocchio's q, v, v̇."""
    q, dq, ddq, base = motion
    vb, ab = base_rates
    v = np.zeros(nv)
    a = np.zeros(nv)
    v[:6], a[:6] = vb[i], ab[i]
    v[ctx.ix.iv], a[ctx.ix.iv] = dq[i], ddq[i]
    return ctx.ix.to_pin(q[i], base[i]), v, a


def test_torques_equal_mass_matrix_times_acceleration_plus_bias(nailing):
    """Away from the legs (no contact term) the torques are M(q) v̇ + h(q, v) from pin.crba / pin.nle; with
    the legs, τ = M v̇ + h - J_c^T f with sole wrenches f that carry the whole base row; at rest the floor
    carries the robot's weight."""
    ctx, model, data, (t, q, dq, ddq, base, i_imp), (tau, wrench), (vb, ab) = _inverse_dynamics(nailing)
    legs = [j for j, n in enumerate(ctx.names) if "LEG" in n]
    upper = [j for j, n in enumerate(ctx.names) if "LEG" not in n]
    checked_moving = 0
    for i in (0, i_imp - 40, i_imp - 5, i_imp, i_imp + 30, len(t) - 1):
        qp, v, a = _pin_state(ctx, model.nv, i, (q, dq, ddq, base), (vb, ab))
        mass = pin.crba(model, data, qp)
        mass = np.triu(mass) + np.triu(mass, 1).T
        full = mass @ a + pin.nle(model, data, qp, v)
        np.testing.assert_allclose(tau[i, upper], full[ctx.ix.iv[upper]], atol=1e-8)
        np.testing.assert_allclose(wrench[i], full[:6], atol=1e-8)
        # the legs: the floor's share must reproduce the base row (Newton-Euler of the whole robot)
        pin.computeJointJacobians(model, data, qp)
        pin.updateFramePlacements(model, data)
        jc = np.vstack([pin.getFrameJacobian(model, data, model.getFrameId(f.frame), pin.LOCAL) for f in ctx.feet])
        f = np.linalg.lstsq(jc[:, ctx.ix.iv[legs]].T, (full[ctx.ix.iv] - tau[i])[legs], rcond=None)[0]
        np.testing.assert_allclose(jc[:, :6].T @ f, full[:6], atol=1e-6)
        checked_moving += int(np.abs(dq[i]).max() > 0.5)
    assert checked_moving >= 2
    # at rest (first sample) the floor wrench is the weight, vertical in the world
    rot = pin.XYZQUATToSE3(base[0]).rotation
    total_mass = sum(inr.mass for inr in model.inertias)
    np.testing.assert_allclose(rot @ wrench[0, :3], [0, 0, total_mass * 9.81], atol=total_mass * 0.02)


def test_floor_split_is_the_least_norm_pair_of_sole_wrenches(nailing):
    """The batched split (one 6x6 solve per sample, all samples at once) is SVD least squares' least-norm
    solution of J_cb^T f = tau_base, sample by sample (numpy.linalg.lstsq, what it replaced)."""
    ctx, model, data, (t, q, dq, ddq, base, i_imp), (tau, wrench), (vb, ab) = _inverse_dynamics(nailing)
    for i in range(0, len(t), 37):
        qp, v, a = _pin_state(ctx, model.nv, i, (q, dq, ddq, base), (vb, ab))
        full = pin.rnea(model, data, qp, v, a)
        pin.computeJointJacobians(model, data, qp)
        pin.updateFramePlacements(model, data)
        jc = np.vstack([pin.getFrameJacobian(model, data, model.getFrameId(f.frame), pin.LOCAL) for f in ctx.feet])
        f = np.linalg.lstsq(jc[:, :6].T, full[:6], rcond=None)[0]
        np.testing.assert_allclose(tau[i], (full - jc.T @ f)[ctx.ix.iv], rtol=0, atol=1e-9)
        np.testing.assert_allclose(wrench[i], full[:6], rtol=0, atol=1e-12)


def test_torque_limit_violation_names_joint_time_value_limit(nailing, monkeypatch):
    """A torque limit below the shoulder's need is reported like the velocity limits: joint, first time,
    peak and limit, with the time where the independent M v̇ + h first exceeds it."""
    task = nailing.task
    robot = task_robot(task)
    j = robot.joint_names.index("RARM_JOINT0")
    peak = nailing.joints[j].peak_torque
    assert 1.0 < peak < nailing.joints[j].torque_limit
    eff = np.array(robot.effort_limit, dtype=float)
    eff[j] = 0.8 * peak
    monkeypatch.setattr(robot, "effort_limit", eff)
    d = design(task, robot=robot)
    bad = [v for v in d.violations if v.kind == "torque"]
    assert [v.what for v in bad] == ["RARM_JOINT0"]
    v = bad[0]
    assert v.limit == pytest.approx(0.8 * peak)
    assert v.value == pytest.approx(peak, rel=1e-9)
    assert "RARM_JOINT0" in v.message and "N m" in v.message
    ctx = TaskContext(task, robot)
    t, q, dq, ddq, base, i_imp = _motion(d)
    tau, _ = joint_torques(ctx, t, q, dq, ddq, base, split=i_imp)
    first = int(np.flatnonzero(np.abs(tau[:, j]) > v.limit)[0])
    assert v.time_s == pytest.approx(t[first])
    assert json.dumps(d.summary(), allow_nan=False)


def test_velocity_step_at_impact_is_reported(nailing):
    """The step at tf is the difference of the designed dq around tf, for each impact joint, with the
    implied acceleration step × rate (RARM_JOINT3: about 3.04 rad/s to 0, about 608 rad/s^2)."""
    t, q, dq, ddq, base, i_imp = _motion(nailing)
    steps = {s.joint: s for s in nailing.velocity_steps}
    cols = list(nailing.trial[names.DQ].columns)
    assert set(steps) <= set(nailing.impact_joints) and "RARM_JOINT3" in steps
    for n, s in steps.items():
        j = cols.index(n)
        assert s.before == pytest.approx(dq[i_imp, j], abs=1e-12)
        # the first swing-back sample starts from rest with zero acceleration: within a few mrad/s of 0
        assert s.step == pytest.approx(dq[i_imp + 1, j] - dq[i_imp, j], abs=5e-3)
        assert s.implied_acceleration == pytest.approx(abs(s.step) * nailing.task.rate_hz)
        assert s.time_s == pytest.approx(nailing.impact_time_s)
    s3 = steps["RARM_JOINT3"]
    assert s3.before == pytest.approx(3.04, abs=0.01) and s3.after == 0.0
    assert s3.implied_acceleration == pytest.approx(608, abs=3)
    js = nailing.summary()["velocity_step_at_impact"]
    assert {e["joint"] for e in js} == set(steps)


def test_velocity_step_with_a_fraction_of_the_impact_velocity():
    """start_velocity = -0.5: the step is -1.5 q̇f for every impact joint; "impact": no step at all."""
    task = _fast(load_task(EXAMPLES / "nailing.toml"))
    d = design(dc.replace(task, swing_back=dc.replace(task.swing_back, start_velocity=-0.5, duration_s=1.2)))
    for s, dqf in zip(d.velocity_steps, [x for x in d.dq_impact if abs(x) > 1e-9], strict=True):
        assert s.step == pytest.approx(-1.5 * dqf, rel=1e-9)
    d2 = design(dc.replace(task, swing_back=dc.replace(task.swing_back, start_velocity="impact", duration_s=1.2)))
    assert d2.velocity_steps == ()


def test_report_says_how_the_start_was_moved(nailing, capsys, tmp_path):
    """The moved start: requested hand position (the task's), the used one (independent forward
    kinematics of the designed q at the impact start), the distance, why; in the console and --json."""
    (c,) = nailing.changes
    assert c["what"] == "start_moved" and c["posture"] == "raised"
    np.testing.assert_allclose(c["hand_requested_m"], [0.06, 0.23, 1.4], atol=1e-3)
    tr = nailing.trial
    i = int(round(nailing.trial.meta["impact_start_s"] * nailing.task.rate_hz))
    robot = task_robot(nailing.task)
    m = np.asarray(
        kinematics.frame_pose(robot, c["hand_frame"], tr[names.Q].values[i : i + 1], tr[names.BASE].values[i : i + 1])
    )
    # the trial's legs are corrected to hold the left sole (0.1 mm of drift moves the whole body)
    np.testing.assert_allclose(c["hand_used_m"], m[0, :3, 3], atol=5e-4)
    moved = np.linalg.norm(np.subtract(c["hand_used_m"], c["hand_requested_m"]))
    assert c["hand_moved_m"] == pytest.approx(moved, abs=1e-12)
    assert c["hand_moved_m"] == pytest.approx(0.30, abs=0.02)
    assert c["why"] and all("joint " in w for w in c["why"])
    assert "moved" in c["message"] and "mm" in c["message"]
    from impactlog.commands.design import report

    text = report(nailing)
    assert "changed from the task: start posture 'raised' moved" in text
    assert "impact step: RARM_JOINT3" in text and "608 rad/s^2" in text
    s = json.loads(json.dumps(nailing.summary(), allow_nan=False))
    assert s["changes"][0]["hand_moved_m"] == pytest.approx(c["hand_moved_m"])
    assert all("peak_torque" in j for j in s["joints"])
