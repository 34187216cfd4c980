"""Run a designed motion in MuJoCo, closed loop, and record what the robot's sensors would log.

The designed joint trajectory (``q_ref``, or ``q`` of a designed Trial, any rate) is played N times
("blows"): interpolated linearly onto the 1 kHz physics clock and fed to the joint servos with its
finite-difference velocity as the D-term reference. The first blow plays the motion from ``start_s``;
the next ones replay it from ``repeat_from_s`` (by default the motion's ``impact_start`` event when the
motion ends in that posture, as a task's swing-back to the raised hammer does), after a rest-to-rest
transition (quintic, ``return_s``) from the motion's last posture. The recorded Trial has the role
``simulated`` and the canonical signals a real experiment log has, at ``rate_hz``:

- ``q``, ``dq``, ``tau`` (servo torques), ``q_ref`` (the reference at the sample times);
- ``wrench/<sensor>`` for each F/T sensor and ``imu/<sensor>/acc|gyro``: the mean over the sample
  period of the physics-rate values (a box anti-aliasing filter, so an impact's impulse survives the
  200 Hz sampling), plus Gaussian sensor noise drawn from ``seed``;
- ``base`` (the floating base in the world), ``zmp`` (from the foot F/T sensors);
- ``nail_depth`` (how far the nail has been driven [m]) and ``events``: ``blow`` (start of each
  repetition, duration = the motion's, value = blow index), ``impact`` (each contact of the hammer head,
  found on the physics clock: start, duration, value = peak normal force [N]) and, when the motion
  carries events, its ``impact`` events shifted to each blow as ``designed_impact``.

The run is deterministic: the same inputs and seed give the same Trial, bit for bit.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from impactlog import names
from impactlog.errors import SimulationError
from impactlog.simulate.model import SimModel, build_model
from impactlog.simulate.scene import NailScene
from impactlog.store import Signal, Trial

if TYPE_CHECKING:
    from impactlog.robot import RobotModel

NAIL_DEPTH = "nail_depth"
EVENT_CODES = ("blow", "impact", "designed_impact")
PREROLL_S = 0.2  # unrecorded settling of the feet on the floor before t = 0 [s]
CONTACT_THRESHOLD_N = 1.0  # hammer-head normal force above which it touches something [N]
IMPACT_MERGE_S = 0.02  # contacts closer than this to the previous one are its rebounds [s]
ACC_SENSORS = frozenset({"gsensor", "accelerometer"})
GYRO_SENSORS = frozenset({"gyrometer", "gyro"})
ACC_COLUMNS = ("ax", "ay", "az")  # as the parsers name them (hrpsys TimedAcceleration3D)
GYRO_COLUMNS = ("wx", "wy", "wz")  # hrpsys TimedAngularVelocity3D


@dataclass(frozen=True)
class SimulationOptions:
    """How to run a motion.

    Args:
        blows: number of repetitions of the motion.
        rate_hz: recording rate [Hz] (hrpsys: 200); the physics step must divide its period.
        timestep_s: physics step [s].
        seed: seed of the sensor noise.
        noise: add sensor noise (F/T 0.5 N / 0.02 N m, accelerometer 0.02 m/s^2, gyro 0.002 rad/s, 1 sigma).
        settle_s: time standing in the motion's first posture before the first blow [s].
        return_s: time of the transition between two blows, from the motion's last posture to the one
            the next blow starts from (a hold when they are the same) [s].
        start_s: motion time [s] the first blow starts from (e.g. the ``impact_start`` event: start in
            the raised posture and skip the approach); the robot starts at rest in that posture.
        repeat_from_s: motion time [s] from which the blows after the first replay the motion; None:
            from the ``impact_start`` event when the motion ends in the posture it has there (a task's
            swing-back to the raised posture), else from the start.
        tail_s: time recorded after the last blow [s].
        fall_drop_m: the robot has fallen when the base drops this far below the designed base [m]
            (the start pose when the motion has no ``base``).
        fall_tilt_deg: ... or when the base tilts this far from the designed base [deg].
        zmp_outside_s: ... or when the ZMP stays on the edge of the support polygon (within ``zmp_edge_m``,
            or outside) this long [s]: the feet are tipping. (A ZMP measured by the foot sensors cannot
            leave the polygon of the contacts; a tipping foot holds it on the edge.)
        zmp_edge_m: width of that edge band [m].
        progress: show a tqdm progress bar.
    """

    blows: int = 1
    rate_hz: float = 200.0
    timestep_s: float = 0.001
    seed: int = 0
    noise: bool = True
    settle_s: float = 0.5
    return_s: float = 1.0
    tail_s: float = 0.5
    start_s: float = 0.0
    repeat_from_s: float | None = None
    fall_drop_m: float = 0.15
    fall_tilt_deg: float = 30.0
    zmp_outside_s: float = 0.25
    zmp_edge_m: float = 0.005
    progress: bool = False

    def __post_init__(self) -> None:
        if int(self.blows) < 1:
            raise SimulationError(f"blows must be >= 1, found {self.blows}")
        for name in ("rate_hz", "timestep_s", "fall_drop_m", "fall_tilt_deg", "zmp_outside_s"):
            v = float(getattr(self, name))
            if not np.isfinite(v) or v <= 0:
                raise SimulationError(f"{name} must be > 0, found {getattr(self, name)!r}")
        for name in ("settle_s", "return_s", "tail_s", "zmp_edge_m"):
            v = float(getattr(self, name))
            if not np.isfinite(v) or v < 0:
                raise SimulationError(f"{name} must be >= 0, found {getattr(self, name)!r}")
        k = 1.0 / (self.rate_hz * self.timestep_s)
        if abs(k - round(k)) > 1e-9 or round(k) < 1:
            raise SimulationError(
                f"the recording period 1/{self.rate_hz:g} Hz must be a whole number of physics steps of "
                f"{self.timestep_s:g} s; found {k:g} steps (choose e.g. --rate 200, 250, 500 or 1000)"
            )

    @property
    def steps_per_sample(self) -> int:
        """Physics steps per recorded sample."""
        return int(round(1.0 / (self.rate_hz * self.timestep_s)))


NOISE = {"force": 0.5, "torque": 0.02, "acc": 0.02, "gyro": 0.002}


@dataclass(frozen=True)
class Schedule:
    """The reference on the physics clock.

    Args:
        q_ref: (n, nj) joint references [rad] at t = i * dt, i = 0..n-1.
        dq_ref: (n, nj) their velocities [rad/s].
        base_ref: (n, 4) designed base height [m] and base z axis (world), for the fall check.
        blow_start_s: (blows,) start time of each repetition [s].
        blow_duration_s: (blows,) duration of each repetition [s].
        designed_impacts_s: (k,) designed impact times over the whole run [s].
        repeat_from_s: motion time the blows after the first replay from [s].
        start_s: motion time the first blow starts from [s].
    """

    q_ref: np.ndarray
    dq_ref: np.ndarray
    base_ref: np.ndarray
    blow_start_s: np.ndarray
    blow_duration_s: np.ndarray
    designed_impacts_s: np.ndarray
    repeat_from_s: float
    start_s: float = 0.0


def _smoothstep(n: int) -> np.ndarray:
    """Quintic rest-to-rest ramp 0 -> 1 over n samples (zero velocity and acceleration at both ends)."""
    if n <= 1:
        return np.ones(n)
    s = np.linspace(0.0, 1.0, n)
    return s**3 * (10.0 - 15.0 * s + 6.0 * s**2)


def motion_reference(robot: RobotModel, motion: Trial) -> Signal:
    """The designed joint reference of ``motion`` in the robot's joint order (``q_ref``, else ``q``);
    joints the motion does not drive hold the half-sitting angle."""
    sig = motion.get(names.Q_REF) or motion.get(names.Q)
    if sig is None:
        raise SimulationError(
            f"the motion has no joint trajectory: expected a signal 'q_ref' or 'q'; it has: "
            f"{', '.join(motion.signals) or '(none)'}"
        )
    if sig.rows < 2:
        raise SimulationError(f"the motion's '{sig.name}' has {sig.rows} sample(s); at least 2 are needed")
    known = set(robot.joint_names)
    unknown = [c for c in sig.columns if c not in known]
    if unknown:
        raise SimulationError(
            f"the motion's '{sig.name}' has joints the robot '{robot.name}' does not have: {', '.join(unknown)}; "
            f"the robot has: {', '.join(robot.joint_names)}"
        )
    if not np.all(np.isfinite(sig.values)):
        bad = int(np.flatnonzero(~np.all(np.isfinite(sig.values), axis=1))[0])
        raise SimulationError(f"the motion's '{sig.name}' has a non-finite value at t = {sig.t_s[bad]:.3f} s")
    full = np.tile(robot.half_sitting(), (sig.rows, 1))
    full[:, robot.joint_index(sig.columns)] = sig.values
    return Signal.canonical(names.Q_REF, sig.t_ns - sig.t_ns[0], full, robot.joint_names)


def _zaxis(quat_xyzw: np.ndarray) -> np.ndarray:
    """World z axes (n, 3) of orientations given as quaternions (n, 4) x y z w."""
    x, y, z, w = quat_xyzw.T
    return np.column_stack([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])


def _base_reference(robot: RobotModel, motion: Trial, t_ns: np.ndarray, q0: np.ndarray) -> np.ndarray:
    """(n, 4) designed base height and z axis (z, ax, ay, az) at motion times ``t_ns``: from the motion's
    ``base`` when it has one (held before its first and after its last sample), else the start pose."""
    base = motion.get(names.BASE)
    if base is None or base.rows == 0:
        b0 = _initial_base(robot, motion, q0)
        return np.tile(np.concatenate([[b0[2]], _zaxis(b0[None, 3:7])[0]]), (t_ns.shape[0], 1))
    rel = base.shifted(-_motion_t0(motion))
    tq = np.clip(t_ns, rel.t_ns[0], rel.t_ns[-1])
    v = rel.resample(tq, method="linear").values if rel.rows > 1 else np.tile(rel.values[0], (t_ns.shape[0], 1))
    return np.column_stack([v[:, 2], _zaxis(v[:, 3:7])])


def _event_times(motion: Trial, code: str) -> np.ndarray:
    """Times [s] from the motion's start of its events ``code`` (empty if none)."""
    ev = motion.get(names.EVENTS)
    if ev is None or code not in list(ev.attrs.get("codes", [])):
        return np.zeros(0)
    k = float(list(ev.attrs["codes"]).index(code))
    return (ev.t_ns[ev.column("code") == k] - _motion_t0(motion)) / names.NS_PER_S


def build_schedule(robot: RobotModel, motion: Trial, options: SimulationOptions) -> Schedule:
    """The whole run's reference on the physics clock: settle, the motion, then for every further blow a
    transition (``return_s``) and the motion again from ``repeat_from_s``, then the tail."""
    ref = motion_reference(robot, motion)
    dt = options.timestep_s
    dt_ns = int(round(dt * names.NS_PER_S))
    n_motion = int(ref.t_ns[-1] // dt_ns) + 1
    t_motion = np.arange(n_motion, dtype=np.int64) * dt_ns
    q_motion = ref.resample(t_motion, method="linear").values
    nj = q_motion.shape[1]
    x_motion = np.hstack([q_motion, _base_reference(robot, motion, t_motion, q_motion[0])])
    rep = _repeat_from(motion, ref, options)
    i_rep = min(int(round(rep / dt)), n_motion - 1)
    repeat = x_motion[i_rep:]
    if not 0.0 <= options.start_s <= ref.t_s[-1]:
        raise SimulationError(f"start_s = {options.start_s:g} s is outside the motion (0 to {ref.t_s[-1]:g} s)")
    i_start = min(int(round(options.start_s / dt)), n_motion - 1)
    first = x_motion[i_start:]
    n_return = int(round(options.return_s / dt))
    # the transition's last sample is the repeated segment's first: blocks join without a duplicate
    back = x_motion[-1] + _smoothstep(n_return + 1)[1:, None] * (repeat[0] - x_motion[-1])
    parts = [np.tile(first[0], (int(round(options.settle_s / dt)), 1))]
    starts, durations, offsets = [], [], []
    for k in range(options.blows):
        n_before = sum(p.shape[0] for p in parts)
        if k == 0:
            starts.append(n_before * dt)
            parts.append(first)
        else:
            parts.append(back)
            starts.append((n_before + n_return - 1) * dt)
            parts.append(repeat[1:])
        durations.append(((first if k == 0 else repeat).shape[0] - 1) * dt)
        offsets.append((i_start if k == 0 else i_rep) * dt)
    parts.append(np.tile(x_motion[-1], (int(round(options.tail_s / dt)), 1)))
    x = np.concatenate(parts, axis=0)
    q_ref = x[:, :nj]
    t_imp = _event_times(motion, "impact")
    designed = [s + t - off for s, off in zip(starts, offsets, strict=True) for t in t_imp if t >= off]
    return Schedule(
        q_ref=q_ref,
        dq_ref=np.gradient(q_ref, dt, axis=0),
        base_ref=x[:, nj:],
        blow_start_s=np.array(starts),
        blow_duration_s=np.array(durations),
        designed_impacts_s=np.array(designed),
        repeat_from_s=i_rep * dt,
        start_s=i_start * dt,
    )


def _repeat_from(motion: Trial, ref: Signal, options: SimulationOptions) -> float:
    """Motion time [s] the blows after the first replay from: the option, else the motion's
    ``impact_start`` event when the motion ends in the posture it has there, else 0."""
    if options.repeat_from_s is not None:
        if options.repeat_from_s > ref.t_s[-1]:
            raise SimulationError(
                f"repeat_from_s = {options.repeat_from_s:g} s is after the motion's end ({ref.t_s[-1]:g} s)"
            )
        return float(options.repeat_from_s)
    starts = _event_times(motion, "impact_start")
    if starts.size:
        i = int(np.searchsorted(ref.t_s, starts[0]))
        if i < ref.rows and np.abs(ref.values[i] - ref.values[-1]).max() < 1e-3:
            return float(ref.t_s[i])
    return 0.0


def _motion_t0(motion: Trial) -> int:
    sig = motion.get(names.Q_REF) or motion.get(names.Q)
    assert sig is not None  # checked by motion_reference
    return int(sig.t_ns[0])


def _initial_base(robot: RobotModel, motion: Trial, q0: np.ndarray, start_s: float = 0.0) -> np.ndarray:
    """The designed base pose at motion time ``start_s`` (its first sample at or after it), else the one
    with the right sole flat on z = 0."""
    base = motion.get(names.BASE)
    if base is not None and base.rows:
        t = (base.t_ns - _motion_t0(motion)) / names.NS_PER_S
        i = min(int(np.searchsorted(t, start_s - 1e-9)), base.rows - 1)
        return base.values[i].copy()
    from impactlog.kinematics import base_from_feet

    return np.asarray(base_from_feet(robot, q0[None], foot="rsole"), dtype=np.float64).reshape(7)


def _tilt_cos(qpos_quat_wxyz: np.ndarray, zaxis_ref: np.ndarray) -> float:
    """cos of the angle between the base z axis of a MuJoCo orientation (w x y z) and ``zaxis_ref``."""
    w, x, y, z = qpos_quat_wxyz
    zax = np.array([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])
    return float(zax @ zaxis_ref / max(np.linalg.norm(zaxis_ref), 1e-12))


def simulate(
    robot: RobotModel,
    motion: Trial,
    *,
    scene: NailScene | None = None,
    options: SimulationOptions | None = None,
    sim: SimModel | None = None,
) -> Trial:
    """Simulate ``motion`` on ``robot`` in ``scene`` and return the recorded Trial (role ``simulated``).

    Args:
        robot: the RobotModel.
        motion: a designed Trial with ``q_ref`` or ``q`` (and optionally ``base`` at its start and
            ``events`` with ``impact``).
        scene: the nailing scene (default ``NailScene()``); ``scene.nail=False`` swings in the air.
        options: run options (blows, rate, seed...).
        sim: a model already built for this robot and scene (to reuse it across runs); its scene is the
            default ``scene``.

    Raises:
        SimulationError: bad motion, or the robot fell (the message says when and how).
    """
    options = SimulationOptions() if options is None else options
    if scene is None:
        scene = sim.scene if sim is not None and sim.scene is not None else NailScene()
    elif sim is not None and sim.scene is not None and sim.scene != scene:
        raise SimulationError("the model was built for another scene than the one given; pass one of them")
    sim = build_model(robot, scene, timestep_s=options.timestep_s) if sim is None else sim
    if abs(sim.timestep_s - options.timestep_s) > 1e-12:
        raise SimulationError(f"the model's step is {sim.timestep_s} s, the options ask for {options.timestep_s} s")
    sched = build_schedule(robot, motion, options)
    m = sim.model
    q0 = sched.q_ref[0]
    base0 = _initial_base(robot, motion, q0, sched.start_s)
    d = sim.make_data(q0, base0)
    ctrl = sim.ctrl_from_reference(sched.q_ref, sched.dq_ref)
    # pre-roll (not recorded): let the soles settle into the floor's soft contact
    d.ctrl[:] = ctrl[0]
    mujoco.mj_step(m, d, nstep=max(1, int(round(PREROLL_S / options.timestep_s))))
    d.time = 0.0
    k = options.steps_per_sample
    n_steps = (sched.q_ref.shape[0] - 1) // k * k
    n_rec = n_steps // k + 1
    nsd = m.nsensordata
    sens = np.empty((n_steps + 1, nsd))
    qpos = np.empty((n_rec, m.nq))
    qvel = np.empty((n_rec, m.nv))
    tau = np.empty((n_rec, m.nu))
    sens[0] = d.sensordata
    qpos[0], qvel[0], tau[0] = d.qpos, d.qvel, d.actuator_force
    b = sim.base_qpos
    bref = sched.base_ref
    cos_tilt = float(np.cos(np.radians(options.fall_tilt_deg)))
    bar = None
    if options.progress:
        from tqdm import tqdm

        bar = tqdm(
            total=round(n_steps * options.timestep_s, 3),
            unit="sim s",
            desc="simulate",
            bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} sim s [{elapsed}<{remaining}]",
        )
    step = mujoco.mj_step
    update_every = max(1, int(round(0.1 / (k * options.timestep_s))))
    try:
        i = 0
        for r in range(1, n_rec):
            for _ in range(k):
                d.ctrl[:] = ctrl[i]
                step(m, d)
                i += 1
                sens[i] = d.sensordata
            qpos[r], qvel[r], tau[r] = d.qpos, d.qvel, d.actuator_force
            cos_now = _tilt_cos(d.qpos[b + 3 : b + 7], bref[i, 1:])
            drop = bref[i, 0] - d.qpos[b + 2]
            if drop > options.fall_drop_m or cos_now < cos_tilt:
                tilt = np.degrees(np.arccos(np.clip(cos_now, -1.0, 1.0)))
                raise SimulationError(
                    _fall_message(
                        d.time,
                        sched,
                        f"the base is {drop:.3f} m below and {tilt:.0f} deg tilted from the designed base "
                        f"(limits {options.fall_drop_m:g} m, {options.fall_tilt_deg:g} deg)",
                    )
                )
            if not np.all(np.isfinite(d.qacc)):
                raise SimulationError(_fall_message(d.time, sched, "the physics diverged (non-finite accelerations)"))
            if bar is not None and r % update_every == 0:
                bar.update(round(update_every * k * options.timestep_s, 6))
    finally:
        if bar is not None:
            bar.close()
    return _record(robot, sim, scene, options, sched, sens, qpos, qvel, tau)


def _fall_message(t_s: float, sched: Schedule, what: str) -> str:
    blow = int(np.searchsorted(sched.blow_start_s, t_s, side="right"))
    where = "before the first blow" if blow == 0 else f"during blow {blow} of {sched.blow_start_s.size}"
    return f"the robot fell at t = {t_s:.3f} s ({where}): {what}"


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
    sens: np.ndarray,
    qpos: np.ndarray,
    qvel: np.ndarray,
    tau: np.ndarray,
) -> Trial:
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
        Signal.canonical(names.Q_REF, t_ns, sched.q_ref[: (n_rec - 1) * k + 1 : k], jn),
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
    # events on the physics clock
    ev: list[tuple[float, float, float, float]] = []  # t, code, duration, value
    for j, (s, dur) in enumerate(zip(sched.blow_start_s, sched.blow_duration_s, strict=True)):
        ev.append((float(s), 0.0, float(dur), float(j + 1)))
    if sim.hammer_touch_adr is not None:
        for s, dur, peak in _contact_events(sens[:, sim.hammer_touch_adr], dt):
            ev.append((s, 1.0, dur, peak))
    for s in sched.designed_impacts_s:
        ev.append((float(s), 2.0, 0.0, 0.0))
    ev.sort()
    ev_t = np.array([int(round(e[0] * names.NS_PER_S)) for e in ev], dtype=np.int64)
    # simultaneous events: nudge by 1 ns to keep the time strictly increasing
    for j in range(1, ev_t.size):
        if ev_t[j] <= ev_t[j - 1]:
            ev_t[j] = ev_t[j - 1] + 1
    ev_v = np.array([e[1:] for e in ev], dtype=np.float64).reshape(-1, 3)
    sigs.append(Signal.canonical(names.EVENTS, ev_t, ev_v, names.EVENT_COLUMNS, attrs={"codes": list(EVENT_CODES)}))
    notes = [
        f"simulated in MuJoCo {mujoco.__version__}: {options.blows} blow(s), physics step {dt * 1e3:g} ms, "
        f"recorded at {options.rate_hz:g} Hz (F/T and IMU averaged over each period)",
        "scene: " + ("nail in a balsa block" if scene.nail else "no nail (swing in the air)"),
    ]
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


def _zmp(robot: RobotModel, q: np.ndarray, base: np.ndarray, feet: dict[str, np.ndarray]) -> np.ndarray:
    """ZMP (n, 3) on the floor z = 0 from the foot sensors' wrenches [m, world]."""
    from impactlog.dynamics import zmp_from_wrenches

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
    from impactlog.dynamics import support_polygon, zmp_margin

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
