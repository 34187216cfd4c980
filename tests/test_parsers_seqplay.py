"""Tests of the hrpsys SequencePlayer pattern reader and writer (parsers/seqplay.py)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from checks import refused_then_lenient
from hypothesis import given
from hypothesis import strategies as st
from impactlog.parsers._common import JointNaming
from impactlog.parsers.seqplay import read_pattern, write_pattern
from strategies import FILE_PROPERTIES, matrices

from impactlog import names, parsers
from impactlog.errors import FormatError, ParseError
from impactlog.spatial import matrix_to_quat, rpy_to_matrix
from impactlog.store import Signal, Trial

DATA = Path(__file__).parents[1] / "sample_logs" / "openhrp_samplerobot"
J29 = tuple(f"J{i}" for i in range(29))


def test_real_samplerobot_pattern() -> None:
    """The real hrpsys samplerobot-gopos000 files: 1999 rows at 2 ms, waist pose, ZMP on the floor."""
    trial = parsers.read(DATA / "samplerobot-gopos000", robot=list(J29))
    assert set(trial.signals) == {"q", "base", "zmp_ref", "optionaldata"}
    q = trial["q"]
    assert q.rows == 1999 and q.columns == J29
    assert np.all(np.diff(q.t_ns) == 2_000_000)
    assert q.values[0, 1] == -0.403476 and q.values[0, 5] == -6.928952e-05
    base = trial["base"]
    assert base.values[0, 2] == 0.668138
    zmp = trial["zmp_ref"]
    assert zmp.frame == "world"
    # .zmp z = -0.66798 in the base frame, waist at 0.668138: the world ZMP lies on the floor
    assert np.all(np.abs(zmp.values[:, 2]) < 2e-3)


def test_real_pattern_other_robot_warns() -> None:
    """The 29-joint sample robot against the shipped 30-joint humanoid: warning, j0..j28."""
    with pytest.warns(parsers.ParserWarning, match="has 30 joints but 'samplerobot-gopos000.pos' has 29"):
        trial = parsers.read(DATA / "samplerobot-gopos000.waist")
    assert trial["q"].columns[-1] == "j28"


def test_only_time_differences_matter(tmp_path: Path) -> None:
    """Rows starting at 1.5 s (OpenHRP3 style, double spaces, e-005 exponents) play from t = 0."""
    (tmp_path / "p.pos").write_text("1.5  -7.779e-005  0.5\n1.502  0.1  0.2\n1.504  0.2  0.3\n")
    trial = read_pattern(tmp_path / "p", naming=JointNaming(("a", "b")))
    assert trial["q"].t_ns.tolist() == [0, 2_000_000, 4_000_000]
    assert trial["q"].values[0].tolist() == [-7.779e-05, 0.5]
    assert trial.role == names.ROLE_DESIGNED


def test_zmp_without_waist_stays_in_base_frame(tmp_path: Path) -> None:
    """Without .waist the ZMP keeps the base-link frame it was written in."""
    (tmp_path / "z.zmp").write_text("0.0 0.014052 0.000203 -0.66798 \n0.002 0.014052 0.000204 -0.66798 \n")
    zmp = read_pattern(tmp_path / "z.zmp", naming=JointNaming(None))["zmp_ref"]
    assert zmp.frame == "base_link" and zmp.values[0, 2] == -0.66798


def test_bad_pattern_rows(tmp_path: Path) -> None:
    """A .waist row with 5 values is an error with file:line; lenient skips it; no files -> what was looked for."""
    f = tmp_path / "w.waist"
    f.write_text("0 0 0 0.7 0 0 0\n0.002 0 0 0.7 0 0\n0.004 0 0 0.7 0 0 0\n")
    message = f"expected a time and 6 values, found a time and 5 (use --lenient to skip bad lines): {f}:2"
    assert refused_then_lenient(read_pattern, f, re.escape(message), naming=JointNaming(None)).meta["skipped_rows"] == 1
    with pytest.raises(ParseError, match=r"no SequencePlayer pattern files match 'none' \(looked for .pos, .zmp"):
        read_pattern(tmp_path / "none", naming=JointNaming(None))


def test_wrenches_blocks_and_world_zmp_needs_base(tmp_path: Path) -> None:
    """.wrenches splits into 6-column sensor blocks; a world ZMP without a base cannot be written."""
    (tmp_path / "f.wrenches").write_text("0 " + " ".join(str(i) for i in range(12)) + "\n")
    trial = read_pattern(tmp_path / "f", naming=JointNaming(None))
    assert trial["wrench/lfsensor"].values[0].tolist() == [6, 7, 8, 9, 10, 11]
    bad = Trial()
    bad.add(Signal.canonical("zmp_ref", np.array([0]), np.zeros((1, 3)), names.XYZ, frame="world"))
    with pytest.raises(FormatError, match="the .zmp file is in the base-link frame and the trial has no 'base'"):
        write_pattern(bad, tmp_path / "bad")
    assert not list(tmp_path.glob("bad*"))


_val = st.floats(-10, 10, allow_nan=False, width=64)


@st.composite
def _designed(draw: st.DrawFn) -> Trial:
    n = draw(st.integers(2, 8))
    t = np.cumsum([0] + draw(st.lists(st.integers(1, 10**8), min_size=n - 1, max_size=n - 1))).astype(np.int64)
    q = draw(matrices(n, 4, _val))
    rpy = draw(matrices(n, 3, st.floats(-1.2, 1.2)))

    base = np.hstack([q[:, :3] / 10, matrix_to_quat(rpy_to_matrix(rpy))])
    trial = Trial(role=names.ROLE_DESIGNED)
    trial.add(Signal.canonical("q", t, q, ("a", "b", "c", "d")))
    trial.add(Signal.canonical("tau", t, q * 3, ("a", "b", "c", "d")))
    trial.add(Signal.canonical("base", t, base, names.POSE_COLUMNS, frame="world"))
    trial.add(Signal.canonical("zmp_ref", t, q[:, 1:4] / 100, names.XYZ, frame="world"))
    for s in names.FORCE_SENSORS:
        trial.add(Signal.canonical(names.wrench(s), t, np.hstack([q, q[:, :2]]), names.WRENCH_COLUMNS, frame=s))
    return trial


@FILE_PROPERTIES
@given(trial=_designed())
def test_write_read_identity(tmp_path_factory: pytest.TempPathFactory, trial: Trial) -> None:
    """write -> read: times and joint / torque / wrench values bit-exact (repr text); base and ZMP within 1e-12
    (rpy and base-frame conversions)."""
    d = tmp_path_factory.mktemp("pat")
    files = write_pattern(trial, d / "m")
    assert sorted(f.suffix for f in files) == [".pos", ".torque", ".waist", ".wrenches", ".zmp"]
    back = read_pattern(d / "m", naming=JointNaming(("a", "b", "c", "d")))
    for name in ("q", "tau", *(names.wrench(s) for s in names.FORCE_SENSORS)):
        assert np.array_equal(back[name].t_ns, trial[name].t_ns)
        assert np.array_equal(back[name].values, trial[name].values)
    assert np.allclose(back["base"].values, trial["base"].values, atol=1e-12, rtol=0)
    assert np.allclose(back["zmp_ref"].values, trial["zmp_ref"].values, atol=1e-12, rtol=0)


def test_hip_gsens_torque_optionaldata(tmp_path: Path) -> None:
    """.hip (r p y), .gsens, .torque and .optionaldata read under their names; .hip with .waist is noted."""
    (tmp_path / "h.hip").write_text("0 0.1 0.2 0.3\n0.005 0.1 0.2 0.4\n")
    (tmp_path / "h.waist").write_text("0 0 0 0.7 0 0 0\n0.005 0 0 0.7 0 0 0\n")
    (tmp_path / "h.gsens").write_text("0 0 0 9.8\n0.005 0 0 9.81\n")
    (tmp_path / "h.torque").write_text("0 1 2\n0.005 3 4\n")
    (tmp_path / "h.optionaldata").write_text("0 1 1 0 0\n0.005 1 0 0 0\n")
    trial = read_pattern(tmp_path / "h", naming=JointNaming(("a", "b")))
    assert trial["hip"].values[1].tolist() == [0.1, 0.2, 0.4] and trial["hip"].columns == ("r", "p", "y")
    assert trial["imu/gsensor/acc"].values[1, 2] == 9.81
    assert trial["tau"].columns == ("a", "b") and trial["tau"].values[1].tolist() == [3, 4]
    assert trial["optionaldata"].values[1].tolist() == [1, 0, 0, 0]
    assert "both .hip and .waist exist: hrpsys loadPattern then ignores .waist" in trial.notes
    files = write_pattern(trial, tmp_path / "w")
    assert sorted(f.suffix for f in files) == [".gsens", ".hip", ".optionaldata", ".torque", ".waist"]


def test_real_pattern_with_its_own_robot() -> None:
    """With --robot sample.wrl (the OpenHRP sample robot, 29 joints) the pattern's joints get the model's names."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error", parsers.ParserWarning)
        trial = parsers.read(DATA / "samplerobot-gopos000.pos", robot=DATA / "sample.wrl")
    assert trial["q"].columns[:4] == ("RLEG_HIP_R", "RLEG_HIP_P", "RLEG_HIP_Y", "RLEG_KNEE")
    assert len(trial["q"].columns) == 29 and trial.robot == "sample"
