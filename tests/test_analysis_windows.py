"""The analysis around the impacts (tool velocity and ZMP only where the metrics read them) against the
whole-log computation: the same report, on the committed samples and on a long log with the blows far apart."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from impactlog import names, parsers
from impactlog.analysis import analyze_trial
from impactlog.analysis.arrays import AnalysisParams
from impactlog.analysis.detection import force_stage
from impactlog.analysis.trial import fill_around_impacts
from impactlog.analysis.trial_arrays import ArraySource
from impactlog.robot import load_robot
from impactlog.store import Signal, Trial

SAMPLES = Path(__file__).parents[1] / "sample_logs"


@pytest.fixture(scope="module")
def robot():
    return load_robot()


def assert_same(a: object, b: object, where: str = "report") -> None:
    """Equal dicts/lists/strings, floats within 1e-9 (relative) or 1e-12 (absolute), NaN == NaN."""
    if isinstance(a, dict) and isinstance(b, dict):
        assert a.keys() == b.keys(), where
        for k in a:
            assert_same(a[k], b[k], f"{where}.{k}")
    elif isinstance(a, list | tuple) and isinstance(b, list | tuple):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            assert_same(x, y, f"{where}[{i}]")
    elif isinstance(a, float) and isinstance(b, float):
        assert (math.isnan(a) and math.isnan(b)) or a == pytest.approx(b, rel=1e-9, abs=1e-12), (where, a, b)
    else:
        assert a == b, (where, a, b)


def padded(trial: Trial, before_s: float, after_s: float) -> Trial:
    """``trial`` with its first sample held ``before_s`` before it and its last ``after_s`` after it (the
    robot standing still, the sensors at their rest wrench plus 0.3 N / 0.03 N m of noise), on its clock."""
    rng = np.random.default_rng(7)
    out = Trial(robot=trial.robot, sources=list(trial.sources))
    for sig in trial:
        if sig.rows < 2 or sig.name == names.EVENTS:
            continue
        dt = int(np.median(np.diff(sig.t_ns)))
        k0, k1 = int(before_s * 1e9 / dt), int(after_s * 1e9 / dt)
        t = np.concatenate(
            [
                sig.t_ns[0] - dt * np.arange(k0, 0, -1),
                sig.t_ns,
                sig.t_ns[-1] + dt * np.arange(1, k1 + 1),
            ]
        )
        v = np.concatenate([np.repeat(sig.values[:1], k0, axis=0), sig.values, np.repeat(sig.values[-1:], k1, axis=0)])
        if sig.name.startswith(names.WRENCH_PREFIX):
            pad = np.r_[0:k0, v.shape[0] - k1 : v.shape[0]]
            v[pad] += rng.normal(0.0, 1.0, (pad.size, 6)) * [0.3, 0.3, 0.3, 0.03, 0.03, 0.03]
        out.add(Signal(sig.name, t - t[0], v, sig.columns, unit=sig.unit, frame=sig.frame, kind=sig.kind))
    return out


@pytest.mark.parametrize("sample", ["nailing_trial", "nailing_datalogger/nailing"])
def test_around_impacts_equals_the_whole_log_on_the_samples(robot, sample: str) -> None:
    trial = parsers.read(SAMPLES / sample)
    windowed = analyze_trial(trial, robot=robot)
    whole = analyze_trial(trial, robot=robot, around_impacts=False)
    assert len(whole.impacts) == 3
    assert_same(windowed.to_dict(), whole.to_dict())


@pytest.mark.parametrize("batch", [None, 1])
def test_around_impacts_computes_a_fraction_of_a_long_log_and_the_same_report(robot, batch, monkeypatch) -> None:
    """Three blows with 60 s of standing before and after: the velocity and ZMP are computed over the
    blows' swings (a few seconds), not the 130 s, and every metric and phase equals the whole log's;
    the same with every run's kinematics in a call of its own (``batch`` 1) as with the runs batched."""
    if batch is not None:
        monkeypatch.setattr(sys.modules[ArraySource.__module__], "BATCH_SAMPLES", batch)
    trial = padded(parsers.read(SAMPLES / "nailing_trial"), 60.0, 60.0)
    whole = analyze_trial(trial, robot=robot, around_impacts=False)
    windowed = analyze_trial(trial, robot=robot)
    assert len(whole.impacts) == 3
    assert_same(windowed.to_dict(), whole.to_dict())
    p = AnalysisParams()
    src = ArraySource(trial, robot=robot, params=p)
    fill_around_impacts(src, force_stage(src.t, src.force, p.detection), p)
    share = src.computed.mean()
    assert 0.0 < share < 0.15, share
    # the computed samples hold the whole log's values, the others none
    full = ArraySource(trial, robot=robot, params=p)
    full.fill_all()
    assert src.vel is not None and full.vel is not None and src.zmp_xy is not None and full.zmp_xy is not None
    np.testing.assert_allclose(src.vel[src.computed], full.vel[src.computed], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(src.zmp_xy[src.zmp_computed], full.zmp_xy[src.zmp_computed], rtol=1e-12, atol=1e-15)
    assert np.isnan(src.vel[~src.computed]).all()
    # the ZMP only around the candidates (not over the swings the phases grow into)
    assert np.isnan(src.zmp_xy[~src.zmp_computed]).all()
    assert (src.computed | ~src.zmp_computed).all() and 0.0 < src.zmp_computed.mean() < share


def test_velocity_over_the_log_equals_the_windows_and_the_whole_log(robot, monkeypatch) -> None:
    """A long log feet flat (here from 2000 samples, ``WHOLE_LOG_MIN``) with candidates: the tool velocity
    computed over the whole log at once gives the report of the windows around the impacts and of the
    whole-log computation, and the windows' velocity where they computed it; a log with no candidate (the
    wrist force at rest) computes no velocity at all."""
    module = sys.modules[ArraySource.__module__]
    logged = padded(parsers.read(SAMPLES / "nailing_trial"), 20.0, 20.0)
    trial = Trial(robot=logged.robot, sources=list(logged.sources))  # no base signal: feet flat, as a DataLogger set
    for sig in logged:
        if sig.name != names.BASE:
            trial.add(sig)
    p = AnalysisParams()
    monkeypatch.setattr(module, "WHOLE_LOG_MIN", 10**12)
    windowed = analyze_trial(trial, robot=robot)
    win = ArraySource(trial, robot=robot, params=p)
    fill_around_impacts(win, force_stage(win.t, win.force, p.detection), p)
    assert win.computed.mean() < 0.5
    monkeypatch.setattr(module, "WHOLE_LOG_MIN", 2000)
    src = ArraySource(trial, robot=robot, params=p)
    assert not src.computed.any() and src.n > 2000
    fill_around_impacts(src, force_stage(src.t, src.force, p.detection), p)
    assert src.computed.all()
    assert src.vel is not None and win.vel is not None and src.vel_after is not None and win.vel_after is not None
    np.testing.assert_allclose(src.vel[win.computed], win.vel[win.computed], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(src.vel_after[win.computed], win.vel_after[win.computed], rtol=1e-9, atol=1e-12)
    at_once = analyze_trial(trial, robot=robot)
    whole = analyze_trial(trial, robot=robot, around_impacts=False)
    assert len(at_once.impacts) == 3
    assert_same(at_once.to_dict(), windowed.to_dict())
    assert_same(at_once.to_dict(), whole.to_dict())
    # candidates whose force alone is no impact's (here: said so by force_rejection) keep the windows
    import impactlog.analysis.trial as trial_module

    monkeypatch.setattr(trial_module, "force_rejection", lambda *a: "slow")
    slow = ArraySource(trial, robot=robot, params=p)
    fill_around_impacts(slow, force_stage(slow.t, slow.force, p.detection), p)
    assert slow.computed.mean() < 0.5
    assert_same(analyze_trial(trial, robot=robot).to_dict(), windowed.to_dict())
    monkeypatch.undo()
    # the wrist force held at its first sample: no candidate, no velocity computed
    quiet = Trial(robot=trial.robot, sources=list(trial.sources))
    for sig in trial:
        if sig.name == names.wrench("rhsensor"):
            sig = Signal(sig.name, sig.t_ns, np.repeat(sig.values[:1], sig.rows, axis=0), sig.columns, frame=sig.frame)
        quiet.add(sig)
    monkeypatch.setattr(module, "WHOLE_LOG_MIN", 2000)
    rest = ArraySource(quiet, robot=robot, params=p)
    stage = force_stage(rest.t, rest.force, p.detection)
    assert not stage.pulses
    fill_around_impacts(rest, stage, p)
    assert not rest.computed.any()


def test_compiled_frame_rotations_equal_the_kinematics(robot) -> None:
    """The compiled rotation loop (used from COMPILED_MIN samples) against kinematics.frame_pose, feet flat
    and with a measured base, for the wrist sensor and a sole (a chain with every joint kind of the robot)."""
    from impactlog import kinematics
    from impactlog.analysis.rotations import COMPILED_MIN, frame_rotations

    rng = np.random.default_rng(3)
    n = COMPILED_MIN
    q = robot.half_sitting() + 0.4 * np.sin(np.linspace(0.0, 40.0, n)[:, None] + rng.uniform(0, 6, robot.nj))
    base = np.c_[rng.normal(0, 0.1, (n, 3)), rng.normal(0, 1, (n, 4))]
    base[:, 3:] /= np.linalg.norm(base[:, 3:], axis=1, keepdims=True)
    for frame in (robot.sensors["rhsensor"].frame, robot.soles["lsole"].frame):
        for b in (None, base):
            got = frame_rotations(robot, frame, q, b)
            want = kinematics.frame_pose(robot, frame, q, b)[:, :3, :3]
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
            # vectors turned block by block: the bits of one einsum with the whole rotations
            vec = rng.normal(size=(n, 3))
            turned = frame_rotations(robot, frame, q, b, apply_to=vec)
            whole = np.einsum("nij,nj->ni", got, vec)
            assert turned.view(np.int64).tolist() == whole.view(np.int64).tolist()
    with pytest.raises(Exception, match="sole"):
        frame_rotations(robot, robot.sensors["rhsensor"].frame, q, None, foot="nosole")


def test_the_filters_equal_scipy_signals() -> None:
    """analysis.filters (used instead of scipy.signal, whose import is a third of a long analysis) against
    scipy.signal itself: Savitzky-Golay with mode "interp" (1-D and 2-D, value and derivative, windows up
    to the whole signal) and the forward/backward 2nd-order Butterworth from the first sample's steady
    state, in the loop (short) and in sosfilt (long)."""
    from scipy.signal import butter, savgol_filter, sosfilt, sosfilt_zi

    from impactlog.analysis import filters

    rng = np.random.default_rng(5)
    for n, w in ((7, 5), (7, 7), (300, 5), (3000, 251)):
        x = rng.normal(size=(n, 3)).cumsum(axis=0)
        for d in (0, 1):
            want = savgol_filter(x, w, 2, deriv=d, delta=0.004, axis=0, mode="interp")
            np.testing.assert_allclose(
                filters.savgol_filter(x, w, 2, deriv=d, delta=0.004), want, rtol=1e-12, atol=1e-12
            )
        np.testing.assert_allclose(
            filters.savgol_filter(x[:, 0], w, 2), savgol_filter(x[:, 0], w, 2, mode="interp"), rtol=1e-12, atol=1e-12
        )
    for fs, cut in ((1000.0, 50.0), (200.0, 50.0), (200.0, 99.0)):
        np.testing.assert_allclose(
            filters.butter2_sos(cut, fs), butter(2, cut, fs=fs, output="sos"), rtol=1e-13, atol=1e-15
        )
        for n in (50, filters.LOOP_MAX + 7):
            x = rng.normal(size=(n, 4)).cumsum(axis=0)
            sos = butter(2, cut, fs=fs, output="sos")
            for backward in (False, True):
                y = x[::-1] if backward else x
                want, _ = sosfilt(sos, y, axis=0, zi=sosfilt_zi(sos)[:, :, None] * y[0][None, None, :])
                got = filters.lowpass2(x, fs, cut, backward=backward)
                np.testing.assert_allclose(got, want[::-1] if backward else want, rtol=1e-11, atol=1e-11)
    x = rng.normal(size=(20, 2))
    assert filters.lowpass2(x, 100.0, 50.0) is x  # at or above Nyquist: unfiltered, as before


def test_polygons_at_many_samples_are_the_polygons_one_by_one(robot) -> None:
    """``PolygonAt.many`` (one pass over the contacts' samples, as ``analyze_arrays`` asks) gives each
    sample's polygon of ``PolygonAt(i)`` bit for bit, from the arrays and from ``zmp_and_polygon``; a
    sample with no sole in contact gives its error."""
    from impactlog.analysis.zmp_polygon import zmp_and_polygon
    from impactlog.errors import ImpactlogError

    trial = parsers.read(SAMPLES / "nailing_trial")
    src = ArraySource(trial, robot=robot)
    _, other, _, _ = zmp_and_polygon(trial, src.t_ns, robot)
    rows = [0, 17, 400, 401, src.n - 1]
    for poly in (src.poly, other):
        assert poly is not None
        many = poly.many(rows)
        for i, got in zip(rows, many, strict=True):
            assert not isinstance(got, ImpactlogError)
            assert got.view(np.int64).tolist() == poly(i).view(np.int64).tolist()
    # both feet unloaded from sample 400 on: a polygon before, the error after
    lifted = Trial(robot=trial.robot, sources=list(trial.sources))
    for sig in trial:
        if sig.name in (names.wrench("lfsensor"), names.wrench("rfsensor")):
            v = sig.values.copy()
            v[sig.t_ns >= src.t_ns[400]] = 0.0
            sig = Signal(sig.name, sig.t_ns, v, sig.columns, unit=sig.unit, frame=sig.frame, kind=sig.kind)
        lifted.add(sig)
    part = ArraySource(lifted, robot=robot)
    assert part.poly is not None
    got = part.poly.many(rows)
    assert [isinstance(g, ImpactlogError) for g in got] == [False, False, True, True, True]
    with pytest.raises(ImpactlogError, match="no foot in contact"):
        part.poly(400)
