"""What a run's recording becomes: the Trial the robot would log (joints, sensors averaged over each
sample period with their noise, base, ZMP, nail depth, the stabilizer's reference and state) and its events
(blows, impacts, designed impacts, swing-back starts, self-collisions, torque saturation), and the ZMP check
that tells a fall by the feet tipping.
"""

from __future__ import annotations

from dataclasses import asdict
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from impactlog import names
from impactlog.dynamics import support_polygon, zmp_from_wrenches, zmp_margin
from impactlog.errors import SimulationError
from impactlog.simulate.options import EVENT_CODES, NAIL_DEPTH, STABILIZER, SimulationOptions
from impactlog.simulate.schedule import Schedule, _fall_message
from impactlog.simulate.stabilizer import CONTROL_RATE_HZ
from impactlog.store import Signal, Trial

if TYPE_CHECKING:
    from impactlog.robot import RobotModel
    from impactlog.simulate.loop import _Run
    from impactlog.simulate.model import SimModel
    from impactlog.simulate.scene import NailScene


CONTACT_THRESHOLD_N = 1.0  # hammer-head normal force above which it touches something [N]
IMPACT_MERGE_S = 0.02  # contacts closer than this to the previous one are its rebounds [s]
ACC_SENSORS = frozenset({"gsensor", "accelerometer"})
GYRO_SENSORS = frozenset({"gyrometer", "gyro"})
ACC_COLUMNS = ("ax", "ay", "az")  # as the parsers name them (hrpsys TimedAcceleration3D)
GYRO_COLUMNS = ("wx", "wy", "wz")  # hrpsys TimedAngularVelocity3D
NOISE = {"force": 0.5, "torque": 0.02, "acc": 0.02, "gyro": 0.002}


def _block_mean(x: np.ndarray, k: int) -> np.ndarray:
    """Row 0 as is; row r >= 1 the mean of physics rows (r-1)k+1 .. rk (the samples of that period)."""
    out = np.empty(((x.shape[0] - 1) // k + 1, x.shape[1]))
    out[0] = x[0]
    out[1:] = x[1:].reshape(-1, k, x.shape[1]).mean(axis=1)
    return out


def _contact_events(touch: np.ndarray, dt: float) -> list[tuple[float, float, float]]:
    """(start [s], duration [s], peak [N]) of each impact: runs of ``touch > CONTACT_THRESHOLD_N``, the
    rebounds that follow within ``IMPACT_MERGE_S`` counted as part of the same impact."""
    on = touch > CONTACT_THRESHOLD_N
    edges = np.diff(np.concatenate([[False], on, [False]]).astype(np.int8))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    if starts.size == 0:
        return []
    keep = np.concatenate([[True], (starts[1:] - ends[:-1]) * dt >= IMPACT_MERGE_S])
    first = np.flatnonzero(keep)
    last = np.concatenate([first[1:] - 1, [starts.size - 1]])
    return [
        (starts[a] * dt, (ends[b] - starts[a]) * dt, float(touch[starts[a] : ends[b]].max()))
        for a, b in zip(first, last, strict=True)
    ]


def _record(
    robot: RobotModel,
    sim: SimModel,
    scene: NailScene,
    options: SimulationOptions,
    sched: Schedule,
    run: _Run,
) -> Trial:
    sens, qpos, qvel, tau = run.sens, run.qpos, run.qvel, run.tau
    k = options.steps_per_sample
    dt = options.timestep_s
    n_rec = qpos.shape[0]
    t_ns = np.arange(n_rec, dtype=np.int64) * np.int64(int(round(k * dt * names.NS_PER_S)))
    rng = np.random.default_rng(options.seed)
    jn = tuple(robot.joint_names)
    sigs = [
        Signal.canonical(names.Q, t_ns, qpos[:, sim.joint_qpos], jn),
        Signal.canonical(names.DQ, t_ns, qvel[:, sim.joint_dof], jn),
        Signal.canonical(names.TAU, t_ns, tau[:, sim.actuator], jn),
        Signal.canonical(names.Q_REF, t_ns, (sched.q_ref + run.shift)[: (n_rec - 1) * k + 1 : k], jn),
        Signal.canonical(names.BASE, t_ns, sim.base_pose(qpos), names.POSE_COLUMNS, frame="world"),
    ]
    mean = _block_mean(sens, k)
    wrenches = sim.wrenches(mean)
    for name, w in wrenches.items():
        if options.noise:
            w = w + rng.normal(0.0, 1.0, w.shape) * np.repeat([NOISE["force"], NOISE["torque"]], 3)
            wrenches[name] = w
        sigs.append(Signal.canonical(names.wrench(name), t_ns, w, names.WRENCH_COLUMNS, frame=name))
    for name, (aa, ga) in sim.imu_sensors.items():
        parts = []
        if name not in GYRO_SENSORS:
            parts.append((names.imu_acc(name), mean[:, aa : aa + 3], NOISE["acc"], ACC_COLUMNS))
        if name not in ACC_SENSORS:
            parts.append((names.imu_gyro(name), mean[:, ga : ga + 3], NOISE["gyro"], GYRO_COLUMNS))
        for sname, v, sigma, cols in parts:
            if options.noise:
                v = v + rng.normal(0.0, sigma, v.shape)
            sigs.append(Signal.canonical(sname, t_ns, v, cols, frame=name))
    q_rec, base_rec = sigs[0].values, sigs[4].values
    feet = {s.sensor: wrenches[s.sensor] for s in robot.soles.values() if s.sensor in wrenches}
    zmp = None
    if feet:
        zmp = _zmp(robot, q_rec, base_rec, feet)
        sigs.append(
            Signal.canonical(names.ZMP, t_ns, zmp, names.XYZ, frame="world", attrs={"source": "foot F/T sensors"})
        )
    if sim.nail_depth_adr is not None:
        depth = sens[: (n_rec - 1) * k + 1 : k, sim.nail_depth_adr : sim.nail_depth_adr + 1]
        sigs.append(
            Signal(
                NAIL_DEPTH,
                t_ns,
                depth,
                ("depth",),
                unit="m",
                frame="nail",
                kind=names.KIND_SCALAR,
                attrs={"meaning": "how far the nail has been driven"},
            )
        )
    # the stabilizer's reference ZMP and state, held from its control steps onto the recording clock
    tick = np.minimum(np.arange(n_rec) * k // run.kc, run.zmp_ref.shape[0] - 1)
    sigs.append(
        Signal.canonical(
            names.ZMP_REF,
            t_ns,
            np.column_stack([run.zmp_ref[tick], np.zeros(n_rec)]),
            names.XYZ,
            frame="world",
            attrs={"source": "multibody ZMP of the reference as scheduled (what the stabilizer tracks)"},
        )
    )
    if run.st is not None:
        sigs.append(
            Signal(
                STABILIZER,
                t_ns,
                run.st_state[tick],
                run.st.state_columns(),
                unit="m, rad",
                frame="world",
                kind=names.KIND_OTHER,
                attrs={
                    "meaning": "stabilizer state: TPCC CoM offset [m], body roll/pitch offset [rad], each sole's "
                    "damping-control roll/pitch [rad]",
                    "gains": asdict(options.stabilizer_gains),
                    "rate_hz": CONTROL_RATE_HZ,
                },
            )
        )
    # events on the physics clock
    ev: list[tuple[float, float, float, float]] = []  # t, code, duration, value
    code = {c: float(i) for i, c in enumerate(EVENT_CODES)}
    for j, (s, dur) in enumerate(zip(sched.blow_start_s, sched.blow_duration_s, strict=True)):
        ev.append((float(s), 0.0, float(dur), float(j + 1)))
    if sim.hammer_touch_adr is not None:
        for s, dur, peak in _contact_events(sens[:, sim.hammer_touch_adr], dt):
            ev.append((s, 1.0, dur, peak))
    for s in sched.designed_impacts_s:
        ev.append((float(s), 2.0, 0.0, 0.0))
    if options.swing_back == "timed":
        for i in sched.impact_idx[sched.impact_idx >= 0]:
            if i <= run.n_steps:
                ev.append((float(i) * dt, code["swing_back_start"], 0.0, 0.0))
    ev += [(t, code[c], dur, v) for t, c, dur, v in run.events]
    collisions = _self_collision_events(run.self_hits, dt, (k if sim.self_collision == "report" else run.kc) * dt)
    ev += [(t, code["self_collision"], dur, float(p)) for t, dur, p, _ in collisions]
    saturations = _saturation_events(tau[:, sim.actuator], np.asarray(robot.effort_limit, dtype=np.float64), k * dt)
    ev += [(t, code["torque_saturation"], dur, float(j)) for t, dur, j in saturations]
    ev.sort()
    ev_t = np.array([int(round(e[0] * names.NS_PER_S)) for e in ev], dtype=np.int64)
    # simultaneous events: nudge by 1 ns to keep the time strictly increasing
    for j in range(1, ev_t.size):
        if ev_t[j] <= ev_t[j - 1]:
            ev_t[j] = ev_t[j - 1] + 1
    ev_v = np.array([e[1:] for e in ev], dtype=np.float64).reshape(-1, 3)
    ev_attrs = {
        "codes": list(EVENT_CODES),
        "values": {
            "blow": "repetition index",
            "impact": "peak normal force [N]",
            "swing_back_start": "0 timed, 1 triggered by the contact detector, 2 no contact detected (miss)",
            "self_collision": "index into self_collision_pairs",
            "torque_saturation": "index into joints",
        },
        "self_collision_pairs": [p.label for p in sim.self_pairs],
        "self_collision_depth_m": [round(float(x), 6) for *_, x in collisions],  # to the micrometre
        "joints": list(robot.joint_names),
    }
    sigs.append(Signal.canonical(names.EVENTS, ev_t, ev_v, names.EVENT_COLUMNS, attrs=ev_attrs))
    notes = [
        f"simulated in MuJoCo {mujoco.__version__}: {options.blows} blow(s), physics step {dt * 1e3:g} ms, "
        f"recorded at {options.rate_hz:g} Hz (F/T and IMU averaged over each period)",
        "scene: " + ("nail in a balsa block" if scene.nail else "no nail (swing in the air)"),
        f"self-collision: {sim.self_collision}"
        + (" (contacts found and reported, not acting)" if sim.self_collision == "report" else ""),
        f"stabilizer: {run.st_note}",
        f"swing-back: {options.swing_back}",
    ]
    if sched.warning:
        notes.append(f"warning: {sched.warning}")
    for t, dur, p, deepest in collisions:
        notes.append(
            f"self-collision {sim.self_pairs[p].label} at t = {t:.3f} s for {dur * 1e3:.0f} ms "
            f"(deepest {deepest * 1e3:.1f} mm)"
        )
    if zmp is not None:
        _check_zmp(robot, q_rec, base_rec, zmp, feet, t_ns, options, sched)
    meta = {
        "simulator": f"mujoco {mujoco.__version__}",
        "options": {k_: (v if not isinstance(v, np.generic) else v.item()) for k_, v in asdict(options).items()},
        "scene": {k_: (list(v) if isinstance(v, tuple) else v) for k_, v in asdict(scene).items()},
        "blow_start_s": [float(s) for s in sched.blow_start_s],
        "blow_duration_s": [float(s) for s in sched.blow_duration_s],
        "repeat_from_s": float(sched.repeat_from_s),
        "start_s": float(sched.start_s),
    }
    return Trial(signals={s.name: s for s in sigs}, role=names.ROLE_SIMULATED, robot=robot.name, notes=notes, meta=meta)


def _self_collision_events(
    hits: list[tuple[int, int, float]], dt: float, step_s: float
) -> list[tuple[float, float, int, float]]:
    """(start [s], duration [s], pair, deepest penetration [m]) of each run of contact steps of a pair
    (gaps shorter than ``IMPACT_MERGE_S`` joined)."""
    out = []
    by_pair: dict[int, list[tuple[int, float]]] = {}
    for i, p, hit_depth in hits:
        by_pair.setdefault(p, []).append((i, hit_depth))
    gap = max(1, int(round(IMPACT_MERGE_S / dt)))  # contacts are sampled every control step (5 ms)
    for p, rows in by_pair.items():
        steps = np.array([r[0] for r in rows])
        depth = np.array([r[1] for r in rows])
        cut = np.flatnonzero(np.diff(steps) > gap) + 1
        for a, b in zip(np.r_[0, cut], np.r_[cut, steps.size], strict=True):
            out.append((steps[a] * dt, (steps[b - 1] - steps[a]) * dt + step_s, p, float(depth[a:b].max())))
    return sorted(out)


def _saturation_events(tau: np.ndarray, limit: np.ndarray, period: float) -> list[tuple[float, float, int]]:
    """(start [s], duration [s], joint) of each run of recorded samples where a joint's servo torque is at
    its effort limit."""
    out = []
    ok = np.isfinite(limit) & (limit > 0)
    at = np.abs(tau) >= np.where(ok, limit * (1.0 - 1e-6), np.inf)
    for j in np.flatnonzero(at.any(axis=0)):
        e = np.diff(np.concatenate([[False], at[:, j], [False]]).astype(np.int8))
        for a, b in zip(np.flatnonzero(e == 1), np.flatnonzero(e == -1), strict=True):
            out.append((a * period, (b - a) * period, int(j)))
    return sorted(out)


def _zmp(robot: RobotModel, q: np.ndarray, base: np.ndarray, feet: dict[str, np.ndarray]) -> np.ndarray:
    """ZMP (n, 3) on the floor z = 0 from the foot sensors' wrenches [m, world]."""

    return np.asarray(zmp_from_wrenches(robot, q, base, feet), dtype=np.float64)


def _check_zmp(
    robot: RobotModel,
    q: np.ndarray,
    base: np.ndarray,
    zmp: np.ndarray,
    feet: dict[str, np.ndarray],
    t_ns: np.ndarray,
    options: SimulationOptions,
    sched: Schedule,
) -> None:
    """SimulationError when the ZMP stays on the polygon's edge (margin < ``zmp_edge_m``) or outside it
    longer than ``zmp_outside_s``."""

    margin = np.asarray(zmp_margin(zmp[:, :2], support_polygon(robot, q, base, feet)), dtype=np.float64)
    outside = margin < options.zmp_edge_m
    if not outside.any():
        return
    edges = np.diff(np.concatenate([[False], outside, [False]]).astype(np.int8))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    longest = int(np.argmax(ends - starts))
    dur = (ends[longest] - starts[longest]) / options.rate_hz
    if dur >= options.zmp_outside_s:
        t = t_ns[starts[longest]] / names.NS_PER_S
        raise SimulationError(
            _fall_message(
                t,
                sched,
                f"the ZMP stayed on the edge of the support polygon (less than {options.zmp_edge_m * 1e3:g} mm "
                f"inside, or outside) for {dur:.3f} s (more than {options.zmp_outside_s:g} s): the feet were "
                f"tipping (smallest margin {margin[starts[longest] : ends[longest]].min() * 1e3:.1f} mm)",
            )
        )
