"""The scene-rate rule picks samples by time: a jittered clock gets the rate asked for, exact clocks a stride."""

from __future__ import annotations

import numpy as np
import pytest
from test_stream import elbow_and_foot, read_rrd

from impactlog import entities as E
from impactlog import names
from impactlog.robot import load_robot
from impactlog.stream import convert_to_rrd, scene_samples


def _jittered_clock(n: int, seed: int = 3) -> np.ndarray:
    """~1 kHz stamps as a bag records them: each stamp up to +-150 us off a clock a hair fast, median
    step 999,936 ns (the bag of issue 22), strictly increasing."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 999_936 + rng.integers(-150_000, 150_001, n)
    t = np.sort(t)
    t[1:] = np.maximum(t[1:], t[:-1] + 1)
    return t.astype(np.int64)


def _rate_hz(t_ns: np.ndarray) -> float:
    return (t_ns.shape[0] - 1) * names.NS_PER_S / float(t_ns[-1] - t_ns[0])


def test_jittered_clock_gets_the_scene_at_200_hz():
    t = _jittered_clock(20_000)
    h = float(np.median(np.diff(t)))
    assert abs(h - 999_936) < 2_000
    # the stride rule this replaces: ceil(rate / 200 - 1e-9) = 6 samples, 166.7 Hz
    assert int(np.ceil(names.NS_PER_S / h / 200.0 - 1e-9)) == 6
    sel = scene_samples(t, 200.0)
    picked = t[sel]
    assert _rate_hz(picked) == pytest.approx(200.0, rel=0.01)
    assert np.all(np.diff(picked) > 0)  # exact samples, in order, none twice
    # each pick is the sample nearest its 5 ms mark (a mark falls between two samples at most ~1.3 ms apart)
    marks = t[0] + np.arange(picked.shape[0]) * 5_000_000
    assert np.max(np.abs(picked - marks)) < 0.8 * h


@pytest.mark.parametrize(
    ("step_ns", "max_hz"),
    [
        (1_000_000, 200.0),
        (2_000_000, 200.0),
        (5_000_000, 200.0),
        (10_000_000, 200.0),
        (1_000_000, 50.0),
        (500_000, 200.0),
    ],
)
def test_exact_clocks_keep_the_stride(step_ns, max_hz):
    """On an exact clock the picks are every k-th sample, k = the old rule's ceil(rate / max - 1e-9)."""
    t = np.arange(3_001, dtype=np.int64) * step_ns + 123_000_000
    k = int(np.ceil(names.NS_PER_S / step_ns / max_hz - 1e-9))
    sel = scene_samples(t, max_hz)
    assert isinstance(sel, slice)
    assert np.array_equal(t[sel], t[::k])


def test_no_rate_or_short_signal_is_every_sample():
    t = np.arange(10, dtype=np.int64) * 1_000_000
    assert np.array_equal(t[scene_samples(t, None)], t)
    assert np.array_equal(t[:2][scene_samples(t[:2], 200.0)], t[:2])


def test_jittered_log_converts_with_the_scene_at_200_hz(tmp_path):
    """End to end: robot transforms and wrench arrows of a jittered 1 kHz log at 200 Hz, plots at every sample."""
    robot = load_robot()
    t = _jittered_clock(1_000)
    n = t.shape[0]
    trial = elbow_and_foot(robot, t)
    _, temporal = read_rrd(convert_to_rrd([trial], tmp_path / "jitter.rrd"))
    tt, _ = temporal["/measured/kin/WAIST_LINK/CHEST_JOINT0"]["Transform3D:quaternion"]
    assert _rate_hz(np.asarray(tt)) == pytest.approx(200.0, rel=0.01)
    assert np.isin(tt, t).all()  # exact samples
    ta, _ = temporal[E.force_arrow("rfsensor")]["Arrows3D:vectors"]
    assert np.array_equal(np.asarray(ta), np.asarray(tt))
    assert len(temporal[E.wrench_component_plot("rfsensor", "force")]["Scalars:scalars"][1]) == n
