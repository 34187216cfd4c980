"""The simulator tells the designer the truth: balance control, self-collision, the calibrated blow, and the
impact-triggered swing-back (issue 18). Each run is a few simulated seconds."""

from __future__ import annotations

from functools import cache
from pathlib import Path

import mujoco
import numpy as np
import pytest

from impactlog import names
from impactlog.dynamics import support_polygon, zmp_margin
from impactlog.errors import SimulationError
from impactlog.kinematics import frame_pose
from impactlog.robot import load_robot
from impactlog.simulate import (
    RIGID,
    Compliance,
    Push,
    ServoGains,
    SimulationOptions,
    build_model,
    hrpsys_gains,
    self_collision_pairs,
    simple_blow,
    simulate,
)
from impactlog.simulate.options import EVENT_CODES
from impactlog.simulate.scene import NailScene
from impactlog.simulate.schedule import _smoothstep
from impactlog.store import Signal, Trial

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

RATE = 200.0
PUSH = Push(t_s=1.0, duration_s=0.1, force_n=(80.0, 0.0, 0.0))  # 8 N s forward on the chest
RECOVERY_S = 0.5  # stated: the stabilizer brings the ZMP back within 10 mm of its reference in this time
DETECTION_DELAY_S = 0.008  # stated: one control period (5 ms) + the force's rise above 40 N (< 3 ms)
CONTACT_MS, CONTACT_TOL_MS = 45.0, 10.0  # the paper's measured impact phase, our stated tolerance
PEAK_MS, PEAK_TOL_MS = 5.0, 3.0  # force peak after contact
DEPTH_13_MM, DEPTH_13_TOL_MM = 10.0, 1.5  # the paper: the last 10 mm in 13 identical blows; stated tolerance


@cache
def _robot():
    return load_robot()


def _motion(q: np.ndarray, duration_s: float) -> Trial:
    t = np.arange(q.shape[0], dtype=np.int64) * int(names.NS_PER_S / RATE)
    sig = Signal.canonical(names.Q_REF, t, q, _robot().joint_names)
    return Trial(signals={sig.name: sig}, role=names.ROLE_DESIGNED, robot="tetsu")


def _stand(duration_s: float) -> Trial:
    n = int(round(duration_s * RATE)) + 1
    return _motion(np.tile(_robot().half_sitting(), (n, 1)), duration_s)


def _events(trial: Trial, code: str) -> tuple[np.ndarray, np.ndarray]:
    ev = trial[names.EVENTS]
    sel = ev.column("code") == EVENT_CODES.index(code)
    return ev.t_s[sel], ev.values[sel]


@cache
def _pushed(stabilizer: bool) -> Trial:
    opts = SimulationOptions(settle_s=0.0, tail_s=0.0, noise=False, stabilizer=stabilizer, pushes=(PUSH,))
    return simulate(_robot(), _stand(2.5), scene=NailScene(nail=False), options=opts)


def _recovery(trial: Trial) -> tuple[float, float, float]:
    """(time after the push's end until the ZMP stays within 10 mm of zmp_ref and 20 mm inside the
    polygon, largest ZMP error during the push [m], smallest margin [m])."""
    r = _robot()
    z, zr, t = trial[names.ZMP].values[:, :2], trial[names.ZMP_REF].values[:, :2], trial[names.ZMP].t_s
    feet = {s: trial[names.wrench(s)].values for s in names.FOOT_SENSORS}
    margin = zmp_margin(z, support_polygon(r, trial[names.Q].values, trial[names.BASE].values, feet))
    err = np.linalg.norm(z - zr, axis=1)
    end = PUSH.t_s + PUSH.duration_s
    bad = np.flatnonzero((t > end) & ((err > 0.01) | (margin < 0.02)))
    return (float(t[bad[-1]] - end) if bad.size else 0.0), float(err.max()), float(np.nanmin(margin))


def test_the_stabilizer_recovers_a_chest_push() -> None:
    """An 8 N s push of the chest: with the stabilizer the ZMP is back within 10 mm of its reference (and
    20 mm inside the soles) within RECOVERY_S of the push's end; without, the body rocks on its ankle
    bushes much longer. The reference ZMP and the stabilizer's state are logged."""
    on, off = _pushed(True), _pushed(False)
    t_on, err_on, _ = _recovery(on)
    t_off, err_off, _ = _recovery(off)
    assert err_on > 0.08 and err_off > 0.08  # the push drove the ZMP far towards the toes
    assert t_on < RECOVERY_S
    assert t_off > 2 * t_on
    st = on["stabilizer"]
    assert st.columns[:4] == ("dcom_x", "dcom_y", "droll", "dpitch")
    assert np.abs(st.values).max() > 1e-3  # it acted
    assert "stabilizer" not in off and names.ZMP_REF in off


# ZMP [mm] every 50 ms of the former simulator (stiff feet, no stabilizer, no self-collision) for the old
# default simple blow without a nail (MuJoCo 3.x/4.x, before issue 18)
_BEFORE_X = [
    19.0,
    26.6,
    29.2,
    26.2,
    21.8,
    19.4,
    18.9,
    19.2,
    19.2,
    18.9,
    19.0,
    20.2,
    22.5,
    25.6,
    29.1,
    32.5,
    35.8,
    38.9,
    41.4,
    43.0,
    43.6,
    43.1,
    41.7,
    39.8,
    37.8,
    36.0,
    34.5,
    33.3,
    32.5,
    32.1,
    32.1,
    32.3,
    32.9,
    33.7,
    34.8,
    35.9,
    36.1,
    35.5,
    34.8,
    34.6,
    34.8,
    31.5,
    18.0,
    4.0,
    2.9,
    20.8,
    49.5,
    66.0,
    63.7,
    52.2,
    44.7,
    91.0,
    82.3,
    56.2,
    39.6,
    40.6,
    53.4,
    62.0,
    57.8,
    43.1,
    27.3,
    18.2,
    17.2,
    20.7,
    24.4,
    27.2,
    31.0,
    36.9,
    39.5,
    38.0,
    34.8,
    32.8,
    33.2,
    34.9,
    36.3,
]
_BEFORE_Y = [
    -2.5,
    -2.0,
    -2.1,
    -2.4,
    -2.7,
    -2.8,
    -3.2,
    -3.7,
    -4.1,
    -4.3,
    -4.4,
    -4.5,
    -4.6,
    -4.6,
    -4.3,
    -3.8,
    -2.9,
    -1.9,
    -0.7,
    0.5,
    1.6,
    2.6,
    3.3,
    3.8,
    4.0,
    4.0,
    3.9,
    3.7,
    3.5,
    3.3,
    3.0,
    2.8,
    2.5,
    2.2,
    1.7,
    1.4,
    1.4,
    1.6,
    1.7,
    1.7,
    1.6,
    1.2,
    0.3,
    -0.2,
    0.3,
    1.7,
    2.9,
    2.9,
    2.0,
    1.5,
    1.6,
    2.2,
    2.4,
    1.5,
    1.6,
    2.1,
    2.5,
    2.5,
    2.1,
    1.8,
    1.5,
    1.3,
    1.0,
    0.8,
    0.7,
    0.9,
    1.4,
    1.8,
    1.9,
    1.6,
    1.5,
    1.5,
    1.6,
    1.7,
    1.7,
]


def test_stabilizer_off_is_the_former_simulator() -> None:
    """Stabilizer off, stiff feet and grip, no self-collision and the former arm servos: the ZMP of the former
    simulator to 1 mm (the only model changes left are the wrist sensor's cut and one gravity constant)."""
    r = _robot()
    b = simple_blow(r, shoulder_deg=-60.0, elbow_deg=-50.0, raise_fraction=0.75)
    scene = NailScene(nail_point=b.nail_point, nail=False)
    g = hrpsys_gains(r)
    arm = np.array([n.startswith(("RARM", "LARM")) and not n.endswith("JOINT6") for n in r.joint_names])
    kp, kd = g.kp.copy(), g.kd.copy()
    kp[arm], kd[arm] = 3000.0, 30.0  # the former simulator's arm servos (the calibrated blow halved them)
    sim = build_model(r, scene, gains=ServoGains(kp, kd, g.armature), compliance=RIGID, self_collision=False)
    opts = SimulationOptions(settle_s=0.2, tail_s=0.0, noise=False, stabilizer=False)
    trial = simulate(r, b.motion, sim=sim, options=opts)
    z = trial[names.ZMP].values[::10, :2] * 1e3
    assert z.shape == (len(_BEFORE_X), 2)
    assert np.abs(z[:, 0] - _BEFORE_X).max() < 1.0
    assert np.abs(z[:, 1] - _BEFORE_Y).max() < 1.0
    assert trial[names.Q_REF].identical(simulate(r, b.motion, sim=sim, options=opts)[names.Q_REF])


def _reference_first_penetration(trial_ref: Signal, pairs) -> tuple[float, str]:
    """When and which pair the reference posture (rigid kinematics) first penetrates: the oracle."""
    r = _robot()
    sim = build_model(r, None)
    m = sim.model
    d = mujoco.MjData(m)
    shapes = {}
    for p in sim.self_pairs:
        shapes[p.label] = [
            [g for g in range(m.ngeom) if m.geom_bodyid[g] == m.body(b).id and "/" in m.geom(g).name]
            for b in (p.body_a, p.body_b)
        ]
    for t, q in zip(trial_ref.t_s, trial_ref.values, strict=True):
        d.qpos[sim.joint_qpos] = q
        mujoco.mj_kinematics(m, d)
        for label, (ga, gb) in shapes.items():
            if min(mujoco.mj_geomDistance(m, d, a, b, 0.01, None) for a in ga for b in gb) < 0:
                return float(t), label
    return float("nan"), ""


def test_hammer_driven_into_the_torso_is_a_self_collision_event() -> None:
    """The elbow folds and the wrist turns the hammer into the chest: the simulator reports a
    CHEST_LINK1|HAMMER_LINK self-collision when the reference first penetrates (within 40 ms, the arm's lag
    behind its reference), the hammer stops at the chest (a few mm deep at most), and the pair list is the
    model's."""
    r = _robot()
    q0 = r.half_sitting()
    q1 = q0.copy()
    q1[r.joint_index(["RARM_JOINT3", "RARM_JOINT4"])] = np.radians([-130.0, 90.0])
    n_hold, n_move = int(0.3 * RATE), int(1.2 * RATE)
    s = _smoothstep(n_move)[:, None]
    q = np.vstack([np.tile(q0, (n_hold, 1)), q0 + s * (q1 - q0), np.tile(q1, (int(0.5 * RATE), 1))])
    motion = _motion(q, q.shape[0] / RATE)
    trial = simulate(
        r, motion, scene=NailScene(nail=False), options=SimulationOptions(settle_s=0.0, tail_s=0.0, noise=False)
    )
    t_ref, label = _reference_first_penetration(motion[names.Q_REF], None)
    assert label == "CHEST_LINK1|HAMMER_LINK"
    t_ev, v_ev = _events(trial, "self_collision")
    ev = trial[names.EVENTS]
    labels = [ev.attrs["self_collision_pairs"][int(v)] for v in v_ev[:, 2]]
    assert labels[0] == label
    assert 0.0 <= t_ev[0] - t_ref <= 0.04
    assert max(ev.attrs["self_collision_depth_m"]) < 0.01
    assert any(f"self-collision {label}" in n for n in trial.notes)
    pairs = {p.label for p in self_collision_pairs(r)}
    assert label in pairs and "RARM_LINK0|RARM_LINK1" not in pairs  # adjacent links are not a pair


def _paper_blow():
    """``simple_blow`` with its wrist velocities scaled so that the head meets the nail at 0.49 m/s."""
    r = _robot()
    s = 0.49 / simple_blow(r).head_speed_mps
    return simple_blow(r, wrist_velocity_mps=(0.3 * s, 0.0, 0.0), wrist_rate_dps=(0.0, 254.0 * s, 0.0))


def _calibrated_blow(arm: float = 1.0, grip: float = 1.0, head: float = 1.0) -> tuple[Trial, float]:
    """The paper's blow on the default model, or with the arm servos, the grip stiffness and the head contact's
    time constant scaled by ``arm``, ``grip`` and ``head`` (the calibration's neighbourhood)."""
    r = _robot()
    b = _paper_blow()
    scene = NailScene(nail_point=b.nail_point)
    scene = NailScene(nail_point=b.nail_point, contact_timeconst_s=scene.contact_timeconst_s * head)
    g = hrpsys_gains(r)
    sel = np.array([n.startswith(("RARM", "LARM")) and not n.endswith("JOINT6") for n in r.joint_names])
    kp, kd = g.kp.copy(), g.kd.copy()
    kp[sel] *= arm
    kd[sel] *= arm
    comp = Compliance()
    comp = Compliance(grip_stiffness_nm_per_rad=comp.grip_stiffness_nm_per_rad * grip)
    sim = build_model(r, scene, gains=ServoGains(kp, kd, g.armature), compliance=comp)
    opts = SimulationOptions(settle_s=0.2, tail_s=0.2, noise=False, rate_hz=1000.0)
    return simulate(r, b.motion, scene=scene, options=opts, sim=sim), b.head_speed_mps


def _wrist_blow(trial: Trial) -> tuple[float, float]:
    """(contact [ms], peak after contact [ms]) from the simulated wrist F/T alone (1 kHz): the force against the
    strike (Xb, the rhsensor rotated into the world) minus its level 80-150 ms before the designed impact; the
    contact from its first sample above 10 N to the first below 10 N after the peak."""
    r = _robot()
    rot = frame_pose(r, "rhsensor", trial[names.Q].values, trial[names.BASE].values)[:, :3, :3]
    fx = np.einsum("nij,nj->ni", rot, trial[names.wrench("rhsensor")].values[:, :3])[:, 0]
    t = trial[names.Q].t_s
    t_design = _events(trial, "designed_impact")[0][0]
    base = np.median(fx[(t > t_design - 0.15) & (t < t_design - 0.08)])
    push = base - fx  # the force the nail pushes the hand side back with
    win = np.flatnonzero((t > t_design - 0.1) & (t < t_design + 0.2))
    on = win[push[win] > 10.0]
    i0 = on[0]
    ip = win[np.argmax(push[win])]
    i1 = ip + np.flatnonzero(push[ip:] < 10.0)[0]
    return 1e3 * (t[i1] - t[i0]), 1e3 * (t[ip] - t[i0])


def test_the_calibrated_blow_at_049_mps() -> None:
    """The paper's measured blow (0.49 m/s): from the simulated wrist F/T signal alone (1 kHz), the force
    against the strike (Xb) lasts CONTACT_MS +- CONTACT_TOL_MS and peaks PEAK_MS +- PEAK_TOL_MS after it
    starts; the hammer head meets the nail at 0.49 m/s; the nail goes in by about a mm. Robustly: with the
    arm servos 10 % stiffer, the grip 13 % stiffer or the head contact 17 % quicker, still within tolerance."""
    trial, speed = _calibrated_blow()
    assert speed == pytest.approx(0.49, abs=1e-3)
    contact_ms, peak_ms = _wrist_blow(trial)
    assert abs(contact_ms - CONTACT_MS) <= CONTACT_TOL_MS, contact_ms
    assert abs(peak_ms - PEAK_MS) <= PEAK_TOL_MS, peak_ms
    depth = trial["nail_depth"].values[-1, 0]
    assert 0.5e-3 < depth < 1.5e-3  # the paper: 10 mm in 13 blows, 0.77 mm a blow
    for kw in ({"arm": 1.1}, {"grip": 1.13}, {"head": 0.83}):
        c, p = _wrist_blow(_calibrated_blow(**kw)[0])
        assert abs(c - CONTACT_MS) <= CONTACT_TOL_MS and abs(p - PEAK_MS) <= PEAK_TOL_MS, (kw, c, p)


@cache
def _nearer(mode: str) -> Trial:
    r = _robot()
    b = simple_blow(r)
    p = (b.nail_point[0] - 0.02, b.nail_point[1], b.nail_point[2])
    opts = SimulationOptions(settle_s=0.2, tail_s=0.0, noise=False, swing_back=mode)
    return simulate(r, b.motion, scene=NailScene(nail_point=p), options=opts)


def test_triggered_swing_back_with_the_nail_20_mm_nearer() -> None:
    """Nail 20 mm nearer than designed: the contact comes ~15 ms early. Triggered, the swing-back starts
    within DETECTION_DELAY_S of the real contact; timed, at the designed time, while the arm keeps pushing
    the nail for the whole difference (the original tool's fragility)."""
    t_design = 0.2 + simple_blow(_robot()).impact_s
    trig, timed = _nearer("on_contact"), _nearer("timed")
    for trial in (trig, timed):
        assert _events(trial, "impact")[0][0] < t_design - 0.01
    t_c = _events(trig, "impact")[0][0]
    t_sb, v_sb = _events(trig, "swing_back_start")
    assert v_sb[0, 2] == 1.0  # triggered by the detector
    assert 0.0 <= t_sb[0] - t_c <= DETECTION_DELAY_S
    t_sb2, v_sb2 = _events(timed, "swing_back_start")
    assert v_sb2[0, 2] == 0.0 and t_sb2[0] == pytest.approx(t_design, abs=1e-3)
    assert t_sb2[0] - _events(timed, "impact")[0][0] > 2 * DETECTION_DELAY_S
    # pushing longer: a longer contact and a higher peak than the triggered swing-back's
    assert _events(timed, "impact")[1][0, 1] > _events(trig, "impact")[1][0, 1]


HEAD_OFF_S = 0.15  # stated: after a triggered swing-back the head is 2 mm off the (driven) nail within this


def test_triggered_swing_back_after_a_designed_follow_through() -> None:
    """A design with a follow-through (examples/paper_nailing.toml: after tf the arm decelerates through where
    the nail is, then swings back): triggered, the swing-back replays the design's swing-back proper (from
    its meta swing_back_start_s), not the follow-through into the nail. The robot does not fall (it did: the
    follow-through pressed the hammer into the block), and the head is 2 mm back off the driven nail within
    HEAD_OFF_S of the contact, every blow (the kinematic oracle on the recorded joints and base)."""
    from impactlog.simulate import event_times, load_motion
    from impactlog.simulate.run import build_schedule

    inp = load_motion(EXAMPLES / "paper_nailing.toml")
    r, motion = inp.robot, inp.motion
    assert r is not None and inp.scene is not None
    meta = motion.meta
    assert meta["swing_back_start_s"] > meta["impact_time_s"] + 0.05  # a follow-through is designed
    opts = SimulationOptions(
        start_s=float(event_times(motion, "impact_start")[0]),
        swing_back="on_contact",
        noise=False,
        settle_s=0.2,
        tail_s=0.0,
        blows=2,
    )
    ref = motion[names.Q_REF] if names.Q_REF in motion else motion[names.Q]
    sched = build_schedule(r, motion, opts)
    i_sb = int(round((meta["swing_back_start_s"] - ref.t_s[0]) * RATE))
    assert sched.swing_back is not None
    np.testing.assert_allclose(sched.swing_back[0], ref.values[i_sb], atol=1e-9)
    trial = simulate(r, motion, scene=inp.scene, options=opts)  # raises if the robot falls
    t_c = _events(trial, "impact")[0]
    t_sb, v_sb = _events(trial, "swing_back_start")
    assert t_c.size == 2 and np.all(v_sb[:, 2] == 1.0)
    assert np.all((t_sb - t_c >= 0.0) & (t_sb - t_c <= DETECTION_DELAY_S + 1e-9))
    head = frame_pose(r, r.tools["hammer"].frame, trial[names.Q].values, trial[names.BASE].values)[:, 0, 3]
    depth = trial["nail_depth"].values[:, 0]
    gap = inp.scene.nail_point[0] + depth - head  # the head's striking face behind the nail's [m]
    t = trial[names.Q].t_s
    for c in t_c:
        after = np.flatnonzero((t > c + 0.02) & (gap > 0.002))
        assert after.size and t[after[0]] - c <= HEAD_OFF_S, (c, t[after[0]] - c if after.size else None)
    assert depth[-1] > 1e-3  # both blows drove the nail


def test_a_timed_follow_through_on_the_nail_is_warned() -> None:
    """The same follow-through design with the timed swing-back plays the follow-through into the nail: the
    robot falls, and the fall message says why and what to change (--swing-back on-contact); the warning is
    given only where it applies (a nail, the timed swing-back, a designed follow-through)."""
    from impactlog.simulate import event_times, load_motion
    from impactlog.simulate.schedule import follow_through_warning

    inp = load_motion(EXAMPLES / "paper_nailing.toml")
    r, motion = inp.robot, inp.motion
    assert r is not None and inp.scene is not None
    start = float(event_times(motion, "impact_start")[0])
    timed = SimulationOptions(start_s=start, swing_back="timed", noise=False, settle_s=0.2, tail_s=0.0, blows=2)
    with pytest.raises(SimulationError, match=r"the robot fell at t = .*follow-through.*--swing-back on-contact"):
        simulate(r, motion, scene=inp.scene, options=timed)
    assert follow_through_warning(motion, timed, nail=False) == ""
    triggered = SimulationOptions(start_s=start, swing_back="on_contact")
    assert follow_through_warning(motion, triggered, nail=True) == ""
    assert follow_through_warning(_paper_blow().motion, timed, nail=True) == ""  # no follow-through designed


@cache
def _repeated(blows: int, follow_nail: bool = True, embedded_m: float | None = None) -> Trial:
    r = _robot()
    b = _paper_blow()
    scene = NailScene(nail_point=b.nail_point)
    if embedded_m is not None:
        scene = NailScene(nail_point=b.nail_point, embedded_m=embedded_m)
    opts = SimulationOptions(settle_s=0.2, tail_s=0.1, noise=False, blows=blows, follow_nail=follow_nail)
    return simulate(r, b.motion, scene=scene, options=opts)


def _per_blow(trial: Trial) -> tuple[np.ndarray, np.ndarray]:
    """(depth driven by each blow [m], contact start minus designed impact of each blow [s])."""
    depth = trial["nail_depth"]
    starts = np.asarray(trial.meta["blow_start_s"])
    at = [float(depth.values[np.searchsorted(depth.t_s, s) - 1, 0]) for s in starts[1:]] + [float(depth.values[-1, 0])]
    t_d, t_c = _events(trial, "designed_impact")[0], _events(trial, "impact")[0]
    lag = np.array([t_c[np.argmin(np.abs(t_c - t))] - t for t in t_d])
    return np.diff(np.r_[0.0, at]), lag


def test_thirteen_identical_blows_drive_the_last_10_mm() -> None:
    """The paper's 13 identical blows (0.49 m/s) drive the nail's last 10 mm: DEPTH_13_MM - DEPTH_13_TOL_MM
    (stated) up to the nail's 10 mm protrusion, read from the simulated nail's slide joint; the depth per blow
    stays within 20 % of its mean until the nail is nearly flush (the 13th blow drives what is left). Each blow
    after the first aims at where the nail head is, so the hammer meets it at the same time relative to its
    designed impact (within 2 ms over the 13 blows, where the nail's 9 mm would make it 18 ms later without the
    re-aim), and the 4th blow drives what a first blow does on a nail as deep (25 % stated tolerance)."""
    trial = _repeated(13)
    d, lag = _per_blow(trial)
    assert d.size == 13 and np.all(d > 0.0), d
    assert np.abs(d[:12] / d[:12].mean() - 1.0).max() < 0.2, d
    total_mm = 1e3 * trial["nail_depth"].values[-1, 0]
    assert DEPTH_13_MM - DEPTH_13_TOL_MM <= total_mm <= NailScene().protrusion_m * 1e3 + 1e-6, (total_mm, d)
    assert total_mm == pytest.approx(1e3 * d.sum())
    drift = lag[1:] - lag[1]
    assert np.abs(drift).max() < 0.002, lag
    assert d[:12].sum() / 0.49 > 0.015  # what the contact would drift by without the re-aim [s]
    scene = NailScene()
    fresh, _ = _per_blow(_repeated(1, embedded_m=scene.embedded_m + float(d[:3].sum())))
    assert abs(d[3] - fresh[0]) < 0.25 * fresh[0], (d, fresh)
