"""Tests of impactlog.design.motion: the nailing example end to end, checks and failures."""

from __future__ import annotations

import dataclasses as dc
import functools
import json
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from impactlog import kinematics, names
from impactlog.design import design as _design
from impactlog.design import load_task
from impactlog.errors import DesignError
from impactlog.robot import load_robot
from impactlog.simulate import self_collision_pairs

design = functools.partial(_design, collision_pairs=self_collision_pairs)

EXAMPLES = Path(__file__).parents[1] / "examples"


@pytest.fixture(scope="module")
def nailing():
    """The designed nailing example."""
    return design(load_task(EXAMPLES / "nailing.toml"))


def _fast(task, **checks):
    """The task without the self-collision check (and with other check options)."""
    return dc.replace(task, checks=dc.replace(task.checks, self_collision=False, **checks))


def test_nailing_head_speed_and_position(nailing):
    """The paper's designed hammer-head speed along Xb at impact, 1.33 +- 0.05 m/s, head at the nail (< 1 mm)."""
    tr = nailing.trial
    i = int(np.flatnonzero(tr[names.TOOL_POSE].t_ns == round(nailing.impact_time_s * names.NS_PER_S))[0])
    v = tr[names.TOOL_VELOCITY].values[i]
    assert v[0] == pytest.approx(1.33, abs=0.05)
    assert nailing.tool_speed_at_impact_mps == pytest.approx(1.33, abs=0.05)
    head = tr[names.TOOL_POSE].values[i, :3]
    assert np.linalg.norm(head - [0.53, 0.23, 1.5]) < 1e-3
    assert nailing.tool_position_error_m < 1e-3
    # independent check with the robot module's kinematics: v_head = v_f + w_f x r
    robot = load_robot()
    q, dq, base = tr["q"].values[i], tr["dq"].values[i], tr["base"].values[i]
    vh = kinematics.frame_velocity(robot, "RARM_JOINT5", q[None], dq[None], base[None])[0]
    np.testing.assert_allclose(vh[:3], [0.3, 0.0, 0.0], atol=1e-3)
    np.testing.assert_allclose(vh[3:], [0.0, math.radians(254.0), 0.0], atol=1e-3)


def test_nailing_joint_profile_at_impact(nailing):
    """At impact the arm joints are at q̇f with zero acceleration and every other joint is at rest."""
    tr = nailing.trial
    i = int(round(nailing.impact_time_s * nailing.task.rate_hz))
    idx = [tr["q"].columns.index(j) for j in nailing.impact_joints]
    np.testing.assert_allclose(tr["dq"].values[i, idx], nailing.dq_impact, atol=1e-12)
    np.testing.assert_allclose(tr["ddq"].values[i, idx], 0.0, atol=1e-9)
    others = [k for k in range(tr["q"].values.shape[1]) if k not in idx]
    assert np.abs(tr["dq"].values[i, others]).max() < 1e-3
    ti = nailing.t_rise_s[np.isfinite(nailing.t_rise_s)]
    assert np.all((ti > 0) & (ti <= nailing.task.impact.duration_s + 1e-12))
    # q̇f = J^-1 [v; w] with the arm Jacobian at the impact posture
    robot = load_robot()
    jac = kinematics.frame_jacobian(robot, "RARM_JOINT5", tr["q"].values[i][None], tr["base"].values[i][None])
    jac = np.asarray(jac)[0]
    cols = [6 + robot.joint_names.index(j) for j in nailing.impact_joints] if jac.shape[1] == 6 + robot.nj else idx
    twist = jac[:, cols] @ nailing.dq_impact
    np.testing.assert_allclose(twist, [0.3, 0, 0, 0, math.radians(254.0), 0], atol=1e-6)


def test_nailing_feet_fixed_and_clock(nailing):
    """Both soles stay at their task poses at every sample (< 1 um); the clock is 200 Hz from 0."""
    tr = nailing.trial
    robot = load_robot()
    q, base = tr["q"].values, tr["base"].values
    for foot in nailing.task.feet:
        m = kinematics.frame_pose(robot, robot.soles[foot.name].frame, q, base)
        np.testing.assert_allclose(m[:, 0, 3], foot.position[0], atol=1e-6)
        np.testing.assert_allclose(m[:, 1, 3], foot.position[1], atol=1e-6)
        np.testing.assert_allclose(m[:, 2, 3], 0.0, atol=1e-6)
        np.testing.assert_allclose(m[:, 2, 2], 1.0, atol=1e-9)  # flat
    assert tr["q"].t_ns[0] == 0 and np.all(np.diff(tr["q"].t_ns) == 5_000_000)
    assert tr.role == names.ROLE_DESIGNED
    ev = tr[names.EVENTS]
    codes = ev.attrs["codes"]
    k = [codes[int(c)] for c in ev.column("code")].index("impact")
    assert ev.t_ns[k] == round(nailing.impact_time_s * names.NS_PER_S)
    assert tr.meta["impact_time_s"] == nailing.impact_time_s


def test_nailing_zmp_matches_pinocchio_centroidal(nailing):
    """zmp_ref equals an independent ZMP from Pinocchio's centroidal momentum (finite differences)."""
    tr = nailing.trial
    robot = load_robot()
    model, data = robot.model, robot.model.createData()
    t = tr["q"].t_s
    sl = slice(100, 400)  # the approach: smooth, no impact in the window
    hg, com = [], []
    base = tr["base"].values
    vb = np.gradient(base[:, :3], t, axis=0)
    for i in range(sl.start - 1, sl.stop + 1):
        qp = robot.configuration(tr["q"].values[i], base[i])
        rot = pin.Quaternion(base[i, 6], base[i, 3], base[i, 4], base[i, 5]).toRotationMatrix()
        r_next = pin.Quaternion(*base[i + 1, [6, 3, 4, 5]]).toRotationMatrix()
        r_prev = pin.Quaternion(*base[i - 1, [6, 3, 4, 5]]).toRotationMatrix()
        w = pin.log3(r_next @ r_prev.T) / (t[i + 1] - t[i - 1])
        v = robot.velocity(tr["dq"].values[i], np.r_[rot.T @ vb[i], rot.T @ w])
        pin.computeCentroidalMomentum(model, data, qp, v)
        hg.append(data.hg.vector.copy())
        com.append(data.com[0].copy())
    hg, com = np.array(hg), np.array(com)
    tt = t[sl.start - 1 : sl.stop + 1]
    dp, dl = np.gradient(hg[:, :3], tt, axis=0), np.gradient(hg[:, 3:], tt, axis=0)
    mass = sum(i.mass for i in model.inertias)
    den = mass * 9.80665 + dp[:, 2]
    zx = com[:, 0] - (com[:, 2] * dp[:, 0] + dl[:, 1]) / den
    zy = com[:, 1] - (com[:, 2] * dp[:, 1] - dl[:, 0]) / den
    ref = tr[names.ZMP_REF].values[sl.start - 1 : sl.stop + 1]
    np.testing.assert_allclose(zx[1:-1], ref[1:-1, 0], atol=2e-4)
    np.testing.assert_allclose(zy[1:-1], ref[1:-1, 1], atol=2e-4)
    np.testing.assert_allclose(tr[names.COM].values[sl.start - 1 : sl.stop + 1], com, atol=1e-12)


def test_nailing_summary_keys(nailing):
    """The JSON summary has the stable keys, serialises, and the nailing motion respects every limit."""
    s = nailing.summary(files=["a.pos"])
    json.dumps(s, allow_nan=False)
    for key in ("impact_time_s", "tool_speed_at_impact_mps", "min_zmp_margin_m", "joints", "files"):
        assert key in s
    j = {x["name"]: x for x in s["joints"]}["RARM_JOINT3"]
    assert set(j) >= {"name", "dq_impact", "t_rise_s", "peak_velocity", "velocity_limit"}
    assert j["peak_velocity"] == pytest.approx(abs(j["dq_impact"]))  # the constant phase is the peak
    assert s["files"] == ["a.pos"]
    assert nailing.ok, [v.message for v in nailing.violations]
    assert s["self_collision"]["distance_m"] > 0 and s["self_collision"]["pairs"] > 400
    assert 0.005 <= s["min_zmp_margin_m"] < 0.12


def test_velocity_limit_violation_is_reported():
    """A motion over the velocity limits is reported with the joint, the time and by how much."""
    task = _fast(load_task(EXAMPLES / "nailing.toml"), velocity_scale=0.5)
    d = design(task)
    j = {r.name: r for r in d.joints}["RARM_JOINT3"]
    assert j.velocity_limit == pytest.approx(2.5) and j.peak_velocity > 2.5
    want = (
        f"RARM_JOINT3 velocity {j.peak_velocity:.3f} rad/s exceeds its limit 2.500 rad/s by "
        f"{j.peak_velocity - 2.5:.3f} rad/s, from t = "
    )
    msgs = [v.message for v in d.violations if v.kind == "velocity"]
    assert any(m.startswith(want) for m in msgs), msgs
    assert not d.ok


def test_infeasible_start_without_adjust():
    """Without adjust_start the paper's start posture is rejected per joint with what to change."""
    task = load_task(EXAMPLES / "nailing.toml")
    task = _fast(dc.replace(task, impact=dc.replace(task.impact, adjust_start=False)))
    with pytest.raises(DesignError) as exc:
        design(task)
    msg = str(exc.value)
    assert msg.startswith("task 'nailing': impact profile infeasible for ")
    assert "joint RARM_JOINT0: rise time ti = 2 (tf dq_f - dq)/(dq_f - dq_s) = " in msg
    assert "impact.adjust_start = true" in msg and "impact.backswing = true" in msg


def test_swing_back_from_impact_velocity_is_continuous():
    """With start_velocity = "impact" the velocity has no jump at impact."""
    task = load_task(EXAMPLES / "nailing.toml")
    task = _fast(dc.replace(task, swing_back=dc.replace(task.swing_back, start_velocity="impact", duration_s=1.2)))
    d = design(task)
    i = int(round(d.impact_time_s * task.rate_hz))
    dq = d.trial["dq"].values
    jump = np.abs(dq[i + 1] - dq[i]).max()
    assert jump < 0.1  # one 5 ms step of a smooth motion, not the 2.9 rad/s jump of start_velocity = "zero"
    zero = design(_fast(load_task(EXAMPLES / "nailing.toml")))
    assert np.abs(zero.trial["dq"].values[i + 1] - zero.trial["dq"].values[i]).max() > 2.0


def test_unknown_tool_and_sole():
    """A tool or sole the robot does not have is named with the valid choices."""
    from impactlog.errors import ModelError

    task = load_task(EXAMPLES / "nailing.toml")
    with pytest.raises(ModelError, match=r"unknown tool 'saw'; the robot tetsu has: hammer"):
        design(dc.replace(task, tool="saw"))
    bad = (dc.replace(task.feet[0], name="rfoot"), task.feet[1])
    with pytest.raises(ModelError, match=r"unknown sole 'rfoot'; the robot has: rsole, lsole"):
        design(dc.replace(task, feet=bad))


def test_downward_blow_example():
    """The second example (a vertical blow) gives the head v_f + w_f x r straight down, on the board."""
    d = design(_fast(load_task(EXAMPLES / "downward_blow.toml")))
    v = d.tool_velocity_at_impact
    want = -0.5 - math.radians(180.0) * 0.23  # hand at pitch 0: the head 0.23 m ahead of the wrist
    assert v[2] == pytest.approx(want, abs=0.01)
    assert abs(v[0]) < 0.01 and abs(v[1]) < 0.01
    assert d.tool_position_error_m < 1e-3 and d.ok


def test_swing_back_from_measured_velocity(tmp_path):
    """start_velocity = {trial, time_s} starts the swing-back with a measured trial's joint velocities."""
    from impactlog.design.task import MeasuredVelocity
    from impactlog.store import Signal, Trial

    joints = [f"RARM_JOINT{i}" for i in range(6)]
    t_ns = np.arange(0, 1_000_000_001, 5_000_000, dtype=np.int64)
    rebound = np.array([0.4, 0.0, 0.0, -0.9, 0.0, -0.8])  # [rad/s] the hammer bounced back
    q = np.outer(t_ns / 1e9, rebound)
    measured = Trial({"q": Signal.canonical("q", t_ns, q, joints)}, role=names.ROLE_MEASURED, robot="tetsu")
    measured.save(tmp_path / "run42")
    task = load_task(EXAMPLES / "nailing.toml")
    sb = dc.replace(task.swing_back, start_velocity=MeasuredVelocity(str(tmp_path / "run42"), 0.7))
    d = design(_fast(dc.replace(task, swing_back=sb)))
    from impactlog.design.profile import quintic

    i = int(round(d.impact_time_s * task.rate_hz))
    idx = [d.trial["q"].columns.index(j) for j in joints]
    # one 5 ms step after the impact, the velocity is that of the quintic starting at the rebound velocity
    p_target, p_end = d.trial["q"].values[i, idx], d.postures["raised"].q[idx]
    want = quintic(p_target, p_end, task.swing_back.duration_s, dq0=rebound).evaluate([0.005])[1][0]
    np.testing.assert_allclose(d.trial["dq"].values[i + 1, idx], want, atol=1e-9)
    assert any(
        n.startswith(f"swing-back starts with the velocities of {tmp_path / 'run42'} at t = 0.7 s") for n in d.notes
    )
    with pytest.raises(DesignError, match=r"t = 5 s is outside the trial \(0 \.\. 1 s\)"):
        design(
            _fast(
                dc.replace(
                    task, swing_back=dc.replace(sb, start_velocity=MeasuredVelocity(str(tmp_path / "run42"), 5.0))
                )
            )
        )


def test_measured_velocity_task_key(tmp_path):
    """The TOML form of a measured start velocity parses and its keys are validated."""
    text = (EXAMPLES / "nailing.toml").read_text()
    text = text.replace('start_velocity = "zero"', 'start_velocity = { trial = "run42", time_s = 0.70 }')
    (tmp_path / "t.toml").write_text(text)
    t = load_task(tmp_path / "t.toml")
    assert t.swing_back.start_velocity.source == "run42" and t.swing_back.start_velocity.time_s == 0.7
    (tmp_path / "t.toml").write_text(text.replace("time_s = 0.70", "at = 0.70"))
    with pytest.raises(
        DesignError,
        match=r"task key 'swing_back.start_velocity.at': unknown key; valid keys in swing_back\.start_velocity: tri",
    ):
        load_task(tmp_path / "t.toml")


def test_push_example_left_hand_without_tool():
    """The push example (left arm, no tool): the hand reaches its target with [v; w] = [0.6 0 0; 0 0 0]."""
    d = design(_fast(load_task(EXAMPLES / "push.toml")))
    assert d.ok and d.tool_position_error_m < 1e-3
    tr = d.trial
    assert names.TOOL_POSE not in tr  # no tool
    i = int(round(d.impact_time_s * d.task.rate_hz))
    robot = load_robot()
    v = kinematics.frame_velocity(robot, "LARM_JOINT5", tr["q"].values[i][None], tr["dq"].values[i][None],
                                  tr["base"].values[i][None])[0]  # fmt: skip
    np.testing.assert_allclose(v, [0.6, 0, 0, 0, 0, 0], atol=2e-3)
    assert d.tool_speed_at_impact_mps == pytest.approx(0.6, abs=2e-3)


SAMPLE_WRL = Path(__file__).parents[1] / "sample_logs" / "openhrp_samplerobot" / "sample.wrl"


def test_design_on_the_openhrp_sample_robot(tmp_path):
    """The designer runs on an imported VRML robot (other joint names, unbounded limits, no tool)."""
    text = (EXAMPLES / "push.toml").read_text()
    for i, jn in enumerate(["SHOULDER_P", "SHOULDER_R", "SHOULDER_Y", "ELBOW", "WRIST_Y", "WRIST_P"]):
        text = text.replace(f'"LARM_JOINT{i}"', f'"LARM_{jn}"')
    text = text.replace('robot = "tetsu"', f'robot = "{SAMPLE_WRL}"').replace(
        "joints_deg = { CHEST_JOINT0 = 0.0, CHEST_JOINT1 = 0.0 }", "joints_deg = { CHEST = 0.0 }"
    )
    text += "\n[checks]\nmin_zmp_margin_m = 0.0\nself_collision = false\n"
    (tmp_path / "push_sample.toml").write_text(text)
    d = design(load_task(tmp_path / "push_sample.toml"))
    assert d.trial.robot == "sample"
    assert d.tool_speed_at_impact_mps == pytest.approx(0.6, abs=5e-3)
    assert d.tool_position_error_m < 1e-3
    json.dumps(d.summary(), allow_nan=False)  # unbounded limits are null, not inf


def test_velocity_given_for_the_tool_frame():
    """With velocity_frame = "tool" the hammer head itself gets exactly the given twist at impact."""
    task = load_task(EXAMPLES / "nailing.toml")
    imp = dc.replace(task.impact, velocity_frame="tool", linear_velocity_mps=(1.2, 0.0, 0.0))
    d = design(_fast(dc.replace(task, impact=imp)))
    np.testing.assert_allclose(d.tool_velocity_at_impact, [1.2, 0, 0, 0, math.radians(254.0), 0], atol=1e-3)
    assert d.tool_speed_at_impact_mps == pytest.approx(1.2, abs=1e-3)


def test_tool_target_without_tool():
    """A tool target in a task without a tool is rejected naming the posture and the key."""
    task = load_task(EXAMPLES / "nailing.toml")
    with pytest.raises(
        DesignError, match=r"posture 'strike' has a tool target but the task has no tool \(key 'tool'\)"
    ):
        design(_fast(dc.replace(task, tool="")))


def test_other_rates_and_grid():
    """At 500 Hz the impact falls on a sample; a tf off the sample grid is rejected with the period."""
    task = _fast(load_task(EXAMPLES / "push.toml"))
    d = design(dc.replace(task, rate_hz=500.0))
    assert np.all(np.diff(d.trial["q"].t_ns) == 2_000_000)
    assert round(d.impact_time_s * names.NS_PER_S) in set(d.trial["q"].t_ns.tolist())
    bad = dc.replace(task, impact=dc.replace(task.impact, duration_s=0.4025))
    with pytest.raises(
        DesignError, match=r"impact.duration_s = 0.4025 s must be a multiple of the sample period 0.005 s"
    ):
        design(bad)


def test_unreachable_posture_fails_with_the_residual():
    """A key posture out of reach stops the design with the IK report (target, residual, limiting joints)."""
    task = load_task(EXAMPLES / "push.toml")
    far = dc.replace(
        task.postures["contact"], hand=dc.replace(task.postures["contact"].hand, position=(1.5, 0.25, 1.0))
    )
    task = _fast(
        dc.replace(task, postures={**task.postures, "contact": far}, ik=dc.replace(task.ik, max_iterations=80))
    )
    with pytest.raises(DesignError) as exc:
        design(task)
    msg = str(exc.value)
    assert msg.startswith("IK failed for posture 'contact' after ")
    assert "target 'hand' (frame LARM_JOINT5) at position (1.5000, 0.2500, 1.0000) m and rpy" in msg
    assert "joints at their limits: " in msg


def test_nailing_head_stays_in_front_of_the_wall(nailing):
    """Before impact the head never passes the nail's plane (x = 0.53 m); in the swing it goes back less than
    1 mm (the wrist's rise) and then moves forward all the way to the nail."""
    tr = nailing.trial
    i = int(round(nailing.impact_time_s * nailing.task.rate_hz))
    i0 = int(round(tr.meta["impact_start_s"] * nailing.task.rate_hz))
    x = tr[names.TOOL_POSE].values[:, 0]
    assert x[:i].max() < 0.53
    k = i0 + int(np.argmin(x[i0 : i + 1]))
    assert x[i0] - x[k] < 1e-3 and (k - i0) / nailing.task.rate_hz <= 0.1
    assert np.all(np.diff(x[k : i + 1]) > 0)
    assert np.abs(tr[names.TOOL_VELOCITY].values[i, 2]) < 1e-3  # arriving level, not from above or below


def test_unloadable_collision_shapes_fail_the_check(tmp_path):
    """A collision mesh Pinocchio cannot load is a DesignError naming the model, not a skipped check."""
    from impactlog.robot import RobotModel
    from impactlog.robot.loader import SHIPPED_DIR

    src = SHIPPED_DIR / "tetsu" / "tetsu.urdf"
    text = src.read_text()
    cut = text.index("<collision>")
    end = text.index("</collision>", cut) + len("</collision>")
    broken = tmp_path / "tetsu.urdf"
    broken.write_text(
        text[:cut] + '<collision><geometry><mesh filename="missing.stl"/></geometry></collision>' + text[end:]
    )
    robot = RobotModel(broken, src.with_suffix(".toml"))
    with pytest.raises(
        DesignError,
        match=r"^self-collision check: the robot's collision shapes cannot be loaded \(Mesh missing\.stl could not "
        r"be found\.\); fix the model.s <collision> elements, or turn the check off with self_collision = false "
        r"under \[checks\]: " + str(broken),
    ):
        design(load_task(EXAMPLES / "nailing.toml"), robot=robot)
