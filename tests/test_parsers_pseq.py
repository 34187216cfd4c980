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
    13.29 s -> 13291 frames. At every key, Pinocchio's forward kinematics of the interpolated joints and
    base puts each keyed ankle where Choreonoid stored it (to 1e-9 m; 1e-8 in the
    rotation, the file keeps 9 digits), and the interpolated
    link/<ankle> is the stored pose too."""
    from impactlog.kinematics import frame_pose
    from impactlog.robot import load_robot
    from impactlog.spatial import quat_to_matrix

    robot = load_robot(SAMPLE_ROBOT)
    path = DATA / "SR1WalkPattern2.pseq"
    with pytest.warns(parsers.ParserWarning, match="by inverse kinematics between the keys"):
        trial = parsers.read(path, robot=robot)
    q, base = trial["q"], trial[names.BASE]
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
