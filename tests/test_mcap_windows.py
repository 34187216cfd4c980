"""MCAP bags in time windows (issue 22 item 1): the windowed read and conversions give the whole read's.

The oracle is the whole read itself (``parsers.read`` and ``convert`` with ``--window 0``) on the same
bag. The bags have many small chunks, header stamps that jitter around their log times (and a few far
out of order), two clocks, partial JointState messages merged by time, a JointState topic that starts
half way, repeated stamps and an unknown topic; the windows are much shorter than the bag, and their
edges fall inside chunks.
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pytest
from impactlog.parsers import _mcap_windows
from impactlog.parsers import windows as windows_module
from impactlog.parsers._common import resolve_robot
from impactlog.parsers._mcap_messages import load_mapping
from impactlog.parsers.ros2_mcap import JOINT_STATE, SCHEMAS, TF_MESSAGE, WRENCH_STAMPED, write_mcap
from impactlog.parsers.windows import read_windows, save_trial_windows, use_windows
from mcap_ros2.writer import Writer as Ros2Writer
from test_windows import _log, assert_windowed_is_whole

from impactlog import entities as E
from impactlog import names, parsers
from impactlog.cli import main
from impactlog.errors import ParseError
from impactlog.store import Trial
from impactlog.stream import RrdOptions, convert_log_to_rrd

T0 = 1_700_000_000 * 10**9  # the recorder's clock
DT = 5_000_000  # 200 Hz
N = 600  # 3 s
DAY = 86_400 * 10**9


def _stamp(t: int) -> dict:
    return {"sec": t // 10**9, "nanosec": t % 10**9}


def _bag(path: Path, *, ft_offset: int) -> None:
    """3 s of /joint_states (A0, A1; every 40th message carries A0 alone and is followed by one with A1
    alone at the same stamp), /arm (B0, from 1.5 s), /ft (WrenchStamped, 2 ms late, its publisher's clock
    ``ft_offset`` from the joints', three times repeated), /tf (the base) and /chatter (a type not read),
    in chunks of ~4 kB. The joints' stamps are the robot's clock (1000 s on the recorder's 1.7e9 s) with
    +-3 ms of jitter, and every 97th stamp is 60 ms late (out of order across chunks)."""
    rng = np.random.default_rng(3)
    robot = 1000 * 10**9 - T0
    with open(path, "wb") as f, Ros2Writer(f, chunk_size=4096) as w:
        js = w.register_msgdef(JOINT_STATE, SCHEMAS[JOINT_STATE])
        ft = w.register_msgdef(WRENCH_STAMPED, SCHEMAS[WRENCH_STAMPED])
        tf = w.register_msgdef(TF_MESSAGE, SCHEMAS[TF_MESSAGE])
        chat = w.register_msgdef("std_msgs/msg/String", "string data\n")
        for i in range(N):
            t = T0 + i * DT
            h = t + robot + int(rng.integers(-3_000_000, 3_000_000)) + (60_000_000 if i % 97 == 5 else 0)
            pos = [np.sin(0.01 * i), np.cos(0.013 * i)]
            if i % 40 == 7:
                for j in (0, 1):
                    msg = {"name": [f"A{j}"], "position": [pos[j]], "velocity": [0.1 * j], "effort": [2.0]}
                    w.write_message("/joint_states", js, {"header": {"stamp": _stamp(h)}, **msg}, log_time=t)
            else:
                msg = {"name": ["A0", "A1"], "position": pos, "velocity": [0.1, 0.2], "effort": [1.0, 3.0]}
                w.write_message("/joint_states", js, {"header": {"stamp": _stamp(h)}, **msg}, log_time=t)
            if i >= N // 2:
                arm = {"header": {"stamp": _stamp(h + 1000)}, "name": ["B0"], "position": [0.5 * pos[0]]}
                w.write_message("/arm", js, arm, log_time=t + 1000)
            lt = t + 2_000_000 - (DT if i in (100, 301, 450) else 0)  # 3 times repeated, on both clocks
            ht = lt + robot + ft_offset
            wrench = {"force": {"x": 1.0 * i, "y": 2.0, "z": 300.0 + i % 17}, "torque": {"x": 0.1, "y": 0.2, "z": 0.3}}
            w.write_message(
                "/ft",
                ft,
                {"header": {"stamp": _stamp(ht), "frame_id": "rfsensor"}, "wrench": wrench},
                log_time=lt,
            )
            if i % 2 == 0:
                tr = {
                    "header": {"stamp": _stamp(h), "frame_id": "world"},
                    "child_frame_id": "WAIST",
                    "transform": {"translation": {"x": 0.001 * i, "y": 0.0, "z": 0.7}, "rotation": {"w": 1.0}},
                }
                w.write_message("/tf", tf, {"transforms": [tr]}, log_time=t + 3000)
            if i % 100 == 0:
                w.write_message("/chatter", chat, {"data": "hello"}, log_time=t)


def _read(path: Path, **kw: object) -> Trial:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", parsers.ParserWarning)
        return parsers.read(path, robot=["A0", "A1"], **kw)


def _windows(path: Path, **kw: object) -> list:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", parsers.ParserWarning)
        return list(read_windows(path, robot=["A0", "A1"], **kw))


def _same(a: Trial, b: Trial) -> None:
    assert list(a.signals) == list(b.signals)
    for name, s in b.signals.items():
        w = a[name]
        assert (w.columns, w.frame, w.unit, w.kind, w.attrs) == (s.columns, s.frame, s.unit, s.kind, s.attrs), name
        assert np.array_equal(w.t_ns, s.t_ns), name
        assert np.array_equal(w.values, s.values, equal_nan=True), name


@pytest.mark.parametrize(
    ("ft_offset", "clock", "chosen"),
    [(0, None, "header"), (DAY, None, "log"), (0, "log", "log")],
    ids=["header-stamps", "two-clocks-a-day-apart", "clock-log"],
)
def test_windows_are_the_whole_read_with_their_margins(tmp_path, ft_offset, clock, chosen):
    bag = tmp_path / "b.mcap"
    _bag(bag, ft_offset=ft_offset)
    whole = _read(bag, clock=clock)
    assert whole.meta["clock"] == chosen and whole["q"].columns == ("A0", "A1", "B0")
    assert any("repeated time stamp" in n for n in whole.notes) and "unknown_topics" in whole.meta
    wins = _windows(bag, window_s=0.37, margin_s=0.05, clock=clock)
    assert len(wins) == 9 and [w.lo_ns for w in wins[1:]] == [w.hi_ns for w in wins[:-1]]
    assert wins[0].lo_ns <= 0 and wins[-1].hi_ns > whole.t_end_ns
    notes: list[str] = []
    for w in wins:
        # each window: the whole read's rows from lo - margin to hi + margin, every signal, column, frame
        _same(w.trial, whole.window(w.lo_ns - 50_000_000, w.hi_ns + 50_000_000))
        assert (w.trial.start_ns, w.trial.meta, w.trial.role) == (whole.start_ns, whole.meta, whole.role)
        notes.extend(n for n in w.trial.notes if n not in notes)
    assert notes == whole.notes  # the repeated stamps counted once each, in the whole read's words
    # the bag has many chunks, and most window edges inside one (its messages on both sides)
    plan = _mcap_windows.plan_of(
        bag, load_mapping(None) if clock is None else load_mapping({"clock": clock}), resolve_robot(["A0", "A1"]), False
    )
    assert plan is not None and len(plan.chunks) > 40
    t0 = whole.start_ns if whole.start_ns is not None else whole.meta["time_origin_ns"]
    edges = np.array([w.hi_ns for w in wins[:-1]]) + t0
    inside = (plan.lo[None, :] < edges[:, None]) & (edges[:, None] <= plan.hi[None, :])
    assert inside.any(axis=1).sum() >= 5  # of 8 edges


def test_windowed_trial_directory_and_recording_are_the_whole_ones(tmp_path):
    """`convert BAG -o DIR` and `-o x.rrd` in windows: the whole read's directory bit for bit, and every
    row of every entity of the whole read's recording."""
    bag = tmp_path / "log.mcap"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", parsers.ParserWarning)
        write_mcap(_log(2.0), bag, chunk_size=20_000)
    whole = parsers.read(bag)
    whole.save(tmp_path / "whole")
    path, notes = save_trial_windows(bag, tmp_path / "win", window_s=0.37)
    assert notes == whole.notes
    win = Trial.load(path)
    assert win.identical(Trial.load(tmp_path / "whole")) and win[names.Q].rows == 2000
    assert json.loads((path / "trial.json").read_text()) == json.loads((tmp_path / "whole" / "trial.json").read_text())
    assert main(["convert", str(bag), "-o", str(tmp_path / "cli"), "--window", "0.5"]) == 0
    assert Trial.load(tmp_path / "cli").identical(win)

    whole_rrd, _ = convert_log_to_rrd(bag, tmp_path / "whole.rrd", RrdOptions(window_s=0, full=True))
    win_rrd, _ = convert_log_to_rrd(bag, tmp_path / "win.rrd", RrdOptions(window_s=0.45, full=True))
    _same_recording(win_rrd, whole_rrd)


def _same_recording(win: Path, whole: Path) -> None:
    """Every temporal row of every entity and every static one of ``whole`` is ``win``'s; only the notes
    differ (they say the log was read in windows)."""
    _, s_win = assert_windowed_is_whole(whole, win, min_entities=80)
    assert "windows" in str(s_win[E.NOTES]["TextDocument:text"])


def test_view_of_a_long_bag_streams_it_in_windows(tmp_path, monkeypatch):
    """`impactlog view BAG` of a bag from ``WINDOWED_FROM_BYTES`` reads and streams it in windows: the
    recording it saves is the one `view` gives reading the bag whole."""
    bag = tmp_path / "log.mcap"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", parsers.ParserWarning)
        write_mcap(_log(1.5), bag, chunk_size=20_000)
    assert main(["view", str(bag), "--save", str(tmp_path / "whole.rrd")]) == 0
    monkeypatch.setattr(windows_module, "WINDOWED_FROM_BYTES", 1000)
    monkeypatch.setattr(windows_module, "WINDOW_S", 0.4)
    assert main(["view", str(bag), "--save", str(tmp_path / "win.rrd")]) == 0
    _same_recording(tmp_path / "win.rrd", tmp_path / "whole.rrd")


def test_a_bag_without_summary_or_damaged_is_read_whole_with_the_whole_reads_errors(tmp_path):
    bag = tmp_path / "b.mcap"
    _bag(bag, ft_offset=0)
    assert use_windows(bag, 0.5) and not use_windows(bag, None) and not use_windows(bag, 0)
    data = bag.read_bytes()
    cut = tmp_path / "cut.mcap"  # a recorder that stopped: no summary, a chunk cut short
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(ParseError) as whole:
        _read(cut)
    with pytest.raises(ParseError) as windowed:
        _windows(cut, window_s=0.37, margin_s=0.05)
    assert str(windowed.value) == str(whole.value) and "truncated" in str(whole.value)
    lenient = _read(cut, lenient=True)
    wins = _windows(cut, window_s=0.37, margin_s=0.05, lenient=True)
    assert len(wins) == 1 and wins[0].trial.notes == lenient.notes
    _same(wins[0].trial, lenient)
    bad = bytearray(data)  # a chunk whose CRC fails: the summary holds, the chunk does not
    at = data.index(b"\x06", 2000)
    bad[at + 200] ^= 0xFF
    (tmp_path / "bad.mcap").write_bytes(bytes(bad))
    with pytest.raises(ParseError) as whole:
        _read(tmp_path / "bad.mcap")
    with pytest.raises(ParseError) as windowed:
        _windows(tmp_path / "bad.mcap", window_s=0.37, margin_s=0.05)
    assert str(windowed.value) == str(whole.value) and "corrupt MCAP" in str(whole.value)


def test_clock_refused_and_json_channels_as_the_whole_read(tmp_path):
    """`--clock header` on clocks a day apart is the whole read's error, before any window; a bag with
    Foxglove JSON channels comes as one window, the whole read."""
    bag = tmp_path / "b.mcap"
    _bag(bag, ft_offset=DAY)
    with pytest.raises(ParseError) as whole:
        _read(bag, clock="header")
    with pytest.raises(ParseError) as windowed:
        _windows(bag, window_s=0.37, margin_s=0.05, clock="header")
    assert str(windowed.value) == str(whole.value) and "different clocks" in str(whole.value)
    from mcap.writer import Writer

    path = tmp_path / "j.mcap"
    with open(path, "wb") as f:
        w = Writer(f)
        w.start(profile="", library="test")
        schema = w.register_schema("foxglove.Point3InFrame", "jsonschema", b"{}")
        chan = w.register_channel("/zmp", "json", schema)
        for i in range(50):
            t = T0 + i * DT
            point = {"timestamp": {"sec": t // 10**9, "nsec": t % 10**9}, "point": {"x": 0.1 * i, "y": 0, "z": 0}}
            w.add_message(chan, t, json.dumps(point).encode(), t)
        w.finish()
    wins = _windows(path, window_s=0.05, margin_s=0.01)
    assert len(wins) == 1 and wins[0].lo_ns < 0 < 10**12 < wins[0].hi_ns
    _same(wins[0].trial, _read(path))


def test_the_plans_force_extremes_are_the_whole_reads_peaks(tmp_path):
    """The arrows' scales need the log's largest force and torque before the first window: the chunk plan
    keeps each sensor's largest rows (no pass of its own) when no sensor repeats a stamp; with a repeat
    (the whole read drops it) the wrenches are read in windows. Either way: the whole read's peaks."""
    from impactlog.parsers.windows import read_wrench_peaks

    from impactlog.robot import load_robot
    from impactlog.stream.windows import is_wrench_port, log_wrench_peaks
    from impactlog.stream.wrenches import wrench_peaks

    robot = load_robot()
    bag = tmp_path / "log.mcap"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", parsers.ParserWarning)
        write_mcap(_log(1.0), bag, chunk_size=20_000)
    got = list(read_wrench_peaks(bag, window_s=0.3, ports=is_wrench_port))
    assert len(got) == 1 and {s.rows for s in got[0].trial} == {296}  # 2 rows of each of the 148 chunks
    assert log_wrench_peaks(robot, got) == wrench_peaks(robot, parsers.read(bag))
    repeated = tmp_path / "b.mcap"
    _bag(repeated, ft_offset=0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", parsers.ParserWarning)
        got = list(read_wrench_peaks(repeated, window_s=0.37, robot=["A0", "A1"], ports=is_wrench_port))
    assert len(got) == 9  # the windows
    assert log_wrench_peaks(robot, got) == wrench_peaks(robot, _read(repeated))
