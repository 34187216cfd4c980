"""The paper's own nailing case (examples/paper_nailing.toml): the start not moved, the impact speed, no
self-collision, every limit including torque, the follow-through without a nail; and a start posture
with the hammer in the torso refused. The oracles are Pinocchio (FK, RNEA) and coal's distance, called
here directly, not through the designer."""

from __future__ import annotations

import dataclasses as dc
import math
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import pytest

from impactlog.design import design, load_task
from impactlog.errors import DesignError
from impactlog.robot import load_robot
from impactlog.simulate import self_collision_pairs

EXAMPLES = Path(__file__).parents[1] / "examples"
PAPER_WRIST = np.array([0.06, 0.23, 1.4])
PAPER_NAIL = np.array([0.53, 0.23, 1.5])


@pytest.fixture(scope="module")
def robot():
    return load_robot("tetsu")


@pytest.fixture(scope="module")
def paper(robot):
    return design(load_task(EXAMPLES / "paper_nailing.toml"), robot=robot, collision_pairs=self_collision_pairs)


def _pin_q(robot, trial, i: int) -> np.ndarray:
    """Pinocchio's configuration of sample i, built from the trial's columns (base x y z qx qy qz qw)."""
    model = robot.model
    q = pin.neutral(model)
    q[:7] = trial["base"].values[i]
    cols = trial["q"].columns
    for name, v in zip(cols, trial["q"].values[i], strict=True):
        q[model.joints[model.getJointId(name)].idx_q] = v
    return q


def _pin_v(robot, trial, sig: str, i: int) -> np.ndarray:
    """Joint velocities (or accelerations) of sample i in Pinocchio's order, the base at rest."""
    model = robot.model
    v = np.zeros(model.nv)
    for name, x in zip(trial[sig].columns, trial[sig].values[i], strict=True):
        v[model.joints[model.getJointId(name)].idx_v] = x
    return v


def _frame(robot, q: np.ndarray, frame: str) -> pin.SE3:
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    return data.oMf[robot.model.getFrameId(frame)]


def test_paper_start_is_the_papers_wrist_point_and_pitch(paper, robot):
    """Held from the end of the approach until the limb leaves it, the wrist O_r5 is at (0.06, 0.23, 1.4) m
    within 1 mm with the hand pitched -170 deg about Yb within 0.1 deg (Pinocchio FK of the trial)."""
    tr = paper.trial
    rate = paper.task.rate_hz
    t_start = tr.meta["impact_start_s"]
    assert tr.meta["backswing_s"] > 0  # the designer inserted a backswing, it did not move the start
    assert not any(c["what"] == "start_moved" for c in paper.changes)
    for t in (paper.task.approach.duration_s, t_start):
        m = _frame(robot, _pin_q(robot, tr, int(round(t * rate))), "RARM_JOINT5")
        assert np.linalg.norm(m.translation - PAPER_WRIST) < 1e-3
        want = pin.utils.rpyToMatrix(0.0, math.radians(-170.0), 0.0)
        assert math.degrees(np.linalg.norm(pin.log3(want.T @ m.rotation))) < 0.1


def test_paper_head_speed_along_xb_at_impact(paper, robot):
    """At tf the hammer head is on the nail and moves along Xb at 1.33 +- 0.05 m/s: Pinocchio's frame
    velocity of the head and the backward difference of its FK positions agree."""
    tr = paper.trial
    rate = paper.task.rate_hz
    i = int(round(paper.impact_time_s * rate))
    head = robot.tools["hammer"].frame
    q = _pin_q(robot, tr, i)
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, q, _pin_v(robot, tr, "dq", i))
    pin.updateFramePlacements(robot.model, data)
    v = pin.getFrameVelocity(robot.model, data, robot.model.getFrameId(head), pin.LOCAL_WORLD_ALIGNED).linear
    assert v[0] == pytest.approx(1.33, abs=0.05)
    x1, x0 = (_frame(robot, _pin_q(robot, tr, k), head).translation for k in (i, i - 1))
    assert (x1[0] - x0[0]) * rate == pytest.approx(v[0], abs=0.01)
    assert np.linalg.norm(x1 - PAPER_NAIL) < 1e-3


def _coal_min_distance(robot, trial, rows, links: set[str]) -> tuple[float, str]:
    """Smallest coal distance over the simulator's pairs that involve one of ``links``, at ``rows``."""
    model = robot.model
    geom = pin.buildGeomFromUrdf(model, str(robot.urdf_path), pin.GeometryType.COLLISION)
    by_link: dict[str, list[int]] = {}
    for k, g in enumerate(geom.geometryObjects):
        by_link.setdefault(model.frames[g.parentFrame].name, []).append(k)
    pairs = {(p.link_a, p.link_b) for p in self_collision_pairs(robot) if {p.link_a, p.link_b} & links}
    shape_pairs = [(a, b, ga, gb) for a, b in pairs for ga in by_link[a] for gb in by_link[b]]
    data, gdata = model.createData(), pin.GeometryData(geom)
    req = coal.DistanceRequest()
    best = (math.inf, "")
    for i in rows:
        pin.updateGeometryPlacements(model, data, geom, gdata, _pin_q(robot, trial, i))
        for a, b, ga, gb in shape_pairs:
            res = coal.DistanceResult()
            d = coal.distance(
                geom.geometryObjects[ga].geometry,
                coal.Transform3s(gdata.oMg[ga].rotation, gdata.oMg[ga].translation),
                geom.geometryObjects[gb].geometry,
                coal.Transform3s(gdata.oMg[gb].rotation, gdata.oMg[gb].translation),
                req,
                res,
            )
            if d < best[0]:
                best = (float(d), f"{a}/{b} at {trial['q'].t_s[i]:.3f} s")
    return best


def test_paper_motion_has_no_self_collision(paper, robot):
    """No pair of the simulator's list that the right arm or the hammer belongs to comes into contact
    anywhere in the motion (coal's distance at every 20 ms), and the design reports none at all."""
    tr = paper.trial
    n = len(tr["q"].t_s)
    arm = {f"RARM_LINK{k}" for k in range(7)} | {"HAMMER_LINK"}
    d, where = _coal_min_distance(robot, tr, range(0, n, 4), arm)
    assert d > 0.0, where
    assert not [v for v in paper.violations if v.kind == "collision"]
    assert paper.closest_approach is not None and paper.closest_approach["distance_m"] > 0


def _rnea_arm(robot, trial, rows, joints) -> np.ndarray:
    """(len(rows), len(joints)) torques of the arm's joints by Pinocchio RNEA (the base at rest: the feet
    are fixed and the arm's torques do not see the floor's contact forces)."""
    model = robot.model
    data = model.createData()
    iv = [model.joints[model.getJointId(j)].idx_v for j in joints]
    out = []
    for i in rows:
        tau = pin.rnea(
            model, data, _pin_q(robot, trial, i), _pin_v(robot, trial, "dq", i), _pin_v(robot, trial, "ddq", i)
        )
        out.append(tau[iv])
    return np.array(out)


def test_paper_motion_respects_every_limit_including_torque(paper, robot):
    """Positions, velocities and accelerations of every joint within the model's limits and the task's
    acceleration limit, the arm's RNEA torques within the effort limits, and the design reports no violation."""
    assert paper.ok, [v.message for v in paper.violations]
    tr = paper.trial
    names_ = list(tr["q"].columns)
    q, dq, ddq = tr["q"].values, tr["dq"].values, tr["ddq"].values
    lo, hi = np.asarray(robot.lower), np.asarray(robot.upper)
    assert np.all(q >= lo - 1e-4) and np.all(q <= hi + 1e-4)
    assert np.all(np.abs(dq) <= np.asarray(robot.velocity_limit) + 1e-9)
    acc = paper.task.checks.acceleration_limit_rad_s2
    assert np.abs(ddq).max() <= acc + 1e-9
    # the accelerations are the derivative of the velocities (no hidden step): central differences
    fd = np.gradient(dq, tr["dq"].t_s, axis=0)
    assert np.abs(fd[1:-1]).max() <= acc * 1.05
    arm = [j for j in names_ if j.startswith("RARM_JOINT") and j != "RARM_JOINT6"]
    rows = range(0, len(q), 2)
    tau = _rnea_arm(robot, tr, rows, arm)
    effort = np.asarray(robot.effort_limit)[[names_.index(j) for j in arm]]
    assert np.all(np.abs(tau) <= effort)
    rep = {j.name: j for j in paper.joints}
    for k, j in enumerate(arm):  # the designer's report against the oracle (sampled at 100 Hz: >= 90 %)
        assert rep[j].peak_torque <= rep[j].torque_limit
        assert np.abs(tau[:, k]).max() == pytest.approx(rep[j].peak_torque, rel=0.1, abs=0.5)


def test_no_nail_follow_through_within_every_limit(paper, robot):
    """Without a nail the tool decelerates after tf: no velocity step at tf, the arm comes to rest within
    every joint's velocity, acceleration and torque limit (RNEA), the tool stops, and the swing-back starts
    from that rest state."""
    tr = paper.trial
    rate = paper.task.rate_hz
    i = int(round(paper.impact_time_s * rate))
    t_ft = tr.meta["follow_through_s"]
    j_end = i + int(round(t_ft * rate))
    assert 0 < t_ft < 0.5
    assert paper.velocity_steps == ()
    ft = next(c for c in paper.changes if c["what"] == "follow_through")
    assert (
        ft["duration_s"] == pytest.approx(t_ft)
        and ft["peak_acceleration_rad_s2"] <= paper.task.checks.acceleration_limit_rad_s2
    )
    names_ = list(tr["q"].columns)
    dq, ddq = tr["dq"].values, tr["ddq"].values
    acc = paper.task.checks.acceleration_limit_rad_s2
    # no step: the velocity changes from tf to the next sample by what the acceleration limit allows
    assert np.abs(dq[i + 1] - dq[i]).max() <= acc / rate
    win = slice(i, j_end + 1)
    assert np.all(np.abs(dq[win]) <= np.asarray(robot.velocity_limit) + 1e-9)
    fd = np.gradient(dq[i - 1 : j_end + 2], 1.0 / rate, axis=0)
    assert np.abs(fd).max() <= acc
    assert np.abs(ddq[win]).max() <= acc
    arm = [j for j in names_ if j.startswith("RARM_JOINT") and j != "RARM_JOINT6"]
    ia = [names_.index(j) for j in arm]
    speed = np.abs(dq[win][:, ia])
    assert np.all(np.diff(speed, axis=0) <= 1e-9)  # each arm joint slows down all along
    np.testing.assert_allclose(dq[j_end], 0.0, atol=1e-5)  # the left leg's sole-holding correction: 1e-7
    tau = _rnea_arm(robot, tr, range(i, j_end + 1), arm)
    assert np.all(np.abs(tau) <= np.asarray(robot.effort_limit)[ia])
    head = tr["tool_velocity"].values
    assert np.linalg.norm(head[i, :3]) > 1.0 and np.linalg.norm(head[j_end, :3]) < 1e-4
    # the swing-back leaves the follow-through's end at rest, continuously
    np.testing.assert_allclose(dq[j_end + 1], 0.0, atol=acc / rate)
    assert np.abs(tr["q"].values[j_end + 1] - tr["q"].values[j_end]).max() < 1e-3


def test_a_start_with_the_hammer_in_the_torso_is_refused(robot):
    """A raised posture whose hammer lies inside the chest (the legs held at half-sitting, so that only the
    upper body can move and the hand's pose fixes the hammer's) is refused before anything is planned,
    naming CHEST_LINK1 and HAMMER_LINK and the depth, which coal confirms at that posture."""
    task = load_task(EXAMPLES / "paper_nailing.toml")
    task = dc.replace(task, ik=dc.replace(task.ik, com_weight=0.0))
    legs = tuple(
        (n, math.degrees(v)) for n, v in zip(robot.joint_names, robot.half_sitting(), strict=True) if "LEG" in n
    )
    r = task.postures["raised"]
    inside = dc.replace(
        r,
        hand=dc.replace(r.hand, position=(0.28, 0.30, 1.15), rpy_deg=(0.0, -175.0, 20.0)),
        joints_deg=r.joints_deg + legs,
    )
    task = dc.replace(task, postures={**task.postures, "raised": inside})
    with pytest.raises(DesignError) as exc:
        design(task, robot=robot, collision_pairs=self_collision_pairs)
    msg = str(exc.value)
    assert msg.startswith("posture 'raised': ")
    m = next(p for p in msg.split("; ") if "CHEST_LINK1 and HAMMER_LINK overlap by" in p)
    depth = float(m.split("overlap by ")[1].split(" mm")[0]) / 1000
    assert depth > 0.01
    # coal at the posture the IK solved (the same IK, without the check)
    off = dc.replace(task, checks=dc.replace(task.checks, self_collision=False))
    from impactlog.design.posture import KeyPostures, TaskContext

    p = KeyPostures(TaskContext(off, robot)).get("raised")
    model = robot.model
    geom = pin.buildGeomFromUrdf(model, str(robot.urdf_path), pin.GeometryType.COLLISION)
    qp = pin.neutral(model)
    qp[:7] = p.base
    for name, v in zip(robot.joint_names, p.q, strict=True):
        qp[model.joints[model.getJointId(name)].idx_q] = v
    data, gdata = model.createData(), pin.GeometryData(geom)
    pin.updateGeometryPlacements(model, data, geom, gdata, qp)
    idx = {n: [k for k, g in enumerate(geom.geometryObjects) if model.frames[g.parentFrame].name == n] for n in
           ("CHEST_LINK1", "HAMMER_LINK")}  # fmt: skip
    d = min(
        coal.distance(
            geom.geometryObjects[a].geometry,
            coal.Transform3s(gdata.oMg[a].rotation, gdata.oMg[a].translation),
            geom.geometryObjects[b].geometry,
            coal.Transform3s(gdata.oMg[b].rotation, gdata.oMg[b].translation),
            coal.DistanceRequest(),
            coal.DistanceResult(),
        )
        for a in idx["CHEST_LINK1"]
        for b in idx["HAMMER_LINK"]
    )
    assert d == pytest.approx(-depth, abs=1e-3)


def test_without_pairs_the_check_is_not_skipped_silently(robot):
    """The self-collision check on and no pair list given: an error, not a design without the check; with
    the check off the report says it was not checked."""
    task = load_task(EXAMPLES / "paper_nailing.toml")
    with pytest.raises(DesignError, match=r"needs the simulator's link pairs"):
        design(task, robot=robot)
    off = design(dc.replace(task, checks=dc.replace(task.checks, self_collision=False)), robot=robot)
    assert "self-collision NOT checked (checks.self_collision = false)" in off.notes
    assert off.closest_approach is None


def test_chest_as_a_design_variable_and_the_ik_keeps_the_clearance(robot):
    """CHEST_JOINT1 among the impact joints and free in the postures: q̇f is the minimum-norm J⁺ twist over
    seven joints (the chest moves at impact), and the IK keeps 5 mm between CHEST_LINK1 and WAIST_LINK,
    which it brings to 1.8 mm without the clearance rows (measured with Pinocchio's coal distances)."""
    task = load_task(EXAMPLES / "paper_nailing.toml")
    free_chest = {k: dc.replace(p, joints_deg=(("CHEST_JOINT0", 0.0),)) for k, p in task.postures.items()}
    imp = dc.replace(task.impact, joints=("CHEST_JOINT1", *task.impact.joints))
    task = dc.replace(task, postures=free_chest, impact=imp)
    d = design(task, robot=robot, collision_pairs=self_collision_pairs)
    assert d.ok, [v.message for v in d.violations]
    k = d.impact_joints.index("CHEST_JOINT1")
    assert abs(d.dq_impact[k]) > 0.05
    assert d.tool_speed_at_impact_mps == pytest.approx(1.33, abs=0.05)
    model = robot.model
    geom = pin.buildGeomFromUrdf(model, str(robot.urdf_path), pin.GeometryType.COLLISION)
    link = [model.frames[g.parentFrame].name for g in geom.geometryObjects]
    for a in range(len(link)):
        for b in range(len(link)):
            if link[a] == "CHEST_LINK1" and link[b] == "WAIST_LINK":
                geom.addCollisionPair(pin.CollisionPair(a, b))
    data, gdata = model.createData(), pin.GeometryData(geom)
    for name in ("raised", "strike"):
        p = d.postures[name]
        qp = pin.neutral(model)
        qp[:7] = p.base
        for jn, v in zip(robot.joint_names, p.q, strict=True):
            qp[model.joints[model.getJointId(jn)].idx_q] = v
        pin.computeDistances(model, data, geom, gdata, qp)
        assert min(r.min_distance for r in gdata.distanceResults) >= task.checks.min_clearance_m - 1e-4, name


def test_auto_placement_finds_where_the_feet_belong(robot):
    """downward_blow with its feet moved 0.2 m forward and placement = "auto": the designer moves them back
    0.2 m (the grid's best: the start 1.4 deg outside the bands there, 28 deg where they were put), says so,
    and the designed soles (Pinocchio FK of the trial) stand where it says."""
    from impactlog.design.placement import shifted

    task = load_task(EXAMPLES / "downward_blow.toml")
    away = dc.replace(shifted(task, 0.2, 0.0), placement="auto")
    d = design(away, robot=robot, collision_pairs=self_collision_pairs)
    where = next(c for c in d.changes if c["what"] == "placement")
    assert where["shift_m"] == pytest.approx([-0.2, 0.0])
    assert where["score_deg"] < where["score_at_task_placement_deg"]
    assert where["message"].startswith("placement auto: feet moved by (-0.20, +0.00) m to rsole")
    for f in task.feet:  # back where the example puts them
        assert where["feet_m"][f.name] == pytest.approx(list(f.position), abs=1e-9)
        m = _frame(robot, _pin_q(robot, d.trial, 0), robot.soles[f.name].frame)
        assert m.translation[:2] == pytest.approx(list(f.position), abs=1e-6)
    assert d.ok, [v.message for v in d.violations]


def test_a_timed_follow_through_is_warned(paper, robot):
    """The follow-through decelerates the arm through where the nail is (as when it meets none): with the
    timed swing-back the designer warns and names the remedy; with the on-contact trigger it does not."""
    (w,) = [v for v in paper.warnings if v.kind == "swing_back"]
    assert paper.task.swing_back.trigger == "timed" and paper.task.swing_back.start_velocity == "follow_through"
    assert w.value == pytest.approx(paper.trial.meta["follow_through_s"]) and w.time_s == paper.impact_time_s
    assert 'trigger = "on_contact"' in w.message and "follow-through" in w.message
    task = load_task(EXAMPLES / "paper_nailing.toml")
    task = dc.replace(task, swing_back=dc.replace(task.swing_back, trigger="on_contact"))
    assert not [
        v for v in design(task, robot=robot, collision_pairs=self_collision_pairs).warnings if v.kind == "swing_back"
    ]
