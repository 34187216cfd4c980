"""Tests of the shipped humanoid's generator: regeneration, public dimensions, half-sitting numbers."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import trimesh

from impactlog import dynamics, kinematics
from impactlog.robot import humanoid, load_robot


@pytest.fixture(scope="module")
def robot():
    """The shipped humanoid."""
    return load_robot()


def test_regenerate_matches_committed(tmp_path: Path) -> None:
    """Regenerating from the parameter table gives the committed URDF, mapping and meshes."""
    humanoid.generate(tmp_path)
    shipped = humanoid.DATA_DIR
    assert (tmp_path / "tetsu.urdf").read_text() == (shipped / "tetsu.urdf").read_text()
    assert (tmp_path / "tetsu.toml").read_text() == (shipped / "tetsu.toml").read_text()
    new = sorted(p.name for p in (tmp_path / "meshes").glob("*.stl"))
    assert new == sorted(p.name for p in (shipped / "meshes").glob("*.stl"))
    for name in new:
        a = trimesh.load(tmp_path / "meshes" / name)
        b = trimesh.load(shipped / "meshes" / name)
        assert a.vertices.shape == b.vertices.shape, name
        np.testing.assert_allclose(a.vertices, b.vertices, atol=1e-6, err_msg=name)


def test_joint_table_hrp2(robot) -> None:
    """30 joints with HRP-2 names in id order and the public limits (left side mirrored)."""
    assert robot.nj == 30
    legs = [f"{s}LEG_JOINT{i}" for s in "RL" for i in range(6)]
    arms = [f"{s}ARM_JOINT{i}" for s in "RL" for i in range(7)]
    assert robot.joint_names == (*legs, "CHEST_JOINT0", "CHEST_JOINT1", "HEAD_JOINT0", "HEAD_JOINT1", *arms)
    deg = dict(zip(robot.joint_names, zip(np.degrees(robot.lower), np.degrees(robot.upper), strict=True), strict=True))
    assert deg["RLEG_JOINT0"] == pytest.approx((-45, 30))
    assert deg["LLEG_JOINT0"] == pytest.approx((-30, 45))
    assert deg["RLEG_JOINT3"] == pytest.approx((-2, 150))
    assert deg["LARM_JOINT1"] == pytest.approx((-10, 95))
    assert deg["RARM_JOINT0"] == pytest.approx((-180, 60))
    assert deg["RARM_JOINT6"] == pytest.approx((-57.2958, 57.2958))
    assert np.all(robot.velocity_limit > 2.0) and np.all(robot.velocity_limit < 8.0)
    assert np.all(robot.effort_limit > 0)


def test_joint_axes(robot) -> None:
    """Yaw joints turn about z, roll about x, pitch about y (HRP-2 axes)."""
    tree = robot.tree
    axis = {robot.joint_names[c]: tree.axis[k] for k, c in enumerate(tree.column)}
    for name, want in (
        ("RLEG_JOINT0", (0, 0, 1)),
        ("LLEG_JOINT1", (1, 0, 0)),
        ("RLEG_JOINT3", (0, 1, 0)),
        ("CHEST_JOINT1", (0, 1, 0)),
        ("RARM_JOINT2", (0, 0, 1)),
        ("LARM_JOINT5", (0, 1, 0)),
    ):
        np.testing.assert_allclose(axis[name], want, atol=1e-12, err_msg=name)


def test_half_sitting_numbers(robot) -> None:
    """Half-sitting: soles on z = 0 at y = ±0.095, waist z = 0.3 cos26° + 0.3 cos24° + 0.105, CoM ≈ 0.81, 58 kg."""
    q, base = robot.half_sitting(), robot.half_sitting_base()
    waist = 0.3 * math.cos(math.radians(26)) + 0.3 * math.cos(math.radians(24)) + 0.105
    assert base[2] == pytest.approx(waist, abs=1e-12)
    assert base[2] == pytest.approx(0.6487, abs=5e-5)
    for sole, y in (("rsole", -0.095), ("lsole", 0.095)):
        pose = kinematics.frame_pose(robot, sole, q, base)
        assert pose[2, 3] == pytest.approx(0.0, abs=1e-12)
        assert pose[1, 3] == pytest.approx(y, abs=1e-12)
        np.testing.assert_allclose(pose[:3, :3], np.eye(3), atol=1e-12)  # flat
    assert robot.mass == pytest.approx(58.0, abs=1e-9)
    c = dynamics.com(robot, q, base)
    assert c[2] == pytest.approx(0.81, abs=0.005)
    assert abs(c[0] - 0.03) < 0.03  # over the feet


def test_symmetric_pose_com_y(robot) -> None:
    """In a left-right symmetric pose the body's CoM is at y = 0; only the hammer moves it."""
    q = robot.half_sitting()
    base = robot.half_sitting_base()
    c = dynamics.com(robot, q, base)
    hammer = kinematics.frame_pose(robot, "HAMMER_LINK", q, base)
    m = robot.model.inertias[robot.model.getJointId("RARM_JOINT5")]  # wrist link + hammer merged
    assert m.mass > 0.44
    # hammer CoM in its own link frame, from the parameter table
    spec = next(lk for lk in humanoid.tables()[1] if lk.name == "HAMMER_LINK")
    c_h = hammer[:3, :3] @ humanoid.link_inertia(spec)[0] + hammer[:3, 3]
    body_y = c[1] * robot.mass - 0.44 * c_h[1]
    assert body_y == pytest.approx(0.0, abs=1e-9)  # URDF numbers are rounded to 1e-10


def test_height_width(robot) -> None:
    """Standing straight the robot is 1.54 m tall; arms out it spans 0.62 m at the shoulders."""
    z = np.zeros(robot.nj)
    base = np.array([0, 0, 0.705, 0, 0, 0, 1.0])
    top = 0.0
    for link in robot.link_names:
        mesh = trimesh.load(robot.mesh_dir / f"{link}.stl") if (robot.mesh_dir / f"{link}.stl").is_file() else None
        if mesh is None:
            continue
        pose = kinematics.frame_pose(robot, link, z, base)
        pts = mesh.vertices @ pose[:3, :3].T + pose[:3, 3]
        top = max(top, pts[:, 2].max())
    assert top == pytest.approx(1.54, abs=0.01)
    sh = kinematics.frame_pose(robot, "RARM_JOINT0", z, base)[1, 3]
    assert 2 * (abs(sh) + 0.06) == pytest.approx(0.62, abs=0.01)


def test_hammer_geometry(robot) -> None:
    """Striking face 0.23 m along the wrist x axis, its normal towards wrist -z; hammer 0.44 kg."""
    q = robot.half_sitting()
    wrist = kinematics.frame_pose(robot, "RARM_JOINT5", q)
    head = kinematics.frame_pose(robot, "hammer_head", q)
    rel = np.linalg.inv(wrist) @ head
    np.testing.assert_allclose(rel[:3, 3], (0.23, 0.0, 0.0), atol=1e-12)
    np.testing.assert_allclose(rel[:3, 2], (0.0, 0.0, -1.0), atol=1e-12)
    spec = next(lk for lk in humanoid.tables()[1] if lk.name == "HAMMER_LINK")
    assert spec.mass == 0.44


def test_inertias_from_solids(robot) -> None:
    """Link inertias in the URDF are those of the solids, physically valid (triangle inequality)."""
    for lk in humanoid.tables()[1]:
        com, inertia = humanoid.link_inertia(lk)
        ev = np.linalg.eigvalsh(inertia)
        assert np.all(ev > 0), lk.name
        assert ev[0] + ev[1] >= ev[2] - 1e-12, lk.name
    jid = robot.model.getJointId("RLEG_JOINT3")
    shank = next(lk for lk in humanoid.tables()[1] if lk.name == "RLEG_LINK3")
    np.testing.assert_allclose(robot.model.inertias[jid].inertia, humanoid.link_inertia(shank)[1], atol=1e-9)
    assert robot.model.inertias[jid].mass == pytest.approx(shank.mass)
    assert isinstance(robot.model.inertias[jid], pin.Inertia)
