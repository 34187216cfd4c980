"""Soles of any robot (issue 15 item 2): from a mapping's frame + offset on a link, from the feet's
geometry when nothing names them, refused with what to add when there are none; --robot-mapping on
every command that takes --robot."""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path

import numpy as np
import pytest

from impactlog import dynamics, kinematics
from impactlog.errors import ModelError
from impactlog.robot import RobotModel
from impactlog.robot.soles import SoleWarning

L = 0.3  # thigh and shin length [m]
HIP = (0.0, 0.1, -0.05)  # hip joint origin in the pelvis frame (left; right is y < 0)
BOX = (0.2, 0.1, 0.04)  # foot collision box [m]
BOX_AT = (0.03, 0.0, -0.06)  # its centre in the foot frame
INERTIA = '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>'


def _link(name: str, geometry: str = "") -> str:
    return f'<link name="{name}"><inertial><mass value="2"/>{INERTIA}</inertial>{geometry}</link>'


def _joint(name: str, parent: str, child: str, xyz: tuple[float, float, float]) -> str:
    return (
        f'<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{xyz[0]} {xyz[1]} {xyz[2]}"/><axis xyz="0 1 0"/>'
        '<limit lower="-2" upper="2" effort="100" velocity="5"/></joint>'
    )


def _biped(feet: bool = True, mirror: bool = False) -> str:
    """A pelvis with two 3-pitch-joint legs; each foot a collision box BOX at BOX_AT (a visual sphere too),
    no sole frame."""
    box = (
        f'<collision><origin xyz="{BOX_AT[0]} {BOX_AT[1]} {BOX_AT[2]}"/>'
        f'<geometry><box size="{BOX[0]} {BOX[1]} {BOX[2]}"/></geometry></collision>'
        '<visual><geometry><sphere radius="0.03"/></geometry></visual>'
    )
    parts = ['<robot name="geo">', _link("pelvis", '<visual><geometry><box size="0.2 0.3 0.1"/></geometry></visual>')]
    for side, y in (("r", -HIP[1]), ("l", HIP[1])):
        y = -y if mirror else y  # a base frame turned half a turn (iCub's x points backwards)
        parts += [_link(f"{side}_thigh"), _link(f"{side}_shin"), _link(f"{side}_foot", box if feet else "")]
        parts.append(_joint(f"{side}_hip", "pelvis", f"{side}_thigh", (HIP[0], y, HIP[2])))
        parts.append(_joint(f"{side}_knee", f"{side}_thigh", f"{side}_shin", (0, 0, -L)))
        parts.append(_joint(f"{side}_ankle", f"{side}_shin", f"{side}_foot", (0, 0, -L)))
    return "\n".join([*parts, "</robot>"])


def _bent(theta_deg: float) -> str:
    """A half-sitting with flat feet: hip -theta, knee 2 theta, ankle -theta (ankles right under the hips)."""
    t = theta_deg
    return "\n".join(f"{s}_hip = {-t}\n{s}_knee = {2 * t}\n{s}_ankle = {-t}" for s in "rl")


@pytest.fixture
def geo(tmp_path: Path) -> Path:
    urdf = tmp_path / "geo" / "geo.urdf"
    urdf.parent.mkdir()
    urdf.write_text(_biped())
    return urdf


def test_soles_from_the_feet_collision_boxes_with_a_note(geo: Path) -> None:
    """No sole frame, no mapping: the soles are the collision boxes' bottom faces (not the visual spheres),
    found with a note; the half-sitting base stands them on the floor at the height the joint origins
    give by hand."""
    with pytest.warns(SoleWarning) as got:
        robot = RobotModel(geo)
    msg = str(got[0].message)
    assert "no sole frames (rsole/lsole) and no [soles] in its mapping: soles found from the lowest face" in msg
    assert "rsole on r_foot (collision geometry, 0.200 x 0.100 m); lsole on l_foot (collision geometry" in msg
    assert "[soles.rsole] and [soles.lsole] tables with link = ..., offset = [x, y, z]" in msg
    assert msg in robot.notes
    assert set(robot.soles) == {"rsole", "lsole"} and robot.soles["rsole"].source == "collision geometry"
    np.testing.assert_allclose(np.ptp(robot.soles["lsole"].corners, axis=0), [BOX[0], BOX[1], 0], atol=1e-12)
    foot_bottom = HIP[2] - 2 * L + BOX_AT[2] - BOX[2] / 2
    base = robot.half_sitting_base()
    assert base[2] == pytest.approx(-foot_bottom, abs=1e-12)
    q = robot.half_sitting()
    for name, y in (("rsole", -HIP[1]), ("lsole", HIP[1])):
        pose = kinematics.frame_pose(robot, name, q, base)
        np.testing.assert_allclose(pose[:3, 3], [BOX_AT[0], y, 0.0], atol=1e-12)
    z = dynamics.com(robot, q, base)[2]
    assert z > 0.3  # the CoM above the floor, not below it as with a base at z = 0


def test_feet_named_right_and_left_win_over_the_side(tmp_path: Path) -> None:
    """A base frame whose y axis points to the robot's right (iCub's root link): the soles follow the
    foot links' names (r_foot is the right foot), not the sign of y."""
    urdf = tmp_path / "mirror.urdf"
    urdf.write_text(_biped(mirror=True))
    with pytest.warns(SoleWarning, match="rsole on r_foot .*lsole on l_foot"):
        robot = RobotModel(urdf)
    assert robot.soles["rsole"].link == "r_foot" and robot.soles["lsole"].link == "l_foot"


def test_mapping_offset_puts_the_half_sitting_where_it_says(geo: Path, tmp_path: Path) -> None:
    """[soles.*] link + offset + size (the URDF has no such frame): the sole frame is added, the standing
    base of a bent-knee half-sitting is where the trigonometry of the legs and the offset put it, and
    the export writes a mapping that loads the same soles."""
    from impactlog.robot.export import export_urdf

    theta = 25.0
    off = (0.04, 0.0, -0.1)
    mapping = tmp_path / "m.toml"
    mapping.write_text(
        f"[half_sitting_deg]\n{_bent(theta)}\n"
        f'[soles.rsole]\nlink = "r_foot"\noffset = [{off[0]}, {off[1]}, {off[2]}]\nsize = [0.22, 0.12]\n'
        f'[soles.lsole]\nlink = "l_foot"\noffset = [{off[0]}, {off[1]}, {off[2]}]\n'
        "points = [[0.1, 0.06, 0], [-0.1, -0.06, 0], [0.1, -0.06, 0], [-0.1, 0.06, 0]]\n"
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error", SoleWarning)  # the mapping names them: no note
        robot = RobotModel(geo, mapping)
    assert robot.soles["rsole"].source == "mapping" and robot.soles["rsole"].link == "r_foot"
    ankle_z = HIP[2] - 2 * L * math.cos(math.radians(theta))
    base = robot.half_sitting_base()
    assert base[2] == pytest.approx(-(ankle_z + off[2]), abs=1e-12)
    q = robot.half_sitting()
    np.testing.assert_allclose(kinematics.frame_pose(robot, "rsole", q, base)[:3, 3], [off[0], -HIP[1], 0], atol=1e-12)
    lsole = robot.soles["lsole"].corners  # contact points, counter-clockwise from above
    ang = np.unwrap(np.arctan2(lsole[:, 1], lsole[:, 0]))
    assert np.all(np.diff(ang) > 0)
    poly = dynamics.support_polygon(robot, q[None], base[None])
    assert dynamics.zmp_margin(np.array([[off[0], 0.0]]), poly)[0] > 0  # between the feet: inside

    out = export_urdf(geo, tmp_path / "export", mapping=mapping)
    again = RobotModel(out)
    assert again.half_sitting_base()[2] == pytest.approx(base[2], abs=1e-12)
    np.testing.assert_allclose(again.soles["lsole"].corners, lsole)


def test_a_robot_without_soles_is_refused_naming_what_to_add(tmp_path: Path, capsys) -> None:
    """No frame, no mapping, no foot geometry: the standing base, the feet-flat base and the support
    polygon refuse, naming the mapping entries to add; `impactlog robot` still describes it."""
    from impactlog.cli import main

    urdf = tmp_path / "bare.urdf"
    urdf.write_text(_biped(feet=False).replace('<visual><geometry><box size="0.2 0.3 0.1"/></geometry></visual>', ""))
    robot = RobotModel(urdf)
    assert robot.soles == {}
    want = (
        r"needs the robot's soles, and robot geo has none \(no rsole/lsole frame, no \[soles\] in its mapping, and "
        r"none found from its geometry \(no link has collision or visual geometry to find soles from\)\); add them "
        r'to the mapping: \[soles.rsole\] link = "<right foot link>", offset = \[x, y, z\]'
    )
    with pytest.raises(ModelError, match=r"standing on the floor .*" + want):
        robot.half_sitting_base()
    q = np.zeros((3, robot.nj))
    with pytest.raises(ModelError, match=r"the feet-flat base \(no base signal\) " + want):
        kinematics.base_from_feet(robot, q)
    with pytest.raises(ModelError, match=r"the support polygon \(ZMP margin\) " + want):
        dynamics.support_polygon(robot, q, np.tile([0, 0, 1.0, 0, 0, 0, 1], (3, 1)))
    assert main(["robot", str(urdf), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["soles"] == [] and d["half_sitting"]["waist_z_m"] is None
    assert d["notes"][0].startswith("robot geo has no soles: no rsole/lsole frame")


def test_robot_mapping_flag_on_every_command_that_takes_robot(geo: Path, tmp_path: Path, capsys) -> None:
    """Every sub-command with --robot (and info, robot) has --robot-mapping; it reaches the loader."""
    import argparse

    from impactlog.cli import build_parser, main

    parser = build_parser(None)  # every command in full
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    with_robot = []
    for name, p in sub.choices.items():
        for q in [p, *(x for a in p._actions if isinstance(a, argparse._SubParsersAction) for x in a.choices.values())]:
            opts = q._option_string_actions
            if "--robot" in opts or name in ("info", "robot"):
                with_robot.append(q.prog)
                assert {"--robot-mapping", "--strict", "--allow-outside-paths"} <= set(opts), q.prog
    assert {"impactlog info", "impactlog view", "impactlog convert", "impactlog analyze", "impactlog design"} <= set(
        with_robot
    )
    mapping = tmp_path / "m.toml"
    mapping.write_text('[soles.rsole]\nlink = "r_foot"\nsize = [0.1, 0.05]\n')
    assert main(["robot", str(geo), "--robot-mapping", str(mapping), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert [(s["name"], s["source"], s["link"]) for s in d["soles"]] == [("rsole", "mapping", "r_foot")]
    assert main(["info", str(tmp_path / "x.pos"), "--robot-mapping", str(tmp_path / "none.toml")]) == 1
    assert "robot mapping file not found (expected a TOML file, --robot-mapping): " in capsys.readouterr().err


def test_mapping_sole_errors(geo: Path, tmp_path: Path) -> None:
    """A bad link, an existing frame with a link, or a malformed offset: one line naming the table."""
    for body, msg in (
        ('link = "nope"', r"\[soles.rsole\] link 'nope' is not a link of the URDF; its links: pelvis"),
        ('link = "r_foot"\nframe = "r_shin"', r"\[soles.rsole\] frame 'r_shin' already exists in the URDF"),
        ('link = "r_foot"\noffset = [1, 2]', r"\[soles.rsole\] offset: expected 3 finite numbers, found \[1, 2\]"),
        ('link = "r_foot"\npoints = [[0, 0, 0]]', r"\[soles.rsole\] points: expected 3 or more contact points"),
    ):
        m = tmp_path / "bad.toml"
        m.write_text(f"[soles.rsole]\n{body}\n")
        with pytest.raises(ModelError, match=msg):
            RobotModel(geo, m)
