"""The floating base of a base-less walking pattern, from its contacts (issue 15 item 3).

The pattern is generated here from the shipped robot's own feet: three steps with the base shifted
over the support foot in double support, the legs solved by a Newton IK (Pinocchio) from the true base
and feet. The base is then dropped; the estimate must keep both soles on (never under) the floor, put
the multibody ZMP inside the support polygon, and give back the true base.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from impactlog import dynamics, kinematics, names
from impactlog.contacts import base_from_contacts
from impactlog.robot import load_robot
from impactlog.spatial import matrix_to_quat
from impactlog.store import Signal, Trial

RATE_HZ = 100.0
DOUBLE_S, SINGLE_S = 1.2, 0.9
STEP_M, LIFT_M, SHIFT_M = 0.1, 0.03, 0.07


def _smooth(u: np.ndarray) -> np.ndarray:
    """Minimum-jerk blend 0 -> 1 (zero velocity and acceleration at both ends)."""
    u = np.clip(u, 0.0, 1.0)
    return u**3 * (10 - 15 * u + 6 * u**2)


def _plan(robot):
    """World poses of the base (n, 4, 4) and soles {name: (n, 4, 4)}: double support, right step, double,
    left step, double, right step (closing), double."""
    q0, b0 = robot.half_sitting(), robot.half_sitting_base()
    home = {s: kinematics.frame_pose(robot, s, q0, b0) for s in ("rsole", "lsole")}
    foot_x = {"rsole": [0.0, STEP_M, 2 * STEP_M], "lsole": [0.0, 2 * STEP_M]}
    phases = [("double", "lsole"), ("single", "rsole"), ("double", "rsole"), ("single", "lsole")]
    phases += [("double", "lsole"), ("single", "rsole"), ("double", None)]
    t = np.arange(int(round((4 * DOUBLE_S + 3 * SINGLE_S) * RATE_HZ)) + 1) / RATE_HZ
    n = len(t)
    base_xy = np.zeros((n, 2))
    feet = {s: np.repeat(home[s][None, :3, 3], n, axis=0) for s in home}
    steps = {"rsole": 0, "lsole": 0}
    bx, by = 0.0, 0.0
    t0 = 0.0
    for kind, foot in phases:
        dur = DOUBLE_S if kind == "double" else SINGLE_S
        m = t >= t0 - 1e-12
        u = _smooth((t[m] - t0) / dur)
        if kind == "double":  # the base over the coming support foot (or back between the feet)
            tx = feet["rsole"][-1, 0] / 2 + feet["lsole"][-1, 0] / 2 if foot is None else feet[foot][-1, 0]
            ty = 0.0 if foot is None else (SHIFT_M if foot == "lsole" else -SHIFT_M)
            tx -= home["rsole"][0, 3]  # the base is behind the sole centres at half-sitting
            base_xy[m] = np.c_[bx + (tx - bx) * u, by + (ty - by) * u]
            bx, by = tx, ty
        else:  # swing foot: forward one step, up and down
            steps[foot] += 1
            x0, x1 = foot_x[foot][steps[foot] - 1], foot_x[foot][steps[foot]]
            feet[foot][m, 0] = home[foot][0, 3] + x0 + (x1 - x0) * u
            feet[foot][m, 2] = LIFT_M * np.sin(np.pi * u) ** 2
            base_xy[m] = (bx, by)
        t0 += dur
    base = np.repeat(np.eye(4)[None], n, axis=0)
    base[:, :2, 3], base[:, 2, 3] = base_xy, b0[2]
    soles = {}
    for s in home:
        soles[s] = np.repeat(home[s][None], n, axis=0)
        soles[s][:, :3, 3] = feet[s]
    return t, base, soles


def _leg_ik(robot, base: np.ndarray, soles: dict[str, np.ndarray]) -> np.ndarray:
    """Joint angles (n, nj) putting each sole at its world pose for that base (Newton on each leg)."""
    q = np.tile(robot.half_sitting(), (len(base), 1))
    ident = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])
    data = robot.model.createData()
    legs = {"rsole": robot.joint_index([f"RLEG_JOINT{k}" for k in range(6)])}
    legs["lsole"] = robot.joint_index([f"LLEG_JOINT{k}" for k in range(6)])
    cur = robot.half_sitting()
    for i in range(len(base)):
        for sole, idx in legs.items():
            fid = robot.frame_id(sole)
            target = pin.SE3(np.linalg.inv(base[i]) @ soles[sole][i])
            for _ in range(30):
                cfg = robot.configuration(cur, ident)
                pin.framesForwardKinematics(robot.model, data, cfg)
                err = pin.log6(data.oMf[fid].actInv(target)).vector
                if np.linalg.norm(err) < 1e-12:
                    break
                jac = pin.computeFrameJacobian(robot.model, data, cfg, fid, pin.LOCAL)[:, robot._vidx[idx]]
                cur[idx] += np.linalg.solve(jac, err)
        q[i] = cur
    return q


@pytest.fixture(scope="module")
def walk():
    robot = load_robot()
    t, base, soles = _plan(robot)
    q = _leg_ik(robot, base, soles)
    pose = np.concatenate([base[:, :3, 3], matrix_to_quat(base[:, :3, :3])], axis=1)
    return robot, t, q, pose


def _lowest_corner(robot, q, base) -> float:
    low = np.inf
    for s in robot.soles.values():
        pose = kinematics.frame_pose(robot, s.frame, q, base)
        z = (np.einsum("nij,kj->nki", pose[:, :3, :3], s.corners) + pose[:, None, :3, 3])[..., 2]
        low = min(low, float(z.min()))
    return low


def _check(robot, t, q, est, true_base) -> None:
    assert _lowest_corner(robot, q, est.base) > -1e-3  # never under the floor by more than 1 mm
    np.testing.assert_allclose(est.base[:, :3], true_base[:, :3], atol=1e-6)  # the true base, back
    zmp = dynamics.zmp_multibody(robot, t, q, est.base)
    poly = dynamics.support_polygon(robot, q, est.base)
    margin = dynamics.zmp_margin(zmp[:, :2], poly)
    assert margin.min() > 0.005, f"ZMP {margin.min():.4f} m from the support polygon's edge"


def test_walking_pattern_lower_sole_rule(walk) -> None:
    """Without a ZMP reference: 3 steps = 3 support switches, made in double support; soles on the floor,
    ZMP inside; the old rule (right sole glued) puts the left sole 3 cm under the floor."""
    robot, t, q, true_base = walk
    est = base_from_contacts(robot, t, q)
    assert [s for _, s in est.switches] == ["lsole", "rsole", "lsole"] and est.unplanned == 0
    assert all(est.double[j] for j, _ in est.switches)
    assert "base estimated from contacts (3 support switches" in est.rule and "the lower sole" in est.rule
    _check(robot, t, q, est, true_base)
    glued = kinematics.base_from_feet(robot, q, foot="rsole")
    assert _lowest_corner(robot, q, glued) < -0.02


def test_walking_pattern_zmp_reference(walk) -> None:
    """With the pattern's ZMP reference (in the base frame, as a .zmp file): the same base, switches at
    the first double-support sample where the ZMP is in the coming support sole."""
    robot, t, q, true_base = walk
    zmp_world = dynamics.zmp_multibody(robot, t, q, true_base)
    r = kinematics.frame_pose(robot, robot.base_link, q, true_base)[:, :3, :3]
    zmp_base = np.einsum("nji,nj->ni", r, zmp_world - true_base[:, :3])
    est = base_from_contacts(robot, t, q, zmp_ref=zmp_base)
    assert "the ZMP reference (base frame)" in est.rule and len(est.switches) == 3
    _check(robot, t, q, est, true_base)
    world = base_from_contacts(robot, t, q, zmp_ref=zmp_world, zmp_frame="world")
    assert [j for j, _ in world.switches] == [j for j, _ in est.switches]


def test_a_standing_motion_keeps_the_feet_flat_base(walk) -> None:
    """Never out of double support: bit for bit the feet-flat base on the right sole, as before."""
    robot = walk[0]
    q = np.tile(robot.half_sitting(), (50, 1))
    q[:, robot.joint_index(["RARM_JOINT0"])[0]] += np.linspace(0, 1, 50)
    est = base_from_contacts(robot, np.arange(50) / 100, q)
    assert est.switches == []
    np.testing.assert_array_equal(est.base, kinematics.base_from_feet(robot, q, foot="rsole"))


def test_view_of_a_baseless_pattern_notes_the_rule(walk, tmp_path, capsys) -> None:
    """`view` of the base-less pattern draws it with the estimated base and says so."""
    from impactlog.cli import main

    robot, t, q, _ = walk
    trial = Trial({names.Q: Signal.canonical(names.Q, (t * 1e9).astype(np.int64), q, robot.joint_names)})
    trial.save(tmp_path / "walk")
    out = tmp_path / "walk.rrd"
    assert main(["view", str(tmp_path / "walk"), "--save", str(out)]) == 0
    assert out.stat().st_size > 0
    said = capsys.readouterr().out
    assert "measured: no 'base' signal: base estimated from contacts (3 support switches" in said, said


def _walk_trial(robot, t, q) -> Trial:
    """The base-less pattern as a 1 kHz log (joints splined from the 100 Hz pattern) with the right
    wrist's F/T: one 10 ms blow of 80 N."""
    from scipy.interpolate import CubicSpline

    tw = np.arange(int(round(t[-1] * 1000)) + 1) / 1000.0
    t_ns = (tw * 1e9).round().astype(np.int64)
    w = np.zeros((len(tw), 6))
    w[:, 0] = 80.0 * np.exp(-(((tw - 2.6) / 0.004) ** 2))
    return Trial(
        {
            names.Q: Signal.canonical(names.Q, t_ns, CubicSpline(t, q)(tw), robot.joint_names),
            names.wrench("rhsensor"): Signal.canonical(names.wrench("rhsensor"), t_ns, w, names.WRENCH_COLUMNS),
        }
    )


def test_analysis_of_a_baseless_walk_uses_the_contact_base(walk) -> None:
    """The analysis (and so `analyze` and the catalog) takes the contact base of a base-less walk: soles
    never under the floor by more than 1 mm, the multibody ZMP inside the support polygon at every
    force sample, the rule in the notes (the old glued right sole: ZMP outside, a sole 3 cm under)."""
    from impactlog.analysis.trial_arrays import trial_arrays

    robot, t, q, true_base = walk
    arr = trial_arrays(_walk_trial(robot, t, q), robot=robot)
    np.testing.assert_allclose(arr.base[::10, :3], true_base[:, :3], atol=1e-4)
    assert any("base estimated from contacts (3 support switches" in n for n in arr.notes), arr.notes
    assert arr.zmp_source == "multibody" and arr.base is not None and arr.polygon is not None
    trial = _walk_trial(robot, t, q)
    assert _lowest_corner(robot, trial[names.Q].values, arr.base) > -1e-3
    inner = slice(200, len(arr.t_s) - 200)  # the multibody ZMP's end samples are one-sided differences
    margins = [
        float(dynamics.zmp_margin(arr.zmp_xy[i : i + 1], arr.polygon(i))[0]) for i in range(len(arr.t_s))[inner][::10]
    ]
    assert min(margins) > 0.005, f"ZMP {min(margins):.4f} m from the support polygon's edge"


def test_analyze_of_a_baseless_walk_states_the_rule(walk, tmp_path, capsys) -> None:
    """`impactlog analyze` of the base-less walk: exit 0, the contact rule among the report's notes."""
    import json

    from impactlog.cli import main

    robot, t, q, _ = walk
    _walk_trial(robot, t, q).save(tmp_path / "walk")
    assert main(["analyze", str(tmp_path / "walk"), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert any(n.startswith("no 'base' signal: base estimated from contacts (3 support") for n in report["notes"])


def test_windowed_conversion_carries_the_contact_base(walk, tmp_path) -> None:
    """A base-less walk read in windows shorter than a step (issue 15, windows of issue 22): each window
    carries the supports decided before it, so the .rrd's base is the whole log's (to 1e-9 m; only
    float32 storage differs) where a window-by-window estimate restarted at the half-sitting place."""
    from impactlog.parsers.datalogger import write_datalogger
    from test_stream import read_rrd

    from impactlog import entities as E
    from impactlog.stream import RrdOptions, convert_log_to_rrd

    robot, t, q, true_base = walk
    t_ns = (t * 1e9).round().astype(np.int64)
    log = tmp_path / "walk"
    write_datalogger(Trial({names.Q: Signal.canonical(names.Q, t_ns, q, robot.joint_names)}), log)
    whole, _ = convert_log_to_rrd(log, tmp_path / "whole.rrd", RrdOptions(window_s=0))
    win, _ = convert_log_to_rrd(log, tmp_path / "win.rrd", RrdOptions(window_s=0.8))
    _, t_whole = read_rrd(whole)
    _, t_win = read_rrd(win)
    root = f"{E.kinematic_root(E.MEASURED)}/{robot.base_link}"
    comps = t_whole[root]
    assert {"Transform3D:translation", "Transform3D:quaternion"} <= set(comps), sorted(comps)
    for c in ("Transform3D:translation", "Transform3D:quaternion"):
        (ta, va), (tb, vb) = comps[c], t_win[root][c]
        assert np.array_equal(ta, tb) and len(ta) == len(t)
        np.testing.assert_allclose(np.asarray(vb, dtype=np.float64), np.asarray(va, dtype=np.float64), atol=1e-9)
    got = np.asarray(comps["Transform3D:translation"][1], dtype=np.float64).reshape(-1, 3)
    np.testing.assert_allclose(got, true_base[:, :3], atol=1e-5)  # the walk's own base (float32 in the file)


SAMPLES = Path(__file__).parents[1] / "sample_logs"


def _both_routes(monkeypatch, run):
    """``run()`` through the NumPy kinematics (the route before the compiled loops) and the compiled loops."""
    from impactlog import contacts

    monkeypatch.setattr(contacts, "COMPILED_MIN", 10**12)
    slow = run()
    monkeypatch.setattr(contacts, "COMPILED_MIN", 0)
    fast = run()
    return slow, fast


def _same_estimate(slow, fast) -> None:
    np.testing.assert_allclose(fast.base, slow.base, rtol=0, atol=1e-9)
    assert np.array_equal(fast.double, slow.double) and np.array_equal(fast.support, slow.support)
    assert fast.switches == slow.switches and fast.unplanned == slow.unplanned and fast.rule == slow.rule


def test_compiled_sole_poses_equal_pinocchio(walk) -> None:
    """The compiled leg chains (a long motion's route) give Pinocchio's sole placements, base at the origin."""
    from impactlog import contacts

    robot, _, q, _ = walk
    ident = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])
    data = robot.model.createData()
    rows = np.r_[0 : len(q) : 97, len(q) - 1]
    poses = contacts._SolePoses(robot, list(robot.soles.values())[:2], q, contacts._compiled(contacts.COMPILED_MIN))
    for s in poses.names:
        got = poses.at(s, 0, len(q))[rows]
        fid = robot.frame_id(s)
        for g, i in zip(got, rows, strict=True):
            pin.framesForwardKinematics(robot.model, data, robot.configuration(q[i], ident))
            np.testing.assert_allclose(g, data.oMf[fid].homogeneous, rtol=0, atol=1e-12)


def test_compiled_contact_base_equals_the_numpy_route_on_the_walk(walk, monkeypatch) -> None:
    """Both ZMP frames and the lower-sole rule, whole motion and a window with history: same decisions, base to 1e-9."""
    robot, t, q, true_base = walk
    zmp_world = dynamics.zmp_multibody(robot, t, q, true_base)
    lo, m = len(t) // 2, 300  # a window from sample lo - m, deciding from lo
    for zmp in (None, zmp_world):
        kw = {} if zmp is None else {"zmp_frame": "world"}
        slow, fast = _both_routes(
            monkeypatch, lambda zmp=zmp, kw=kw: base_from_contacts(robot, t, q, zmp_ref=zmp, **kw)
        )
        assert len(slow.switches) == 3
        _same_estimate(slow, fast)
        hist = {k: [(j - lo + m, s, w) for j, s, w in v if j < lo] for k, v in slow.anchors.items()}
        zw = None if zmp is None else zmp[lo - m :]

        def window(zw=zw, kw=kw, hist=hist):
            return base_from_contacts(
                robot, t[lo - m :] - t[lo - m], q[lo - m :], zmp_ref=zw, history=hist, decide_from=m, **kw
            )

        slow_w, fast_w = _both_routes(monkeypatch, window)
        _same_estimate(slow_w, fast_w)
        np.testing.assert_allclose(fast_w.base, slow.base[lo - m :], rtol=0, atol=1e-9)  # the whole motion's


def test_compiled_contact_base_equals_the_numpy_route_on_a_sample(monkeypatch) -> None:
    """The DataLogger sample, its base signal ignored (its zmp_ref used): the same estimate by both routes."""
    from impactlog import parsers
    from impactlog.analysis.trial_arrays import joints_for_analysis
    from impactlog.contacts import contact_base_of_trial

    robot = load_robot()
    trial = parsers.read(SAMPLES / "nailing_datalogger" / "nailing")
    t_ns = trial[names.Q].t_ns
    q = joints_for_analysis(robot, trial[names.Q], t_ns)
    slow, fast = _both_routes(monkeypatch, lambda: contact_base_of_trial(robot, trial, t_ns, q))
    _same_estimate(slow, fast)
