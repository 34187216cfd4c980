"""Tests of the OpenHRP VRML model reader and its URDF export (impactlog.robot.vrml)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy
from checks import message_of
from hypothesis import given
from hypothesis import strategies as st
from strategies import FILE_PROPERTIES

from impactlog import cli
from impactlog.errors import ModelError, ParseError
from impactlog.robot import vrml
from impactlog.robot.vrml import UNBOUNDED, export_urdf, find_soles, read_vrml

DATA = Path(__file__).parents[1] / "sample_logs" / "openhrp_samplerobot"
SAMPLE = DATA / "sample.wrl"

# The OpenHRP PROTOs, as a model file declares them (trimmed to the fields the tests use).
PROTOS = """#VRML V2.0 utf8
PROTO Joint [
  exposedField SFVec3f    translation 0 0 0
  exposedField SFRotation rotation    0 0 1 0
  exposedField SFVec3f    center      0 0 0
  exposedField MFNode     children    []
  exposedField SFString   jointType   ""
  exposedField SFInt32    jointId     -1
  exposedField SFVec3f    jointAxis   0 0 1
  exposedField MFFloat    llimit      []
  exposedField MFFloat    ulimit      []
  exposedField MFFloat    lvlimit     []
  exposedField MFFloat    uvlimit     []
  exposedField SFFloat    gearRatio   1
  exposedField MFFloat    climit      []
  exposedField SFFloat    torqueConst 1
]
{ Transform { translation IS translation rotation IS rotation children IS children } }
PROTO Segment [
  exposedField SFVec3f centerOfMass     0 0 0
  exposedField SFFloat mass             0
  exposedField MFFloat momentsOfInertia [ 0 0 0 0 0 0 0 0 0 ]
  exposedField MFNode  children         [ ]
]
{ Group { children IS children } }
PROTO Humanoid [
  exposedField SFString name         ""
  exposedField MFString info         [ ]
  exposedField MFNode   humanoidBody [ ]
  exposedField MFNode   joints       [ ]
  exposedField MFNode   segments     [ ]
]
{ Transform { children IS humanoidBody } }
PROTO ForceSensor [
  exposedField SFVec3f    maxForce    -1 -1 -1
  exposedField SFVec3f    translation 0 0 0
  exposedField SFRotation rotation    0 0 1 0
  exposedField SFInt32    sensorId    -1
]
{ Transform { translation IS translation rotation IS rotation } }
"""


def _write(root: Path, files: dict[str, str]) -> Path:
    for rel, text in files.items():
        p = root / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(text)
    return root / next(iter(files))


def _pin_fk(urdf: Path, model: vrml.VrmlModel, q: np.ndarray, base: np.ndarray) -> dict[str, np.ndarray]:
    """World poses of the frames named like the model's links and sensors, from Pinocchio."""
    pm = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
    pd = pm.createData()
    idx = {pm.names[i]: pm.joints[i].idx_q for i in range(2, pm.njoints)}
    names = [*model.link_names, *(s.name for s in model.sensors)]
    out = {n: np.zeros((len(q), 4, 4)) for n in names}
    for k in range(len(q)):
        qp = np.zeros(pm.nq)
        qp[:7] = base[k]
        for c, name in enumerate(model.joint_names):
            qp[idx[name]] = q[k, c]
        pin.framesForwardKinematics(pm, pd, qp)
        for n in names:
            out[n][k] = pd.oMf[pm.getFrameId(n, pin.BODY)].homogeneous
    return out


def _yourdfpy_fk(urdf: Path, model: vrml.VrmlModel, q: np.ndarray) -> dict[str, np.ndarray]:
    """Poses of the links and sensors relative to the root link, from yourdfpy."""
    u = yourdfpy.URDF.load(str(urdf), load_meshes=False)
    names = [*model.link_names, *(s.name for s in model.sensors)]
    out = {n: np.zeros((len(q), 4, 4)) for n in names}
    for k in range(len(q)):
        u.update_cfg({name: q[k, c] for c, name in enumerate(model.joint_names)})
        for n in names:
            out[n][k] = u.get_transform(n, model.root.link)
    return out


def _random_state(rng: np.random.Generator, n: int, nj: int) -> tuple[np.ndarray, np.ndarray]:
    q = rng.uniform(-math.pi, math.pi, (n, nj))
    base = np.hstack([rng.normal(size=(n, 3)), rng.normal(size=(n, 4))])
    base[:, 3:] /= np.linalg.norm(base[:, 3:], axis=1, keepdims=True)
    return q, base


# ------------------------------------------------------------------------------------------- sample


@pytest.fixture(scope="module")
def sample() -> vrml.VrmlModel:
    """The OpenHRP sample robot (shipped in sample_logs/openhrp_samplerobot), read once."""
    return read_vrml(SAMPLE)


SAMPLE_JOINTS = [
    # (jointId, name, axis) as written in sample.wrl; jointAxis missing -> the PROTO default 0 0 1
    (0, "RLEG_HIP_R", "x"), (1, "RLEG_HIP_P", "y"), (2, "RLEG_HIP_Y", "z"), (3, "RLEG_KNEE", "y"),
    (4, "RLEG_ANKLE_P", "y"), (5, "RLEG_ANKLE_R", "x"),
    (6, "RARM_SHOULDER_P", "y"), (7, "RARM_SHOULDER_R", "x"), (8, "RARM_SHOULDER_Y", "z"),
    (9, "RARM_ELBOW", "y"), (10, "RARM_WRIST_Y", "z"), (11, "RARM_WRIST_P", "y"), (12, "RARM_WRIST_R", "x"),
    (13, "LLEG_HIP_R", "x"), (14, "LLEG_HIP_P", "y"), (15, "LLEG_HIP_Y", "z"), (16, "LLEG_KNEE", "y"),
    (17, "LLEG_ANKLE_P", "y"), (18, "LLEG_ANKLE_R", "x"),
    (19, "LARM_SHOULDER_P", "y"), (20, "LARM_SHOULDER_R", "x"), (21, "LARM_SHOULDER_Y", "z"),
    (22, "LARM_ELBOW", "y"), (23, "LARM_WRIST_Y", "z"), (24, "LARM_WRIST_P", "y"), (25, "LARM_WRIST_R", "x"),
    (26, "WAIST_P", "y"), (27, "WAIST_R", "x"), (28, "CHEST", "z"),
]  # fmt: skip
AXES = {"x": [1.0, 0.0, 0.0], "y": [0.0, 1.0, 0.0], "z": [0.0, 0.0, 1.0]}


def test_sample_joints_names_axes(sample) -> None:
    """29 rotate joints in jointId order with the file's axes, plus the free root WAIST."""
    assert sample.root.name == "WAIST" and sample.root.type == "free"
    assert len(sample.joints) == 30
    assert sample.joint_names == [n for _, n, _ in SAMPLE_JOINTS]
    for jid, name, axis in SAMPLE_JOINTS:
        j = sample.joint(name)
        assert (j.type, j.joint_id) == ("rotate", jid)
        np.testing.assert_array_equal(j.axis, AXES[axis], err_msg=name)


def test_sample_limits_masses_offsets(sample) -> None:
    """No limits in the file (unbounded), total mass 130.8 kg, segment masses and offsets as written."""
    lim = sample.limits()
    assert np.all(lim["lower"] == -np.inf) and np.all(lim["upper"] == np.inf)
    assert np.all(lim["velocity_lower"] == -np.inf) and np.all(lim["velocity_upper"] == np.inf)
    assert sample.total_mass == pytest.approx(130.8, abs=1e-12)
    assert sample.root_pose[:3, 3].tolist() == [0.0, 0.0, 0.7135]
    chest = sample.joint("WAIST_R")
    assert (chest.link, chest.mass) == ("WAIST_LINK2", 30.0)
    np.testing.assert_array_equal(chest.com, [0.11, 0.0, 0.25])
    np.testing.assert_array_equal(chest.inertia, np.eye(3))
    assert sample.joint("CHEST").origin[:3, 3].tolist() == [0.0, 0.0, 0.35]
    assert sample.joint("LARM_SHOULDER_P").origin[:3, 3].tolist() == [0.0, 0.21, 0.0]
    assert sample.joint("RLEG_HIP_Y").origin[:3, 3].tolist() == [0.0, 0.0, -0.3535]
    assert [(s.name, s.kind, s.link) for s in sample.sensors] == [
        ("gsensor", "acceleration", "WAIST_LINK0"),
        ("gyrometer", "gyro", "WAIST_LINK0"),
        ("VISION_SENSOR1", "vision", "WAIST_LINK3"),
        ("VISION_SENSOR2", "vision", "WAIST_LINK3"),
    ]
    assert sample.sensors[2].attrs["name"] == "LeftCamera"
    assert len(sample.visuals) == 49
    assert sample.notes == (f"3 ROUTE statement(s) in {SAMPLE} ignored",)


def test_sample_fk_by_hand(sample) -> None:
    """At q = 0 the right ankle is 0.3535 + 0.3 m below the hip, 0.09 m right of the waist; knee bends back."""
    fk = sample.forward_kinematics(np.zeros(29))
    np.testing.assert_allclose(fk["RLEG_LINK6"][0][:3, 3], [0.0, -0.09, 0.7135 - 0.6535], atol=1e-15)
    # knee +90 deg about +y turns the shank (0 0 -0.3) to (-0.3 0 0): backwards, as knees bend
    q = np.zeros(29)
    q[3] = math.pi / 2
    p = sample.forward_kinematics(q)["RLEG_LINK6"][0][:3, 3]
    np.testing.assert_allclose(p, [-0.3, -0.09, 0.7135 - 0.3535], atol=1e-12)


def test_sample_urdf_fk_matches_pinocchio_and_yourdfpy(sample, tmp_path: Path) -> None:
    """FK of every link and sensor frame: VRML tree == Pinocchio == yourdfpy to 1e-9 (random q, base)."""
    urdf = export_urdf(sample, tmp_path)
    q, base = _random_state(np.random.default_rng(7), 12, 29)
    ours = sample.forward_kinematics(q, base)
    theirs = _pin_fk(urdf, sample, q, base)
    for name, poses in theirs.items():
        np.testing.assert_allclose(poses, ours[name], atol=1e-9, rtol=0, err_msg=name)
    ours0 = sample.forward_kinematics(q, np.tile([0, 0, 0, 0, 0, 0, 1.0], (len(q), 1)))
    for name, poses in _yourdfpy_fk(urdf, sample, q).items():
        np.testing.assert_allclose(poses, ours0[name], atol=1e-9, rtol=0, err_msg=name)


def test_sample_com_matches_pinocchio(sample, tmp_path: Path) -> None:
    """The CoM from the VRML tree equals Pinocchio's on the exported URDF (random q and base) to 1e-12."""
    pm = pin.buildModelFromUrdf(str(export_urdf(sample, tmp_path)), pin.JointModelFreeFlyer())
    pd = pm.createData()
    idx = [pm.joints[pm.getJointId(n)].idx_q for n in sample.joint_names]
    q, base = _random_state(np.random.default_rng(11), 8, 29)
    ours = sample.com(q, base)
    for k in range(len(q)):
        cfg = np.zeros(pm.nq)
        cfg[:7], cfg[idx] = base[k], q[k]
        np.testing.assert_allclose(pin.centerOfMass(pm, pd, cfg), ours[k], atol=1e-12, rtol=0)


def test_sample_urdf_inertia_and_limits_in_pinocchio(sample, tmp_path: Path) -> None:
    """Pinocchio sees 130.8 kg, the WAIST_LINK2 CoM and unbounded (largest double) limits."""
    pm = pin.buildModelFromUrdf(str(export_urdf(sample, tmp_path)), pin.JointModelFreeFlyer())
    assert pin.computeTotalMass(pm) == pytest.approx(130.8, abs=1e-12)
    assert pm.nq == 7 + 29
    assert np.all(pm.upperPositionLimit[7:] == UNBOUNDED) and np.all(pm.lowerPositionLimit[7:] == -UNBOUNDED)
    body = pm.inertias[pm.getJointId("WAIST_R")]
    assert body.mass == 30.0
    np.testing.assert_array_equal(body.lever, [0.11, 0.0, 0.25])


def test_sample_yourdfpy_loads_visuals(sample, tmp_path: Path) -> None:
    """yourdfpy builds the visual scene: one geometry per VRML shape."""
    u = yourdfpy.URDF.load(str(export_urdf(sample, tmp_path)), load_meshes=True)
    assert len(u.scene.geometry) == 49
    assert set(u.actuated_joint_names) == set(sample.joint_names)


def test_sample_soles_from_foot_geometry(sample) -> None:
    """The sole is the bottom face of the 0.25 x 0.14 x 0.01 foot box at (0.055, 0, -0.05) in the ankle link."""
    soles = {s.name: s for s in find_soles(sample)}
    assert set(soles) == {"rsole", "lsole"}
    r = soles["rsole"]
    assert r.link == "RLEG_LINK6" and soles["lsole"].link == "LLEG_LINK6"
    np.testing.assert_allclose(r.pose[:3, 3], [0.055, 0.0, -0.055], atol=1e-12)
    np.testing.assert_allclose(r.corners, [[0.125, -0.07, 0], [0.125, 0.07, 0], [-0.125, 0.07, 0], [-0.125, -0.07, 0]],
                               atol=1e-12)  # fmt: skip


def test_load_robot_dispatches_wrl(sample, tmp_path: Path, monkeypatch) -> None:
    """load_robot("sample.wrl") gives a RobotModel in jointId order with 130.8 kg, sensors and soles."""
    from impactlog.robot import load_robot

    monkeypatch.setenv("IMPACTLOG_CACHE_DIR", str(tmp_path))
    robot = load_robot(SAMPLE)
    assert tuple(robot.joint_names) == tuple(sample.joint_names)
    assert robot.mass == pytest.approx(130.8, abs=1e-12)
    assert {n: s.kind for n, s in robot.sensors.items()} == {"gsensor": "imu", "gyrometer": "imu"}
    assert set(robot.soles) == {"rsole", "lsole"}
    assert robot.urdf_path.parent.parent == tmp_path / "vrml"
    assert vrml.load_vrml(SAMPLE) is robot  # converted once, then cached


# ------------------------------------------------------------------ the walking pattern on the sample


def _multibody_zmp(urdf: Path, t_s: np.ndarray, q: np.ndarray, names: list[str], base: np.ndarray) -> np.ndarray:
    """ZMP on z = 0 from the rate of change of centroidal momentum (Pinocchio), velocities by central
    differences on the configuration manifold."""
    pm = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
    pd = pm.createData()
    idx = {pm.names[i]: pm.joints[i].idx_q for i in range(2, pm.njoints)}
    n = len(t_s)
    cfg = np.zeros((n, pm.nq))
    cfg[:, :7] = base
    for c, name in enumerate(names):
        cfg[:, idx[name]] = q[:, c]
    v = np.zeros((n, pm.nv))
    for k in range(n):
        a, b = max(k - 1, 0), min(k + 1, n - 1)
        v[k] = pin.difference(pm, cfg[a], cfg[b]) / (t_s[b] - t_s[a])
    acc = np.gradient(v, t_s, axis=0)
    mass, g = pin.computeTotalMass(pm), 9.80665
    out = np.zeros((n, 2))
    for k in range(n):
        pin.computeCentroidalMomentumTimeVariation(pm, pd, cfg[k], v[k], acc[k])
        c, f, dl = pd.com[0], pd.dhg.linear + [0.0, 0.0, mass * g], pd.dhg.angular
        out[k] = [c[0] - (dl[1] + c[2] * f[0]) / f[2], c[1] + (dl[0] - c[2] * f[1]) / f[2]]
    return out


def test_gopos000_multibody_zmp_vs_pattern(sample, tmp_path: Path) -> None:
    """The real gopos000 walk on sample.wrl: multibody ZMP vs the pattern's .zmp, RMS 31.3 / 7.1 mm (x / y).

    Almost all of x is a constant offset already there at t = 0, standing still (ZMP = GCoM): this
    file's mass distribution puts the CoM 30.5 mm ahead of where the pattern generator's simplified
    model put it; the rest (9.3 mm x, 7.1 mm y) is the dynamic error of the cart-table model.
    """
    from impactlog import parsers

    trial = parsers.read(DATA / "samplerobot-gopos000.pos", robot=sample.joint_names)
    assert trial["q"].columns == tuple(sample.joint_names)
    q, base, ref = trial["q"], trial["base"], trial["zmp_ref"]
    assert ref.frame == "world" and len(q.t_ns) == 1999
    assert np.array_equal(q.t_ns, base.t_ns) and np.array_equal(q.t_ns, ref.t_ns)
    zmp = _multibody_zmp(export_urdf(sample, tmp_path), q.t_s, q.values, sample.joint_names, base.values)
    d = zmp - ref.values[:, :2]
    rms = np.sqrt(np.mean(d**2, axis=0))
    np.testing.assert_allclose(rms, [0.0313, 0.0071], atol=0.0005)
    np.testing.assert_allclose(d[0], [0.0311, -0.0005], atol=0.0005)  # standing still: static offset
    gcom0 = sample.com(q.values[:1], base.values[:1])[0, :2] - ref.values[0, :2]
    np.testing.assert_allclose(gcom0, [0.0305, 0.0000], atol=0.0005)  # ... which is the GCoM's offset
    rms_dyn = np.sqrt(np.mean((d - d.mean(axis=0)) ** 2, axis=0))
    np.testing.assert_allclose(rms_dyn, [0.0093, 0.0071], atol=0.0005)
    assert np.abs(d - d.mean(axis=0)).max() < 0.03  # never more than 3 cm of dynamic error


def test_gopos000_zmp_agrees_with_dynamics(sample, tmp_path: Path, monkeypatch) -> None:
    """impactlog.dynamics.zmp_multibody on load_robot("sample.wrl") gives this test's Pinocchio ZMP to 1e-5 m
    (interior samples; the first and last two use one-sided differences that the two routes take differently)."""
    from impactlog import dynamics, parsers
    from impactlog.robot import load_robot

    monkeypatch.setenv("IMPACTLOG_CACHE_DIR", str(tmp_path))
    robot = load_robot(SAMPLE)
    trial = parsers.read(DATA / "samplerobot-gopos000.pos", robot=robot)
    q, base = trial["q"], trial["base"]
    ours = _multibody_zmp(robot.urdf_path, q.t_s, q.values, list(robot.joint_names), base.values)
    theirs = dynamics.zmp_multibody(robot, q.t_s, q.values, base.values)
    np.testing.assert_allclose(theirs[2:-2, :2], ours[2:-2], atol=1e-5, rtol=0)


def test_gopos000_in_rerun_with_the_vrml_robot(tmp_path: Path, monkeypatch) -> None:
    """`impactlog view gopos000.pos --robot sample.wrl --save x.rrd`: the recording, read back with Rerun's
    reader, draws the 49 shapes of the file; the foot box has the file's 0.25 x 0.14 x 0.01 m size."""
    from rerun.chunk import RrdReader

    from impactlog.cli import main

    monkeypatch.setenv("IMPACTLOG_CACHE_DIR", str(tmp_path / "cache"))
    out = tmp_path / "gopos.rrd"
    assert main(["view", str(DATA / "samplerobot-gopos000.pos"), "--robot", str(SAMPLE), "--save", str(out)]) == 0
    shapes, foot = set(), None
    for chunk in RrdReader(out).stream():
        parts = chunk.entity_path.split("/")
        if "visual_geometries" in parts and parts[-1].startswith("visual_"):
            shapes.add("/".join(parts[parts.index("visual_geometries") :]))
            rb = chunk.to_record_batch()
            if chunk.entity_path.endswith("RLEG_LINK6/visual_1") and "Boxes3D:half_sizes" in rb.schema.names:
                foot = rb.column("Boxes3D:half_sizes").to_pylist()[-1][0]
    assert len(shapes) == 49
    np.testing.assert_allclose(foot, [0.125, 0.07, 0.005], rtol=1e-7)  # float32 in Rerun


# ------------------------------------------------------------------------ a multi-file model (Inline)

MAIN = (
    PROTOS
    + """
EXTERNPROTO Gyro [
  exposedField SFVec3f    translation
  exposedField SFRotation rotation
  exposedField SFInt32    sensorId
] [ "missing/nothere.wrl#Gyro", "protos/sensors.wrl#Gyro" ]
DEF Bot Humanoid {
  name "bot"
  info [ "test robot" ]
  humanoidBody [
    DEF BASE Joint {
      jointType "free"
      translation 0 0 1.0
      children [
        DEF imu Gyro { translation 0.1 0 0.2 sensorId 0 }
        DEF BASE_LINK Segment {
          mass 10 centerOfMass 0 0 0.1
          momentsOfInertia [ 0.1 0 0 0 0.2 0 0 0 0.3 ]
          children [ Inline { url "parts/body.wrl" } ]
        }
        DEF R_HIP Joint {
          jointType "rotate" jointAxis 2 0 0 jointId 1
          translation 0 -0.1 0 rotation 0 0 1 0.3
          llimit [ -0.5 ] ulimit [ 0.6 ] lvlimit [ -3 ] uvlimit [ 2.5 ]
          climit [ 4 ] gearRatio 100 torqueConst 0.05
          children [
            Transform {
              translation 0 0 -0.05 rotation 1 0 0 0.2
              children DEF THIGH Segment {
                mass 2 centerOfMass 0 0 -0.1
                momentsOfInertia [ 0.02 0 0 0 0.02 0 0 0 0.01 ]
                children Inline { url [ "parts/leg.wrl" ] }
              }
            }
            DEF R_SLIDE Joint {
              jointType "slide" jointAxis 0 0 1 jointId 0
              translation 0 0 -0.3
              llimit [ -0.1 ] ulimit [ 0.05 ]
              children [
                DEF R_FOOT Segment {
                  mass 1 centerOfMass 0.05 0 -0.02
                  momentsOfInertia [ 0.001 0 0 0 0.002 0 0 0 0.002 ]
                  children DEF FOOT_SHAPE Shape {
                    appearance Appearance { material Material { diffuseColor 0 0 1 transparency 0.25 } }
                    geometry Box { size 0.2 0.1 0.02 }
                  }
                }
                DEF rfsensor ForceSensor { translation 0 0 -0.01 rotation 0 1 0 3.141592653589793 sensorId 0 }
                DEF R_TOE Joint {
                  jointType "fixed" translation 0.1 0 0
                  children [ DEF TOE Segment { mass 0.5 centerOfMass 0.02 0 0 } ]
                }
              ]
            }
          ]
        }
        DEF L_HIP Joint {
          jointType "rotate" jointAxis 0 1 0 jointId 2
          translation 0 0.1 0
          children [
            DEF L_THIGH Segment {
              mass 2 centerOfMass 0 0 -0.1
              momentsOfInertia [ 0.02 0 0 0 0.02 0 0 0 0.01 ]
              children [
                Inline { url "parts/leg.wrl" } USE FOOT_SHAPE
                DEF lhsensor ForceSensor { translation 0 0 -0.2 rotation 1 0 0 0.5 sensorId 1 }
              ]
            }
            Inline { url "parts/lknee.wrl" }
          ]
        }
      ]
    }
  ]
}
"""
)
BODY = """#VRML V2.0 utf8
Transform { translation 0 0 0.2 children Shape { geometry Sphere { radius 0.1 } } }
"""
LEG = """#VRML V2.0 utf8
# a leg part: DEF/USE inside an Inline'd file, and a nested Inline relative to this file
DEF BONE Shape {
  appearance DEF RED Appearance { material Material { diffuseColor 1 0 0 } }
  geometry Cylinder { radius 0.03 height 0.25 }
}
Transform { translation 0 0 -0.2 children [
  Shape { appearance USE RED geometry Cone { bottomRadius 0.04 height 0.08 } }
  Transform { translation 0 0 0.5 children USE BONE }
] }
Inline { url "sub/knee.wrl" }
"""
KNEE = """#VRML V2.0 utf8
Transform {
  scale 2 1 1 translation 0 0 -0.25
  children Shape {
    geometry IndexedFaceSet {
      coord Coordinate { point [ 0 0 0, 0.02 0 0, 0 0.02 0, 0 0 0.02 ] }
      coordIndex [ 0 2 1 -1 0 1 3 -1 0 3 2 -1 1 2 3 -1 ]
      color Color { color [ 1 0 0, 0 1 0, 0 0 1, 1 1 1 ] }
    }
  }
}
"""
LKNEE = """#VRML V2.0 utf8
# a joint subtree in its own file, written with the main file's PROTOs
DEF L_KNEE Joint {
  jointType "rotate" jointAxis 0 1 0 jointId 3 translation 0 0 -0.3 llimit [ 0 ] ulimit [ 2.5 ]
  children DEF L_SHANK Segment { mass 1.5 centerOfMass 0 0 -0.12 momentsOfInertia [ 0.01 0 0 0 0.01 0 0 0 0.002 ] }
}
"""
SENSORS = """#VRML V2.0 utf8
PROTO Gyro [
  exposedField SFVec3f    translation 0 0 0
  exposedField SFRotation rotation    0 0 1 0
  exposedField SFInt32    sensorId    -1
]
{ Transform { translation IS translation rotation IS rotation } }
"""


@pytest.fixture()
def multi(tmp_path: Path) -> Path:
    """The multi-file model: main + 4 Inline/EXTERNPROTO files in three directories."""
    return _write(
        tmp_path / "model",
        {
            "main.wrl": MAIN,
            "parts/body.wrl": BODY,
            "parts/leg.wrl": LEG,
            "parts/sub/knee.wrl": KNEE,
            "parts/lknee.wrl": LKNEE,
            "protos/sensors.wrl": SENSORS,
        },
    )


def test_multi_file_tree(multi: Path) -> None:
    """Joints, types, axes, limits, masses and sensors of the Inline/EXTERNPROTO model."""
    m = read_vrml(multi)
    assert m.name == "bot" and m.info == ("test robot",)
    assert [j.name for j in m.joints] == ["BASE", "R_HIP", "R_SLIDE", "R_TOE", "L_HIP", "L_KNEE"]
    assert m.joint_names == ["R_SLIDE", "R_HIP", "L_HIP", "L_KNEE"]
    assert [j.type for j in m.joints] == ["free", "rotate", "slide", "fixed", "rotate", "rotate"]
    assert m.joint("L_KNEE").parent == "L_HIP" and m.joint("L_KNEE").link == "L_SHANK"
    np.testing.assert_array_equal(m.joint("R_HIP").axis, [1.0, 0.0, 0.0])  # normalised from 2 0 0
    lim = m.limits()
    np.testing.assert_array_equal(lim["lower"], [-0.1, -0.5, -np.inf, 0.0])
    np.testing.assert_array_equal(lim["upper"], [0.05, 0.6, np.inf, 2.5])
    np.testing.assert_array_equal(lim["velocity_upper"], [np.inf, 2.5, np.inf, np.inf])
    assert m.total_mass == pytest.approx(17.0, abs=1e-12)
    # THIGH sits under Transform(0 0 -0.05, rot x 0.2): its CoM moves with it
    thigh = m.joint("R_HIP")
    c, s = math.cos(0.2), math.sin(0.2)
    np.testing.assert_allclose(thigh.com, [0.0, 0.1 * s, -0.05 - 0.1 * c], atol=1e-15)
    np.testing.assert_allclose(thigh.inertia[1:, 1:], [[0.02 * c * c + 0.01 * s * s, (0.02 - 0.01) * s * c],
                                                       [(0.02 - 0.01) * s * c, 0.02 * s * s + 0.01 * c * c]],
                               atol=1e-15)  # fmt: skip
    assert m.joint("R_TOE").link == "TOE" and m.joint("R_TOE").mass == 0.5
    assert [(x.name, x.kind, x.link) for x in m.sensors] == [
        ("imu", "gyro", "BASE_LINK"),
        ("rfsensor", "force", "R_FOOT"),
        ("lhsensor", "force", "L_THIGH"),  # a sensor among a Segment's children, as in OpenHRP's sample1.wrl
    ]
    assert len(m.files) == 6 and m.files[0] == multi.resolve()


def test_multi_file_visuals(multi: Path) -> None:
    """Inline'd shapes with DEF/USE land on every link that Inlines them, with their colours."""
    m = read_vrml(multi)
    per_link = {}
    for v in m.visuals:
        per_link.setdefault(v.link, []).append(v.kind)
    assert per_link == {
        "BASE_LINK": ["sphere"],
        "THIGH": ["cylinder", "cone", "cylinder", "mesh"],
        "R_FOOT": ["box"],
        "L_THIGH": ["cylinder", "cone", "cylinder", "mesh", "box"],
    }
    thigh = [v for v in m.visuals if v.link == "THIGH"]
    assert thigh[0].rgba == (1.0, 0.0, 0.0, 1.0) and thigh[1].rgba == (1.0, 0.0, 0.0, 1.0)
    assert thigh[3].rgba == (1.0, 1.0, 1.0, 1.0)  # no Appearance: white
    np.testing.assert_array_equal(thigh[3].faces, [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    assert thigh[3].vertex_colors is not None and thigh[3].vertex_colors.shape == (4, 3)
    # USE BONE under Transform(0 0 -0.2) > Transform(0 0 0.5): 0.3 m along the segment's z (rotated 0.2 about x)
    d = thigh[2].pose[:3, 3] - thigh[0].pose[:3, 3]
    np.testing.assert_allclose(d, [0.0, -0.3 * math.sin(0.2), 0.3 * math.cos(0.2)], atol=1e-15)
    foot = [v for v in m.visuals if v.link == "R_FOOT"][0]
    assert foot.rgba == (0.0, 0.0, 1.0, 0.75)


def test_multi_file_export_and_fk(multi: Path, tmp_path: Path) -> None:
    """URDF + meshes: the slide and fixed joints, sensor frames and baked meshes load in Pinocchio and
    yourdfpy with the VRML FK to 1e-9."""
    m = read_vrml(multi)
    urdf = export_urdf(multi, tmp_path / "out")
    assert urdf == tmp_path / "out" / "bot.urdf"
    meshes = sorted(p.name for p in (tmp_path / "out" / "meshes").iterdir())
    # the cone is one file for both legs (one geometry node, rigid); the scaled knee is baked per link
    assert meshes == ["L_THIGH_3.obj", "THIGH_1.obj", "THIGH_3.obj"]
    knee = (tmp_path / "out" / "meshes" / "THIGH_3.obj").read_text().splitlines()
    v = np.array([[float(x) for x in line.split()[1:]] for line in knee if line.startswith("v ")])
    f = np.array([[int(x) for x in line.split()[1:]] for line in knee if line.startswith("f ")])
    # knee.wrl: Transform(scale 2 1 1, z -0.25) inside the THIGH segment's Transform(z -0.05, rot x 0.2)
    c, s = math.cos(0.2), math.sin(0.2)
    seg = np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    local = np.array([[0, 0, 0], [0.04, 0, 0], [0, 0.02, 0], [0, 0, 0.02]]) + [0, 0, -0.25]
    np.testing.assert_allclose(v[:, :3], local @ seg.T + [0, 0, -0.05], atol=1e-15)
    np.testing.assert_array_equal(v[:, 3:], [[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1]])  # vertex colours
    np.testing.assert_array_equal(f, [[1, 3, 2], [1, 2, 4], [1, 4, 3], [2, 3, 4]])
    q, base = _random_state(np.random.default_rng(3), 10, 4)
    ours = m.forward_kinematics(q, base)
    for name, poses in _pin_fk(urdf, m, q, base).items():
        np.testing.assert_allclose(poses, ours[name], atol=1e-9, rtol=0, err_msg=name)
    ours0 = m.forward_kinematics(q, np.tile([0, 0, 0, 0, 0, 0, 1.0], (len(q), 1)))
    for name, poses in _yourdfpy_fk(urdf, m, q).items():
        np.testing.assert_allclose(poses, ours0[name], atol=1e-9, rtol=0, err_msg=name)
    u = yourdfpy.URDF.load(str(urdf), load_meshes=True)
    assert len(u.scene.geometry) == 11  # 1 + 4 + 1 + 5 shapes
    import mujoco

    assert mujoco.MjModel.from_xml_path(str(urdf)).ngeom == 11  # collision shapes = drawn shapes, as in OpenHRP
    pm = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
    j = pm.getJointId("R_HIP")
    assert pm.lowerPositionLimit[pm.joints[j].idx_q] == -0.5 and pm.upperPositionLimit[pm.joints[j].idx_q] == 0.6
    assert pm.velocityLimit[pm.joints[j].idx_v] == 2.5
    assert pm.effortLimit[pm.joints[j].idx_v] == pytest.approx(4 * 100 * 0.05, abs=1e-12)  # climit x gear x kt
    assert pin.computeTotalMass(pm) == pytest.approx(17.0, abs=1e-12)


def test_multi_file_robot_model(multi: Path, tmp_path: Path) -> None:
    """load_vrml: RobotModel limits, force sensor and the sole found under the right foot."""
    robot = vrml.load_vrml(multi, out_dir=tmp_path / "robot")
    assert tuple(robot.joint_names) == ("R_SLIDE", "R_HIP", "L_HIP", "L_KNEE")
    np.testing.assert_array_equal(robot.lower[:2], [-0.1, -0.5])
    assert robot.sensors["rfsensor"].kind == "force" and robot.sensors["imu"].kind == "imu"
    assert robot.soles["rsole"].sensor == "rfsensor"
    np.testing.assert_allclose(robot.soles["rsole"].corners[0], [0.1, -0.05, 0.0], atol=1e-12)
    assert robot.mesh_dir == (tmp_path / "robot" / "meshes").resolve()
    assert len(robot.urdf().scene.geometry) == 11  # what the viewer draws: every shape, meshes resolved


def test_inline_parsed_once(multi: Path, monkeypatch) -> None:
    """A file Inlined twice (leg.wrl) is parsed once."""
    from impactlog.robot.vrml import parser as vrml_parser

    calls = []
    real = vrml_parser._parse_text
    monkeypatch.setattr(
        vrml_parser, "_parse_text", lambda text, label, *a: calls.append(Path(label).name) or real(text, label, *a)
    )
    read_vrml(multi)
    assert sorted(calls) == sorted(["main.wrl", "sensors.wrl", "body.wrl", "leg.wrl", "knee.wrl", "lknee.wrl"])


def test_missing_inline(multi: Path) -> None:
    """A missing Inline file names every path tried and where the Inline is."""
    (multi.parent / "parts" / "sub" / "knee.wrl").unlink()
    with pytest.raises(ParseError) as e:
        read_vrml(multi)
    knee = multi.parent.resolve() / "parts" / "sub" / "knee.wrl"
    leg = multi.parent.resolve() / "parts" / "leg.wrl"
    assert str(e.value) == f"Inline file not found: tried {knee}; the Inline is at line 11, column 1 in {leg}"


def test_failed_export_leaves_nothing(multi: Path, tmp_path: Path) -> None:
    """A conversion that fails writes no file."""
    (multi.parent / "parts" / "leg.wrl").write_text(LEG.replace("height 0.08", "height -0.08"))
    out = tmp_path / "out"
    with pytest.raises(ParseError, match="malformed Cone"):
        export_urdf(multi, out)
    assert not out.exists()


# ----------------------------------------------------------------------------- model-level errors


def _model(body: str) -> str:
    return PROTOS + "DEF R Humanoid { humanoidBody [\n" + body + "\n] }\n"


@pytest.mark.parametrize(
    ("body", "error", "message"),
    [
        (
            'DEF W Joint { jointType "hinge" }',
            ModelError,
            "joint 'W': unknown jointType 'hinge' at line 42, column 7 in {path}; valid: free, fixed, rotate, slide",
        ),
        (
            'DEF W Joint { jointType "free" children DEF J Joint { jointType "free" } }',
            ModelError,
            "joint 'J': jointType 'free' is only valid for the root joint, at line 42, column 47 in {path}",
        ),
        (
            'DEF W Joint { jointType "rotate" }',
            ModelError,
            "root joint 'W' is 'rotate'; supported root joint types: free, fixed (line 42, column 7 in {path})",
        ),
        (
            'DEF W Joint { jointType "free" children [ DEF A Joint { jointType "rotate" jointId 0 }'
            ' DEF B Joint { jointType "rotate" jointId 0 } ] }',
            ModelError,
            "jointId 0 is used by both 'A' and 'B' (line 42, column 94 in {path})",
        ),
        (
            'DEF W Joint { jointType "free" children DEF A Joint { jointType "rotate" jointAxis 0 0 0 } }',
            ParseError,
            "malformed field 'jointAxis' of joint 'A': the axis is 0 0 0 at line 42, column 84 in {path}",
        ),
        (
            'DEF W Joint { jointType "free" children DEF A Joint { jointType "rotate" llimit [1] ulimit [0] } }',
            ModelError,
            "joint 'A': llimit 1.0 > ulimit 0.0 at line 42, column 47 in {path}",
        ),
        (
            'DEF W Joint { jointType "free" children Segment { momentsOfInertia [ 1 0 0 0 1 0 0 0 ] } }',
            ParseError,
            "malformed field 'momentsOfInertia' of Segment None: expected 9 numbers (3x3 row-major), "
            "found 8 at line 42, column 68 in {path}",
        ),
        (
            'DEF W Joint { jointType "free" children Segment { momentsOfInertia [ 1 2 0 0 1 0 0 0 1 ] } }',
            ParseError,
            "malformed field 'momentsOfInertia' of Segment None: not symmetric "
            "([[1.0, 2.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]) at line 42, column 68 in {path}",
        ),
        (
            'DEF W Joint { jointType "free" children Segment { mass -2 } }',
            ParseError,
            "malformed field 'mass' of Segment None: negative (-2.0) at line 42, column 41 in {path}",
        ),
        (
            'Joint { jointType "free" }',
            ModelError,
            "Joint without a DEF name at line 42, column 1 in {path}; OpenHRP names joints by DEF",
        ),
        (
            'DEF W Joint { jointType "free" children Shape { geometry IndexedFaceSet {\n'
            "coord Coordinate { point [ 0 0 0, 1 0 0, 0 1 0 ] } coordIndex [ 0 1 3 -1 ] } } }",
            ParseError,
            "malformed field 'coordIndex': index 3 is out of range for 3 points (valid 0..2, -1 ends a face) "
            "at line 43, column 63 in {path}",
        ),
    ],
)
def test_model_errors(tmp_path: Path, body: str, error: type, message: str) -> None:
    """Each invalid model gives its message with the line and column."""
    path = tmp_path / "bad.wrl"
    path.write_text(_model(body))
    assert message_of(error, read_vrml, path) == message.format(path=path.resolve())


def test_user_proto_expands_with_is_values(tmp_path: Path) -> None:
    """An instance of a model's own PROTO stands for its body, with IS fields from the instance or defaults."""
    proto = (
        "PROTO Rod [ field SFFloat len 0.3 field SFColor col 1 1 0 ] {\n"
        "  Transform { translation 0 0 0.1 children Shape {\n"
        "    appearance Appearance { material Material { diffuseColor IS col } }\n"
        "    geometry Cylinder { radius 0.01 height IS len } } } }\n"
    )
    body = 'DEF W Joint { jointType "free" children Segment { mass 1 children [ Rod { len 0.5 } Rod { } ] } }'
    path = tmp_path / "rod.wrl"
    path.write_text(_model(body).replace("#VRML V2.0 utf8\n", "#VRML V2.0 utf8\n" + proto, 1))
    m = read_vrml(path)
    assert [(v.kind, v.size, v.rgba) for v in m.visuals] == [
        ("cylinder", (0.01, 0.5), (1.0, 1.0, 0.0, 1.0)),
        ("cylinder", (0.01, 0.3), (1.0, 1.0, 0.0, 1.0)),
    ]
    assert m.visuals[0].pose[:3, 3].tolist() == [0.0, 0.0, 0.1]


R, G = [1, 0, 0], [0, 1, 0]


@pytest.mark.parametrize(
    ("fields", "want"),
    [
        ("colorPerVertex FALSE", [R] * 3 + [G] * 6),  # one colour per face, in order
        ("colorPerVertex FALSE colorIndex [ 1 0 ]", [G] * 3 + [R] * 6),
        ("colorIndex [ 0 1 1 -1 1 0 0 1 -1 ]", [R, G, G, G, R, R, G, R, G]),  # per corner, as coordIndex
    ],
)
def test_faceset_colour_layouts(tmp_path: Path, fields: str, want: list) -> None:
    """Per-face and per-corner IndexedFaceSet colours: each triangle gets its own three coloured vertices."""
    body = (
        'DEF W Joint { jointType "free" children Shape { geometry IndexedFaceSet {\n'
        "  coord Coordinate { point [ 0 0 0, 1 0 0, 1 1 0, 0 1 0 ] } coordIndex [ 0 1 2 -1 0 2 3 1 -1 ]\n"
        f"  color Color {{ color [ 1 0 0, 0 1 0 ] }} {fields} }} }} }}"
    )
    path = tmp_path / "c.wrl"
    path.write_text(_model(body))
    (v,) = read_vrml(path).visuals
    assert v.faces.tolist() == [[0, 1, 2], [3, 4, 5], [6, 7, 8]]  # the triangle, then the quad's fan
    np.testing.assert_array_equal(v.vertices, [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 0, 0], [1, 1, 0], [0, 1, 0],
                                               [0, 0, 0], [0, 1, 0], [1, 0, 0]])  # fmt: skip
    np.testing.assert_array_equal(v.vertex_colors, want)


def test_faceset_bad_colour_index(tmp_path: Path) -> None:
    """A colour index past the Color list is refused with its location."""
    body = (
        'DEF W Joint { jointType "free" children Shape { geometry IndexedFaceSet {\n'
        "  coord Coordinate { point [ 0 0 0, 1 0 0, 1 1 0 ] } coordIndex [ 0 1 2 ]\n"
        "  color Color { color [ 1 0 0 ] } colorIndex [ 0 0 5 ] } } }"
    )
    path = tmp_path / "c.wrl"
    path.write_text(_model(body))
    assert message_of(ParseError, read_vrml, path) == (
        "malformed field 'colorIndex': index 5 is out of range for 1 colours (valid 0..0) "
        f"at line 44, column 46 in {path.resolve()}"
    )


def test_notes_list_what_is_not_converted(tmp_path: Path) -> None:
    """Nothing is dropped in silence: ignored Joint fields, PROTOs, geometry and colours are in the notes."""
    body = (
        'DEF W Joint { jointType "free" children [\n'
        '  DEF A Joint { jointType "rotate" jointId 2 center 0 0 1 }\n'
        "  DEF X ExtraJoint { }\n"
        '  Shape { geometry Text { string "hi" } }\n'
        "  Shape { geometry IndexedFaceSet { coord Coordinate { point [ 0 0 0, 1 0 0, 0 1 0 ] } coordIndex [ 0 1 2 ]\n"
        "    color Color { color [ 1 0 0 ] } } }\n"
        "  PointLight { }\n"
        "] }"
    )
    path = tmp_path / "notes.wrl"
    path.write_text(
        _model(body).replace("#VRML V2.0 utf8\n", "#VRML V2.0 utf8\nPROTO ExtraJoint [ ] { Group { } }\n", 1)
    )
    m = read_vrml(path)
    p = path.resolve()
    assert m.notes == (
        f"joint 'A': center (0.0, 0.0, 1.0) ignored (OpenHRP semantics) at line 44, column 9 in {p}",
        f"ExtraJoint at line 45, column 9 in {p} is not converted",
        "jointIds are not contiguous from 0: missing [0, 1]",
        f"geometry Text at line 46, column 20 in {p} is not converted",
        f"IndexedFaceSet at line 47, column 20 in {p}: fewer colours than points (Material colour used)",
    )


OLD_PROTOS = """#VRML V2.0 utf8
PROTO Joint [ exposedField SFVec3f translation 0 0 0 exposedField MFNode children [ ]
  exposedField SFString jointType "" exposedField SFString jointAxis "Z" exposedField SFInt32 jointId -1 ]
{ Transform { translation IS translation children IS children } }
PROTO Humanoid [ exposedField SFVec3f translation 0 0 0 exposedField SFRotation rotation 0 0 1 0
  exposedField MFNode humanoidBody [ ] ]
{ Transform { translation IS translation rotation IS rotation children IS humanoidBody } }
"""


def test_old_string_axes_and_humanoid_transform(tmp_path: Path) -> None:
    """Old files give jointAxis as "X"/"Y"/"Z"; the Humanoid's own transform places the root."""
    path = tmp_path / "old.wrl"
    path.write_text(
        OLD_PROTOS + "Humanoid { translation 1 2 0 rotation 0 0 1 1.5707963267948966 humanoidBody DEF W Joint {\n"
        '  jointType "free" translation 0 0 0.5 children [ DEF A Joint { jointType "rotate" jointAxis "Y" jointId 0 }\n'
        '  DEF B Joint { jointType "slide" jointId 1 } ] } }\n'
    )
    m = read_vrml(path)
    np.testing.assert_array_equal(m.joint("A").axis, [0.0, 1.0, 0.0])
    np.testing.assert_array_equal(m.joint("B").axis, [0.0, 0.0, 1.0])  # the PROTO default "Z"
    np.testing.assert_allclose(m.root_pose[:3, 3], [1.0, 2.0, 0.5], atol=1e-15)
    np.testing.assert_allclose(m.root_pose[:3, :3], [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-15)
    path.write_text(path.read_text().replace('jointAxis "Y"', 'jointAxis "W"'))
    assert message_of(ParseError, read_vrml, path) == (
        f"malformed field 'jointAxis' of joint 'A': expected \"X\", \"Y\" or \"Z\", found 'W' "
        f"at line 9, column 94 in {path.resolve()}"
    )


def test_no_humanoid(tmp_path: Path) -> None:
    """A file without a Humanoid or a top-level Joint says what it expected."""
    path = tmp_path / "empty.wrl"
    path.write_text(PROTOS + "Transform { }\n")
    assert message_of(ModelError, read_vrml, path) == (
        f"no Humanoid node and 0 top-level Joint nodes (expected a Humanoid or one root Joint) in {path}"
    )


# ------------------------------------------------------------------------ property: random chains


@st.composite
def chains(draw):
    """A random serial chain: per joint a type, an axis, a translation and a rotation."""
    n = draw(st.integers(1, 5))
    joints = []
    num = st.floats(-1.0, 1.0, allow_nan=False).map(lambda x: round(x, 6))
    for _ in range(n):
        joints.append(
            dict(
                type=draw(st.sampled_from(["rotate", "rotate", "slide", "fixed"])),
                axis=[draw(num) for _ in range(3)],
                t=[draw(num) for _ in range(3)],
                r=[draw(num) for _ in range(3)] + [draw(st.floats(-math.pi, math.pi).map(lambda x: round(x, 6)))],
            )
        )
    return joints


def _chain_text(joints: list[dict]) -> str:
    inner = ""
    for k in reversed(range(len(joints))):
        j = joints[k]
        axis = j["axis"] if np.linalg.norm(j["axis"]) > 1e-3 else [0, 0, 1]
        r = j["r"] if np.linalg.norm(j["r"][:3]) > 1e-3 else [0, 0, 1, j["r"][3]]
        inner = (
            f'DEF J{k} Joint {{ jointType "{j["type"]}" jointId {k} jointAxis {" ".join(map(str, axis))}\n'
            f"  translation {' '.join(map(str, j['t']))} rotation {' '.join(map(str, r))}\n"
            f"  children [ DEF S{k} Segment {{ mass 1 centerOfMass 0.1 0 0 momentsOfInertia [1 0 0 0 1 0 0 0 1] }}\n"
            f"  {inner} ] }}"
        )
    return _model(f'DEF ROOT Joint {{ jointType "free" children [ {inner} ] }}')


@FILE_PROPERTIES
@given(joints=chains(), seed=st.integers(0, 2**31))
def test_random_chains_roundtrip(tmp_path: Path, joints: list[dict], seed: int) -> None:
    """VRML -> URDF -> Pinocchio keeps the FK of every link of random chains to 1e-9."""
    path = tmp_path / "chain.wrl"
    path.write_text(_chain_text(joints))
    m = read_vrml(path)
    urdf = export_urdf(m, tmp_path / "out")
    q, base = _random_state(np.random.default_rng(seed), 3, len(m.joint_names))
    ours = m.forward_kinematics(q, base)
    for name, poses in _pin_fk(urdf, m, q, base).items():
        np.testing.assert_allclose(poses, ours[name], atol=1e-9, rtol=0, err_msg=name)


# ----------------------------------------------------------------------------------- command line


def test_robot_command_exports_urdf(tmp_path: Path, capsys) -> None:
    """impactlog robot sample.wrl --export-urdf DIR writes the URDF and its mapping; the model has the
    sample robot's 29 joints, 30 links, 130.8 kg, 49 shapes from 1 file, RLEG_KNEE unbounded about +y."""
    m = read_vrml(SAMPLE)
    assert (len(m.joint_names), len(m.joints), len(m.visuals), len(m.files)) == (29, 30, 49, 1)
    assert f"{m.total_mass:.3f}" == "130.800"
    knee = next(j for j in m.movable if j.name == "RLEG_KNEE")
    lim = m.limits()
    k = m.movable.index(knee)
    assert (knee.joint_id, knee.type, tuple(knee.axis)) == (3, "rotate", (0.0, 1.0, 0.0))
    assert (lim["lower"][k], lim["upper"][k]) == (-math.inf, math.inf)
    assert cli.main(["robot", str(SAMPLE), "--export-urdf", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert out.rstrip().endswith(f"wrote {tmp_path / 'sample.urdf'}")
    assert (tmp_path / "sample.toml").is_file()


def test_robot_command_export_error(tmp_path: Path, capsys) -> None:
    """A bad file gives exit code 1 and a one-line error."""
    path = tmp_path / "x.wrl"
    path.write_text("#VRML V2.0 utf8\nFoo { }\n")
    assert cli.main(["robot", str(path), "--export-urdf", str(tmp_path / "out")]) == 1
    err = capsys.readouterr().err
    assert err == (
        f"impactlog: error: unknown node type or PROTO 'Foo' at line 2, column 1 in {path.resolve()}; "
        "PROTOs declared before this point: none\n"
    )
