"""What users see, read back from written .rrd files: the task's scene, the see-through torque model, the
ghost hidden outside its motion, torque arrows out of the feet, plots zoomed on the ``--at`` window."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import rerun as rr
from rerun.chunk import RrdReader
from test_stream import read_rrd

from impactlog import blueprints, names
from impactlog import entities as E
from impactlog.robot import load_robot
from impactlog.store import Signal, Trial
from impactlog.stream import (
    DEFAULT_TORQUE_SCALE,
    HIDDEN_SCALE,
    NAIL_LENGTH_M,
    TORQUE_MODEL_RGBA,
    WALL_PANEL_M,
    RrdOptions,
    convert_to_rrd,
    stream_trials,
)

DT_NS = 5_000_000  # 200 Hz
N = 120  # 0.595 s
SCENE = {
    "nail_point": [0.53, 0.23, 1.5],
    "nail": True,
    "protrusion_m": 0.01,
    "head_diameter_m": 0.006,
    "head_thickness_m": 0.0015,
    "shank_diameter_m": 0.0025,
    "block_size_m": [0.05, 0.1, 0.1],
    "wall_thickness_m": 0.02,
}


@pytest.fixture(scope="module")
def robot():
    return load_robot()


def _simulated(robot, *, scene: dict | None = SCENE) -> Trial:
    """Half-sitting with loaded feet and a driven nail (depth 0 -> 2 mm at 0.3 s), the scene in its meta."""
    t_ns = np.arange(N, dtype=np.int64) * DT_NS
    q = np.tile(robot.half_sitting(), (N, 1))
    sigs = [Signal.canonical(names.Q, t_ns, q, robot.joint_names)]
    for k, s in enumerate(names.FORCE_SENSORS):
        w = np.zeros((N, 6))
        if s in names.FOOT_SENSORS:
            w[:, 2] = 290.0
        w[:, 3:] = [4.0 + k, -6.0, 2.0]  # 4-9 N m: what an ankle carries standing
        sigs.append(Signal.canonical(names.wrench(s), t_ns, w, names.WRENCH_COLUMNS, frame=s))
    depth = np.where(t_ns >= 300_000_000, 0.002, 0.0)[:, None]
    sigs.append(Signal.canonical("nail_depth", t_ns, depth, ("depth",), unit="m"))
    meta = {"simulator": "mujoco", "scene": scene} if scene is not None else {}
    return Trial(sigs, role=names.ROLE_SIMULATED, robot="tetsu", meta=meta)


def _designed(robot, n: int) -> Trial:
    """A designed motion of ``n`` samples starting 0.1 s into the measured clock (it ends before it)."""
    t_ns = 100_000_000 + np.arange(n, dtype=np.int64) * DT_NS
    q = np.tile(robot.half_sitting(), (n, 1))
    return Trial([Signal.canonical(names.Q, t_ns, q, robot.joint_names)], role=names.ROLE_DESIGNED, robot="tetsu")


def _write(tmp: Path, trials: list[Trial], robot, **kw) -> Path:
    out = tmp / "look.rrd"
    rec = rr.RecordingStream(blueprints.APPLICATION_ID, recording_id="look")
    rec.save(str(out))
    stream_trials(trials, recording=rec, robot=robot, **kw)
    rec.flush()
    rec.disconnect()
    return out


def test_scene_wall_block_and_nail_where_the_simulator_put_them(robot, tmp_path):
    """The wall panel, block and nail sit where simulate.scene.add_scene puts them; the nail moves by nail_depth."""
    from impactlog.simulate.scene import NailScene

    static, temporal = read_rrd(_write(tmp_path, [_simulated(robot)], robot, design_offset_s=0.0))
    sc = NailScene(**{k: tuple(v) if isinstance(v, list) else v for k, v in SCENE.items()})
    px, py, pz = sc.nail_point
    bx, by, bz = sc.block_size_m
    np.testing.assert_allclose(static[E.SCENE_BLOCK]["Boxes3D:centers"], [[sc.block_face_x + bx / 2, py, pz]])
    np.testing.assert_allclose(static[E.SCENE_BLOCK]["Boxes3D:half_sizes"], [[bx / 2, by / 2, bz / 2]])
    wall_c = static[E.SCENE_WALL]["Boxes3D:centers"][0]
    np.testing.assert_allclose(wall_c, [sc.wall_face_x + sc.wall_thickness_m / 2, py, pz], atol=1e-7)
    np.testing.assert_allclose(
        static[E.SCENE_WALL]["Boxes3D:half_sizes"], [[sc.wall_thickness_m / 2, WALL_PANEL_M / 2, WALL_PANEL_M / 2]]
    )
    parts = f"{E.SCENE_NAIL}/parts"
    head, shank = static[parts]["Cylinders3D:centers"]
    assert head[0] - sc.head_thickness_m / 2 == pytest.approx(px, abs=1e-7)  # striking face on the nail point
    assert shank[0] == pytest.approx(px + sc.head_thickness_m + (NAIL_LENGTH_M - sc.head_thickness_m) / 2, abs=1e-7)
    t, tr = temporal[E.SCENE_NAIL]["Transform3D:translation"]
    assert len(t) == N
    x = np.array([v[0][0] for v in tr])
    assert x[t < 300_000_000].max() == 0.0 and x[t >= 300_000_000] == pytest.approx(0.002)


def test_no_scene_in_the_meta_draws_none(robot, tmp_path):
    """A trial without meta["scene"] (a measured log) gets no /scene entities."""
    out = _write(tmp_path, [_simulated(robot, scene=None)], robot)
    assert not [c.entity_path for c in RrdReader(out).stream() if c.entity_path.startswith(E.SCENE)]


def test_torque_model_is_see_through_and_torque_arrows_leave_the_foot(robot, tmp_path):
    """The torque copy's meshes have alpha < 255; a standing ankle's 4-9 N m arrows are 8-18 cm long."""
    static, temporal = read_rrd(_write(tmp_path, [_simulated(robot)], robot))
    colours = [
        v
        for path, comps in static.items()
        if path.startswith(E.robot_root(E.TORQUE_MODEL))
        for k, v in comps.items()
        if k.endswith((":albedo_factor", ":colors"))
    ]
    assert colours and all((c[0] if isinstance(c, list) else c) & 0xFF == TORQUE_MODEL_RGBA[3] for c in colours)
    _, vecs = temporal[E.torque_arrows("rfsensor")]["Arrows3D:vectors"]
    lengths = np.linalg.norm(np.array(vecs[0]), axis=1)
    assert DEFAULT_TORQUE_SCALE == 0.02
    np.testing.assert_allclose(sorted(lengths), sorted(np.array([4.0, 6.0, 2.0]) * 0.02), rtol=1e-5)
    assert np.linalg.norm(np.array(vecs[0]), axis=1).max() > 0.1  # longer than the foot is high


def test_ghost_hidden_before_and_after_its_motion(robot, tmp_path):
    """A designed motion from 0.1 s to 0.3 s: its kinematic root is scaled to ~0 at 0 s and after 0.3 s."""
    m, d = _simulated(robot), _designed(robot, 41)
    _, temporal = read_rrd(_write(tmp_path, [m, d], robot, design_offset_s=0.0))
    t, scale = temporal[E.kinematic_root(E.DESIGNED)]["Transform3D:scale"]
    assert t.tolist() == [0, 100_000_000, 300_000_001]
    np.testing.assert_allclose([s[0][0] for s in scale], [HIDDEN_SCALE, 1.0, HIDDEN_SCALE], rtol=1e-6)
    assert E.kinematic_root(E.MEASURED) not in temporal  # the measured robot is never hidden


def test_ghost_covering_the_trial_is_never_hidden(robot, tmp_path):
    """A designed motion spanning the whole measured clock gets no visibility rows."""
    m = _simulated(robot)
    d = Trial([m[names.Q].renamed(names.Q)], role=names.ROLE_DESIGNED, robot="tetsu")
    _, temporal = read_rrd(_write(tmp_path, [m, d], robot, design_offset_s=0.0))
    assert E.kinematic_root(E.DESIGNED) not in temporal


def test_at_zooms_every_plot_on_the_window(robot, tmp_path):
    """convert_to_rrd with --at: every plot's and the event lanes' x range is the looped selection [ns]."""
    from test_blueprints import read_blueprint

    trial = _simulated(robot)
    out = convert_to_rrd([trial], tmp_path / "at.rrd", RrdOptions(at="0.3", blueprint="stability"))
    reader = RrdReader(out)
    ranges = []
    for chunk in reader.stream(store=reader.blueprints()[0]):
        rb = chunk.to_record_batch()
        if "TimeAxis:view_range" in rb.schema.names:
            ranges.append(rb.column("TimeAxis:view_range").to_pylist()[-1][0])
    views = read_blueprint(out)["views"]
    plots = [v for v in views if v["class"] in ("TimeSeries", "StateTimeline")]
    assert len(plots) == 4 and len(ranges) == len(plots)  # 3 plots and the event lanes
    sel = {(r["start"], r["end"]) for r in ranges}
    assert len(sel) == 1
    t0, t1 = next(iter(sel))
    assert t0 < 300_000_000 < t1


def test_malformed_scene_is_noted_not_drawn(robot, tmp_path):
    """A meta["scene"] whose nail point has two numbers is skipped with a note saying what was found."""
    bad = dict(SCENE, nail_point=[0.53, 0.23])
    out = tmp_path / "bad.rrd"
    rec = rr.RecordingStream(blueprints.APPLICATION_ID, recording_id="bad")
    rec.save(str(out))
    summary = stream_trials([_simulated(robot, scene=bad)], recording=rec, robot=robot)
    rec.flush()
    rec.disconnect()
    note = next(n for n in summary.notes if n.startswith("scene in the trial's meta not drawn"))
    assert "expected 3, got 2" in note and "'nail_point': [0.53, 0.23]" in note
    assert not [c.entity_path for c in RrdReader(out).stream() if c.entity_path.startswith(E.SCENE)]
