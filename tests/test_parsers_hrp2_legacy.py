"""Tests of the legacy HRP-2 -astate.log / -rstate.log reader and writer (parsers/hrp2_legacy.py)."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from impactlog.parsers._common import JointNaming, resolve_robot
from impactlog.parsers.hrp2_legacy import layout_labels, read_hrp2_legacy, write_hrp2_legacy

from impactlog import names, parsers
from impactlog.errors import FormatError, ParseError
from impactlog.store import Signal, Trial

HRP2 = resolve_robot(None)
T0_S = 1403256789  # an epoch clock (2014, the LAAS HRP-2 experiments)


def _rot_z(yaw: np.ndarray) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    m = np.zeros((yaw.size, 3, 3))
    m[:, 0, 0], m[:, 0, 1], m[:, 1, 0], m[:, 1, 1], m[:, 2, 2] = c, -s, s, c, 1.0
    return m


def _astate_rows(n: int, rng: np.random.Generator) -> np.ndarray:
    """n lines of the documented 176-column layout: a standing HRP-2 (56 kg) at 200 Hz."""
    a = np.zeros((n, 176))
    a[:, 0:30] = rng.normal(0.0, 0.3, (n, 30))
    a[:, 40:70] = rng.normal(0.0, 20.0, (n, 30))
    a[:, 80:110] = 1.0  # servo on
    a[:, 120:126] = [1.0, 2.0, 300.0, 0.1, 0.2, 0.3]  # slot 0: right foot carries a bit more
    a[:, 126:132] = [-1.0, 2.5, 249.0, 0.4, 0.5, 0.6]
    a[:, 144:150] = [0.0, 0.0, 9.81, 0.1, 0.0, 9.8]
    a[:, 150:153] = rng.normal(0.0, 0.01, (n, 3))
    a[:, 153:162] = np.eye(3).reshape(9)
    a[:, 162:165] = [0.01, 0.0, 0.6487]
    a[:, 165:174] = _rot_z(np.full(n, 0.3)).reshape(n, 9)
    a[:, 175] = np.arange(n) * 0.005
    return a


def _write_rows(path: Path, rows: np.ndarray, tcol: int, times: list[str], header: str | None = None) -> None:
    """Lines as a legacy logger prints them (%g values, the clock as given text, two-space gaps)."""
    text = [header + "\n"] if header is not None else []
    for r, t in zip(rows.tolist(), times, strict=True):
        toks = [f"{v:.9g}" for v in r]
        toks[tcol] = t
        text.append("  ".join(toks) + "\n")
    path.write_text("".join(text))


def _times(n: int, start_us: int = 123456, step_us: int = 5000) -> list[str]:
    return [f"{T0_S}.{start_us + i * step_us:06d}" for i in range(n)]


@pytest.fixture
def pair(tmp_path: Path) -> Path:
    """A walk-astate.log (with the `%JA0 ...` header line) + walk-rstate.log (no header), 50 lines each."""
    rng = np.random.default_rng(4)
    n = 50
    _write_rows(tmp_path / "walk-astate.log", _astate_rows(n, rng), 174, _times(n), "%JA0 JA1 JA2 JA3 JA4 JA5 JA6 JA7")
    r = np.zeros((n, 100))
    r[:, 0:30] = rng.normal(0.0, 0.3, (n, 30))
    r[:, 40:70] = rng.normal(0.0, 1.0, (n, 30))
    r[:, 83:86] = [0.02, -0.01, -0.6487]  # waist frame: the floor seen from the waist
    r[:, 86:89] = [0.0, 0.0, 0.6487]
    r[:, 89:98] = np.eye(3).reshape(9)
    _write_rows(tmp_path / "walk-rstate.log", r, 98, _times(n, start_us=125000))
    return tmp_path / "walk"


def test_documented_layout_by_columns(pair: Path) -> None:
    """Every documented block lands in its canonical signal; time comes from clockv2 (column 175)."""
    trial = parsers.read(pair)
    assert trial.meta["format"] == "hrp2-legacy"
    assert trial.start_ns == T0_S * 10**9 + 123_456_000  # exact, from the text (not column 0)
    q = trial["q"]
    assert q.columns == HRP2.names and q.rows == 50
    assert np.all(np.diff(q.t_ns) == 5_000_000)
    raw = np.loadtxt(pair.with_name("walk-astate.log"), comments="%")
    assert np.array_equal(q.values, raw[:, 0:30]) and np.array_equal(trial["tau"].values, raw[:, 40:70])
    assert np.array_equal(trial["servo_state"].values, raw[:, 80:110])
    rf = trial["wrench/rfsensor"]
    assert rf.values[0].tolist() == [1.0, 2.0, 300.0, 0.1, 0.2, 0.3] and rf.frame == "rfsensor"
    assert trial["wrench/lfsensor"].values[0, 2] == 249.0
    assert trial["imu/gsensor/acc"].values[0].tolist() == [0.0, 0.0, 9.81]
    assert trial["imu/gsensor1/acc"].values[0].tolist() == [0.1, 0.0, 9.8]
    base = trial["base"].values[0]
    assert base[:3].tolist() == [0.01, 0.0, 0.6487]
    assert np.allclose(base[3:], [0.0, 0.0, np.sin(0.15), np.cos(0.15)], atol=1e-9)  # yaw 0.3 rad
    assert np.array_equal(trial["control_time"].values[:, 0], raw[:, 175])
    # reference: its own clock (starts 1.544 ms later), joint angles and velocities
    assert trial["q_ref"].t_ns[0] == 1_544_000
    assert trial["dq_ref"].columns == HRP2.names
    assert trial["base_ref"].unit == "m" and trial["base_ref"].kind == names.KIND_POSE
    assert any("RL LL RA LA" in n for n in trial.notes)


def test_zmp_ref_auto_frame_from_waist(pair: Path) -> None:
    """A ZMP 0.6487 m below the waist origin is a waist-frame ZMP: in the world it lies on the floor."""
    trial = parsers.read(pair)
    zmp = trial["zmp_ref"]
    assert zmp.frame == "world" and zmp.attrs["converted_from"] == "base_link"
    assert np.allclose(zmp.values[0], [0.02, -0.01, 0.0], atol=1e-12)
    assert any("taken as base_link" in n for n in trial.notes)
    as_world = read_hrp2_legacy(pair, naming=HRP2, zmp_frame="world")["zmp_ref"]
    assert as_world.values[0, 2] == -0.6487


def test_force_sensor_order_overridable(pair: Path, tmp_path: Path) -> None:
    """The ambiguous order: a keyword, a mapping dict and a TOML file (the CLI's --mapping) rename slots."""
    order = ["lfsensor", "rfsensor", "lhsensor", "rhsensor"]
    t1 = read_hrp2_legacy(pair, naming=HRP2, force_sensors=order)
    assert t1["wrench/lfsensor"].values[0, 2] == 300.0
    toml = tmp_path / "legacy.toml"
    toml.write_text('force_sensors = ["lfsensor", "rfsensor", "lhsensor", "rhsensor"]\nzmp_frame = "world"\n')
    t2 = parsers.read(pair, mapping=toml)
    assert t2["wrench/lfsensor"].values[0, 2] == 300.0 and "converted_from" not in t2["zmp_ref"].attrs
    with pytest.raises(ParseError, match=r"force_sensors must be 4 distinct sensor names .*\['a', 'a'"):
        read_hrp2_legacy(pair, naming=HRP2, mapping={"force_sensors": ["a", "a", "b", "c"]})
    with pytest.raises(ParseError, match="unknown key.*sensors_order.*valid keys: force_sensors, zmp_frame"):
        read_hrp2_legacy(pair, naming=HRP2, mapping={"sensors_order": []})


def test_either_file_selects_the_pair(pair: Path) -> None:
    """walk, walk-astate.log and walk-rstate.log all read both files; detection needs no extension."""
    for p in (pair, pair.with_name("walk-astate.log"), pair.with_name("walk-rstate.log")):
        assert parsers.detect(p).name == "hrp2-legacy"
        assert {"q", "q_ref"} <= set(parsers.read(p).signals)
    with pytest.raises(ParseError, match=r"no legacy HRP-2 log matches 'run'.*run-astate.log and run-rstate.log"):
        read_hrp2_legacy(pair.with_name("run"), naming=HRP2)


def test_choreonoid_label_variant(tmp_path: Path) -> None:
    """Choreonoid's HrpsysLogLoader labels: JA, zmpXYZ, waist X Y Z R P Y; no clock means 200 Hz frames."""
    header = "% JA0 JA1 JA2 zmpX zmpY zmpZ waistX waistY waistZ waistR waistP waistY SS0 SS1 foo"
    rows = "0.1 0.2 0.3 0.01 0.02 0.0 0.0 0.0 0.65 0.0 0.0 1.5707963267948966 1 1 7\n" * 3
    (tmp_path / "motion.log").write_text(header + "\n" + rows)
    assert parsers.detect(tmp_path / "motion.log").name == "hrp2-legacy"
    with pytest.warns(parsers.ParserWarning, match="no clockv2 column: frames taken 5 ms apart"):
        trial = read_hrp2_legacy(tmp_path / "motion.log", naming=JointNaming(("A", "B", "C"), "three"))
    assert trial["q"].columns == ("A", "B", "C") and trial["q"].t_ns.tolist() == [0, 5_000_000, 10_000_000]
    assert np.allclose(trial["base"].values[0, 3:], [0, 0, np.sqrt(0.5), np.sqrt(0.5)])  # yaw pi/2
    assert trial["zmp"].values[0].tolist() == [0.01, 0.02, 0.0]  # near z = 0: world
    assert trial["servo_state"].columns == ("j0", "j1")  # 2 servo slots, 3 joints: by index (warned)
    assert trial["foo"].values[:, 0].tolist() == [7.0, 7.0, 7.0]


def test_label_count_mismatch(tmp_path: Path) -> None:
    """A header naming 3 columns over lines of 4 values: file:line of the header, both counts."""
    (tmp_path / "x.log").write_text("%JA0 JA1 clockv2\n0.1 0.2 0.3 1.0\n")
    with pytest.raises(ParseError, match=r"names 3 columns but most data lines have 4 values: .*x.log:1$"):
        read_hrp2_legacy(tmp_path / "x.log", naming=HRP2)


def test_unknown_width_without_labels(tmp_path: Path) -> None:
    """175 values and no labels: neither the documented layout nor a label file."""
    (tmp_path / "a-astate.log").write_text(" ".join(["0"] * 175) + "\n")
    with pytest.raises(ParseError, match=r"expected 176 values per line .* found 175 values and no labels"):
        parsers.read(tmp_path / "a")


def test_bad_lines_named_and_lenient(pair: Path) -> None:
    """Wrong value count, a non-number, clockv2 going back: file:line errors; lenient skips and counts."""
    f = pair.with_name("walk-astate.log")
    lines = f.read_text().splitlines(keepends=True)
    good = lines[:]
    lines[5] = lines[5].rsplit("  ", 1)[0] + "\n"  # line 6: 175 values
    toks = lines[10].split("  ")
    toks[3] = "nan?"
    lines[10] = "  ".join(toks)  # line 11
    toks = lines[20].split("  ")
    toks[174] = f"{T0_S}.000001"
    lines[20] = "  ".join(toks)  # line 21: the clock jumps back
    f.write_text("".join(lines))
    with pytest.raises(ParseError, match=r"expected 176 values \(the documented -astate.log layout\), found 175.*:6$"):
        parsers.read(pair)
    f.write_text("".join(good[:5] + lines[10:]))
    with pytest.raises(ParseError, match=r"column 4: 'nan\?' is not a number .*walk-astate.log:6$"):
        parsers.read(pair)
    f.write_text("".join(good[:20] + lines[20:]))
    with pytest.raises(
        ParseError, match=r"clockv2 1403256789.000001 s is not after the previous line's 1403256789.213456 s .*:21$"
    ):
        parsers.read(pair)
    f.write_text("".join(lines))
    with pytest.warns(parsers.ParserWarning, match="3 line"):
        trial = parsers.read(pair, lenient=True)
    assert trial["q"].rows == 47 and trial.meta["skipped_rows"] == 3
    assert any(re.search(r"skipped walk-astate.log:11: column 4", n) for n in trial.notes)


def test_truncated_last_line_and_empty_file(pair: Path) -> None:
    """A save cut mid-line keeps every complete line and reports the cut one; an empty file is an error."""
    f = pair.with_name("walk-astate.log")
    text = f.read_text()
    f.write_text(text[: len(text) - 400])
    with pytest.warns(parsers.ParserWarning, match="1 line"):
        trial = parsers.read(pair)
    assert trial["q"].rows == 49 and trial.meta["skipped_rows"] == 1
    assert any("walk-astate.log:51: truncated last line" in n for n in trial.notes)
    f.write_text("% nothing logged\n\n")
    with pytest.raises(ParseError, match=r"empty file \(no data lines\): .*walk-astate.log"):
        parsers.read(pair)


def test_unused_slots_kept_when_not_zero(pair: Path) -> None:
    """Slots 30..39 are dropped (with a note) when all zero, kept under their own name otherwise."""
    trial = parsers.read(pair)
    assert "q_unused_slots" not in trial.signals and any("slots 30..39 are all zero" in n for n in trial.notes)
    small = read_hrp2_legacy(pair, naming=JointNaming(tuple(f"J{i}" for i in range(20)), "small"))
    assert small["q"].columns[-1] == "J19"
    assert small["q_unused_slots"].columns[0] == "JA20"


def _trial(n: int, seed: int) -> Trial:
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.integers(1, 10**7, n)).astype(np.int64)
    t -= t[0]  # a read puts t = 0 at the first line
    tr = Trial(role=names.ROLE_MEASURED, start_ns=int(rng.integers(EPOCH := 946_684_800 * 10**9, EPOCH * 2)))
    j = HRP2.names
    assert j is not None
    for name in (names.Q, names.TAU, "servo_state", names.Q_REF, "dq_ref"):
        tr.add(Signal.canonical(name, t, rng.normal(0, 2, (n, 30)), j))
    for s in names.FORCE_SENSORS:
        tr.add(Signal.canonical(names.wrench(s), t, rng.normal(0, 100, (n, 6)), names.WRENCH_COLUMNS, frame=s))
    tr.add(Signal.canonical(names.imu_acc("gsensor"), t, rng.normal(0, 9, (n, 3)), ("ax", "ay", "az")))
    tr.add(Signal.canonical(names.imu_gyro("gyrometer"), t, rng.normal(0, 1, (n, 3)), ("wx", "wy", "wz")))
    rot = rng.normal(size=(n, 4))
    rot /= np.linalg.norm(rot, axis=1, keepdims=True)
    rot[rot[:, 3] < 0] *= -1.0  # the reader's quaternions have w >= 0
    tr.add(Signal.canonical(names.BASE, t, np.hstack([rng.normal(0, 1, (n, 3)), rot]), names.POSE_COLUMNS))
    tr.add(Signal.canonical(names.ZMP_REF, t, rng.normal(0, 0.1, (n, 3)), names.XYZ, frame="world"))
    return tr


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(n=st.integers(1, 30), seed=st.integers(0, 2**31))
def test_write_read_identity(tmp_path: Path, n: int, seed: int) -> None:
    """write -> read: times to the ns and values bit for bit; the base quaternion within 1e-15 (a 3x3 matrix
    in the file, its quaternion recomputed)."""
    trial = _trial(n, seed)
    files = write_hrp2_legacy(trial, tmp_path / f"rt{seed}")
    assert [f.name for f in files] == [f"rt{seed}-astate.log", f"rt{seed}-rstate.log"]
    assert files[0].read_text().splitlines()[0] == "%" + " ".join(layout_labels("astate"))
    back = read_hrp2_legacy(files[1], naming=HRP2, zmp_frame="world")
    assert back.start_ns == trial.start_ns
    for s in trial:
        if s.name == names.BASE:
            got = back[s.name].values
            assert np.array_equal(got[:, :3], s.values[:, :3])
            assert np.allclose(got[:, 3:], s.values[:, 3:], atol=1e-15, rtol=0)
        else:
            assert np.array_equal(back[s.name].t_ns, s.t_ns), s.name
            assert np.array_equal(back[s.name].values, s.values), s.name


def test_writer_refuses_other_clocks(tmp_path: Path) -> None:
    """One clock per file: a tau on other times than q is an error naming both."""
    tr = Trial(role=names.ROLE_MEASURED)
    tr.add(Signal.canonical(names.Q, np.array([0, 5]), np.zeros((2, 30)), HRP2.names))
    tr.add(Signal.canonical(names.TAU, np.array([0, 6]), np.zeros((2, 30)), HRP2.names))
    with pytest.raises(FormatError, match="signal 'tau' has 2 samples at other times than 'q' \\(2\\)"):
        write_hrp2_legacy(tr, tmp_path / "x")
    assert not list(tmp_path.iterdir())
    with pytest.raises(FormatError, match="needs 'q' and / or 'q_ref'"):
        write_hrp2_legacy(Trial(role=names.ROLE_MEASURED), tmp_path / "x")


def test_cli_info_and_convert(pair: Path, tmp_path: Path) -> None:
    """`impactlog info` and `impactlog convert` take the basename; --mapping renames the force sensors."""
    cmd = [sys.executable, "-m", "impactlog"]
    info = subprocess.run([*cmd, "info", str(pair), "--json"], capture_output=True, text=True, check=False)
    assert info.returncode == 0, info.stderr
    assert "wrench/rfsensor" in info.stdout and "q_ref" in info.stdout
    toml = tmp_path / "m.toml"
    toml.write_text('force_sensors = ["lfsensor", "rfsensor", "lhsensor", "rhsensor"]\n')
    out = tmp_path / "walk.trial"
    conv = subprocess.run(
        [*cmd, "convert", str(pair), "--mapping", str(toml), "-o", str(out)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert conv.returncode == 0, conv.stderr
    back = Trial.load(out)
    assert back["wrench/lfsensor"].values[0, 2] == 300.0
    assert json.loads((out / "trial.json").read_text())["meta"]["format"] == "hrp2-legacy"


def test_irregular_whitespace_and_blank_lines(pair: Path) -> None:
    """Tabs, CRLF, leading spaces, blank and '%' lines between the data read as the clean file does."""
    f = pair.with_name("walk-astate.log")
    clean = parsers.read(pair)
    lines = f.read_text().splitlines()
    messy = [" \t" + ln.replace("  ", "\t ", 3) + " \r" for ln in lines]
    messy.insert(7, "")
    messy.insert(12, "   % a comment in the middle")
    f.write_text("\n".join(messy) + "\n")
    trial = parsers.read(pair)
    assert np.array_equal(trial["q"].values, clean["q"].values)
    assert np.array_equal(trial["q"].t_ns, clean["q"].t_ns)
    lines[30] = lines[30].replace("  ", "  x", 1)
    f.write_text("\n".join(messy[:31] + ["\t" + lines[30]] + messy[32:]) + "\n")
    with pytest.raises(ParseError, match=r"'x0\.\S*' is not a number .*walk-astate.log:32$"):
        parsers.read(pair)


def test_missing_file_in_a_list(pair: Path) -> None:
    """Explicit files of which one does not exist: a ParseError naming it."""
    files = [pair.with_name("walk-astate.log"), pair.with_name("gone-rstate.log")]
    with pytest.raises(ParseError, match=r"cannot read the legacy HRP-2 log \(No such file or directory\): .*gone"):
        read_hrp2_legacy(files, naming=HRP2)
