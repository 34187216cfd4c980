"""Tests of the Choreonoid BodyMotion reader (versions 1-4) and writer (version 4) (parsers/choreonoid.py)."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
from checks import assert_bit_exact, write_then_read
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from impactlog.parsers._common import JointNaming
from impactlog.parsers.choreonoid import read_body_motion, write_body_motion
from strategies import FILE_PROPERTIES, increasing_ns, matrices

from impactlog import names, parsers
from impactlog.errors import ParseError
from impactlog.store import Signal, Trial

NAMING = JointNaming(("a", "b", "c"), "toy")

V1 = """# Body motion data set format version 1.0 defined by Choreonoid
type: BodyMotion
components:
  -
    type: "MultiValueSeq"
    purpose: "JointPosition"
    frameRate: 100
    numParts: 3
    numFrames: 2
    frames:
      - [ 0, 0.1, -0.2 ]
      - [ 0.5, 0.6, 0.7 ]
  -
    type: "MultiAffine3Seq"
    purpose: "LinkPosition"
    frameRate: 100
    numParts: 1
    format: XYZQXQYQZQW
    numFrames: 2
    frames:
      - [ [ 0, 0, 0.7, 0, 0, 0, 1 ] ]
      - [ [ 0.1, 0, 0.7, 0, 0, 0, 1 ] ]
  -
    type: "Vector3Seq"
    purpose: "RelativeZMP"
    frameRate: 100
    numFrames: 2
    frames:
      - [ 0.01, 0, -0.7 ]
      - [ 0.02, 0, -0.7 ]
"""

V2 = """type: CompositeSeq
content: BodyMotion
formatVersion: 2
frameRate: 500
numFrames: 3
components:
  -
    type: MultiValueSeq
    content: JointDisplacement
    numParts: 3
    frames:
      - [ 0, -0.036, 0 ]
      - [ 0.0785, -0.0425, 1e-3 ]
      - [ 0.175, -0.00349, -1.57 ]
  -
    type: MultiSE3Seq
    content: LinkPosition
    numParts: 1
    SE3Format: XYZRPY
    frames:
      - [ [ -2, -0.5, 0.1, 0, 0, 1.5707963267948966 ] ]
      - [ [ -2, -0.5, 0.1, 0, 0, 0 ] ]
      - [ [ -2, -0.5, 0.1, 0, 0, 0 ] ]
  -
    type: Vector3Seq
    content: ZMP
    isRootRelative: false
    frames:
      - [ 0.01, 0, 0 ]
      - [ 0.01, 0, 0 ]
      - [ 0.01, 0, 0 ]
"""


def _v2_with(renames: dict[str, str]) -> str:
    """The version 2 file ``V2`` with each key of ``renames`` replaced by its value, in order."""
    text = V2
    for old, new in renames.items():
        text = text.replace(old, new)
    return text


def test_version1_camelcase_relative_zmp(tmp_path: Path) -> None:
    """Version 1: purpose JointPosition, XYZQXQYQZQW link seq, RelativeZMP converted with the root link."""
    f = tmp_path / "v1.seq"
    f.write_text(V1)
    trial = parsers.read(f, robot=["a", "b", "c"])
    assert trial["q"].values.tolist() == [[0, 0.1, -0.2], [0.5, 0.6, 0.7]]
    assert trial["q"].t_ns.tolist() == [0, 10_000_000]
    assert trial["base"].values[1].tolist() == [0.1, 0, 0.7, 0, 0, 0, 1]
    zmp = trial["zmp_ref"]
    assert zmp.frame == "world" and np.allclose(zmp.values[1], [0.12, 0, 0.0], atol=1e-15)
    assert trial.meta["format_version"] == 1.0


def test_version2_sample_layout(tmp_path: Path) -> None:
    """Version 2 (as SR1WalkPattern1.seq): components inherit frameRate; XYZRPY links; global ZMP."""
    f = tmp_path / "v2.seq"
    f.write_text(V2)
    trial = read_body_motion(f, naming=NAMING)
    assert trial["q"].t_ns.tolist() == [0, 2_000_000, 4_000_000]
    assert trial["q"].values[1].tolist() == [0.0785, -0.0425, 0.001]
    assert np.allclose(trial["base"].values[0], [-2, -0.5, 0.1, 0, 0, np.sqrt(0.5), np.sqrt(0.5)], atol=1e-15)
    assert trial["zmp_ref"].frame == "world"


def test_version4_snake_case_and_json(tmp_path: Path) -> None:
    """Version 4 keys (frame_rate, num_parts, has_frame_time) and a JSON body read the same."""
    snake_case = {"frameRate": "frame_rate", "numParts": "num_parts", "numFrames": "num_frames"}
    text = _v2_with({"formatVersion: 2": "format_version: 4", **snake_case})
    (tmp_path / "v4.seq").write_text(text)
    yaml_trial = read_body_motion(tmp_path / "v4.seq", naming=NAMING)
    doc = {
        "type": "CompositeSeq",
        "content": "BodyMotion",
        "format_version": 4,
        "frame_rate": 500,
        "components": [
            {
                "type": "MultiValueSeq",
                "content": "JointDisplacement",
                "num_parts": 3,
                "has_frame_time": True,
                "frames": [[0.0, 0, -0.036, 0], [0.003, 0.0785, -0.0425, 1e-3]],
            }
        ],
    }
    (tmp_path / "j.seq").write_text(json.dumps(doc))
    json_trial = read_body_motion(tmp_path / "j.seq", naming=NAMING)
    assert yaml_trial["q"].values[:2].tolist() == json_trial["q"].values.tolist()
    assert json_trial["q"].t_ns.tolist() == [0, 3_000_000]


def test_bad_body_motions(tmp_path: Path) -> None:
    """Version 5, wrong part counts, non-numeric frames and unknown SE3 formats are errors naming the file."""
    f = tmp_path / "bad.seq"
    f.write_text(V2.replace("formatVersion: 2", "formatVersion: 5"))
    with pytest.raises(ParseError, match=re.escape(f"BodyMotion format version 5 is not supported (1 to 4 are): {f}")):
        read_body_motion(f, naming=NAMING)
    f.write_text(V2.replace("[ 0.0785, -0.0425, 1e-3 ]", "[ 0.0785, -0.0425 ]"))
    with pytest.raises(
        ParseError,
        match=re.escape(f"component 0 (JointDisplacement): 8 numbers in 3 frames; expected 3 per frame: {f}"),
    ):
        read_body_motion(f, naming=NAMING)
    f.write_text(V2.replace("[ 0.0785, -0.0425, 1e-3 ]", "[ 0.0785, abc, 1e-3 ]"))
    with pytest.raises(
        ParseError, match=re.escape(f"component 0 (JointDisplacement): frame 1 is not a list of numbers: {f}:13")
    ):
        read_body_motion(f, naming=NAMING)
    f.write_text(V2.replace("XYZRPY", "XYZABC"))
    with pytest.raises(ParseError, match="unknown SE3Format 'XYZABC'; known: XYZQWQXQYQZ, XYZQXQYQZQW, XYZRPY"):
        read_body_motion(f, naming=NAMING)


_v = st.floats(allow_nan=False, allow_infinity=False, width=64)


@st.composite
def _motions(draw: st.DrawFn) -> Trial:
    n = draw(st.integers(1, 10))
    dt = draw(st.sampled_from([1_000_000, 2_000_000, 5_000_000, 3_000_000]))
    t = np.arange(n, dtype=np.int64) * dt
    q = draw(matrices(n, 3, _v))
    trial = Trial(role=names.ROLE_DESIGNED)
    trial.add(Signal.canonical("q", t, q, ("a", "b", "c")))
    trial.add(Signal.canonical("base", t, np.hstack([q, q[:, :3], q[:, :1]]), names.POSE_COLUMNS, frame="world"))
    irregular = draw(increasing_ns(n))
    trial.add(Signal.canonical("zmp_ref", irregular, q[:, ::-1].copy(), names.XYZ, frame="world"))
    return trial


@FILE_PROPERTIES
@given(trial=_motions())
def test_write_read_identity(tmp_path_factory: pytest.TempPathFactory, trial: Trial) -> None:
    """write (v4) -> read is bit-exact: uniform clocks by frame_rate, irregular ones with has_frame_time."""
    out = tmp_path_factory.mktemp("s") / "m.seq"
    back = write_then_read(write_body_motion, read_body_motion, trial, out, naming=NAMING)
    for s in trial:
        assert_bit_exact(back[s.name], s, "frame")


def test_version3_type_names(tmp_path: Path) -> None:
    """Version 3 (Choreonoid 1.7) names the components MultiJointDisplacementSeq / MultiLinkPositionSeq / ZMPSeq."""
    text = _v2_with(
        {
            "formatVersion: 2": "formatVersion: 3",
            "type: MultiValueSeq\n    content: JointDisplacement": "type: MultiJointDisplacementSeq",
            "type: MultiSE3Seq\n    content: LinkPosition": "type: MultiLinkPositionSeq",
            "type: Vector3Seq\n    content: ZMP": "type: ZMPSeq",
        }
    )
    assert "content: JointDisplacement" not in text
    (tmp_path / "v3.seq").write_text(text)
    trial = read_body_motion(tmp_path / "v3.seq", naming=NAMING)
    assert set(trial.signals) == {"q", "base", "zmp_ref"}
    assert trial["q"].values[2].tolist() == [0.175, -0.00349, -1.57]


_line = st.sampled_from(
    [
        "type: CompositeSeq",
        "components:",
        "  -",
        "    type: MultiValueSeq",
        "    content: ZMP",
        "    frames:",
        "      - [ 1, 2, 3 ]",
        "      - [ 1, [2",
        "    num_parts: 2",
        "frame_rate: 0",
        "frame_rate: x",
        "  - [ ]",
        "format_version: 4",
        "key",
        "- a: b",
        "    frames: [ [1, 2] ]",
        "\t",
        "    frames: 5",
        "    has_frame_time: true",
        "    num_parts: abc",
        "    type: MultiSE3Seq",
        "    content: JointDisplacement",
        "    content: LinkPosition",
        "    SE3Format: XYZRPY",
        "frame_rate: 100",
        "      - [ 0.5, 1, 2 ]",
        "      - [ [ 1, 2, 3, 4, 5, 6 ] ]",
    ]
)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(lines=st.lists(_line, min_size=1, max_size=14))
def test_garbage_gives_parse_errors_only(tmp_path_factory: pytest.TempPathFactory, lines: list[str]) -> None:
    """Any mangled body motion either reads or fails with a ParseError naming the file, never another exception."""
    f = tmp_path_factory.mktemp("g") / "g.seq"
    f.write_text("\n".join(lines) + "\n")
    try:
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            read_body_motion(f, naming=NAMING)
    except ParseError as exc:
        assert str(f) in str(exc)


def test_bad_keys_and_frame_times(tmp_path: Path) -> None:
    """Non-numeric frame_rate / num_parts and frame times going back are ParseErrors naming the component."""
    f = tmp_path / "k.seq"
    f.write_text(V2.replace("frameRate: 500", "frameRate: fast"))
    with pytest.raises(
        ParseError,
        match=re.escape(f"component 0 (JointDisplacement): 'frame_rate' must be a number, found 'fast': {f}"),
    ):
        read_body_motion(f, naming=NAMING)
    f.write_text(V2.replace("numParts: 3", "numParts: three", 1))
    with pytest.raises(ParseError, match="'num_parts' must be a number, found 'three'"):
        read_body_motion(f, naming=NAMING)
    doc = {
        "type": "CompositeSeq",
        "frame_rate": 10,
        "components": [
            {
                "type": "Vector3Seq",
                "content": "ZMP",
                "has_frame_time": True,
                "frames": [[0.1, 1, 2, 3], [0.05, 1, 2, 3]],
            }
        ],
    }
    f.write_text(json.dumps(doc))
    with pytest.raises(
        ParseError, match=re.escape(f"component 0 (ZMP): frame 1 has time 0.05 s, not after frame 0's 0.1 s: {f}")
    ):
        read_body_motion(f, naming=NAMING)
