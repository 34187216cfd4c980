"""Long logs in windows (issue 22 item 1): the windowed read and conversion give what the whole log gives.

The oracle is the whole-log path itself (``parsers.read`` + ``convert_to_rrd``), run on the same small
DataLogger set; the windowed path cuts it into windows much shorter than the log (and blocks much
smaller than a file), so every window edge is crossed by the derived quantities (ZMP low-pass,
velocities, trails, the scene's picks, what changed).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from impactlog.parsers import _text
from impactlog.parsers._common import resolve_robot
from impactlog.parsers.datalogger import write_datalogger
from impactlog.parsers.windows import read_windows, save_trial_windows
from test_stream import read_rrd

from impactlog import entities as E
from impactlog import names, parsers
from impactlog.cli import main
from impactlog.errors import ParseError
from impactlog.store import Signal, Trial
from impactlog.stream import RrdOptions, convert_log_to_rrd, scene_samples

JOINTS = resolve_robot(None).names  # the shipped humanoid's 30 HRP-2 joints, in order


def _log(seconds: float, rate_hz: int = 1000) -> Trial:
    """A 1 kHz HRP-2 log: joints swinging, F/T sensors, IMU, the commanded joints and ZMP."""
    n = int(seconds * rate_hz)
    t = np.arange(n, dtype=np.int64) * (1_000_000_000 // rate_hz)
    rng = np.random.default_rng(7)
    ts = t / 1e9
    q = 0.4 * np.sin(2 * np.pi * 0.7 * ts[:, None] + rng.uniform(0, 6, 30)) + 1e-4 * rng.standard_normal((n, 30))
    trial = Trial(start_ns=1_403_256_789_123_457_000)
    trial.add(Signal.canonical(names.Q, t, q, JOINTS))
    trial.add(Signal.canonical(names.DQ, t, np.gradient(q, axis=0) * rate_hz, JOINTS))
    trial.add(Signal.canonical(names.TAU, t, 20 * q, JOINTS))
    trial.add(Signal.canonical(names.Q_REF, t, q + 1e-3, JOINTS))
    for k, s in enumerate(names.FORCE_SENSORS):
        w = np.array([5, 5, 300, 2, 2, 0.5]) * (1 + 0.1 * rng.standard_normal((n, 6)))
        w[:, 2] += 200 * np.sin(2 * np.pi * 0.3 * ts + k)  # the peak is late in the log: the scales need it all
        trial.add(Signal.canonical(names.wrench(s), t, w, names.WRENCH_COLUMNS, frame=s))
    acc = [0, 0, 9.80665] + 0.05 * rng.standard_normal((n, 3))
    trial.add(Signal.canonical(names.imu_acc("gsensor"), t, acc, ("ax", "ay", "az"), frame="gsensor"))
    zmp = [0.01, 0, -0.65] + 1e-3 * rng.standard_normal((n, 3))
    trial.add(Signal.canonical(names.ZMP_REF, t, zmp, names.XYZ, frame="base_link"))
    return trial


@pytest.fixture(scope="module")
def logset(tmp_path_factory) -> Path:
    base = tmp_path_factory.mktemp("windows") / "long"
    write_datalogger(_log(4.0), base)
    return base


def test_windows_put_together_are_the_whole_read(logset, monkeypatch):
    monkeypatch.setattr(_text, "BLOCK_BYTES", 50_000)  # ~160 lines of a joint port: many blocks per window
    whole = parsers.read(logset)
    wins = list(read_windows(logset, window_s=0.37, margin_s=0.05))
    assert len(wins) == 11
    assert [w.lo_ns for w in wins[1:]] == [w.hi_ns for w in wins[:-1]]
    for name, sig in whole.signals.items():
        parts = [w.trial[name].window(w.lo_ns, w.hi_ns) for w in wins if name in w.trial]
        t = np.concatenate([p.t_ns for p in parts])
        v = np.concatenate([p.values for p in parts])
        assert np.array_equal(t, sig.t_ns), name
        assert np.array_equal(v, sig.values), name
        assert parts[0].columns == sig.columns and parts[0].frame == sig.frame and len(parts) == len(wins)
    # each window holds its margin: 50 ms before and after (where the log has them)
    mid = wins[3].trial[names.Q]
    assert mid.t_ns[0] == wins[3].lo_ns - 50_000_000 and mid.t_ns[-1] == wins[3].hi_ns + 50_000_000 - 1_000_000
    assert all(w.trial.start_ns == whole.start_ns and w.trial.role == whole.role for w in wins)


def test_a_bad_line_is_the_whole_read_error(tmp_path, monkeypatch):
    """A damaged file read in blocks fails (or, lenient, is repaired) exactly as read whole."""
    monkeypatch.setattr(_text, "BLOCK_BYTES", 20_000)
    base = tmp_path / "bad"
    write_datalogger(_log(1.0), base)
    f = next(p for p in tmp_path.iterdir() if p.name.endswith("_q"))
    lines = f.read_bytes().splitlines(keepends=True)
    lines[700] = b"1403256789.823457 oops\n"
    f.write_bytes(b"".join(lines))
    with pytest.raises(ParseError) as whole:
        parsers.read(base)
    with pytest.raises(ParseError) as windowed:
        list(read_windows(base, window_s=0.2, margin_s=0.01))
    assert str(windowed.value) == str(whole.value) and str(whole.value).endswith("_q:701")
    with pytest.warns(parsers.ParserWarning, match="1 line"):
        lenient = parsers.read(base, lenient=True)
    with pytest.warns(parsers.ParserWarning, match="1 line"):
        wins = list(read_windows(base, window_s=0.2, margin_s=0.01, lenient=True))
    t = np.concatenate([w.trial[names.Q].window(w.lo_ns, w.hi_ns).t_ns for w in wins])
    assert lenient[names.Q].rows == 999 and np.array_equal(t, lenient[names.Q].t_ns)
    assert [n for w in wins for n in w.trial.notes] == lenient.notes  # "skipped bad...q:701: expected..."
    assert wins[-1].trial.meta["skipped_rows"] == lenient.meta["skipped_rows"] == 1


def test_a_stretch_of_a_clock_picks_the_whole_clocks_scene_samples():
    rng = np.random.default_rng(1)
    t = np.cumsum(rng.integers(999_000, 1_001_000, 20_000)).astype(np.int64)  # a jittered 1 kHz clock
    whole = t[scene_samples(t, 200.0)]
    clock = (int(t[0]), float(np.median(np.diff(t))))
    for a, b in ((0, 3000), (2999, 7001), (12_345, 20_000)):
        part = t[a:b][scene_samples(t[a:b], 200.0, clock=clock)]
        inside = whole[(whole >= t[a]) & (whole <= t[b - 1])]
        # a stretch leaves out only a first pick that could have been a sample before it
        assert np.array_equal(part, inside) or (a > 0 and np.array_equal(part, inside[1:]))


def assert_windowed_is_whole(whole_rrd: Path, win_rrd: Path, *, min_entities: int = 100) -> tuple[dict, dict]:
    """Every temporal row of every entity of the windowed recording ``win_rrd`` is the whole one's (its
    times exactly, its values to 1e-9), and every static one but the notes; the whole one has more than
    ``min_entities`` temporal entities. Returns both static parts."""
    s_whole, t_whole = read_rrd(whole_rrd)
    s_win, t_win = read_rrd(win_rrd)
    assert set(t_win) == set(t_whole)
    assert len(t_whole) > min_entities
    for ent, comps in t_whole.items():
        assert set(t_win[ent]) == set(comps), ent
        for c, (t, vals) in comps.items():
            tw, vw = t_win[ent][c]
            assert np.array_equal(tw, t), (ent, c)
            try:
                a, b = np.array(vals, dtype=np.float64), np.array(vw, dtype=np.float64)
            except (TypeError, ValueError):
                assert vw == vals, (ent, c)
                continue
            # the ZMP's low-pass runs over each window and its margin: equal to ~1e-12 m
            np.testing.assert_allclose(b, a, rtol=1e-9, atol=1e-9, err_msg=f"{ent} {c}")
    for ent in s_whole:
        if ent not in (E.NOTES, "/__properties"):
            assert s_win[ent] == s_whole[ent], ent
    return s_whole, s_win


def test_windowed_recording_equals_the_whole_log(logset, tmp_path, monkeypatch):
    """Every temporal row of every entity (robots, arrows, ZMPs, polygon, trails, plots) and every static
    one (meshes, styles, arrow scales) is the whole-log conversion's; only the notes say it was windowed."""
    monkeypatch.setattr(_text, "BLOCK_BYTES", 200_000)
    whole_rrd, _ = convert_log_to_rrd(logset, tmp_path / "whole.rrd", RrdOptions(window_s=0, full=True))
    win_rrd, _ = convert_log_to_rrd(logset, tmp_path / "win.rrd", RrdOptions(window_s=0.7, full=True))
    s_whole, s_win = assert_windowed_is_whole(whole_rrd, win_rrd)
    notes = s_win[E.NOTES]["TextDocument:text"]
    assert "windows" in str(notes)
    # the arrows were scaled to the whole log's peak, not the first window's
    assert s_win == s_win and str(s_whole[E.WRENCH_SCALE_NOTE]) == str(s_win[E.WRENCH_SCALE_NOTE])


def test_default_recording_leaves_out_what_a_review_does_without(logset, tmp_path):
    """Issue 22 item 2: without a design, no commanded ghost and the joint error at the scene rate; every
    logged signal still at its own rate (q and q_ref joint plots, wrenches, IMU at 1 kHz); --full has all."""
    cut, _ = convert_log_to_rrd(logset, tmp_path / "cut.rrd", RrdOptions(window_s=0))
    full, _ = convert_log_to_rrd(logset, tmp_path / "full.rrd", RrdOptions(window_s=0, full=True))
    _, t_cut = read_rrd(cut)
    _, t_full = read_rrd(full)
    n = 4000
    designed_kin = [e for e in t_full if e.startswith(E.kinematic_root(E.DESIGNED))]
    assert len(designed_kin) > 20 and not [e for e in t_cut if e.startswith(E.kinematic_root(E.DESIGNED))]
    for limb in ("rarm", "lleg"):
        for kind in (E.JOINTS_MEASURED, E.JOINTS_DESIGNED):
            for t in (t_cut, t_full):
                assert len(t[E.joint_limb_plot(kind, limb)]["Scalars:scalars"][1]) == n
        err_cut = t_cut[E.joint_limb_plot(E.JOINTS_ERROR, limb)]["Scalars:scalars"]
        err_full = t_full[E.joint_limb_plot(E.JOINTS_ERROR, limb)]["Scalars:scalars"]
        assert len(err_full[1]) == n and len(err_cut[1]) == n // 5  # 1 kHz -> 200 Hz, the same samples
        keep = np.isin(err_full[0], err_cut[0])
        assert np.array_equal(np.asarray(err_full[1])[keep], np.asarray(err_cut[1]))
    for sig in ("imu/gsensor/acc", "tau", "dq", "zmp_ref"):
        assert len(t_cut[E.signal_plot(sig)]["Scalars:scalars"][1]) == n, sig
    assert (tmp_path / "cut.rrd").stat().st_size < 0.9 * (tmp_path / "full.rrd").stat().st_size  # 0.85 here


def test_windowed_trial_directory_is_the_whole_save(logset, tmp_path, monkeypatch):
    """`convert SET -o DIR` in windows (item 1, `-o trial`): the directory `parsers.read(SET).save(DIR)` writes,
    signal for signal bit for bit, manifest for manifest."""
    monkeypatch.setattr(_text, "BLOCK_BYTES", 50_000)
    parsers.read(logset).save(tmp_path / "whole")
    path, notes = save_trial_windows(logset, tmp_path / "win", window_s=0.37)
    assert path == tmp_path / "win" and notes == []
    whole, win = Trial.load(tmp_path / "whole"), Trial.load(tmp_path / "win")
    assert win.identical(whole) and win[names.Q].rows == 4000
    m_whole = json.loads((tmp_path / "whole" / "trial.json").read_text())
    m_win = json.loads((tmp_path / "win" / "trial.json").read_text())
    assert m_win == m_whole
    # the command takes that path with --window, and the row groups are the windows'
    assert main(["convert", str(logset), "-o", str(tmp_path / "cli"), "--window", "1.5"]) == 0
    assert Trial.load(tmp_path / "cli").identical(whole)
    q_file = next((tmp_path / "cli").glob("q.parquet"))
    assert pq.ParquetFile(q_file).num_row_groups == 3
