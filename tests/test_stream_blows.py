"""The designed motion at every blow of a multi-blow log, and the task's scene for a log without one."""

from __future__ import annotations

import numpy as np
import pytest
from test_stream import read_rrd

from impactlog import entities as E
from impactlog import names
from impactlog.robot import load_robot
from impactlog.store import Signal, Trial
from impactlog.stream import HIDDEN_SCALE, convert_to_rrd
from impactlog.stream.blows import blow_offsets_ns, repeat_design

DT_NS = 5_000_000
BLOW_S = 0.5  # one designed blow: 0.5 s, impact at 0.3 s
IMPACTS_S = (0.35, 1.05, 1.75)  # three blows in the log


@pytest.fixture(scope="module")
def robot():
    return load_robot()


def _blow(robot, t_s: np.ndarray, impact_s: float) -> np.ndarray:
    """Half-sitting with the right arm swinging down to ``impact_s`` (a hammer blow), rest otherwise."""
    q = np.tile(robot.half_sitting(), (t_s.shape[0], 1))
    s = np.clip((t_s - (impact_s - 0.3)) / 0.3, 0.0, 1.0) * (t_s <= impact_s + 0.1)
    q[:, list(robot.joint_names).index("RARM_JOINT0")] += -1.0 * np.sin(np.pi * s) ** 2
    return q


def _events(times_s, code: str) -> Signal:
    t = np.round(np.asarray(times_s) * 1e9).astype(np.int64)
    vals = np.column_stack([np.zeros(len(t)), np.full(len(t), 0.006), np.zeros(len(t))])
    return Signal.canonical("events", t, vals, names.EVENT_COLUMNS, attrs={"codes": [code]})


def _log(robot, scene: bool = False) -> Trial:
    t_ns = np.arange(int(2.3e9 // DT_NS)) * DT_NS
    t = t_ns / 1e9
    q = sum((_blow(robot, t, s) - robot.half_sitting() for s in IMPACTS_S), robot.half_sitting())
    sigs = {"q": Signal.canonical("q", t_ns, q, robot.joint_names), "events": _events(IMPACTS_S, "impact")}
    return Trial(sigs, role="measured", robot="tetsu", meta={})  # a DataLogger log: no scene in its meta


def _design(robot) -> Trial:
    t_ns = np.arange(int(BLOW_S * 1e9 // DT_NS) + 1) * DT_NS
    q = _blow(robot, t_ns / 1e9, 0.3)
    sigs = {"q": Signal.canonical("q", t_ns, q, robot.joint_names), "events": _events([0.3], "impact")}
    return Trial(sigs, role="designed", robot="tetsu", meta={"scene": {"nail_point": [0.53, 0.23, 1.5]}})


def test_offsets_follow_the_logs_impacts(robot):
    """Aligned on blow 1 (offset 0.05 s), the design is repeated 0.7 s and 1.4 s later."""
    offsets, note = blow_offsets_ns(_log(robot), _design(robot), 50_000_000)
    assert offsets == [50_000_000, 750_000_000, 1_450_000_000] and "3 impacts" in note
    single = _log(robot).with_signals([_log(robot)["q"], _events([0.35], "impact")])
    assert blow_offsets_ns(single, _design(robot), 50_000_000) == ([50_000_000], None)


def test_repeated_design_is_strictly_increasing_and_cut_at_the_next_copy(robot):
    """Copies overlapping the next one are cut where it starts; the joined clock stays strictly increasing."""
    joined, spans = repeat_design(_design(robot), [0, 400_000_000], ["q"])
    t = joined["q"].t_ns
    assert np.all(np.diff(t) > 0) and spans[0] == (0, 399_999_999) and spans[1][0] == 400_000_000
    assert t[-1] == 400_000_000 + int(BLOW_S * 1e9)


def test_ghost_present_at_every_impact_and_scene_drawn(robot, tmp_path):
    """A 3-blow log + a 1-blow design: the ghost is shown (scale 1) and posed at each impact, hidden between
    blows; the design's scene (wall, block, nail, target) is drawn for the log that has none."""
    out = tmp_path / "blows.rrd"
    convert_to_rrd([_log(robot)], out, _options(_design(robot)))
    static, temporal = read_rrd(out)
    t_sc, scale = temporal[E.kinematic_root(E.DESIGNED)]["Transform3D:scale"]
    s = np.array([v[0][0] for v in scale])
    for impact in IMPACTS_S:
        k = np.searchsorted(t_sc, int(impact * 1e9), side="right") - 1
        assert s[k] == pytest.approx(1.0), impact  # shown at the impact
    assert np.isclose(s, HIDDEN_SCALE).sum() >= 3  # before, between and after the blows
    joint = next(p for p in temporal if p.startswith("/designed/kin/") and p.endswith("RARM_JOINT0"))
    t_j, _ = temporal[joint]["Transform3D:quaternion"]
    for impact in IMPACTS_S:
        assert np.min(np.abs(t_j - int(impact * 1e9))) <= DT_NS  # the ghost's joints are sampled at each blow
    for path in (E.SCENE_WALL, E.SCENE_BLOCK, E.SCENE_TARGET):
        assert path in static, path


def _options(design: Trial):
    from impactlog.stream import RrdOptions

    return RrdOptions(blueprint="compare", design=design, scene_rate_hz=None)


def test_design_preview_checks_the_designers_own_zmp(robot, tmp_path):
    """A designed trial alone: the drawn ZMP and its margin are the design's zmp_ref (not a re-differentiated
    multibody ZMP, which a velocity step at the impact throws off), and a note says so."""
    from impactlog import dynamics, kinematics

    d = _design(robot)
    t_ns = d["q"].t_ns
    zmp = np.column_stack([np.full(t_ns.shape, 0.1), np.full(t_ns.shape, 0.48), np.zeros(t_ns.shape)])
    d.add(Signal.canonical(names.ZMP_REF, t_ns, zmp, names.XYZ, frame="world"))
    d.meta["impact_time_s"] = 0.3
    out = tmp_path / "design.rrd"
    convert_to_rrd([d], out)
    static, temporal = read_rrd(out)
    assert E.ZMP_MULTIBODY not in temporal
    _, pts = temporal[E.ZMP_DESIGNED]["Points3D:positions"]
    np.testing.assert_allclose(np.array([p[0] for p in pts]), zmp, atol=1e-6)
    q = d["q"].values
    base = kinematics.base_from_feet(robot, q, foot="rsole")
    poly = dynamics.support_polygon(robot, q, base)
    _, margin = temporal[f"{E.ZMP_MARGIN}/designed"]["Scalars:scalars"]
    np.testing.assert_allclose(np.asarray(margin)[:, 0], dynamics.zmp_margin(zmp[:, :2], poly), atol=1e-9)
    notes = static[E.NOTES]["TextDocument:text"][0]
    assert "design's own 'zmp_ref'" in notes and "t = 0.300 s" in notes
