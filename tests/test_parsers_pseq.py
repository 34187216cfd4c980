"""Choreonoid PoseSeq ``.pseq`` (issue 15 item 6): key poses read and interpolated as Choreonoid's
PoseSeqInterpolator does. Oracles: cubic Hermite values worked out by hand, and Pinocchio's forward
kinematics of the OpenHRP sample robot (Choreonoid's SR1) against the ankle poses Choreonoid stored
in its own sample ``SR1WalkPattern2.pseq`` (tests/data/choreonoid, MIT, see LICENSE there)."""

from __future__ import annotations

import math
import re
import warnings
from pathlib import Path

import numpy as np
import pytest

from impactlog import names, parsers
from impactlog.errors import ParseError

DATA = Path(__file__).parent / "data" / "choreonoid"
SAMPLE_ROBOT = Path(__file__).parents[1] / "sample_logs" / "openhrp_samplerobot" / "sample.wrl"


def _flow(xs: list[float]) -> str:
    return "[ " + ", ".join(repr(float(x)) if not isinstance(x, int) else str(x) for x in xs) + " ]"


def _pseq(path: Path, keys: list[dict]) -> Path:
    """A PoseSeq as Choreonoid's PoseSeq::save writes it; ``keys``: time, joints {id: q}, and optional
    maxTransitionTime, spJoints, zmp, links [(name, index, xyz, R, flags)]."""
    out = [
        "# Body pose sequence format version 1.0 defined by cnoid-Robotics",
        "",
        "type: PoseSeq",
        'name: "test"',
        'targetBody: "toy"',
        "refs: ",
    ]
    for k in keys:
        out += ["  - ", f"    time: {k['time']}"]
        if "transition" in k:
            out.append(f"    maxTransitionTime: {k['transition']}")
        out += ["    refer: ", "      type: Pose", '      name: ""']
        if k.get("joints"):
            out.append(f"      joints: {_flow(list(k['joints']))}")
            out.append(f"      q: {_flow(list(k['joints'].values()))}")
        if "sp" in k:
            out.append(f"      spJoints: {_flow(k['sp'])}")
        if "links" in k:
            out.append("      ikLinks: ")
            for name, index, xyz, rot, flags in k["links"]:
                out += ["        - ", f"          name: {name}", f"          index: {index}"]
                out += [f"          {f}: true" for f in flags]
                out.append(f"          translation: {_flow(list(xyz))}")
                out.append(f"          rotation: {_flow(list(np.asarray(rot).ravel()))}")
        if "zmp" in k:
            out += [f"      zmp: {_flow(k['zmp'])}", "      isZmpStationaryPoint: true"]
    path.write_text("\n".join(out) + "\n")
    return path


def _read(path: Path, robot: object = ("a", "b")) -> parsers.Trial:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", parsers.ParserWarning)
        return parsers.read(path, robot=list(robot) if isinstance(robot, tuple) else robot)


def _at(sig: parsers.Signal, t_s: float) -> np.ndarray:
    k = int(round(t_s * 1000))
    assert sig.t_ns[k] == k * 1_000_000
    return sig.values[k]


def test_hermite_segments_worked_by_hand(tmp_path: Path) -> None:
    """Joint a: 0 -> 1 -> 2 at t = 0, 1, 2. Key 0 is a stationary point (the motion starts from q = 0, so
    the first step 'reverses'), key 1 gets the mean slope (1 + 1) / 2 = 1 rad/s, the last key 0. The
    cubic Hermite segments: y(0.5) = h01 + h11 * 1 = 0.5 - 0.125 = 0.375; y(1.5) = h00 + h10 * 1 + 2 h01
    = 0.5 + 0.125 + 1 = 1.625. Joint b: 0 -> 1 -> 0 reverses at t = 1: velocity 0 there, so each
    segment is the symmetric smooth step, y(0.5) = y(1.5) = 0.5, y(0.25) = 3/16 * 3 - 2/64 * ... (checked
    by the formula 3 s^2 - 2 s^3)."""
    trial = _read(
        _pseq(
            tmp_path / "m.pseq",
            [
                {"time": 0, "joints": {0: 0.0, 1: 0.0}},
                {"time": 1, "joints": {0: 1.0, 1: 1.0}},
                {"time": 2, "joints": {0: 2.0, 1: 0.0}},
            ],
        )
    )
    q = trial["q"]
    assert q.columns == ("a", "b") and q.rows == 2001 and trial.role == names.ROLE_DESIGNED
    assert np.array_equal(q.t_ns, np.arange(2001) * 1_000_000)
    for t, a in ((0, 0.0), (1, 1.0), (2, 2.0), (0.5, 0.375), (1.5, 1.625)):
        assert _at(q, t)[0] == pytest.approx(a, abs=1e-12)
    for t in (0.25, 0.5, 0.8, 1.3):
        s = t if t <= 1 else 2 - t
        assert _at(q, t)[1] == pytest.approx(3 * s**2 - 2 * s**3, abs=1e-12)
    v = np.gradient(q.values[:, 0], 1e-3)
    assert v[1000] == pytest.approx(1.0, abs=2e-3) and abs(v[0]) < 2e-3 and abs(v[-1]) < 2e-3


def test_small_steps_and_stationary_keys_have_zero_velocity(tmp_path: Path) -> None:
    """A step under 1e-3 rad, or a key in spJoints, gets velocity 0: monotone keys 0, 1, 2 with the
    middle one stationary give two smooth steps (y(0.5) = 0.5, not 0.375)."""
    trial = _read(
        _pseq(
            tmp_path / "m.pseq",
            [
                {"time": 0, "joints": {0: 0.0, 1: 0.0}},
                {"time": 1, "joints": {0: 1.0, 1: 0.0005}, "sp": [0]},
                {"time": 2, "joints": {0: 2.0, 1: 1.0}},
            ],
        )
    )
    q = trial["q"]
    assert _at(q, 0.5)[0] == pytest.approx(0.5, abs=1e-12) and _at(q, 1.5)[0] == pytest.approx(1.5, abs=1e-12)
    # joint b: first step 0.0005 < 1e-3, so key 1 has velocity 0: segment 1-2 is a smooth step
    assert _at(q, 1.5)[1] == pytest.approx(0.0005 + 0.5 * (1.0 - 0.0005), abs=1e-12)


def test_max_transition_time_holds_then_moves(tmp_path: Path) -> None:
    """maxTransitionTime 0.5 on a key 2 s after the previous one: held until 1.5 s, then a smooth step
    of 0.5 s (mid value at 1.75 s), as Choreonoid inserts a copy of the previous key at time - 0.5."""
    trial = _read(
        _pseq(
            tmp_path / "m.pseq",
            [
                {"time": 0, "joints": {0: 0.2, 1: 0.0}, "zmp": [0.0, 0.0, 0.0]},
                {"time": 2, "transition": 0.5, "joints": {0: 1.2, 1: 0.0}, "zmp": [0.1, -0.2, 0.0]},
            ],
        )
    )
    q, zmp = trial["q"], trial[names.ZMP_REF]
    assert _at(q, 1.0)[0] == 0.2 and _at(q, 1.5)[0] == 0.2
    assert _at(q, 1.75)[0] == pytest.approx(0.7, abs=1e-12)
    assert _at(q, 1.6)[0] == pytest.approx(0.2 + 3 * 0.2**2 - 2 * 0.2**3, abs=1e-12)
    assert _at(zmp, 1.75).tolist() == pytest.approx([0.05, -0.1, 0.0], abs=1e-12) and _at(zmp, 0.9)[0] == 0.0


def test_never_keyed_joint_is_zero_with_a_note(tmp_path: Path) -> None:
    trial = _read(
        _pseq(tmp_path / "m.pseq", [{"time": 0, "joints": {0: 0.3}}, {"time": 1, "joints": {2: 0.1}}]),
        robot=("a", "b", "c"),
    )
    q = trial["q"]
    assert q.columns == ("a", "b", "c") and np.all(q.values[:, 1] == 0.0) and np.all(q.values[:, 0] == 0.3)
    assert "1 joint(s) never keyed, held at 0 as Choreonoid does: b" in trial.notes


def test_link_rotation_unwrapped_through_pi(tmp_path: Path) -> None:
    """Base yaw keys 3.0 and -3.0 rad: Choreonoid unwraps the second to 2pi - 3, so the base turns
    0.28 rad through pi, not 6 rad through 0. The root link (index 0) is the base, others link/<name>."""

    def rz(a: float) -> np.ndarray:
        return np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])

    trial = _read(
        _pseq(
            tmp_path / "m.pseq",
            [
                {
                    "time": 0,
                    "joints": {0: 0.0, 1: 0.0},
                    "links": [
                        ("WAIST", 0, (0, 0, 0.7), rz(3.0), ["isBaseLink"]),
                        ("RFOOT", 6, (0, -0.1, 0), np.eye(3), []),
                    ],
                },
                {
                    "time": 1,
                    "joints": {0: 0.0, 1: 0.0},
                    "links": [("WAIST", 0, (0.2, 0, 0.7), rz(-3.0), ["isBaseLink"])],
                },
            ],
        )
    )
    base = trial[names.BASE]
    qx, qy, qz, qw = _at(base, 0.5)[3:]
    assert abs(2 * math.atan2(qz, qw)) == pytest.approx(math.pi, abs=1e-9)  # yaw pi at the middle
    assert _at(base, 0.5)[0] == pytest.approx(0.1, abs=1e-12)
    assert trial["link/RFOOT"].values[-1, :3].tolist() == [0.0, -0.1, 0.0]


def test_real_choreonoid_sample_sr1_walk_pattern() -> None:
    """Choreonoid's own SR1WalkPattern2.pseq with the OpenHRP sample robot (SR1's model): 15 keys,
    13.29 s -> 13291 frames. At every key, Pinocchio's forward kinematics of the joints (the legs solved
    for the IK links) and base puts each keyed ankle where Choreonoid stored it (to 1e-9 m; 1e-8 in the
    rotation, the file keeps 9 digits), and the interpolated link/<ankle> is the stored pose too; between
    the keys the ankles follow their interpolated poses to 1e-9 m (the keyed joints interpolated put a
    foot up to 0.20 m off)."""
    from impactlog.kinematics import frame_pose
    from impactlog.robot import load_robot
    from impactlog.spatial import quat_to_matrix

    robot = load_robot(SAMPLE_ROBOT)
    path = DATA / "SR1WalkPattern2.pseq"
    trial = parsers.read(path, robot=robot)
    assert any("solved by inverse kinematics as Choreonoid does" in n for n in trial.notes)
    q, base = trial["q"], trial[names.BASE]
    for name in ("RLEG_ANKLE_R", "LLEG_ANKLE_R"):
        fk = frame_pose(robot, name, q.values, base.values)[:, :3, 3]
        assert np.abs(fk - trial[f"link/{name}"].values[:, :3]).max() < 1e-9, name
    assert q.columns == tuple(robot.joint_names) and q.rows == 13291 and trial.meta["key_poses"] == 15
    text = path.read_text()
    keys = re.split(r"\n  - \n", text)[1:]
    assert len(keys) == 15
    checked = 0
    for block in keys:
        t = float(re.search(r"^    time: (\S+)", block, re.M).group(1))
        k = int(t * 1000)
        if k / 1000 != t:
            continue  # 8.33055279 s falls between frames
        for m in re.finditer(
            r"name: ((?:R|L)LEG_ANKLE_R)\n.*?translation: \[ ([^\]]+) \]\n\s+rotation: \[ ([^\]]+)\]", block, re.S
        ):
            name = m.group(1)
            xyz = np.array([float(v) for v in m.group(2).split(",")])
            rot = np.array([float(v) for v in m.group(3).replace("\n", " ").split(",")]).reshape(3, 3)
            fk = frame_pose(robot, name, q.values[k : k + 1], base.values[k : k + 1])[0]
            assert np.abs(fk[:3, 3] - xyz).max() < 1e-9, (t, name)
            assert np.abs(fk[:3, :3] - rot).max() < 1e-8, (t, name)  # the file keeps 9 digits
            link = trial[f"link/{name}"].values[k]
            assert np.abs(link[:3] - xyz).max() < 1e-12
            assert np.abs(quat_to_matrix(link[3:]) - rot).max() < 1e-8
            checked += 1
    assert checked == 12  # every ankle key that falls on a frame (two keys are between frames)
    # a real walking pattern without its base (issue 15 item 3): the estimate from the contacts walks it as
    # Choreonoid's keys do, to 0.5 mm (the file's soles sink 0.5 mm into the floor), never under the floor
    from impactlog.contacts import base_from_contacts

    qv, bv = q.values[::10], base.values[::10]
    est = base_from_contacts(robot, q.t_s[::10], qv)
    assert [s for _, s in est.switches] == ["lsole", "rsole", "lsole", "rsole"] and est.unplanned == 0
    assert np.abs(est.base[:, :3] - bv[:, :3]).max() < 1e-3
    for sole in robot.soles.values():
        pose = frame_pose(robot, sole.frame, qv, est.base)
        assert (np.einsum("nij,kj->nki", pose[:, :3, :3], sole.corners) + pose[:, None, :3, 3])[..., 2].min() > -1e-3


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            "type: BodyMotion\nrefs: []\n",
            "not a Choreonoid PoseSeq: expected 'type: PoseSeq' at the top, found 'BodyMotion'",
        ),
        ("type: PoseSeq\nname: x\n", "a PoseSeq needs a 'refs' list of key poses, found None"),
        (
            "type: PoseSeq\nrefs: \n  - \n    time: 0\n    refer: \n      type: PronunSymbol\n      name: a\n",
            "no key pose in the PoseSeq (refs: 1, none of type Pose)",
        ),
        (
            "type: PoseSeq\nrefs: \n  - \n    time: 0\n    refer: \n      type: Pose\n      joints: [ 0, 1 ]\n"
            "      q: [ 0.1 ]\n",
            "refs[0] (time 0 s) q (2 joints): expected a list of 2 numbers, found [0.1]",
        ),
        (
            "type: PoseSeq\nrefs: \n  - \n    time: 1e9\n    refer: \n      type: Pose\n",
            "refs[0] time: time 1000000000.0 s is beyond the 3600 s a pose sequence may span",
        ),
        (
            "type: PoseSeq\nrefs: \n  - \n    time: -1\n    refer: \n      type: Pose\n",
            "refs[0] time: expected a time >= 0 [s], found -1",
        ),
        (
            "type: PoseSeq\nrefs: \n  - \n    time: 0\n    refer: \n      type: Pose\n      joints: [ 0 ]\n"
            "      q: [ .nan ]\n",
            "refs[0] (time 0 s) q (1 joints): a value is not finite ([nan])",
        ),
        (
            "type: PoseSeq\nrefs: \n  - \n    time: 0\n    refer: \n      type: Pose\n      ikLinks: \n        - \n"
            "          name: W\n          index: 0\n          translation: [ 0, 0, 0 ]\n"
            "          rotation: [ 2, 0, 0, 0, 1, 0, 0, 0, 1 ]\n",
            "refs[0] (time 0 s) ikLinks[0] rotation: not a rotation matrix",
        ),
        (
            "type: PoseSeq\nrefs: \n  - \n    time: 0\n    refer: \n      type: Pose\n      joints: [ 0, 99999 ]\n"
            "      q: [ 0, 0 ]\n",
            "refs[0] (time 0 s) joints: expected joint ids 0..9999",
        ),
    ],
)
def test_damaged_pose_seq_is_an_error_naming_the_key(tmp_path: Path, text: str, message: str) -> None:
    (tmp_path / "m.pseq").write_text(text)
    with pytest.raises(ParseError) as e:
        parsers.read(tmp_path / "m.pseq", robot=["a", "b"])
    assert str(e.value).startswith(message) and str(e.value).endswith(str(tmp_path / "m.pseq"))


def test_one_link_under_two_names_is_an_error(tmp_path: Path) -> None:
    """Found by the fuzzer: two IK links with index 0 gave two 'base' signals (a ValidationError)."""
    eye = np.eye(3)
    path = _pseq(
        tmp_path / "m.pseq",
        [
            {"time": 0, "joints": {0: 0.0}, "links": [("WAIST", 0, (0, 0, 0.7), eye, ["isBaseLink"])]},
            {"time": 1, "joints": {0: 0.1}, "links": [("WAIST2", 0, (0, 0, 0.7), eye, ["isBaseLink"])]},
        ],
    )
    with pytest.raises(ParseError, match=r"^key at 1 s: IK link 'WAIST2' has index 0, as 'WAIST' has \(one link"):
        parsers.read(path, robot=["a"])


@pytest.mark.parametrize(
    ("last", "found"),
    [("      - [ 0.3, -0.2, 2.001", "[ 0.3, -0.2, 2.001"), ("      - [ 0.3, , 1.5 ]", "[ 0.3, , 1.5 ]")],
)
def test_seq_frame_cut_or_with_an_empty_value_is_an_error(tmp_path: Path, last: str, found: str) -> None:
    """Found by the fuzzer (.seq): a file cut inside its last frame read the cut number (2.001 for
    2.001xxx), and '0.3, , -1.5' lost a value's sign ('-' flipped to ','): both are errors now."""
    body = (
        "type: CompositeSeq\ncontent: BodyMotion\nformat_version: 4\nframe_rate: 100\nnum_frames: 2\n"
        "components:\n  -\n    type: MultiValueSeq\n    content: JointDisplacement\n    frame_rate: 100\n"
        "    num_frames: 2\n    num_parts: 3\n    frames:\n      - [ 0.1, 0.2, 0.3 ]\n"
    )
    (tmp_path / "m.seq").write_text(body + last)
    with pytest.raises(ParseError) as e:
        parsers.read(tmp_path / "m.seq", robot=["a", "b", "c"])
    assert str(e.value) == (
        f"component 0 (JointDisplacement): frame 1 is not one list '[ v1, v2, ... ]' (found '{found}'; a cut "
        f"file?): {tmp_path / 'm.seq'}:15"
    )


def test_legs_follow_the_interpolated_ik_links(tmp_path: Path) -> None:
    """A PoseSeq written here for the OpenHRP sample robot: a step of the right foot (lifted 5 cm, 16 cm
    forward) while the base sways over the left foot, which stays touching the floor. The keys' legs are
    solved for their feet; between the keys Choreonoid solves the legs for the interpolated IK links, and
    so does the reader: at every frame (forward kinematics, independent of the solver) each ankle is within
    1 mm of its interpolated pose, the left sole stays on the floor (z = 0 +- 1 mm, xy still), the right
    sole is on the floor at both ends. Interpolating the keyed joints instead (no robot model) leaves a
    foot millimetres off, with the warning."""
    from impactlog.kinematics import frame_pose
    from impactlog.robot import load_robot
    from impactlog.robot.link_ik import solve_links
    from impactlog.spatial import matrix_to_quat

    robot = load_robot(SAMPLE_ROBOT)
    q0 = np.zeros(robot.nj)
    for side in "RL":
        q0[robot.joint_index([f"{side}LEG_HIP_P", f"{side}LEG_KNEE", f"{side}LEG_ANKLE_P"])] = [-0.4, 0.8, -0.4]
    ident = np.array([0.0, 0, 0, 0, 0, 0, 1])
    lift = -frame_pose(robot, "rsole", q0, ident)[2, 3]  # base height with the soles on z = 0
    base0 = np.array([0.0, 0, lift, 0, 0, 0, 1])
    ankles = {s: frame_pose(robot, f"{s}LEG_ANKLE_R", q0, base0) for s in "RL"}
    plan = [  # time, base (x, y, z offset), right ankle offset (x, z)
        (0.0, (0.0, 0.0, 0.0), (0.0, 0.0)),
        (1.0, (0.03, 0.08, -0.04), (0.08, 0.05)),
        (2.0, (0.08, 0.0, 0.0), (0.16, 0.0)),
    ]
    keys = []
    for t, (bx, by, bz), (rx, rz) in plan:
        base = base0 + [bx, by, bz, 0, 0, 0, 0]
        right = ankles["R"].copy()
        right[:3, 3] += [rx, 0.0, rz]
        target = {
            f"{s}LEG_ANKLE_R": np.r_[m[:3, 3], matrix_to_quat(m[:3, :3])][None]
            for s, m in (("R", right), ("L", ankles["L"]))
        }
        q = solve_links(robot, q0[None], base[None], target).q[0]
        links = [("WAIST", 0, base[:3], np.eye(3), ["isBaseLink"])]
        links += [("RLEG_ANKLE_R", 6, right[:3, 3], right[:3, :3], [] if rz else ["isTouching"])]
        links += [("LLEG_ANKLE_R", 13, ankles["L"][:3, 3], ankles["L"][:3, :3], ["isTouching"])]
        keys.append({"time": t, "joints": dict(enumerate(q.tolist())), "links": links})
    path = _pseq(tmp_path / "step.pseq", keys)
    trial = parsers.read(path, robot=robot)
    assert any("solved by inverse kinematics as Choreonoid does" in n for n in trial.notes), trial.notes
    q, base = trial["q"].values, trial[names.BASE].values
    assert q.shape == (2001, robot.nj)
    for s in "RL":
        fk = frame_pose(robot, f"{s}LEG_ANKLE_R", q, base)
        want = trial[f"link/{s}LEG_ANKLE_R"].values
        assert np.abs(fk[:, :3, 3] - want[:, :3]).max() < 1e-3, s
    left = frame_pose(robot, "lsole", q, base)[:, :3, 3]
    assert np.abs(left[:, 2]).max() < 1e-3 and np.abs(left[:, :2] - left[0, :2]).max() < 1e-3
    right = frame_pose(robot, "rsole", q, base)[:, :3, 3]
    assert abs(right[0, 2]) < 1e-3 and abs(right[-1, 2]) < 1e-3 and right[1000, 2] > 0.03
    # the keyed joints interpolated (names only: no model to solve with) put a foot off its pose
    with pytest.warns(parsers.ParserWarning, match="no robot model, so here the keyed joint angles are interpolated"):
        plain = parsers.read(path, robot=list(robot.joint_names))
    off = frame_pose(robot, "LLEG_ANKLE_R", plain["q"].values, base)[:, :3, 3] - ankles["L"][:3, 3]
    assert np.abs(off).max() > 5e-3, np.abs(off).max()
