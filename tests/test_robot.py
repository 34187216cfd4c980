"""Tests of RobotModel: loading other URDFs with a mapping, mesh paths, errors, the ``robot`` command."""
# ruff: noqa: E501  (embedded URDF lines and exact error messages are kept whole)

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import trimesh

from impactlog import cli, dynamics, kinematics
from impactlog.errors import ModelError
from impactlog.robot import RobotModel, load_robot

# fmt: off
LINKS = (  # name, centre of mass, mass [kg], ixx, iyy, izz [kg m^2] (products 0), visual mesh
    ("pelvis", "0 0 0.05", "4.0", "0.05", "0.04", "0.03", "package://kogata_description/meshes/pelvis.stl"),
    ("torso", "0 0 0.15", "6.0", "0.1", "0.1", "0.05", "../meshes/torso.stl"),
    ("z_thigh", "0 0 -0.15", "2.0", "0.02", "0.02", "0.005", "ABSOLUTE"),
    ("a_shank", "0 0 -0.15", "1.5", "0.015", "0.015", "0.004", None),
    ("r_foot", "0.02 0 -0.03", "0.8", "0.002", "0.003", "0.003", None),
    ("l_leg", "0 0 -0.3", "3.0", "0.05", "0.05", "0.01", None),
    ("spinner", "0 0.05 0", "0.5", "0.001", "0.001", "0.001", None),
    ("slider", "0.05 0 0", "0.3", "0.001", "0.001", "0.001", None),
)
MOVING_JOINTS = (  # name, type, parent, child, origin xyz, origin rpy, axis, limit attributes
    ("waist_yaw", "revolute", "pelvis", "torso", "0 0 0.1", "0 0 0", "0 0 1", 'lower="-1" upper="1" velocity="2" effort="50"'),
    ("r_hip", "revolute", "pelvis", "z_thigh", "0 -0.08 0", "0.1 0 0", "0 -1 0", 'lower="-2" upper="1" velocity="3" effort="80"'),
    ("r_knee", "revolute", "z_thigh", "a_shank", "0 0 -0.3", "-0.1 0 0", "0 1 0", 'lower="0" upper="2.5" velocity="4" effort="80"'),
    ("r_ankle", "revolute", "a_shank", "r_foot", "0 0 -0.3", "0 0 0", "0.6 0.8 0", 'lower="-1" upper="1" velocity="3" effort="40"'),
    ("l_hip", "revolute", "pelvis", "l_leg", "0 0.08 0", "0 0 0", "0 1 0", 'lower="-2" upper="1" velocity="3" effort="80"'),
    ("head_spin", "continuous", "torso", "spinner", "0 0 0.4", "0 0 0.3", "0 0 1", 'velocity="6" effort="5"'),
    ("arm_slide", "prismatic", "torso", "slider", "0.1 0 0.3", "0 0.2 0", "1 0 0", 'lower="0" upper="0.2" velocity="0.5" effort="100"'),
)
# fmt: on


def _link(name: str, com: str, mass: str, ixx: str, iyy: str, izz: str, mesh: str | None) -> str:
    """One link of ``OTHER_URDF`` with its inertia (diagonal in the link frame) and its visual mesh if any."""
    visual = f'    <visual><geometry><mesh filename="{mesh}"/></geometry></visual>\n' if mesh else ""
    inertia = f'<inertia ixx="{ixx}" ixy="0" ixz="0" iyy="{iyy}" iyz="0" izz="{izz}"/>'
    return f'  <link name="{name}">\n    <inertial><origin xyz="{com}"/><mass value="{mass}"/>{inertia}</inertial>\n{visual}  </link>\n'


def _moving_joint(name: str, kind: str, parent: str, child: str, xyz: str, rpy: str, axis: str, limit: str) -> str:
    """One moving joint of ``OTHER_URDF`` (four lines of URDF)."""
    return (
        f'  <joint name="{name}" type="{kind}">\n'
        f'    <parent link="{parent}"/><child link="{child}"/><origin xyz="{xyz}" rpy="{rpy}"/><axis xyz="{axis}"/>\n'
        f"    <limit {limit}/>\n"
        "  </joint>\n"
    )


OTHER_URDF = (
    """<?xml version="1.0"?>
<robot name="kogata">
"""
    + "".join(_link(*k) for k in LINKS)
    + """  <link name="r_ankle_ft"/>
  <link name="r_sole_frame"/>
  <link name="l_sole_frame"/>
  <link name="tip"/>
"""
    + "".join(_moving_joint(*j) for j in MOVING_JOINTS)
    + """  <joint name="ft_fix" type="fixed"><parent link="r_foot"/><child link="r_ankle_ft"/><origin xyz="0 0 -0.04"/></joint>
  <joint name="rsole_fix" type="fixed"><parent link="r_foot"/><child link="r_sole_frame"/><origin xyz="0.02 0 -0.07"/></joint>
  <joint name="lsole_fix" type="fixed"><parent link="l_leg"/><child link="l_sole_frame"/><origin xyz="0.02 0 -0.67"/></joint>
  <joint name="tip_fix" type="fixed"><parent link="slider"/><child link="tip"/><origin xyz="0.12 0 0"/></joint>
</robot>
"""
)

MAPPING = """
[robot]
name = "kogata-test"
[sensors]
rfsensor = { frame = "r_ankle_ft", kind = "force" }
[soles.rsole]
frame = "r_sole_frame"
sensor = "rfsensor"
size = [0.2, 0.1]
[soles.lsole]
frame = "l_sole_frame"
[tools.pointer]
frame = "tip"
[joints.aliases]
RLEG_JOINT2 = "r_hip"
[half_sitting_deg]
r_hip = -20.0
r_knee = 40.0
"""


@pytest.fixture(scope="module")
def other(tmp_path_factory) -> Path:
    """A small robot in a ROS-like package: URDF in urdf/, meshes by package://, relative and absolute paths."""
    root = tmp_path_factory.mktemp("ws") / "kogata_description"
    (root / "urdf").mkdir(parents=True)
    (root / "meshes").mkdir()
    (root / "abs").mkdir()
    for name, extents in (("pelvis", (0.2, 0.25, 0.1)), ("torso", (0.2, 0.3, 0.3))):
        (root / "meshes" / f"{name}.stl").write_bytes(trimesh.creation.box(extents=extents).export(file_type="stl"))
    absolute = root / "abs" / "thigh.stl"
    absolute.write_bytes(trimesh.creation.box(extents=(0.06, 0.06, 0.3)).export(file_type="stl"))
    urdf = root / "urdf" / "kogata.urdf"
    urdf.write_text(OTHER_URDF.replace("ABSOLUTE", str(absolute)))
    (root / "urdf" / "kogata.toml").write_text(MAPPING)
    return urdf


def test_other_robot_joint_order_and_mapping(other) -> None:
    """Canonical order is the file's (not Pinocchio's); the mapping names sensors, soles, tools, pose."""
    robot = RobotModel(other)
    assert robot.name == "kogata-test"
    assert robot.joint_names == ("waist_yaw", "r_hip", "r_knee", "r_ankle", "l_hip", "head_spin", "arm_slide")
    pin_order = [robot.model.names[i] for i in range(2, robot.model.njoints)]
    assert pin_order != list(robot.joint_names)
    assert robot.base_link == "pelvis"
    assert robot.sensors["rfsensor"].frame == "r_ankle_ft" and robot.sensors["rfsensor"].link == "r_foot"
    np.testing.assert_allclose(
        robot.soles["rsole"].corners[:, :2], [[0.1, -0.05], [0.1, 0.05], [-0.1, 0.05], [-0.1, -0.05]]
    )
    assert robot.soles["lsole"].sensor is None
    assert robot.tools["pointer"].link == "slider"
    hs = robot.half_sitting()
    assert hs[robot.joint_index(["r_knee"])[0]] == pytest.approx(math.radians(40))
    assert robot.joint_index(["RLEG_JOINT2", "l_hip"]).tolist() == [1, 4]  # alias
    assert robot.lower[robot.joint_index(["head_spin"])[0]] == -np.inf
    assert robot.upper[robot.joint_index(["arm_slide"])[0]] == pytest.approx(0.2)
    assert robot.velocity_limit.tolist() == [2, 3, 4, 3, 3, 6, 0.5]
    assert robot.mass == pytest.approx(18.1)


def test_other_robot_kinematics_match_pinocchio(other) -> None:
    """FK, CoM and frame velocity of a robot with unaligned, continuous and prismatic joints match Pinocchio."""
    robot = RobotModel(other)
    rng = np.random.default_rng(0)
    n = 5
    q = rng.uniform(-1, 1, (n, robot.nj))
    q[:, robot.joint_index(["arm_slide"])[0]] = rng.uniform(0, 0.2, n)
    base = np.c_[rng.normal(size=(n, 3)), rng.normal(size=(n, 4))]
    base[:, 3:] /= np.linalg.norm(base[:, 3:], axis=1, keepdims=True)
    dq, bt = rng.normal(size=(n, robot.nj)), rng.normal(size=(n, 6))
    tip = kinematics.frame_pose(robot, "pointer", q, base)
    vel = kinematics.frame_velocity(robot, "tip", q, dq, base, bt)
    com = dynamics.com(robot, q, base)
    fid = robot.model.getFrameId("tip")
    for i in range(n):
        qp = robot.configuration(q[i], base[i])
        r = pin.XYZQUATToSE3(base[i]).rotation  # Pinocchio as the oracle
        v = robot.velocity(dq[i], np.r_[r.T @ bt[i, :3], r.T @ bt[i, 3:]])
        pin.forwardKinematics(robot.model, robot.data, qp, v)
        pin.updateFramePlacements(robot.model, robot.data)
        np.testing.assert_allclose(tip[i], robot.data.oMf[fid].homogeneous, atol=1e-12)
        want_v = pin.getFrameVelocity(robot.model, robot.data, fid, pin.LOCAL_WORLD_ALIGNED).vector
        np.testing.assert_allclose(vel[i], want_v, atol=1e-12)
        np.testing.assert_allclose(com[i], pin.centerOfMass(robot.model, robot.data, qp), atol=1e-12)


def test_other_robot_feet_flat_and_zmp(other) -> None:
    """Feet-flat on the mapped sole works and a static pose's ZMP is its GCoM."""
    robot = RobotModel(other)
    q = np.tile(robot.half_sitting(), (10, 1))
    z = dynamics.zmp_multibody(robot, np.arange(10) * 0.01, q)
    np.testing.assert_allclose(z, dynamics.gcom(robot, q), atol=1e-9)
    home = robot.half_sitting_base()
    assert kinematics.frame_pose(robot, "lsole", q[0], home)[2, 3] == pytest.approx(0.0, abs=1e-12)  # lowest sole
    sole = kinematics.frame_pose(robot, "rsole", q[0])
    np.testing.assert_allclose(sole, kinematics.frame_pose(robot, "rsole", q[0], home), atol=1e-12)


def test_mesh_paths_resolve(other) -> None:
    """package://, relative and absolute mesh references all resolve; yourdfpy loads the meshes."""
    robot = RobotModel(other)
    root = other.parent.parent
    assert robot.resolve_mesh("package://kogata_description/meshes/pelvis.stl") == root / "meshes" / "pelvis.stl"
    assert robot.resolve_mesh("../meshes/torso.stl").resolve() == root / "meshes" / "torso.stl"
    assert robot.resolve_mesh(str(root / "abs" / "thigh.stl")) == root / "abs" / "thigh.stl"
    assert robot.mesh_dir == root / "meshes"
    urdf = robot.urdf()
    assert len(urdf.scene.geometry) == 3
    with pytest.raises(ModelError, match=r"mesh .package://nope/x.stl. not found; searched: "):
        robot.resolve_mesh("package://nope/x.stl")


def test_shipped_meshes_load() -> None:
    """The shipped humanoid's URDF loads in yourdfpy with every mesh."""
    robot = load_robot()
    urdf = robot.urdf()
    assert len(urdf.scene.geometry) == len([p for p in robot.link_names if (robot.mesh_dir / f"{p}.stl").is_file()])
    assert robot.mesh_dir.name == "meshes"


def test_explicit_mapping_and_order(other, tmp_path) -> None:
    """A mapping passed explicitly may set the joint order."""
    order = ["l_hip", "r_hip", "r_knee", "r_ankle", "waist_yaw", "head_spin", "arm_slide"]
    m = tmp_path / "m.toml"
    m.write_text("[joints]\norder = " + json.dumps(order) + "\n")
    robot = RobotModel(other, m)
    assert list(robot.joint_names) == order
    assert robot.name == "kogata"
    q = np.zeros(7)
    q[0] = 0.5  # l_hip
    foot = kinematics.frame_pose(robot, "l_sole_frame", q, np.array([0, 0, 1.0, 0, 0, 0, 1]))
    assert foot[0, 3] == pytest.approx(0.02 * math.cos(0.5) - 0.67 * math.sin(0.5), abs=1e-12)


# --- errors -----------------------------------------------------------------------------------------
def write(tmp_path: Path, text: str, name: str = "r.urdf") -> Path:
    """Write a file into the test directory."""
    p = tmp_path / name
    p.write_text(text)
    return p


def test_error_missing_files(tmp_path) -> None:
    """Missing model files and mapping files are named."""
    with pytest.raises(
        ModelError, match="unknown robot 'nope': not a shipped model \\(tetsu\\) and no such file: nope"
    ):
        load_robot("nope")
    with pytest.raises(ModelError, match="robot model file not found \\(expected a URDF file\\): .*absent.urdf"):
        RobotModel(tmp_path / "absent.urdf")
    urdf = write(tmp_path, OTHER_URDF.replace("ABSOLUTE", "x.stl"))
    with pytest.raises(ModelError, match="mapping file not found \\(expected a TOML file\\): .*none.toml"):
        RobotModel(urdf, tmp_path / "none.toml")


def test_error_malformed_urdf(tmp_path) -> None:
    """Broken XML names line and column; a non-robot root and a broken tree are reported."""
    with pytest.raises(ModelError, match=r"malformed URDF at line 4, column 2: mismatched tag: /.*r.urdf"):
        RobotModel(write(tmp_path, '<?xml version="1.0"?>\n<robot name="x">\n  <link name="a">\n</robot>\n'))
    with pytest.raises(ModelError, match=r"not a URDF: root element is <sdf>, expected <robot>"):
        RobotModel(write(tmp_path, "<sdf><model/></sdf>"))
    with pytest.raises(ModelError, match="URDF has no <link>"):
        RobotModel(write(tmp_path, '<robot name="x"></robot>'))
    bad = '<robot name="x"><link name="a"/><joint name="j" type="revolute"><parent link="a"/><child link="zz"/><axis xyz="0 0 1"/><limit lower="0" upper="1" velocity="1" effort="1"/></joint></robot>'
    with pytest.raises(ModelError, match="cannot build a Pinocchio model: .*r.urdf"):
        RobotModel(write(tmp_path, bad))


def test_error_unknown_joint_and_frame(other) -> None:
    """Unknown joints and frames list the valid names."""
    robot = RobotModel(other)
    with pytest.raises(
        ModelError, match="unknown joint 'r_hp' for robot kogata-test; the model has: waist_yaw, r_hip, r_knee"
    ):
        robot.joint_index(["r_hip", "r_hp"])
    with pytest.raises(
        ModelError,
        match="unknown frame 'tipp' for robot kogata-test; sensors/soles/tools: rfsensor, rsole, lsole, pointer; links: pelvis, torso",
    ):
        kinematics.frame_pose(robot, "tipp", np.zeros(7))


@pytest.mark.parametrize(
    ("mapping", "message"),
    [
        (
            '[sensors]\nrfsensor = { frame = "r_ankle_fts" }',
            r"\[sensors\] rfsensor: frame 'r_ankle_fts' not in the URDF; its links: pelvis, torso",
        ),
        (
            '[sensors]\nrfsensor = { frame = "r_ankle_ft", kind = "torque" }',
            r"\[sensors\] rfsensor: kind 'torque'; expected 'force' or 'imu'",
        ),
        (
            '[soles.rsole]\nframe = "r_sole_frame"\nsensor = "rfsensr"',
            r"\[soles.rsole\] sensor 'rfsensr' is not a sensor of the model; sensors: ",
        ),
        (
            '[soles.rsole]\nframe = "r_sole_frame"\ncorners = [[0, 0, 0]]',
            r"\[soles.rsole\] corners: expected 4 points x y z, found shape \(1, 3\)",
        ),
        ('[tools.hammer]\nframe = "hammer_head"', r"\[tools.hammer\]: frame 'hammer_head' not in the URDF"),
        (
            '[joints]\norder = ["r_hip"]',
            r"\[joints\] order must list every movable joint once; unknown: \[\], missing: \[",
        ),
        (
            '[joints.aliases]\nRLEG_JOINT0 = "r_hipp"',
            r"\[joints.aliases\] RLEG_JOINT0 = 'r_hipp': no such joint; the model has: waist_yaw",
        ),
        ("[half_sitting_deg]\nknee = 3.0", r"unknown joint 'knee' for robot kogata"),
        ('[robot]\nbase_link = "torso"', r"mapping says base_link = 'torso' but the URDF's root link is 'pelvis'"),
        ("[robot\nname = 1", r"malformed mapping TOML: .*bad.toml"),
    ],
)
def test_error_mapping(other, tmp_path, mapping, message) -> None:
    """Every mapping mistake is reported with the table, the value and the valid choices."""
    m = write(tmp_path, mapping, "bad.toml")
    with pytest.raises(ModelError, match=message):
        RobotModel(other, m)


def test_error_base_shape() -> None:
    """A zero quaternion is rejected with the sample index."""
    robot = load_robot()
    with pytest.raises(ModelError, match="base quaternion of zero norm at sample 0"):
        robot.configuration(robot.half_sitting(), np.zeros(7))


# --- the command --------------------------------------------------------------------------------------
def test_robot_command_json(capsys) -> None:
    """``impactlog robot --json`` prints the documented keys with the half-sitting numbers."""
    assert cli.main(["robot", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert {"name", "dof", "mass_kg", "joints", "half_sitting", "sensors", "tools", "soles"} <= set(d)
    assert d["name"] == "tetsu" and d["dof"] == 30 and d["mass_kg"] == pytest.approx(58.0)
    assert set(d["joints"][0]) >= {"name", "axis", "lower", "upper", "velocity"}
    assert d["joints"][3] == {**d["joints"][3], "name": "RLEG_JOINT3", "axis": "y"}
    assert d["joints"][3]["upper"] == pytest.approx(math.radians(150))
    assert d["half_sitting"]["waist_z_m"] == pytest.approx(0.6487, abs=5e-5)
    assert d["half_sitting"]["com_m"][2] == pytest.approx(0.81, abs=0.005)
    assert [s["name"] for s in d["sensors"]] == ["rfsensor", "lfsensor", "rhsensor", "lhsensor", "gsensor", "gyrometer"]
    assert d["tools"][0]["frame"] == "hammer_head"
    assert [s["name"] for s in d["soles"]] == ["rsole", "lsole"]


def test_robot_command_text_and_other_model(other, capsys) -> None:
    """The text table lists joints with degrees; another URDF by path works; errors exit 1 in one line."""
    assert cli.main(["robot"]) == 0
    out = capsys.readouterr().out
    assert "robot tetsu: 30 DOF, 58.00 kg" in out and "RARM_JOINT0" in out and "-180.0" in out
    assert cli.main(["robot", str(other), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["name"] == "kogata-test" and d["dof"] == 7
    axes = {j["name"]: j["axis"] for j in d["joints"]}
    assert axes["r_hip"] == "-y" and axes["arm_slide"] == "prismatic x" and axes["r_ankle"] == "0.600 0.800 0.000"
    spin = next(j for j in d["joints"] if j["name"] == "head_spin")
    assert spin["lower"] is None and spin["upper"] is None and spin["velocity"] == 6.0  # continuous: no limits
    assert cli.main(["robot", "missing.urdf"]) == 1
    err = capsys.readouterr().err
    assert (
        err.strip()
        == "impactlog: error: unknown robot 'missing.urdf': not a shipped model (tetsu) and no such file: missing.urdf"
    )
