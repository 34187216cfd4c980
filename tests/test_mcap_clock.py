"""Issue 15 item 4: one clock per MCAP trial, chosen and stated; channels on clocks a day apart are
aligned (auto: the recorder's log time) or refused (``--clock header``) with both spans named."""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import numpy as np
import pytest
from impactlog.parsers.ros2_mcap import IMU, JOINT_STATE, SCHEMAS
from mcap_ros2.writer import Writer as Ros2Writer

from impactlog import cli, parsers
from impactlog.errors import FormatError, ParseError

T0 = 1_700_000_000 * 10**9  # the recorder's clock (log time)
DAY = 86_400 * 10**9
N = 50
DT = 10_000_000  # 100 Hz


def _stamp(t: int) -> dict:
    return {"sec": t // 10**9, "nanosec": t % 10**9}


def _bag(path: Path, *, js_offset: int, imu_offset: int, imu_zero: bool = False) -> None:
    """/joint_states and /imu logged together at 100 Hz on the recorder's clock (log time T0 + i*DT);
    their header stamps are log time + the publisher's clock offset."""
    with open(path, "wb") as f, Ros2Writer(f) as w:
        js = w.register_msgdef(JOINT_STATE, SCHEMAS[JOINT_STATE])
        imu = w.register_msgdef(IMU, SCHEMAS[IMU])
        for i in range(N):
            t = T0 + i * DT
            w.write_message(
                "/joint_states",
                js,
                {"header": {"stamp": _stamp(t + js_offset)}, "name": ["A0"], "position": [0.01 * i]},
                log_time=t,
            )
            w.write_message(
                "/imu",
                imu,
                {
                    "header": {"stamp": _stamp(0 if imu_zero else t + 2_000_000 + imu_offset)},
                    "orientation": {"w": 1.0},
                    "angular_velocity": {"x": 0.1 * i},
                    "linear_acceleration": {"z": 9.8},
                },
                log_time=t + 2_000_000,
            )


def _read(path: Path, **kw: object) -> parsers.Trial:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", parsers.ParserWarning)
        return parsers.read(path, robot=["A0"], **kw)


def test_one_clock_header_stamps_when_every_channel_agrees(tmp_path: Path) -> None:
    """A robot on simulated time (stamps from 1000 s while the recorder is at 1.7e9 s): one clock for
    both channels, so the header stamps are used, and the note says so."""
    _bag(tmp_path / "b.mcap", js_offset=1000 * 10**9 - T0, imu_offset=1000 * 10**9 - T0)
    trial = _read(tmp_path / "b.mcap")
    assert trial.meta["clock"] == "header"
    assert "clock: header stamps (every channel has them, on one clock)" in trial.notes
    assert trial.start_ns is None and trial.meta["time_origin_ns"] == 1000 * 10**9
    assert trial["q"].t_ns.tolist() == [i * DT for i in range(N)]
    assert trial["imu/imu/gyro"].t_ns[0] == 2_000_000  # the IMU's 2 ms lag is kept, on the same clock


def test_clocks_a_day_apart_are_aligned_on_log_time_with_both_spans_named(tmp_path: Path) -> None:
    """TF-like robot clock vs the recorder's: the joint states' stamps are a day ahead of the IMU's.
    Mixed, the trial would span a day (the 515105 s of the issue); auto reads both on log time."""
    _bag(tmp_path / "b.mcap", js_offset=DAY, imu_offset=0)
    with pytest.warns(parsers.ParserWarning) as rec:
        trial = parsers.read(tmp_path / "b.mcap", robot=["A0"])
    msgs = [str(w.message) for w in rec]
    msg = next(m for m in msgs if m.startswith("clock: log time"))
    assert msg.startswith("clock: log time for every channel, as the header stamps are on different clocks: ")
    assert "/imu header stamps span 1700000000.002..1700000000.492 s (log time 1700000000.002..1700000000.492 s)" in msg
    assert "/joint_states header stamps span 1700086400.000..1700086400.490 s (log time " in msg
    assert msg.endswith("their clocks are 86400.000 s apart")
    assert trial.meta["clock"] == "log"
    q, gyro = trial["q"], trial["imu/imu/gyro"]
    # aligned: both on the recorder's clock, the IMU 2 ms after each joint state, as they were logged
    assert trial.start_ns == T0
    assert q.t_ns.tolist() == [i * DT for i in range(N)]
    assert gyro.t_ns.tolist() == [i * DT + 2_000_000 for i in range(N)]
    span = max(int(s.t_ns[-1]) for s in trial.signals.values()) - min(int(s.t_ns[0]) for s in trial.signals.values())
    assert span < 10**9


def test_clocks_a_day_apart_refused_with_clock_header(tmp_path: Path) -> None:
    _bag(tmp_path / "b.mcap", js_offset=DAY, imu_offset=0)
    with pytest.raises(ParseError) as e:
        _read(tmp_path / "b.mcap", clock="header")
    msg = str(e.value)
    assert msg.startswith("--clock header: the channels' header stamps are on different clocks: ")
    assert "/imu header stamps span 1700000000.002..1700000000.492 s" in msg
    assert "/joint_states header stamps span 1700086400.000..1700086400.490 s" in msg
    assert "86400.000 s apart; use --clock log" in msg and msg.endswith(str(tmp_path / "b.mcap"))
    # the command line: one line, exit 1, no traceback
    assert cli.main(["info", "--clock", "header", str(tmp_path / "b.mcap")]) == 1


def test_clock_log_forced(tmp_path: Path) -> None:
    """Stamps on one clock, but --clock log: every channel on the log time (the IMU's 2 ms lag is the
    log's, the joint states' 1 h offset is gone)."""
    _bag(tmp_path / "b.mcap", js_offset=3600 * 10**9, imu_offset=3600 * 10**9)
    assert _read(tmp_path / "b.mcap").start_ns == T0 + 3600 * 10**9
    trial = _read(tmp_path / "b.mcap", clock="log")
    assert trial.meta["clock"] == "log" and trial.start_ns == T0
    assert "clock: log time (--clock log), the recorder's clock for every channel" in trial.notes
    # through a mapping file too
    (tmp_path / "m.toml").write_text('clock = "log"\n')
    assert _read(tmp_path / "b.mcap", mapping=tmp_path / "m.toml").start_ns == T0


def test_zero_stamps_on_one_channel_put_every_channel_on_log_time(tmp_path: Path) -> None:
    """Before: the IMU on log time (its stamps are zero) and the joint states on their header stamps,
    an hour apart, silently. Now both on log time, with the reason; --clock header refuses."""
    _bag(tmp_path / "b.mcap", js_offset=3600 * 10**9, imu_offset=0, imu_zero=True)
    trial = _read(tmp_path / "b.mcap")
    assert trial.meta["clock"] == "log" and trial.start_ns == T0
    assert "clock: log time for every channel, as /imu has zero header stamps on 50 of 50 messages" in trial.notes
    assert np.array_equal(trial["imu/imu/gyro"].t_ns - trial["q"].t_ns, np.full(N, 2_000_000))
    with pytest.raises(ParseError, match=re.escape("--clock header: /imu has zero header stamps on 50 of 50 messages")):
        _read(tmp_path / "b.mcap", clock="header")


def test_clock_is_for_mcap_only(tmp_path: Path) -> None:
    (tmp_path / "t.csv").write_text("time,a\n0,1\n0.01,2\n")
    with pytest.raises(FormatError, match=r"--clock log applies to MCAP files .*t\.csv is table"):
        parsers.read(tmp_path / "t.csv", clock="log")
    _bag(tmp_path / "b.mcap", js_offset=0, imu_offset=0)
    (tmp_path / "m.toml").write_text('clock = "gps"\n')
    with pytest.raises(ParseError, match=r"'clock' must be \"auto\", \"header\" or \"log\", found 'gps'"):
        parsers.read(tmp_path / "b.mcap", mapping=tmp_path / "m.toml")


def test_every_command_that_reads_mcap_takes_clock(tmp_path: Path, capsys) -> None:
    """--clock on analyze, catalog build, convert (--each too), info and view: each reaches the MCAP reader
    (--clock header on the day-apart bag: one line naming both spans, exit 1; catalog build: the error row)."""
    import argparse

    parser = cli.build_parser(None)
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    progs = {
        q.prog
        for p in sub.choices.values()
        for q in [p, *(x for a in p._actions if isinstance(a, argparse._SubParsersAction) for x in a.choices.values())]
        if "--clock" in q._option_string_actions
    }
    want = {"impactlog analyze", "impactlog catalog build", "impactlog convert", "impactlog info", "impactlog view"}
    assert want <= progs, want - progs
    bag = tmp_path / "b.mcap"
    _bag(bag, js_offset=DAY, imu_offset=0)
    spans = ("/imu header stamps span 1700000000.002..1700000000.492 s", "/joint_states header stamps span")
    runs = [
        ["info", str(bag)],
        ["analyze", str(bag)],
        ["convert", str(bag), "-o", str(tmp_path / "b.rrd")],
        ["convert", "--each", str(bag), "-o", str(tmp_path / "each")],
        ["view", str(bag), "--save", str(tmp_path / "v.rrd")],
    ]
    for args in runs:
        capsys.readouterr()
        assert cli.main([*args, "--clock", "header"]) == 1, args
        err = capsys.readouterr().err
        assert err.startswith("impactlog: error: --clock header: the channels' header stamps are on different"), err
        assert all(s in err for s in spans) and err.count("\n") == 1, err
    assert not (tmp_path / "b.rrd").exists() and not (tmp_path / "v.rrd").exists()
    (tmp_path / "logs").mkdir()
    bag.rename(tmp_path / "logs" / "b.mcap")
    out = str(tmp_path / "cat")
    assert cli.main(["catalog", "build", str(tmp_path / "logs"), "-o", out, "--clock", "header", "--strict"]) == 1
    err = capsys.readouterr().err
    assert "error (read): --clock header: the channels' header stamps are on different clocks" in err, err
    assert spans[0] in err
    # the same catalog with --clock log: the source is read again (other options), on log time
    assert cli.main(["catalog", "build", str(tmp_path / "logs"), "-o", out, "--clock", "log"]) == 0
    assert "error (read)" not in capsys.readouterr().err
