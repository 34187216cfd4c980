"""Closed-loop simulation of the shipped humanoid: standing, a hammer blow with and without the nail,
determinism, falls and bad inputs."""

from __future__ import annotations

from collections.abc import Callable
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from impactlog import names
from impactlog.dynamics import gcom, support_polygon, zmp_margin
from impactlog.errors import SimulationError
from impactlog.kinematics import base_from_feet, frame_pose
from impactlog.robot import RobotModel, load_robot
from impactlog.simulate.blow import Blow, simple_blow
from impactlog.simulate.model import build_model, hrpsys_gains
from impactlog.simulate.run import EVENT_CODES, SimulationOptions, simulate
from impactlog.simulate.scene import NailScene
from impactlog.store import Signal, Trial

RATE = 200.0


@cache
def _robot():
    return load_robot()


@cache
def _blow() -> Blow:
    return simple_blow(_robot())


def _hold(q: np.ndarray, duration_s: float) -> Trial:
    n = int(round(duration_s * RATE)) + 1
    t = np.arange(n, dtype=np.int64) * int(names.NS_PER_S / RATE)
    sig = Signal.canonical(names.Q_REF, t, np.tile(q, (n, 1)), _robot().joint_names)
    return Trial(signals={sig.name: sig}, role=names.ROLE_DESIGNED, robot="tetsu")


@cache
def _run(nail: bool, seed: int = 0) -> Trial:
    b = _blow()
    opts = SimulationOptions(blows=1, settle_s=0.2, tail_s=0.0, seed=seed)
    return simulate(_robot(), b.motion, scene=NailScene(nail_point=b.nail_point, nail=nail), options=opts)


def _scene_resistance() -> float:
    return NailScene().resistance_at(0.0)


def _events(trial: Trial, code: str) -> tuple[np.ndarray, np.ndarray]:
    ev = trial[names.EVENTS]
    sel = ev.column("code") == EVENT_CODES.index(code)
    return ev.t_s[sel], ev.values[sel]


def _wrist_force_world(trial: Trial) -> np.ndarray:
    r = _robot()
    rot = frame_pose(r, "rhsensor", trial[names.Q].values, trial[names.BASE].values)[:, :3, :3]
    return np.einsum("nij,nj->ni", rot, trial[names.wrench("rhsensor")].values[:, :3])


def test_model_matches_the_robot() -> None:
    """The MuJoCo model has the robot's joints, mass, servos and sensors, and the hrpsys-class gains."""
    r = _robot()
    sim = build_model(r, NailScene())
    assert sim.nj == 30
    assert sim.model.nu == 30
    robot_mass = sum(i.mass for i in r.model.inertias)
    assert sim.model.body_subtreemass[1] == pytest.approx(robot_mass, rel=1e-3)
    assert set(sim.force_sensors) == {"rfsensor", "lfsensor", "rhsensor", "lhsensor"}
    assert set(sim.imu_sensors) == {"gsensor", "gyrometer"}
    g = hrpsys_gains(r)
    assert g.kp[r.joint_index(["RLEG_JOINT3"])[0]] == 30000.0
    assert g.kp[r.joint_index(["RARM_JOINT0"])[0]] == 1500.0


def test_stands_still_for_two_seconds() -> None:
    """Half-sitting with no motion for 2 s: base drift < 5 mm, feet carry the weight, ZMP = GCoM, gsensor reads g."""
    r = _robot()
    q = r.half_sitting()
    trial = simulate(
        r, _hold(q, 2.0), scene=NailScene(nail=False), options=SimulationOptions(settle_s=0.0, tail_s=0.0, noise=False)
    )
    assert trial.duration_s == pytest.approx(2.0)
    base0 = base_from_feet(r, q[None], foot="rsole")[0]
    drift = np.linalg.norm(trial[names.BASE].values[:, :3] - base0[:3], axis=1)
    assert drift.max() < 0.005
    fz = trial[names.wrench("rfsensor")].column("fz") + trial[names.wrench("lfsensor")].column("fz")
    weight = sum(i.mass for i in r.model.inertias) * 9.81
    assert np.abs(fz[1:] - weight).max() < 0.05 * weight
    # standing still, the ZMP of the foot sensors' wrenches (forces and moments) is the ground CoM
    zmp = trial[names.ZMP].values
    ground_com = gcom(r, trial[names.Q].values, trial[names.BASE].values)
    late = trial[names.ZMP].t_s > 1.0
    assert np.abs(zmp[late, :2] - ground_com[late, :2]).max() < 0.001
    acc = trial[names.imu_acc("gsensor")].values
    assert np.abs(np.linalg.norm(acc, axis=1) - 9.81).max() < 0.1
    assert np.abs(trial[names.Q].values - q).max() < np.radians(0.5)
    assert _events(trial, "impact")[0].size == 0


def test_blow_hits_the_nail_at_the_designed_time() -> None:
    """The blow: one impact within 20 ms of the designed time, wrist force along -Xb, the nail advances."""
    trial, b = _run(True), _blow()
    t_design = 0.2 + b.impact_s
    t_imp, v_imp = _events(trial, "impact")
    assert t_imp.size == 1
    assert abs(t_imp[0] - t_design) < 0.02
    assert _scene_resistance() < v_imp[0, 2] < 3000.0  # peak normal force [N]: above what the wood holds
    designed = _events(trial, "designed_impact")[0]
    assert designed == pytest.approx([t_design], abs=1e-3)
    fx = _wrist_force_world(trial)[:, 0]
    t = trial[names.wrench("rhsensor")].t_s
    window = (t > t_design - 0.02) & (t < t_design + 0.05)
    i_peak = np.flatnonzero(window)[np.argmin(fx[window])]
    assert fx[i_peak] < -30.0  # the nail pushes the hand side back along -Xb
    assert abs(t[i_peak] - t_imp[0]) <= 0.02  # the compliant grip: the hand side peaks a few ms after the head
    impulse = fx[window].sum() / RATE  # [N s]
    assert impulse < -0.2
    depth = trial["nail_depth"].values[:, 0]
    assert depth[0] == pytest.approx(0.0, abs=1e-6)
    assert 1.0e-3 < depth[-1] < 8.0e-3  # the designed 1.32 m/s blow (2.7x the measured 0.49 m/s): a few mm
    assert np.all(depth[t < t_imp[0]] < 1e-6)


def test_zmp_stays_inside_and_deflects_against_the_swing() -> None:
    """The ZMP stays inside the soles; after the impact it moves back with the nail, forward without."""
    nail, air = _run(True), _run(False)
    r = _robot()
    for trial in (nail, air):
        q, base = trial[names.Q].values, trial[names.BASE].values
        feet = {s: trial[names.wrench(s)].values for s in names.FOOT_SENSORS}
        margin = zmp_margin(trial[names.ZMP].values[:, :2], support_polygon(r, q, base, feet))
        assert np.nanmin(margin) > 0.02  # at least 2 cm inside all along
        assert np.isfinite(margin).all()
    t_design = 0.2 + _blow().impact_s
    t = nail[names.ZMP].t_s
    before = np.searchsorted(t, t_design - 0.01)
    after = (t > t_design) & (t < t_design + 0.15)
    dx_nail = nail[names.ZMP].values[after, 0] - nail[names.ZMP].values[before, 0]
    dx_air = air[names.ZMP].values[after, 0] - air[names.ZMP].values[before, 0]
    # the paper: ~0.05 -> 0.01 m about 0.07 s after the peak; without a collision the opposite sign
    assert dx_nail[np.argmax(np.abs(dx_nail))] < -0.03
    assert dx_air[np.argmax(np.abs(dx_air))] > 0.02


def test_without_the_nail_there_is_no_impact() -> None:
    """Swinging in the air: no contact event, no nail signal, the wrist force stays small."""
    trial = _run(False)
    assert _events(trial, "impact")[0].size == 0
    assert "nail_depth" not in trial
    assert np.abs(_wrist_force_world(trial)[:, 0]).max() < 80.0


def test_deterministic_for_a_seed() -> None:
    """The same seed gives the same Trial bit for bit; another seed changes only the sensor noise."""
    a, c = _run(True), _run(True, seed=1)
    b = simulate(
        _robot(),
        _blow().motion,
        scene=NailScene(nail_point=_blow().nail_point),
        options=SimulationOptions(blows=1, settle_s=0.2, tail_s=0.0, seed=0),
    )
    assert a.identical(b)
    assert a[names.Q].identical(c[names.Q])
    assert not np.array_equal(a[names.wrench("rfsensor")].values, c[names.wrench("rfsensor")].values)


def _ankle_lean(r: RobotModel, deg: float, weight: Callable[[np.ndarray], np.ndarray]) -> Trial:
    """A designed 1 s motion from half-sitting: both ankles pitched forward by ``weight(s)`` times ``deg``
    (s from 0 to 1 over the motion, an (n, 1) column)."""
    q = r.half_sitting()
    lean = q.copy()
    lean[r.joint_index(["RLEG_JOINT4", "LLEG_JOINT4"])] += np.radians(deg)
    n = int(1.0 * RATE) + 1
    s = np.linspace(0.0, 1.0, n)[:, None]
    t = np.arange(n, dtype=np.int64) * int(names.NS_PER_S / RATE)
    sig = Signal.canonical(names.Q_REF, t, q + (lean - q) * weight(s), r.joint_names)
    return Trial(signals={sig.name: sig}, role=names.ROLE_DESIGNED)


def test_a_fall_is_reported_with_its_time() -> None:
    """Pitching both ankles 25 deg forward tips the robot over; the error says when."""
    r = _robot()
    motion = _ankle_lean(r, 25.0, lambda s: np.minimum(3 * s, 1.0))
    with pytest.raises(SimulationError, match=r"the robot fell at t = \d+\.\d{3} s \(during blow 1 of 1\): "):
        simulate(r, motion, scene=NailScene(nail=False), options=SimulationOptions(settle_s=0.1, tail_s=1.0))


def test_bad_motion_and_options() -> None:
    """A motion without joints, with unknown joints, or a rate that is not whole steps, is refused."""
    r = _robot()
    t = np.arange(3, dtype=np.int64) * 5_000_000
    empty = Trial(signals={}, role=names.ROLE_DESIGNED)
    with pytest.raises(SimulationError, match=r"expected a signal 'q_ref' or 'q'; it has: \(none\)"):
        simulate(r, empty)
    bad = Signal.canonical(names.Q, t, np.zeros((3, 1)), ("ELBOW_X",))
    with pytest.raises(SimulationError, match=r"joints the robot 'tetsu' does not have: ELBOW_X; the robot has: "):
        simulate(r, Trial(signals={bad.name: bad}, role=names.ROLE_DESIGNED))
    with pytest.raises(SimulationError, match=r"whole number of physics steps of 0.001 s; found 3.33333 steps"):
        SimulationOptions(rate_hz=300.0)
    with pytest.raises(SimulationError, match="blows must be >= 1, found 0"):
        SimulationOptions(blows=0)


def test_schedule_repeats_from_the_impact_start() -> None:
    """Blows after the first replay from the raised posture (impact_start), with the designed impacts."""
    from impactlog.simulate.schedule import build_schedule

    b = _blow()
    opts = SimulationOptions(blows=3, settle_s=0.5, return_s=0.25, tail_s=0.5)
    s = build_schedule(_robot(), b.motion, opts)
    rep = 1.5 + 0.3  # approach + hold of simple_blow: the impact_start event
    assert s.repeat_from_s == pytest.approx(rep)
    motion_s = b.motion[names.Q_REF].t_s[-1]
    assert s.blow_duration_s == pytest.approx([motion_s, motion_s - rep, motion_s - rep])
    assert s.blow_start_s == pytest.approx([0.5, 0.5 + motion_s + 0.25, 0.5 + 2 * motion_s - rep + 0.5])
    assert s.designed_impacts_s == pytest.approx(s.blow_start_s + [b.impact_s, b.impact_s - rep, b.impact_s - rep])
    n = s.q_ref.shape[0]
    assert n * 0.001 == pytest.approx(0.5 + motion_s + 2 * (0.25 + motion_s - rep) + 0.5 + 0.001, abs=0.003)
    i2 = int(round(s.blow_start_s[1] / 0.001))
    raised = b.motion[names.Q_REF].values[int(rep * 200)]
    assert s.q_ref[i2] == pytest.approx(raised, abs=1e-9)
    whole = build_schedule(_robot(), b.motion, SimulationOptions(blows=2, repeat_from_s=0.0))
    assert whole.blow_duration_s == pytest.approx([motion_s, motion_s])


def test_bad_schedule_and_gains() -> None:
    """Start or repeat times outside the motion, bad servo gains and negative durations are refused."""
    from impactlog.simulate.model import ServoGains
    from impactlog.simulate.schedule import build_schedule

    b = _blow()
    with pytest.raises(SimulationError, match=r"start_s = 9 s is outside the motion \(0 to 3.5 s\)"):
        build_schedule(_robot(), b.motion, SimulationOptions(start_s=9.0))
    with pytest.raises(SimulationError, match=r"repeat_from_s = 7 s is after the motion's end \(3.5 s\)"):
        build_schedule(_robot(), b.motion, SimulationOptions(repeat_from_s=7.0))
    with pytest.raises(SimulationError, match=r"settle_s must be >= 0, found -1"):
        SimulationOptions(settle_s=-1.0)
    with pytest.raises(SimulationError, match=r"servo gains of different lengths: kp \(2,\), kd \(1,\)"):
        ServoGains(kp=np.ones(2), kd=np.ones(1), armature=np.ones(2))
    with pytest.raises(SimulationError, match=r"servo kp must be a 1-D array of finite values >= 0"):
        ServoGains(kp=-np.ones(2), kd=np.ones(2), armature=np.ones(2))
    with pytest.raises(SimulationError, match=r"servo gains for 2 joints, robot 'tetsu' has 30"):
        build_model(_robot(), gains=ServoGains(kp=np.ones(2), kd=np.ones(2), armature=np.ones(2)))


def test_zmp_outside_the_polygon_is_reported() -> None:
    """A 3 deg lean on the ankles and back rocks the robot onto its toes: the ZMP check reports it."""
    r = _robot()
    motion = _ankle_lean(r, 3.0, lambda s: np.clip(np.minimum(s / 0.3, (0.6 - s) / 0.3), 0.0, 1.0))  # up and back
    with pytest.raises(
        SimulationError,
        match=r"during blow 1 of 1\): the ZMP stayed on the edge of the support "
        r"polygon \(less than 5 mm inside, or outside\) for \d\.\d{3} s "
        r"\(more than 0.25 s\): the feet were tipping",
    ):
        simulate(r, motion, scene=NailScene(nail=False), options=SimulationOptions(settle_s=0.1, tail_s=1.0))


def test_the_openhrp_sample_robot_stands() -> None:
    """Another robot (the OpenHRP sample robot, 29 joints, 131 kg, from its VRML) stands 2 s within 5 mm."""
    wrl = Path(__file__).parents[1] / "sample_logs" / "openhrp_samplerobot" / "sample.wrl"
    r = load_robot(wrl)
    q = r.half_sitting()
    n = int(2.0 * RATE) + 1
    t = np.arange(n, dtype=np.int64) * int(names.NS_PER_S / RATE)
    sig = Signal.canonical(names.Q_REF, t, np.tile(q, (n, 1)), r.joint_names)
    trial = simulate(
        r,
        Trial(signals={sig.name: sig}, role=names.ROLE_DESIGNED),
        scene=NailScene(nail=False),
        options=SimulationOptions(settle_s=0.0, tail_s=0.0, noise=False),
    )
    base0 = base_from_feet(r, q[None], foot="rsole")[0]
    assert np.linalg.norm(trial[names.BASE].values[:, :3] - base0[:3], axis=1).max() < 0.005
    assert np.abs(np.linalg.norm(trial[names.imu_acc("gsensor")].values, axis=1) - 9.81).max() < 0.1
