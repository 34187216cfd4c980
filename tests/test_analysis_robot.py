"""Impact analysis with the shipped humanoid: world force, tool speed from the joints, ZMP from the feet."""

from __future__ import annotations

import numpy as np
import pytest

from impactlog import names
from impactlog.analysis import analyze_trial, convex_margin, events_signal
from impactlog.kinematics import frame_pose
from impactlog.robot import load_robot
from impactlog.store import Signal, Trial

FS = 1000.0
T_CONTACT, DUR, PEAK = 0.8, 0.03, 100.0
MOVING = {"RARM_JOINT0": -1.5, "RARM_JOINT3": -1.0}  # [rad/s] during the swing (0.2 s .. contact)
P_BEFORE, P_AFTER, ZMP_DELAY = np.array([0.02, 0.0]), np.array([-0.01, 0.0]), 0.06


@pytest.fixture(scope="module")
def robot():
    """The shipped humanoid."""
    return load_robot()


def joints(robot, t: np.ndarray) -> np.ndarray:
    """(n, nj) swing: the shoulder and elbow at constant speed from 0.2 s to contact, 20 % of it after."""
    q = np.tile(robot.half_sitting(), (t.size, 1))
    tau = np.clip(t, 0.2, T_CONTACT) - 0.2 + 0.2 * (np.maximum(t, T_CONTACT) - T_CONTACT)
    for name, w in MOVING.items():
        q[:, robot.joint_index([name])[0]] += w * tau
    return q


def fk_velocity(robot, t: np.ndarray, frame: str) -> np.ndarray:
    """(n, 3) velocity of a frame by central differences of forward kinematics (independent of the Jacobian)."""
    h = 1e-5
    p1 = frame_pose(robot, frame, joints(robot, t + h))[:, :3, 3]
    p0 = frame_pose(robot, frame, joints(robot, t - h))[:, :3, 3]
    return (p1 - p0) / (2 * h)


def measured_trial(robot, *, with_dq: bool) -> tuple[Trial, np.ndarray]:
    """A measured trial of the swing: q (and dq), the wrist wrench in its sensor frame, foot wrenches."""
    rng = np.random.default_rng(5)
    t = np.arange(0.0, 1.3, 1 / FS)
    t_ns = np.round(t * names.NS_PER_S).astype(np.int64)
    q = joints(robot, t)
    u = fk_velocity(robot, np.array([T_CONTACT - 0.005]), "hammer_head")[0]
    u /= np.linalg.norm(u)
    pulse = np.zeros(t.size)
    m = (t >= T_CONTACT) & (t < T_CONTACT + DUR)
    pulse[m] = PEAK * np.sin(np.pi * (t[m] - T_CONTACT) / DUR)
    f_world = -np.outer(pulse, u) + [0.0, 0.0, -0.44 * 9.81] + rng.normal(0, 0.5, (t.size, 3))
    rot = frame_pose(robot, "rhsensor", q)[:, :3, :3]
    f_sensor = np.einsum("nji,nj->ni", rot, f_world)  # R^T f
    sigs = [
        Signal.canonical(names.Q, t_ns, q, robot.joint_names),
        Signal.canonical(
            names.wrench("rhsensor"),
            t_ns,
            np.c_[f_sensor, np.zeros((t.size, 3))],
            names.WRENCH_COLUMNS,
            frame="rhsensor",
        ),
    ]
    if with_dq:
        sigs.append(Signal.canonical(names.DQ, t_ns, np.gradient(q, t, axis=0), robot.joint_names))
    # feet: each foot's centre of pressure at the ZMP, which steps back ZMP_DELAY after the force peak
    zmp = np.where((t >= T_CONTACT + DUR / 2 + ZMP_DELAY)[:, None], P_AFTER, P_BEFORE)
    weight = robot.mass * 9.81
    for s in names.FOOT_SENSORS:
        pose = frame_pose(robot, s, q)
        r, p = pose[:, :3, :3], pose[:, :3, 3]
        f = np.tile([0.0, 0.0, weight / 2], (t.size, 1))
        arm = p - np.c_[zmp, np.zeros(t.size)]
        tau = -np.cross(arm, f)
        w = np.c_[np.einsum("nji,nj->ni", r, f), np.einsum("nji,nj->ni", r, tau)]
        sigs.append(Signal.canonical(names.wrench(s), t_ns, w, names.WRENCH_COLUMNS, frame=s))
    return Trial(signals={x.name: x for x in sigs}, robot=robot.name, sources=["synthetic-swing"]), t


@pytest.mark.parametrize("with_dq", [True, False])
def test_tool_speed_force_direction_and_zmp_from_the_robot(robot, with_dq: bool) -> None:
    """Tool speed before/after within 1.5 % of differentiated FK, force along the motion = -peak, ZMP step 60 ms."""
    trial, t = measured_trial(robot, with_dq=with_dq)
    rep = analyze_trial(trial, robot=robot)
    assert rep.force_frame == "world" and rep.tool == "hammer" and rep.zmp_source == "foot wrenches"
    assert len(rep.impacts) == 1
    imp = rep.impacts[0]
    assert imp.t_contact_s == pytest.approx(T_CONTACT, abs=0.002)
    assert imp.peak_force_n == pytest.approx(PEAK, rel=0.03)
    assert imp.peak_force_along_motion_n == pytest.approx(-PEAK, rel=0.03)
    before = t[(t >= imp.t_contact_s - 0.01) & (t < imp.t_contact_s)]
    v_before = np.linalg.norm(fk_velocity(robot, before, "hammer_head"), axis=1).mean()
    after = t[(t > imp.t_end_s) & (t <= imp.t_end_s + 0.01)]
    v_after = np.linalg.norm(fk_velocity(robot, after, "hammer_head"), axis=1).mean()
    assert v_before > 0.5 and v_after == pytest.approx(0.2 * v_before, rel=0.2)
    assert imp.tool_speed_before_mps == pytest.approx(v_before, rel=0.015)
    assert imp.tool_speed_after_mps == pytest.approx(v_after, rel=0.015)
    assert rep.tool_mass_kg == pytest.approx(0.44)  # the hammer link of the shipped model
    assert imp.tool_energy_before_j == pytest.approx(0.5 * 0.44 * imp.tool_speed_before_mps**2)
    assert imp.zmp_before_m == pytest.approx(tuple(P_BEFORE), abs=1e-9)
    assert imp.zmp_delay_s == pytest.approx(ZMP_DELAY, abs=0.003)
    assert imp.zmp_excursion_m == pytest.approx(0.03, abs=1e-9)


def test_support_polygon_and_margin_of_the_two_feet(robot) -> None:
    """The polygon is the box around both soles in half-sitting; the margin is the ZMP's distance to its edges."""
    trial, _ = measured_trial(robot, with_dq=True)
    rep = analyze_trial(trial, robot=robot)
    q0 = robot.half_sitting()[None]
    corners = np.vstack(
        [
            s.corners @ frame_pose(robot, s.frame, q0)[0, :3, :3].T + frame_pose(robot, s.frame, q0)[0, :3, 3]
            for s in robot.soles.values()
        ]
    )
    lo, hi = corners[:, :2].min(axis=0), corners[:, :2].max(axis=0)
    want = min(hi[0] - P_BEFORE[0], P_BEFORE[0] - lo[0], hi[1] - P_BEFORE[1], P_BEFORE[1] - lo[1])
    imp = rep.impacts[0]
    assert imp.zmp_margin_before_m == pytest.approx(want, abs=1e-9)
    box = np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])
    want_after = float(convex_margin(P_AFTER[None], box)[0])
    assert imp.zmp_margin_after_m == pytest.approx(min(want_after, want), abs=1e-9)


def test_events_of_a_robot_trial_have_swing_and_swing_back(robot) -> None:
    """With the tool speed the events hold the swing from 0.2 s, the contact, the impact and the swing-back."""
    trial, _ = measured_trial(robot, with_dq=True)
    rep = analyze_trial(trial, robot=robot)
    ev = events_signal(rep.impacts)
    assert ev.rows == 4
    assert ev.t_s[0] == pytest.approx(0.2, abs=0.03)
    assert ev.values[0, 2] == pytest.approx(rep.impacts[0].tool_speed_before_mps)


def designed_trial(robot, *, shift_s: float, t_contact_s: float, error_rad: float) -> Trial:
    """The swing as designed: the same joints ``shift_s`` earlier, a sine error on the elbow, a contact event."""
    td = np.arange(0.0, 1.0, 0.002)
    q = joints(robot, td + shift_s)
    q[:, robot.joint_index(["RARM_JOINT3"])[0]] += error_rad * np.sin(2 * np.pi * 4 * td)
    t_ns = np.round(td * names.NS_PER_S).astype(np.int64)
    ev = Signal.canonical(
        names.EVENTS,
        np.array([round(t_contact_s * names.NS_PER_S)]),
        [[1.0, 0.0, 0.0]],
        names.EVENT_COLUMNS,
        attrs={"codes": ["swing", "contact"]},
    )
    sigs = [Signal.canonical(names.Q, t_ns, q, robot.joint_names), ev]
    return Trial(signals={s.name: s for s in sigs}, role=names.ROLE_DESIGNED, robot=robot.name)


def test_designed_vs_measured_offset_speed_and_tracking(robot) -> None:
    """Design 0.1 s ahead, contact designed 10 ms early, 5 mrad elbow error: all three recovered."""
    trial, _ = measured_trial(robot, with_dq=True)
    design = designed_trial(robot, shift_s=0.1, t_contact_s=0.69, error_rad=0.005)
    rep = analyze_trial(trial, robot=robot, design=design)
    d = rep.design
    assert d is not None and d.aligned_by.startswith("joint velocities")
    assert d.offset_s == pytest.approx(0.1, abs=0.002)
    assert d.t_contact_designed_s == pytest.approx(0.79, abs=0.002)
    assert d.contact_time_offset_s == pytest.approx(0.01, abs=0.003)
    v_des = np.linalg.norm(fk_velocity(robot, np.array([0.789]), "hammer_head"))
    assert d.tool_speed_designed_mps == pytest.approx(v_des, rel=0.02)
    assert d.tool_speed_measured_mps == rep.impacts[0].tool_speed_before_mps
    elbow = next(j for j in d.tracking if j.joint == "RARM_JOINT3")
    assert elbow.rms_rad == pytest.approx(0.005 / np.sqrt(2), rel=0.1)
    assert elbow.max_rad == pytest.approx(0.005, rel=0.05)
    assert max(j.rms_rad for j in d.tracking if j.joint != "RARM_JOINT3") < 2e-3
    assert d.swing_s == pytest.approx((0.1, 0.79), abs=0.002)
    given = analyze_trial(trial, robot=robot, design=design, design_offset_s=0.1).design
    assert given is not None and given.aligned_by == "given" and given.offset_s == 0.1


def test_zmp_with_and_without_collision(robot) -> None:
    """A run without the nail whose ZMP goes forward instead of back: opposite sign, 30 + 10 mm apart."""
    trial, t = measured_trial(robot, with_dq=True)
    other, _ = measured_trial(robot, with_dq=True)
    # no collision: no pulse on the wrist, and the feet's pressure moves 10 mm forward at the same instant
    w = other[names.wrench("rhsensor")]
    quiet = w.values.copy()
    rot = frame_pose(robot, "rhsensor", other[names.Q].values)[:, :3, :3]
    quiet[:, :3] = np.einsum("nji,nj->ni", rot, np.tile([0.0, 0.0, -0.44 * 9.81], (t.size, 1)))
    sigs = dict(other.signals)
    sigs[w.name] = Signal.canonical(w.name, w.t_ns, quiet, w.columns, frame=w.frame)
    zmp = np.where((t >= T_CONTACT + DUR / 2 + ZMP_DELAY)[:, None], P_BEFORE + [0.01, 0.0], P_BEFORE)
    weight = robot.mass * 9.81
    for s in names.FOOT_SENSORS:
        pose = frame_pose(robot, s, other[names.Q].values)
        r, p = pose[:, :3, :3], pose[:, :3, 3]
        f = np.tile([0.0, 0.0, weight / 2], (t.size, 1))
        tau = -np.cross(p - np.c_[zmp, np.zeros(t.size)], f)
        sigs[names.wrench(s)] = Signal.canonical(
            names.wrench(s),
            w.t_ns,
            np.c_[np.einsum("nji,nj->ni", r, f), np.einsum("nji,nj->ni", r, tau)],
            names.WRENCH_COLUMNS,
            frame=s,
        )
    without = Trial(signals=sigs, robot=robot.name)
    assert analyze_trial(without, robot=robot).impacts == ()
    z = analyze_trial(trial, robot=robot, no_contact=without).no_contact
    assert z is not None and z.aligned_by == "joints (q)" and z.opposite_sign
    # signed along the hammer head's horizontal direction of motion at contact (here mostly -x)
    u = fk_velocity(robot, np.array([T_CONTACT - 0.005]), "hammer_head")[0][:2]
    assert z.axis_source == "tool motion at contact"
    assert z.axis == pytest.approx(tuple(u / np.linalg.norm(u)), abs=0.02)
    assert z.excursion_along_with_m == pytest.approx(-0.03 * z.axis[0], abs=1e-6)  # the ZMP steps 30 mm to -x
    assert z.excursion_along_without_m == pytest.approx(0.01 * z.axis[0], abs=1e-6)
    assert z.effect_along_m == pytest.approx(-0.04 * z.axis[0], abs=1e-6)
    assert z.max_difference_m == pytest.approx(0.04, abs=1e-6)
    assert z.t_contact_without_s == pytest.approx(z.t_contact_with_s, abs=0.002)


def test_unknown_tool_or_foreign_joints_are_clear_errors(robot) -> None:
    """--tool with a name the robot lacks, and joints of another robot: errors naming what is valid."""
    from impactlog.errors import AnalysisError

    trial, _ = measured_trial(robot, with_dq=False)
    with pytest.raises(AnalysisError, match="robot 'tetsu' has no tool 'hamer'; it has: hammer"):
        analyze_trial(trial, robot=robot, tool="hamer")
    q = trial[names.Q]
    foreign = Signal.canonical(names.Q, q.t_ns, q.values[:, :2], ("WAIST_Y", "NECK_P"))
    sigs = {**trial.signals, names.Q: foreign}
    with pytest.raises(
        AnalysisError, match=r"signal 'q' does not match robot 'tetsu' \(unknown joint 'WAIST_Y'.*--no-robot"
    ):
        analyze_trial(Trial(signals=sigs), robot=robot)


def test_convex_margin_agrees_with_the_robot_modules_zmp_margin(robot) -> None:
    """The robot-free margin of the metrics equals dynamics.zmp_margin on the feet's polygon (1e-12)."""
    from impactlog import dynamics

    hull = dynamics.support_polygon(robot, robot.half_sitting()[None])[0]
    pts = np.random.default_rng(3).uniform(-0.3, 0.3, (200, 2))
    np.testing.assert_allclose(convex_margin(pts, hull), dynamics.zmp_margin(pts, hull), atol=1e-12)
