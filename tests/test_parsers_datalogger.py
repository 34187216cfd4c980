"""Tests of the hrpsys DataLogger reader and writer (parsers/datalogger.py)."""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import numpy as np
import pytest
from checks import refused_then_lenient
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from impactlog.parsers._common import JointNaming, parse_time_ns, resolve_robot
from impactlog.parsers.datalogger import read_datalogger, write_datalogger
from strategies import FILE_PROPERTIES, matrices

from impactlog import names, parsers
from impactlog.errors import FormatError, ParseError
from impactlog.spatial import rpy_to_matrix
from impactlog.store import Signal, Trial

NAMING = JointNaming(resolve_robot(None).names, "hrp2")  # the shipped humanoid's 30 HRP-2 joints, in order
HRP2 = NAMING.names


def _lines(times: list[str], rows: list[list[float]] | np.ndarray, fmt: str = "%.6f") -> str:
    return "".join(t + " " + "".join(fmt % v + " " for v in row) + "\n" for t, row in zip(times, rows, strict=True))


def _q_rows(n: int, nj: int = 30) -> np.ndarray:
    return np.round(np.linspace(-1, 1, n * nj).reshape(n, nj), 6)


def test_exact_time_and_values(tmp_path: Path) -> None:
    """Epoch times parse to exact int64 ns (no float), values to the printed float64."""
    times = ["1403256789.123457", "1403256789.128457", "1403256789.133458"]
    rows = _q_rows(3)
    (tmp_path / "run.RobotHardware0_q").write_text(_lines(times, rows))
    trial = read_datalogger(tmp_path / "run", naming=NAMING)
    q = trial["q"]
    assert trial.start_ns == 1403256789_123457000
    assert q.t_ns.tolist() == [0, 5_000_000, 10_001_000]
    assert q.columns == HRP2
    assert np.array_equal(q.values, rows)
    assert q.unit == "rad" and q.kind == names.KIND_JOINT_POSITION


@pytest.mark.parametrize("prefix", ["", "RobotHardware0_", "SampleRobot(Robot)0_", "RobotHardware_choreonoid0_"])
def test_port_generations(tmp_path: Path, prefix: str) -> None:
    """Bare, RobotHardware0_, simulator (Robot)0_ and Choreonoid prefixes all map to canonical names."""
    t = ["12.000000", "12.005000"]
    (tmp_path / f"s.{prefix}q").write_text(_lines(t, _q_rows(2)))
    (tmp_path / f"s.{prefix}dq").write_text(_lines(t, _q_rows(2)))
    (tmp_path / f"s.{prefix}tau").write_text(_lines(t, _q_rows(2)))
    (tmp_path / f"s.{prefix}rfsensor").write_text(_lines(t, [[1, -2, 305.1, 0.1, -1.2, 0.01]] * 2))
    (tmp_path / f"s.{prefix}gsensor").write_text(_lines(t, [[0.012, -0.034, 9.80665]] * 2))
    (tmp_path / f"s.{prefix}gyrometer").write_text(_lines(t, [[0.00012, -0.00034, 0.00001]] * 2))
    (tmp_path / "s.sh_qOut").write_text(_lines(t, _q_rows(2)))
    trial = parsers.read(tmp_path / f"s.{prefix}q", robot=list(HRP2))
    assert set(trial.signals) == {"q", "dq", "tau", "q_ref", "wrench/rfsensor", "imu/gsensor/acc", "imu/gyrometer/gyro"}
    assert trial["wrench/rfsensor"].columns == names.WRENCH_COLUMNS
    assert trial["wrench/rfsensor"].values[0, 2] == 305.1
    assert trial["imu/gsensor/acc"].values[0, 2] == 9.80665
    assert trial.start_ns is None and trial.meta["time_origin_ns"] == 12 * 10**9
    assert trial.role == (
        "simulated" if prefix in ("SampleRobot(Robot)0_", "RobotHardware_choreonoid0_") else "measured"
    )


def test_trailing_spaces_nan_inf_scientific(tmp_path: Path) -> None:
    """nan, -nan, inf, -inf and log_precision scientific values are read as printed."""
    text = (
        "1.000000 nan -nan inf -inf 1.2345678901e-01 -3.0000000000e+00 \n"
        "1.001000 0.000000 -0.000000 1.000000 2.000000 3.000000 4.000000 \n"
    )
    (tmp_path / "a.RobotHardware0_lhsensor").write_text(text)
    w = parsers.read(tmp_path / "a", robot=list(HRP2))["wrench/lhsensor"].values
    assert np.isnan(w[0, 0]) and np.isnan(w[0, 1])
    assert w[0, 2] == np.inf and w[0, 3] == -np.inf
    assert w[0, 4] == 0.12345678901 and w[0, 5] == -3.0
    assert np.signbit(w[1, 1])


def test_different_line_counts_join_on_time(tmp_path: Path) -> None:
    """Files of one save keep their own clocks (never joined on line index)."""
    (tmp_path / "r.RobotHardware0_q").write_text(_lines(["5.000000", "5.002000", "5.004000"], _q_rows(3)))
    (tmp_path / "r.st_zmp").write_text(_lines(["5.002000", "5.004000"], [[0.01, 0, -0.6], [0.02, 0, -0.6]]))
    trial = parsers.read(tmp_path / "r", robot=list(HRP2))
    assert trial["q"].t_ns.tolist() == [0, 2_000_000, 4_000_000]
    assert trial["zmp"].t_ns.tolist() == [2_000_000, 4_000_000]
    assert trial["zmp"].frame == "base_link"


def test_base_tform_and_zmp_to_world(tmp_path: Path) -> None:
    """12-value abc_baseTformOut becomes the base pose; sh_zmpOut (base-link frame) goes to the world."""
    yaw = 0.5
    rot = rpy_to_matrix(np.array([[0.0, 0.0, yaw]]))[0]
    t = ["1.000000", "1.005000"]
    (tmp_path / "b.abc_baseTformOut").write_text(_lines(t, [[0.1, 0.2, 0.7, *rot.ravel()]] * 2, "%.17g"))
    (tmp_path / "b.sh_zmpOut").write_text(_lines(t, [[0.1, 0.0, -0.7]] * 2))
    trial = parsers.read(tmp_path / "b", robot=list(HRP2))
    base = trial["base"]
    assert base.columns == names.POSE_COLUMNS
    assert np.allclose(base.values[0], [0.1, 0.2, 0.7, 0, 0, np.sin(yaw / 2), np.cos(yaw / 2)], atol=1e-12)
    zmp = trial["zmp_ref"]
    assert zmp.frame == "world"
    assert np.allclose(zmp.values[0], [0.1 + 0.1 * np.cos(yaw), 0.2 + 0.1 * np.sin(yaw), 0.0], atol=1e-12)


def test_waist_rpy_from_simulator(tmp_path: Path) -> None:
    """The simulator's 6-value WAIST (x y z r p y) becomes the base pose."""
    (tmp_path / "w.HRP2(Robot)0_WAIST").write_text(_lines(["0.000000", "0.001000"], [[0, 0, 0.705, 0, 0.2, 0]] * 2))
    base = parsers.read(tmp_path / "w", robot=list(HRP2))["base"]
    assert np.allclose(base.values[1], [0, 0, 0.705, 0, np.sin(0.1), 0, np.cos(0.1)], atol=1e-12)


def test_other_ports_kept(tmp_path: Path) -> None:
    """Ports without a canonical name are kept under their own names, never dropped."""
    t = ["1.000000", "1.001000"]
    (tmp_path / "k.kf_rpy").write_text(_lines(t, [[0.001, -0.002, 0.0]] * 2))
    (tmp_path / "k.RobotHardware0_servoState").write_text("1.000000 7 7 7 \n1.001000 7 7 6 \n")
    (tmp_path / "k.abc_contactStates").write_text("1.000000 1 1 0 0 \n1.001000 1 0 0 0 \n")
    trial = parsers.read(tmp_path / "k", robot=list(HRP2))
    assert trial["kf_rpy"].columns == ("r", "p", "y")
    assert trial["RobotHardware0_servoState"].values[1].tolist() == [7, 7, 6]
    assert trial["abc_contactStates"].values[1].tolist() == [1, 0, 0, 0]


def test_joint_count_mismatch_warns_with_both_counts(tmp_path: Path) -> None:
    """A log of another robot opens with j0.. columns and a warning giving both counts."""
    (tmp_path / "o.RobotHardware0_q").write_text(_lines(["1.000000"], _q_rows(1, 29)))
    with pytest.warns(parsers.ParserWarning, match=r"robot 'hrp2' has 30 joints but 'o.RobotHardware0_q' has 29"):
        trial = read_datalogger(tmp_path / "o", naming=NAMING)
    assert trial["q"].columns[:2] == ("j0", "j1") and trial["q"].columns[-1] == "j28"
    assert any("30 joints" in n and "29 joint columns" in n for n in trial.notes)


def test_default_robot_names_joints(tmp_path: Path) -> None:
    """With no --robot, the shipped 30-joint humanoid names the joint columns."""
    (tmp_path / "d.RobotHardware0_q").write_text(_lines(["1.000000"], _q_rows(1)))
    trial = parsers.read(tmp_path / "d")
    assert trial["q"].columns[0] == "RLEG_JOINT0" and trial["q"].columns[-1] == "LARM_JOINT6"
    assert trial.robot


def test_truncated_last_line_kept_rest_counted(tmp_path: Path) -> None:
    """A crash mid-save: the partial last line is reported with its number, the rest kept and counted."""
    text = _lines(["1.000000", "1.001000"], _q_rows(2)) + "1.002000 0.1 0.2"
    (tmp_path / "c.RobotHardware0_q").write_text(text)
    with pytest.warns(parsers.ParserWarning, match="1 line"):
        trial = read_datalogger(tmp_path / "c", naming=NAMING)
    assert trial["q"].rows == 2
    assert trial.meta["skipped_rows"] == 1
    assert "skipped c.RobotHardware0_q:3: truncated last line (no end of line)" in trial.notes


def test_wrong_column_count_error_and_lenient(tmp_path: Path) -> None:
    """A short line is an error naming file:line; lenient skips and counts it."""
    rows = _q_rows(3)
    text = _lines(["1.000000"], rows[:1]) + "1.001000 0.5 0.5 \n" + _lines(["1.002000"], rows[2:])
    f = tmp_path / "e.RobotHardware0_q"
    f.write_text(text)
    msg = (
        f"expected a time and 30 values (as on most lines), found a time and 2 (use --lenient to skip bad lines): {f}:2"
    )
    with pytest.raises(ParseError, match=re.escape(msg)):
        read_datalogger(tmp_path / "e", naming=NAMING)
    with pytest.warns(parsers.ParserWarning):
        trial = read_datalogger(tmp_path / "e", naming=NAMING, lenient=True)
    assert trial["q"].t_ns.tolist() == [0, 2_000_000]
    assert trial.meta["skipped_rows"] == 1


def test_non_numeric_token(tmp_path: Path) -> None:
    """A non-numeric token names file, line and column; lenient skips the line."""
    f = tmp_path / "n.RobotHardware0_gsensor"
    f.write_text("1.000000 0.1 0.2 9.8 \n1.001000 0.1 abc 9.8 \n1.002000 0.1 0.2 9.8 \n")
    with pytest.raises(
        ParseError, match=re.escape(f"column 3: 'abc' is not a number (use --lenient to skip bad lines): {f}:2")
    ):
        parsers.read(f, robot=list(HRP2))
    with pytest.warns(parsers.ParserWarning):
        trial = parsers.read(f, robot=list(HRP2), lenient=True)
    assert trial["imu/gsensor/acc"].rows == 2


def test_non_monotonic_time(tmp_path: Path) -> None:
    """A time not after the previous line's is an error naming file:line; lenient drops that row."""
    f = tmp_path / "m.RobotHardware0_gyrometer"
    f.write_text("1.000000 0 0 0 \n1.002000 0 0 1 \n1.001000 0 0 2 \n1.003000 0 0 3 \n")
    trial = refused_then_lenient(
        parsers.read,
        f,
        re.escape(
            f"time 1.001 s is not after the previous line's 1.002 s (time must increase; use --lenient to skip such "
            f"lines): {f}:3"
        ),
        robot=list(HRP2),
    )
    assert trial["imu/gyrometer/gyro"].values[:, 2].tolist() == [0, 1, 3]
    assert trial.meta["skipped_rows"] == 1


def test_empty_file_and_missing_basename(tmp_path: Path) -> None:
    """An empty file is an error naming it; a basename that matches nothing says what was looked for."""
    f = tmp_path / "z.RobotHardware0_q"
    f.write_text("")
    with pytest.raises(ParseError, match=re.escape(f"empty file (no samples): {f}")):
        parsers.read(tmp_path / "z", robot=list(HRP2))
    with pytest.raises(ParseError, match=r"nothing to read at '.*/nothere'.*DataLogger set 'nothere.<port>'"):
        parsers.read(tmp_path / "nothere", robot=list(HRP2))
    with pytest.raises(ParseError, match=r"no DataLogger files match 'nothere.\*'"):
        read_datalogger(tmp_path / "nothere", naming=NAMING)


def test_writer_line_grammar(tmp_path: Path) -> None:
    """The writer prints %.6f time, 6-decimal values each followed by one space, port names as hrpsys."""
    trial = Trial(start_ns=1403256789_123457000)
    trial.add(
        Signal.canonical(
            "wrench/rfsensor",
            np.array([0, 5_000_000]),
            np.array([[1.2345674, -2, 305.1234567, 0.1, -1e-9, np.nan]] * 2),
            names.WRENCH_COLUMNS,
        )
    )
    trial.add(Signal.canonical("q_ref", np.array([0]), np.zeros((1, 30)), HRP2))
    files = write_datalogger(trial, tmp_path / "out")
    assert sorted(f.name for f in files) == ["out.RobotHardware0_rfsensor", "out.sh_qOut"]
    lines = (tmp_path / "out.RobotHardware0_rfsensor").read_text().split("\n")
    assert lines[0] == "1403256789.123457 1.234567 -2.000000 305.123457 0.100000 -0.000000 nan "
    assert lines[1].startswith("1403256789.128457 ") and lines[2] == ""
    sim = write_datalogger(trial, tmp_path / "sim", robot_prefix="SampleRobot(Robot)0", precision=4)
    assert "sim.SampleRobot(Robot)0_rfsensor" in [f.name for f in sim]
    assert (
        (tmp_path / "sim.SampleRobot(Robot)0_rfsensor")
        .read_text()
        .startswith("1403256789.123457 1.2346e+00 -2.0000e+00 3.0512e+02 ")
    )


def test_writer_world_zmp_needs_base(tmp_path: Path) -> None:
    """A world ZMP without a base pose cannot be printed in the base-link frame, and nothing is left behind."""
    trial = Trial()
    trial.add(Signal.canonical("q", np.array([0]), np.zeros((1, 30)), HRP2))
    trial.add(Signal.canonical("zmp", np.array([0]), np.zeros((1, 3)), names.XYZ, frame="world"))
    with pytest.raises(FormatError, match="prints ZMPs in the base-link frame and the trial has no 'base'"):
        write_datalogger(trial, tmp_path / "x")
    assert list(tmp_path.iterdir()) == []


def test_compiled_writer_prints_what_python_prints(tmp_path: Path) -> None:
    """A set big enough for the compiled printer gives the bytes of Python's "%.6f " line by line."""
    from impactlog.parsers._printf import COMPILED_MIN_VALUES

    rng = np.random.default_rng(7)
    n = COMPILED_MIN_VALUES // 31 + 1
    t = np.arange(n, dtype=np.int64) * 1_000_000
    q = rng.standard_normal((n, 30)) * np.resize([1e-3, 1.0, 1e3], 30)
    q[::997, 4] = np.round(q[::997, 4] * 128) / 128  # exact ties (k/2^7) every 997 rows
    q[123, 7] = np.nan
    q[456, 8] = -0.0
    trial = Trial(start_ns=1_403_256_789_123_457_000)
    trial.add(Signal.canonical("q", t, q, HRP2))
    (path,) = write_datalogger(trial, tmp_path / "big")
    lines = path.read_bytes().split(b"\n")
    assert len(lines) == n + 1 and lines[-1] == b""
    t_abs = t + trial.start_ns
    t_s = (t_abs // 10**9).astype(np.float64) + (t_abs % 10**9).astype(np.float64) / 1e9
    for i in [*range(0, n, 97), 123, 456, n - 1]:
        ref = "%.6f " % t_s[i] + "".join("%.6f " % x for x in q[i])  # noqa: UP031 - % is the reference
        assert lines[i] == ref.encode(), i


def test_write_creates_missing_directories(tmp_path: Path) -> None:
    """parsers.write to runs/42/run makes runs/42/; a failed write removes the directories it made."""
    trial = Trial()
    trial.add(Signal.canonical("q", np.array([0]), np.zeros((1, 30)), HRP2))
    files = parsers.write(trial, tmp_path / "runs" / "42" / "run", format="datalogger")
    assert files == [tmp_path / "runs" / "42" / "run.RobotHardware0_q"] and files[0].exists()
    trial.add(Signal.canonical("zmp", np.array([0]), np.zeros((1, 3)), names.XYZ, frame="world"))  # no base
    with pytest.raises(FormatError, match="no 'base' pose"):
        parsers.write(trial, tmp_path / "new" / "deep" / "run", format="datalogger")
    assert not (tmp_path / "new").exists()


def test_write_under_a_file_is_a_clear_error(tmp_path: Path) -> None:
    """A file where the output directory should be: an error naming it, nothing written."""
    trial = Trial()
    trial.add(Signal.canonical("q", np.array([0]), np.zeros((1, 30)), HRP2))
    (tmp_path / "f").write_text("x")
    with pytest.raises(FormatError, match=re.escape(f"cannot write run: {tmp_path / 'f'} is not a directory")):
        parsers.write(trial, tmp_path / "f" / "run", format="datalogger")
    with pytest.raises(
        FormatError,
        match=re.escape(f"cannot create the directory for run: a file is in the way: {tmp_path / 'f' / 'x'}"),
    ):
        parsers.write(trial, tmp_path / "f" / "x" / "run", format="datalogger")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f"]


_finite = st.floats(-1e4, 1e4, allow_nan=False, width=64)


@st.composite
def _trials(draw: st.DrawFn) -> Trial:
    n = draw(st.integers(1, 6))
    steps = draw(st.lists(st.integers(1, 10_000), min_size=n - 1, max_size=n - 1))
    t = np.cumsum([0, *steps]).astype(np.int64) * 1000  # µs-aligned, as DataLogger prints
    q = draw(matrices(n, 30, _finite))
    w = draw(matrices(n, 6, _finite))
    yaw = draw(st.floats(-3, 3))
    quat = np.tile([0.0, 0.0, np.sin(yaw / 2), np.cos(yaw / 2)], (n, 1))
    base = np.hstack([w[:, :3] / 1e4, quat])
    zmp = w[:, 3:] / 1e4
    trial = Trial(
        start_ns=draw(st.integers(1_000_000_000, 2_000_000_000)) * 10**9 + draw(st.integers(0, 999_999)) * 1000
    )
    trial.add(Signal.canonical("q", t, q, HRP2))
    trial.add(Signal.canonical("wrench/rhsensor", t, w, names.WRENCH_COLUMNS, frame="rhsensor"))
    trial.add(Signal.canonical("base", t, base, names.POSE_COLUMNS, frame="world"))
    trial.add(Signal.canonical("zmp_ref", t, zmp, names.XYZ, frame="world"))
    return trial


@FILE_PROPERTIES
@given(trial=_trials(), precision=st.sampled_from([0, 17]))
def test_write_read_identity(tmp_path_factory: pytest.TempPathFactory, trial: Trial, precision: int) -> None:
    """write -> read: times exact; values bit-exact with log_precision 17, within 5e-7 with the default 6 decimals."""
    d = tmp_path_factory.mktemp("rt")
    write_datalogger(trial, d / "rt", precision=precision)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        back = read_datalogger(d / "rt", naming=NAMING)
    assert back.start_ns == trial.start_ns
    for name in ("q", "wrench/rhsensor"):
        assert np.array_equal(back[name].t_ns, trial[name].t_ns)
        assert back[name].columns == trial[name].columns
        if precision == 17:
            assert back[name].identical(trial[name].renamed(name)) or np.array_equal(
                back[name].values, trial[name].values
            )
        else:
            assert np.max(np.abs(back[name].values - trial[name].values)) <= 5e-7 * (1 + 1e-9)
    tol = 1e-15 if precision == 17 else 2e-6
    assert np.allclose(back["base"].values, trial["base"].values, atol=tol * 10, rtol=0)
    assert np.allclose(back["zmp_ref"].values, trial["zmp_ref"].values, atol=tol * 10, rtol=0)


def test_parse_time_ns_exact() -> None:
    """Decimal time text -> ns without float round-off; other spellings fall back to float."""
    got = parse_time_ns(["1403256789.123457", "0.010000", "-0.5", "1e-3", "7"])
    assert got.tolist() == [1403256789_123457000, 10_000_000, -500_000_000, 1_000_000, 7_000_000_000]


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    vals=st.lists(st.floats(-1e6, 1e6, allow_nan=False), min_size=8, max_size=8),
    fmt=st.sampled_from(["%.6f", "%.10e", "%.16e", "%.6e"]),
)
def test_values_are_correctly_rounded(tmp_path_factory: pytest.TempPathFactory, vals: list[float], fmt: str) -> None:
    """Whatever parser path runs, every value is the float64 nearest to its text (Python's float())."""
    d = tmp_path_factory.mktemp("cr")
    rows = [vals[:4], vals[4:]]
    text = "".join(f"{1 + i}.00{i}000 " + "".join(fmt % v + " " for v in row) + "\n" for i, row in enumerate(rows))
    (d / "v.RobotHardware0_x").write_text(text)
    got = read_datalogger(d / "v", naming=NAMING)["RobotHardware0_x"].values
    want = np.array([[float(fmt % v) for v in row] for row in rows])
    assert got.view(np.uint64).tolist() == want.view(np.uint64).tolist()


def test_shell_glob_list_skips_foreign_files(tmp_path: Path) -> None:
    """``run.*`` as the shell expands it: the DataLogger ports are read, run.csv / run.mcap are not ports."""
    (tmp_path / "run.RobotHardware0_q").write_text(_lines(["1.000000"], _q_rows(1)))
    (tmp_path / "run.sh_zmpOut").write_text(_lines(["1.000000"], [[0.0, 0.0, -0.7]]))
    (tmp_path / "run.csv").write_text("t,a\n0,1\n")
    (tmp_path / "run.mcap").write_bytes(b"\x89MCAP0\r\n")
    trial = read_datalogger(sorted(tmp_path.glob("run.*")), naming=NAMING)
    assert set(trial.signals) == {"q", "zmp_ref"}
    assert len(trial.sources) == 2


def test_basename_with_dots(tmp_path: Path) -> None:
    """Port names never hold a dot, so 'exp.2024.run' is the basename of 'exp.2024.run.sh_qOut'."""
    (tmp_path / "exp.2024.run.sh_qOut").write_text(_lines(["1.000000"], _q_rows(1)))
    (tmp_path / "exp.2024.run.st_zmp").write_text(_lines(["1.000000"], [[0.0, 0.0, -0.7]]))
    trial = parsers.read(tmp_path / "exp.2024.run.st_zmp", robot=list(HRP2))
    assert set(trial.signals) == {"q_ref", "zmp"}


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(us=st.lists(st.integers(0, 4_000_000_000 * 10**6), min_size=2, max_size=20, unique=True))
def test_times_exact_on_every_path(tmp_path_factory: pytest.TempPathFactory, us: list[int]) -> None:
    """µs times from 0 to 4e9 s (either side of the 2^31 s float shortcut limit) come back exactly."""
    us = sorted(us)
    d = tmp_path_factory.mktemp("tm")
    (d / "t.RobotHardware0_gsensor").write_text("".join(f"{u // 10**6}.{u % 10**6:06d} 0 0 9.8 \n" for u in us))
    trial = read_datalogger(d / "t", naming=NAMING)
    origin = trial.start_ns if trial.start_ns is not None else trial.meta["time_origin_ns"]
    assert (trial["imu/gsensor/acc"].t_ns + origin).tolist() == [u * 1000 for u in us]


def test_many_bad_lines_are_counted_not_all_listed(tmp_path: Path) -> None:
    """Lenient on a badly damaged file: every skipped line counted, the first 20 listed, the rest summed up."""
    good = "1.000000 0 0 9.8 \n"
    bad_lines = "".join(f"1.{i:06d} 0 x 9.8 \n" for i in range(1, 51))
    (tmp_path / "b.RobotHardware0_gsensor").write_text(good + bad_lines + "2.000000 0 0 9.8 \n")
    with pytest.warns(parsers.ParserWarning, match="50 line"):
        trial = read_datalogger(tmp_path / "b", naming=NAMING, lenient=True)
    assert trial.meta["skipped_rows"] == 50 and trial["imu/gsensor/acc"].rows == 2
    assert sum(n.startswith("skipped b.RobotHardware0_gsensor:") for n in trial.notes) == 20
    assert "skipped 30 more line(s) of b.RobotHardware0_gsensor (last: line 51)" in trial.notes


def test_nan_time(tmp_path: Path) -> None:
    """A 'nan' time is an error naming file:line (lenient: skipped), never a crash."""
    f = tmp_path / "n.RobotHardware0_gsensor"
    f.write_text("1.000000 0 0 9.8 \nnan 0 0 9.8 \n1.002000 0 0 9.8 \n")
    message = f"column 1: time 'nan' is not a finite number (use --lenient to skip bad lines): {f}:2"
    trial = refused_then_lenient(read_datalogger, tmp_path / "n", re.escape(message), naming=NAMING)
    assert trial["imu/gsensor/acc"].rows == 2


_tok = st.sampled_from(["0", "1.5", "-2.000000", "nan", "-inf", "1e-3", "x", "", "1.2.3", "-", "12.000001", "\t"])


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    lines=st.lists(st.lists(_tok, min_size=1, max_size=5), min_size=1, max_size=6),
    end=st.booleans(),
    lenient=st.booleans(),
)
def test_garbage_gives_parse_errors_only(
    tmp_path_factory: pytest.TempPathFactory, lines: list[list[str]], end: bool, lenient: bool
) -> None:
    """Any damaged text either reads or fails with a ParseError naming the file, never another exception."""
    d = tmp_path_factory.mktemp("g")
    f = d / "g.RobotHardware0_x"
    f.write_text("\n".join(" ".join(toks) + " " for toks in lines) + ("\n" if end else ""))
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            trial = read_datalogger(d / "g", naming=NAMING, lenient=lenient)
    except ParseError as exc:
        assert str(f) in str(exc) or str(d) in str(exc)
    else:
        assert all(np.all(np.diff(s.t_ns) > 0) for s in trial)
