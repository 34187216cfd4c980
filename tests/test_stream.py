"""The streamer, checked by reading the written .rrd back with Rerun's own reader (rerun.chunk.RrdReader)."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import rerun as rr
from rerun.chunk import RrdReader
from rerun.urdf import UrdfTree
from scipy.spatial.transform import Rotation

from impactlog import blueprints, dynamics, kinematics, names
from impactlog import entities as E
from impactlog.errors import ViewerError
from impactlog.robot import load_robot
from impactlog.store import Signal, Trial
from impactlog.stream import EVENT_TICK_S, ZMP_CUTOFF_HZ, StreamSummary, align_offset_ns, convert_to_rrd, stream_trials
from impactlog.stream.wrenches import FOOT_ARROW_GAP_M, FORCE_FIT_M, TORQUE_FIT_M, nice_scale

N = 150  # samples of the measured trial
DT_NS = 5_000_000  # 200 Hz
START_NS = 1_700_000_000_123_456_789
DESIGN_OFFSET_S = 0.12


@pytest.fixture(scope="module")
def robot():
    return load_robot()


def _swing(robot, n: int, t0_s: float) -> np.ndarray:
    """Half-sitting with a right-arm swing starting at ``t0_s`` (what a hammer blow looks like)."""
    t = np.arange(n) * DT_NS / 1e9
    q = np.tile(robot.half_sitting(), (n, 1))
    jn = list(robot.joint_names)
    s = np.clip((t - t0_s) / 0.4, 0.0, 1.0)
    for joint, amp in (("RARM_JOINT0", -1.2), ("RARM_JOINT3", -0.7), ("RARM_JOINT5", 0.4), ("CHEST_JOINT1", 0.2)):
        q[:, jn.index(joint)] += amp * np.sin(0.5 * np.pi * s) ** 2
    return q


def _measured(robot) -> Trial:
    t_ns = np.arange(N, dtype=np.int64) * DT_NS
    q = _swing(robot, N, 0.05 + DESIGN_OFFSET_S)
    sigs = {"q": Signal.canonical("q", t_ns, q, robot.joint_names)}
    rng = np.random.default_rng(7)
    for k, sensor in enumerate(names.FORCE_SENSORS):
        w = rng.normal(0.0, 5.0, (N, 6))
        if sensor in names.FOOT_SENSORS:
            w[:, 2] += 280.0 + 10 * k
        w[:, 3 + k % 3] += 8.0 + k
        sigs[names.wrench(sensor)] = Signal.canonical(names.wrench(sensor), t_ns, w, names.WRENCH_COLUMNS, frame=sensor)
    sigs["imu/gsensor/acc"] = Signal.canonical(
        "imu/gsensor/acc", t_ns, rng.normal(0, 0.1, (N, 3)) + [0, 0, 9.8], ("ax", "ay", "az")
    )
    sigs["events"] = Signal.canonical(
        "events",
        np.array([int(0.4e9)]),
        np.array([[0.0, 0.045, 1.0]]),
        names.EVENT_COLUMNS,
        attrs={"codes": ["impact"]},
    )
    return Trial(sigs, role="measured", robot="tetsu", start_ns=START_NS, sources=["in-code fixture"])


def _designed(robot, n: int = 125) -> Trial:
    t_ns = np.arange(n, dtype=np.int64) * DT_NS
    return Trial(
        {"q": Signal.canonical("q", t_ns, _swing(robot, n, 0.05), robot.joint_names)}, role="designed", robot="tetsu"
    )


def read_rrd(path: Path) -> tuple[dict[str, dict[str, Any]], dict[str, dict[str, tuple[np.ndarray, list]]]]:
    """Static components and temporal (time_ns, values) per entity and component, rows sorted by time."""
    static: dict[str, dict[str, Any]] = defaultdict(dict)
    rows: dict[str, dict[str, list]] = defaultdict(lambda: defaultdict(list))
    for chunk in RrdReader(path).stream():
        rb = chunk.to_record_batch()
        cols = [c for c in rb.schema.names if ":" in c]
        if chunk.is_static:
            for c in cols:
                static[chunk.entity_path][c] = rb.column(c).to_pylist()[-1]
            continue
        t = rb.column(E.TIMELINE).cast("int64").to_numpy()
        for c in cols:
            for ti, v in zip(t, rb.column(c).to_pylist(), strict=True):
                if v is not None:
                    rows[chunk.entity_path][c].append((int(ti), v))
    temporal = {}
    for ent, comps in rows.items():
        temporal[ent] = {}
        for c, pairs in comps.items():
            pairs.sort(key=lambda p: p[0])
            temporal[ent][c] = (np.array([p[0] for p in pairs]), [p[1] for p in pairs])
    return dict(static), temporal


@pytest.fixture(scope="module")
def streamed(robot, tmp_path_factory) -> tuple[StreamSummary, Path, Trial, Trial]:
    out = tmp_path_factory.mktemp("stream") / "run.rrd"
    measured, designed = _measured(robot), _designed(robot)
    rec = rr.RecordingStream(blueprints.APPLICATION_ID, recording_id="test")
    rec.save(str(out), default_blueprint=blueprints.get("impact", speed=0.125))
    summary = stream_trials([measured, designed], recording=rec, robot=robot)
    rec.flush()
    rec.disconnect()
    return summary, out, measured, designed


@pytest.fixture(scope="module")
def contents(streamed):
    return read_rrd(streamed[1])


def _rotm(q: np.ndarray) -> np.ndarray:
    return Rotation.from_quat(q).as_matrix()  # scipy as the oracle, not the streamer's own formula


def _transform_at(static, temporal, entity: str, k: int) -> tuple[np.ndarray, np.ndarray]:
    tmp = temporal.get(entity, {})
    if "Transform3D:quaternion" in tmp:
        qu = np.asarray(tmp["Transform3D:quaternion"][1][k][0])
        tr = np.asarray(tmp["Transform3D:translation"][1][k][0])
    else:
        st = static[entity]
        qu = np.asarray((st.get("Transform3D:quaternion") or [[0, 0, 0, 1]])[0])
        tr = np.asarray((st.get("Transform3D:translation") or [[0, 0, 0]])[0])
    return _rotm(qu), tr


def test_every_link_of_both_robots_has_entities(robot, streamed, contents):
    """Each URDF link of the measured and designed copies has its kinematic entity and its meshes in the file."""
    summary, _, _, _ = streamed
    static, temporal = contents
    paths = set(static) | set(temporal)
    tree = UrdfTree.from_file_path(str(robot.urdf_path))
    links = [tree.root_link().name, *(j.child_link for j in tree.joints())]
    for copy in (E.MEASURED, E.DESIGNED, E.TORQUE_MODEL):
        ents = summary.robots[copy]
        assert sorted(ents.links) == sorted(links)
        for link in links:
            assert ents.links[link] in paths, (copy, link)
            for vis in ents.visuals[link]:
                assert static[vis]["CoordinateFrame:frame"] == ["tf#" + ents.links[link]]
        meshes = [v for vs in ents.visuals.values() for v in vs]
        assert len(meshes) >= 30  # the shipped robot has a mesh on (almost) every link
        assert all("Asset3D:blob" in static[v] for v in meshes)


def test_transform_rows_equal_sample_counts(robot, streamed, contents):
    """Every movable joint of each copy has one transform row per sample, on the trial's times."""
    summary, _, measured, designed = streamed
    _, temporal = contents
    for copy, n, t0 in ((E.MEASURED, N, 0), (E.TORQUE_MODEL, N, 0), (E.DESIGNED, 125, summary.design_offset_ns)):
        ents = summary.robots[copy]
        assert len(ents.joints) == len(robot.joint_names)
        for joint, path in ents.joints.items():
            t, quats = temporal[path]["Transform3D:quaternion"]
            assert len(quats) == n, (copy, joint)
            assert t[0] == t0 and np.all(np.diff(t) == DT_NS)
        t, _ = temporal[ents.links[next(iter(ents.links))]]["Transform3D:translation"]
        assert len(t) == n  # the floating base too


def test_link_poses_in_the_file_equal_kinematics(robot, streamed, contents):
    """Chaining the transforms read from the file gives the link poses of impactlog.kinematics (float32 storage)."""
    summary, _, measured, _ = streamed
    static, temporal = contents
    ents = summary.robots[E.MEASURED]
    q = measured["q"].values
    base = kinematics.base_from_feet(robot, q)
    for k in (0, 77, N - 1):
        ref = kinematics.link_poses(robot, q[k : k + 1], base[k : k + 1])
        for link, path in ents.links.items():
            parts = path.split("/")
            R, p = np.eye(3), np.zeros(3)
            for depth in range(4, len(parts) + 1):  # /measured/kin/<root>/<joint>/...
                Rj, pj = _transform_at(static, temporal, "/".join(parts[:depth]), k)
                p = p + R @ pj
                R = R @ Rj
            assert np.allclose(p, ref[link][0, :3, 3], atol=2e-6), (link, k)
            assert np.allclose(R, ref[link][0, :3, :3], atol=2e-6), (link, k)


def test_force_and_torque_arrows_equal_scaled_world_wrenches(robot, streamed, contents):
    """Arrows are the sensor wrench rotated to the world and scaled per kind; feet end at their CoP, the hammer hand
    at the hammer head, the other hand starts at its sensor."""
    summary, _, measured, _ = streamed
    _, temporal = contents
    q = measured["q"].values
    base = kinematics.base_from_feet(robot, q)
    wrenches = {s: measured[names.wrench(s)].values for s in names.FOOT_SENSORS}
    cops = dynamics.foot_cops(robot, q, base, wrenches)  # the library's CoP: an independent oracle
    cop_of = {sole.sensor: cops[name] for name, sole in robot.soles.items()}
    hammer = kinematics.frame_pose(robot, "hammer_head", q, base)[:, :3, 3]
    scales = summary.arrow_scales
    for sensor in names.FORCE_SENSORS:
        kind = "feet" if sensor in names.FOOT_SENSORS else "hands"
        w = measured[names.wrench(sensor)].values
        pose = kinematics.frame_pose(robot, sensor, q, base)
        f = np.einsum("nij,nj->ni", pose[:, :3, :3], w[:, :3]) * scales.force[kind]
        tau = np.einsum("nij,nj->ni", pose[:, :3, :3], w[:, 3:]) * scales.torque[kind]
        t, vecs = temporal[E.force_arrow(sensor)]["Arrows3D:vectors"]
        _, origins = temporal[E.force_arrow(sensor)]["Arrows3D:origins"]
        assert len(vecs) == N and t[5] == 5 * DT_NS
        for k in (0, 33, 101, N - 1):
            assert np.allclose(vecs[k][0], f[k], atol=1e-6)
            if kind == "feet":
                head = np.asarray(origins[k][0]) + np.asarray(vecs[k][0])
                below = np.array([0.0, 0.0, FOOT_ARROW_GAP_M])  # just below the sole, so its head shows
                assert np.allclose(head + below, cop_of[sensor][k], atol=1e-5), (sensor, k)
            elif sensor == "rhsensor":
                assert np.allclose(np.asarray(origins[k][0]) + f[k], hammer[k], atol=1e-5)
            else:
                assert np.allclose(origins[k][0], pose[k, :3, 3], atol=1e-6)
            _, tv = temporal[E.torque_arrows(sensor)]["Arrows3D:vectors"]
            assert np.allclose(np.asarray(tv[k]), np.diag(tau[k]), atol=1e-6)  # three orthogonal arrows
    assert summary.force_scale == scales.force["feet"]


def test_longest_arrow_of_each_kind_fits_and_is_readable(robot, streamed, contents):
    """Fitted scales: per kind, the longest force arrow is 0.2-0.5 m and the longest torque arrow 0.12-0.3 m."""
    _, temporal = contents
    for kind, sensors in (("feet", names.FOOT_SENSORS), ("hands", ("rhsensor", "lhsensor"))):
        f = max(
            np.linalg.norm(np.array([v[0] for v in temporal[E.force_arrow(s)]["Arrows3D:vectors"][1]]), axis=1).max()
            for s in sensors
        )
        t = max(np.abs(np.array(temporal[E.torque_arrows(s)]["Arrows3D:vectors"][1])).max() for s in sensors)
        assert 0.2 <= f <= FORCE_FIT_M + 1e-9, (kind, f)
        assert 0.12 <= t <= TORQUE_FIT_M + 1e-9, (kind, t)


def test_given_scales_override_the_fit(robot, tmp_path):
    """--force-scale/--torque-scale apply to every sensor."""
    rec = rr.RecordingStream("t", recording_id="t")
    rec.save(str(tmp_path / "s.rrd"))
    summary = stream_trials(_measured(robot), recording=rec, robot=robot, force_scale=0.003, torque_scale=0.05)
    rec.flush()
    rec.disconnect()
    assert dict(summary.arrow_scales.force) == {"feet": 0.003, "hands": 0.003}
    assert dict(summary.arrow_scales.torque) == {"feet": 0.05, "hands": 0.05}


def test_nice_scale_is_the_largest_1_2_5_step_that_fits():
    """nice_scale(0.5 m, 570 N) = 0.0005 m/N (0.285 m); 0.5 m for 100 N -> 0.005."""
    assert nice_scale(0.5, 570.0) == pytest.approx(0.0005)
    assert nice_scale(0.5, 100.0) == pytest.approx(0.005)
    assert nice_scale(0.3, 7.0) == pytest.approx(0.02)
    for peak in (0.3, 7.0, 123.0, 9999.0):
        sc = nice_scale(0.5, peak)
        assert 0.2 <= sc * peak <= 0.5 + 1e-12


def test_floor_points_equal_dynamics(robot, streamed, contents):
    """ZMP (multibody, from F/T) and GCoM points in the file are impactlog.dynamics' output."""
    _, _, measured, _ = streamed
    _, temporal = contents
    q = measured["q"].values
    base = kinematics.base_from_feet(robot, q)
    t_s = measured["q"].t_s
    expected = {
        E.GCOM: dynamics.gcom(robot, q, base),
        E.ZMP_MULTIBODY: dynamics.zmp_multibody(robot, t_s, q, base, cutoff_hz=ZMP_CUTOFF_HZ),
    }
    if hasattr(dynamics, "zmp_from_wrenches"):
        feet = {s: measured[names.wrench(s)].values for s in names.FOOT_SENSORS}
        expected[E.ZMP_FT] = dynamics.zmp_from_wrenches(robot, q, base, feet)
    for path, ref in expected.items():
        t, pts = temporal[path]["Points3D:positions"]
        ok = np.isfinite(ref).all(axis=1)
        assert len(pts) == int(ok.sum()) and len(pts) > N // 2, path
        lift = np.array([0.0, 0.0, 0.004 if path == E.GCOM else 0.0])  # the GCoM is drawn just above the ZMPs
        assert np.allclose(np.asarray([p[0] for p in pts]), ref[ok] + lift, atol=1e-6), path
        assert np.array_equal(t, measured["q"].t_ns[ok])


def test_ghost_is_semi_transparent_and_measured_is_not(streamed, contents):
    """Every designed mesh carries an albedo alpha below 255; the measured meshes keep the URDF's opaque colours."""
    summary, _, _, _ = streamed
    static, _ = contents
    ghost = [v for vs in summary.robots[E.DESIGNED].visuals.values() for v in vs]
    for v in ghost:
        rgba = static[v]["Asset3D:albedo_factor"][0]
        alpha = rgba & 0xFF if isinstance(rgba, int) else rgba[3]
        assert alpha < 255, v
    for v in (v for vs in summary.robots[E.MEASURED].visuals.values() for v in vs):
        rgba = static[v].get("Asset3D:albedo_factor")
        if rgba:
            assert (rgba[0] & 0xFF if isinstance(rgba[0], int) else rgba[0][3]) == 255


def test_log_time_timeline_is_absolute(streamed):
    """Where the trial knows its start, every sample also has log_time = start_ns + t."""
    _, out, _, _ = streamed
    for chunk in RrdReader(out).stream():
        if chunk.entity_path == E.force_arrow("rhsensor") and not chunk.is_static:
            rb = chunk.to_record_batch()
            t = rb.column(E.TIMELINE).cast("int64").to_numpy()
            abs_t = rb.column(E.LOG_TIME).cast("int64").to_numpy()
            assert np.array_equal(abs_t - t, np.full(t.shape, START_NS))
            return
    pytest.fail("no force arrow chunk")


def test_design_is_aligned_on_the_measured_clock(robot, streamed):
    """The designed swing starts DESIGN_OFFSET_S later in the log: the offset found is that, within one sample."""
    summary, _, measured, designed = streamed
    assert abs(summary.design_offset_ns - DESIGN_OFFSET_S * 1e9) <= DT_NS
    assert abs(align_offset_ns(measured, designed) - DESIGN_OFFSET_S * 1e9) <= DT_NS


def test_plots_events_and_other_signals(robot, streamed, contents):
    """Wrench components, joints (measured, designed, error), events and every other signal are plotted."""
    _, _, measured, _ = streamed
    static, temporal = contents
    t, v = temporal[E.wrench_component_plot("rfsensor", "force")]["Scalars:scalars"]
    assert len(v) == N and np.allclose(np.asarray(v), measured["wrench/rfsensor"].values[:, :3])
    assert static[E.wrench_component_plot("rfsensor", "force")]["SeriesLines:names"] == [
        "rfsensor fx",
        "rfsensor fy",
        "rfsensor fz",
    ]
    limbs = {E.limb_of(j) for j in robot.joint_names}
    widths = {
        limb: len(temporal[E.joint_limb_plot(E.JOINTS_MEASURED, limb)]["Scalars:scalars"][1][0]) for limb in limbs
    }
    assert sum(widths.values()) == 30 and widths["rarm"] == sum(E.limb_of(j) == "rarm" for j in robot.joint_names)
    assert static[E.joint_limb_plot(E.JOINTS_MEASURED, "rarm")]["SeriesLines:names"][0] == "RARM_JOINT0 measured"
    err_t, err = temporal[E.joint_limb_plot(E.JOINTS_ERROR, "rarm")]["Scalars:scalars"]
    assert len(err) > 50 and np.max(np.abs(np.asarray(err))) < 0.05  # aligned: small tracking error
    _, acc = temporal[E.signal_plot("imu/gsensor/acc")]["Scalars:scalars"]
    assert np.allclose(np.asarray(acc), measured["imu/gsensor/acc"].values)
    st_t, states = temporal[f"{E.EVENT_STATE}/impact"]["StateChange:state"]
    assert states == [["impact"], []]  # the lane from the impact, cleared by an empty row...
    assert st_t.tolist() == [int(0.4e9), int(0.445e9)]  # ...45 ms later: the lane shows its true duration
    assert E.signal_plot("q") not in temporal  # q is drawn as the robot and the joint plots


def test_zero_length_event_is_a_tick(robot, tmp_path):
    """A zero-length event's lane lasts EVENT_TICK_S (3 ms), a 7 ms one 7 ms."""
    m = _measured(robot)
    m.add(
        Signal.canonical(
            "events",
            np.array([int(0.2e9), int(0.4e9)]),
            np.array([[0.0, 0.0, 0.0], [1.0, 0.007, 0.0]]),
            names.EVENT_COLUMNS,
            attrs={"codes": ["designed_impact", "impact"]},
        ),
        replace_existing=True,
    )
    out = tmp_path / "ev.rrd"
    convert_to_rrd([m], out)
    _, temporal = read_rrd(out)
    t_tick, _ = temporal[f"{E.EVENT_STATE}/designed_impact"]["StateChange:state"]
    t_imp, _ = temporal[f"{E.EVENT_STATE}/impact"]["StateChange:state"]
    assert np.diff(t_tick).tolist() == [int(EVENT_TICK_S * 1e9)] and EVENT_TICK_S == 0.003
    assert np.diff(t_imp).tolist() == [7_000_000]


def test_blueprint_embedded_with_views_and_speed(streamed):
    """The .rrd carries the impact layout: both 3-D views, a plot per sensor and component, speed 0.125."""
    _, out, _, _ = streamed
    views, speed = _blueprint_views(out)
    assert ("force model", "3D") in views and ("torque model", "3D") in views
    assert ("rfsensor force [N] (xyz: RGB)", "TimeSeries") in views
    assert ("lhsensor torque [N m] (xyz: RGB)", "TimeSeries") in views
    assert ("events", "StateTimeline") in views
    assert speed == pytest.approx(0.125)


def _blueprint_views(path: Path) -> tuple[set[tuple[str, str]], float | None]:
    reader = RrdReader(path)
    views, speed = set(), None
    for chunk in reader.stream(store=reader.blueprints()[0]):
        rb = chunk.to_record_batch()
        if "ViewBlueprint:display_name" in rb.schema.names:
            for name, cls in zip(
                rb.column("ViewBlueprint:display_name").to_pylist(),
                rb.column("ViewBlueprint:class_identifier").to_pylist(),
                strict=True,
            ):
                views.add((name[0] if isinstance(name, list) else name, cls[0] if isinstance(cls, list) else cls))
        if "TimePanelBlueprint:playback_speed" in rb.schema.names:
            sp = rb.column("TimePanelBlueprint:playback_speed").to_pylist()[-1]
            speed = sp[0] if isinstance(sp, list) else sp
    return views, speed


def test_designed_only_is_solid(robot, tmp_path):
    """A designed motion alone (the designer's preview) is drawn solid, with its floor quantities."""
    out = convert_to_rrd([_designed(robot)], tmp_path / "design.rrd")
    static, temporal = read_rrd(out)
    vis = [
        p for p in static if p.startswith("/designed/") and "/visual_geometries/" in p and "Asset3D:blob" in static[p]
    ]
    assert vis and all(
        not static[p].get("Asset3D:albedo_factor") or (static[p]["Asset3D:albedo_factor"][0] & 0xFF) == 255 for p in vis
    )
    assert len(temporal[E.GCOM]["Points3D:positions"][1]) == 125
    assert "/measured/kin" not in {p[:13] for p in temporal}


def test_one_measured_and_one_designed_per_recording(robot):
    """Two measured trials in one recording is refused with a message that says what to do."""
    rec = rr.RecordingStream("impactlog-test")
    with pytest.raises(ViewerError, match=r"found 2 measured/simulated and 0 designed trials .*their own recordings"):
        stream_trials([_measured(robot), _measured(robot)], recording=rec, robot=robot)


def test_trial_without_joints_is_refused(robot):
    """A trial without q cannot draw the robot: the message lists what the trial has."""
    t = Trial({"zmp": Signal.canonical("zmp", np.arange(3), np.zeros((3, 3)), names.XYZ)}, sources=["x.log"])
    with pytest.raises(ViewerError, match=r"needs joint angles 'q' to draw the robot; it has: zmp \(x.log\)"):
        stream_trials(t, recording=rr.RecordingStream("impactlog-test"), robot=robot)


def test_unknown_joint_names_are_refused(robot):
    """Joint columns the robot does not have are named in the error, with the model's joints."""
    t = Trial({"q": Signal.canonical("q", np.arange(3), np.zeros((3, 2)), ("RLEG_JOINT0", "KNEE_X"))})
    with pytest.raises(
        ViewerError, match=r"joints the robot 'tetsu' does not have: KNEE_X; the model has: RLEG_JOINT0"
    ):
        stream_trials(t, recording=rr.RecordingStream("impactlog-test"), robot=robot)


def test_bad_scales_and_colours_are_refused(robot):
    """Arrow scales must be positive and the ghost colour four bytes."""
    rec = rr.RecordingStream("impactlog-test")
    with pytest.raises(ViewerError, match=r"arrow scales must be > 0, found force_scale=0"):
        stream_trials(_designed(robot), recording=rec, robot=robot, force_scale=0)
    with pytest.raises(ViewerError, match=r"ghost_rgba must be 4 integers in 0..255"):
        stream_trials(_designed(robot), recording=rec, robot=robot, ghost_rgba=(1, 2, 300, 4))


def test_failed_conversion_leaves_nothing(robot, tmp_path):
    """convert_to_rrd writes to a temporary name: an error leaves neither the output nor a partial file."""
    bad = Trial({"zmp": Signal.canonical("zmp", np.arange(3), np.zeros((3, 3)), names.XYZ)})
    with pytest.raises(ViewerError):
        convert_to_rrd([bad], tmp_path / "bad.rrd")
    assert list(tmp_path.iterdir()) == []


def elbow_and_foot(robot, t_ns: np.ndarray) -> Trial:
    """A log on the clock ``t_ns``: half-sitting with the right elbow bending by 0.5 rad, and a constant
    right-foot wrench (280 N up)."""
    n = t_ns.shape[0]
    q = np.tile(robot.half_sitting(), (n, 1))
    q[:, robot.joint_names.index("RARM_JOINT3")] -= np.linspace(0, 0.5, n)
    w = np.tile([0.0, 0.0, 280.0, 1.0, 2.0, 0.0], (n, 1))
    return Trial(
        {
            "q": Signal.canonical("q", t_ns, q, robot.joint_names),
            "wrench/rfsensor": Signal.canonical("wrench/rfsensor", t_ns, w, names.WRENCH_COLUMNS),
        }
    )


def test_fast_logs_show_the_scene_at_the_scene_rate(robot, tmp_path):
    """A 1 kHz log: robot poses and arrows at every 5th sample (200 Hz, exact samples), plots at 1 kHz."""
    n = 400
    t_ns = np.arange(n, dtype=np.int64) * 1_000_000
    trial = elbow_and_foot(robot, t_ns)
    out = convert_to_rrd([trial], tmp_path / "fast.rrd")
    _, temporal = read_rrd(out)
    t, rows = temporal["/measured/kin/WAIST_LINK/CHEST_JOINT0"]["Transform3D:quaternion"]
    assert len(rows) == n // 5 and np.array_equal(t, t_ns[::5])
    assert len(temporal[E.force_arrow("rfsensor")]["Arrows3D:vectors"][1]) == n // 5
    assert len(temporal[E.wrench_component_plot("rfsensor", "force")]["Scalars:scalars"][1]) == n
    assert len(temporal[E.joint_limb_plot(E.JOINTS_MEASURED, "rleg")]["Scalars:scalars"][1]) == n


def test_support_polygon_equals_dynamics(robot, streamed, contents):
    """The floor polygon in the file is dynamics.support_polygon's hull, closed, sent only where it changes."""
    _, _, measured, _ = streamed
    _, temporal = contents
    q = measured["q"].values
    base = kinematics.base_from_feet(robot, q)
    feet = {s: measured[names.wrench(s)].values for s in names.FOOT_SENSORS}
    poly = dynamics.support_polygon(robot, q, base, feet)
    t, strips = temporal[E.SUPPORT_POLYGON]["LineStrips3D:strips"]
    assert t[0] == 0 and 1 <= len(strips) <= N
    hull = poly.vertices[0, : poly.counts[0]]
    drawn = np.asarray(strips[0][0])
    assert np.allclose(drawn[: len(hull), :2], hull, atol=1e-6)
    assert np.allclose(drawn[len(hull) :, :2], hull[0], atol=1e-6)  # closed (and padded) on the first vertex
    _, lo = temporal[E.zmp_plot("x") + "/polygon_min"]["Scalars:scalars"]
    assert np.allclose(np.asarray(lo)[:, 0], np.nanmin(poly.vertices[..., 0], axis=1), atol=1e-9)
