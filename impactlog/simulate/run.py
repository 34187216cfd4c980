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

import math
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from impactlog import names
from impactlog.errors import SimulationError
from impactlog.simulate.collision import pair_lookup
from impactlog.simulate.model import SimModel, build_model
from impactlog.simulate.scene import NailScene
from impactlog.simulate.stabilizer import CONTROL_RATE_HZ, Stabilizer, StabilizerGains
from impactlog.store import Signal, Trial

if TYPE_CHECKING:
    from impactlog.robot import RobotModel

NAIL_DEPTH = "nail_depth"
EVENT_CODES = ("blow", "impact", "designed_impact", "swing_back_start", "self_collision", "torque_saturation")
SWING_BACK_MODES = ("timed", "on_contact")
STABILIZER = "stabilizer"  # the stabilizer's state signal
ZMP_REF_CUTOFF_HZ = 10.0  # low-pass of the reference motion before its ZMP is differentiated
PREROLL_S = 0.2  # unrecorded settling of the feet on the floor before t = 0 [s]
CONTACT_THRESHOLD_N = 1.0  # hammer-head normal force above which it touches something [N]
IMPACT_MERGE_S = 0.02  # contacts closer than this to the previous one are its rebounds [s]
ACC_SENSORS = frozenset({"gsensor", "accelerometer"})
GYRO_SENSORS = frozenset({"gyrometer", "gyro"})
ACC_COLUMNS = ("ax", "ay", "az")  # as the parsers name them (hrpsys TimedAcceleration3D)
GYRO_COLUMNS = ("wx", "wy", "wz")  # hrpsys TimedAngularVelocity3D


@dataclass(frozen=True)
class Push:
    """An external wrench on a link (a push of the chest), constant over its duration.

    Args:
        t_s: start [s] on the run's clock (t = 0 at the start of the recording).
        duration_s: how long [s].
        force_n: force (world) at the link's centre of mass [N].
        torque_nm: torque (world) [N m].
        link: the link pushed.
    """

    t_s: float
    duration_s: float
    force_n: tuple[float, float, float]
    torque_nm: tuple[float, float, float] = (0.0, 0.0, 0.0)
    link: str = "CHEST_LINK1"

    @property
    def impulse_ns(self) -> float:
        """Magnitude of the linear impulse [N s]."""
        return float(np.linalg.norm(self.force_n) * self.duration_s)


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
        stabilizer: run the balance controller (``impactlog.simulate.stabilizer``) between the reference
            and the servos; False: the servos get the designed reference as it is.
        stabilizer_gains: its gains.
        swing_back: ``timed`` (the swing-back starts at the designed time, the original tool) or
            ``on_contact`` (when the wrist F/T sensor detects the contact; if it does not within
            ``max_extension_s`` after the designed impact, at the end of that window: a miss).
        contact_threshold_n: the detector fires when the force the hand side feels against the strike
            direction rises by more than this between two control steps (5 ms) [N].
        max_extension_s: how long the impact's constant-velocity phase may go on after the designed impact
            while waiting for the contact (``on_contact``) [s].
        follow_nail: each blow after the first aims at where the nail head is (the designed impact point
            moved by the depth driven so far, through the arm's Jacobian), as an operator re-aiming would.
        pushes: external wrenches (a push test).
        self_collision: ``contact`` (the links collide), ``report`` (their contacts are found and reported as
            events but do not act: to see where a motion passes through the robot) or ``off``; used when
            ``simulate`` builds the model (a given ``sim`` has its own).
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
    stabilizer: bool = True
    stabilizer_gains: StabilizerGains = StabilizerGains()
    swing_back: str = "timed"
    contact_threshold_n: float = 40.0
    max_extension_s: float = 0.1
    follow_nail: bool = True
    pushes: tuple[Push, ...] = ()
    self_collision: str = "contact"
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
        if self.self_collision not in ("contact", "report", "off"):
            raise SimulationError(f"self_collision must be one of contact, report, off, found {self.self_collision!r}")
        if self.swing_back not in SWING_BACK_MODES:
            raise SimulationError(f"swing_back must be one of {', '.join(SWING_BACK_MODES)}, found {self.swing_back!r}")
        for name in ("contact_threshold_n", "max_extension_s"):
            v = float(getattr(self, name))
            if not np.isfinite(v) or v < 0:
                raise SimulationError(f"{name} must be >= 0, found {getattr(self, name)!r}")
        kc = 1.0 / (CONTROL_RATE_HZ * self.timestep_s)
        if abs(kc - round(kc)) > 1e-9 or round(kc) < 1:
            raise SimulationError(
                f"the control period 1/{CONTROL_RATE_HZ:g} Hz must be a whole number of physics steps of "
                f"{self.timestep_s:g} s"
            )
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

    @property
    def steps_per_control(self) -> int:
        """Physics steps per control step (the stabilizer's and the contact detector's period)."""
        return int(round(1.0 / (CONTROL_RATE_HZ * self.timestep_s)))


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
        blow_start_idx, blow_end_idx: (blows,) physics steps where each repetition starts and ends.
        transition_idx: (blows,) physics step where the transition before each repetition starts (its
            start for the first).
        impact_idx: (blows,) physics step of each repetition's designed impact (-1: none).
        swing_back: (L, nj) the designed reference from the impact to the motion's final posture.
        impact_velocity: (nj,) the reference joint velocity just before the designed impact [rad/s].
        impact_cols: joints that move in the impact segment (the striking arm).
        extension_steps: steps the impact may be extended while waiting for the contact (on_contact).
    """

    q_ref: np.ndarray
    dq_ref: np.ndarray
    base_ref: np.ndarray
    blow_start_s: np.ndarray
    blow_duration_s: np.ndarray
    designed_impacts_s: np.ndarray
    repeat_from_s: float
    start_s: float = 0.0
    blow_start_idx: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    blow_end_idx: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    transition_idx: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    impact_idx: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    swing_back: np.ndarray | None = None
    impact_velocity: np.ndarray | None = None
    impact_cols: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    extension_steps: int = 0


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
    start_idx = np.array([int(round(s_ / dt)) for s_ in starts], dtype=np.int64)
    end_idx = start_idx + np.array([int(round(d_ / dt)) for d_ in durations], dtype=np.int64)
    trans_idx = np.array([start_idx[0]] + [int(e) + 1 for e in end_idx[:-1]], dtype=np.int64)
    impact_idx = np.full(options.blows, -1, dtype=np.int64)
    sb = v_imp = None
    cols = np.zeros(0, dtype=np.int64)
    n_ext = 0
    first_imp = t_imp[t_imp >= 0.0]
    if first_imp.size:
        i_m = min(int(round(first_imp[0] / dt)), n_motion - 1)
        for k, (s0, off) in enumerate(zip(start_idx, offsets, strict=True)):
            if first_imp[0] >= off - 1e-9:
                impact_idx[k] = s0 + int(round((first_imp[0] - off) / dt))
        settled = np.flatnonzero(np.abs(q_motion[i_m:] - q_motion[-1]).max(axis=1) < 1e-6)
        i_final = i_m + int(settled[0]) if settled.size else n_motion - 1
        sb = q_motion[i_m : i_final + 1].copy()
        v_imp = (q_motion[i_m] - q_motion[max(i_m - 1, 0)]) / dt
        starts_imp = _event_times(motion, "impact_start")
        i_is = int(round(starts_imp[0] / dt)) if starts_imp.size and starts_imp[0] < first_imp[0] else max(i_m - 500, 0)
        cols = np.flatnonzero(np.abs(q_motion[i_m] - q_motion[i_is]) > 1e-3)
        if options.swing_back == "on_contact":
            hold = int(min(end_idx[k] - i - (sb.shape[0] - 1) for k, i in enumerate(impact_idx) if i >= 0))
            n_ext = max(0, min(int(round(options.max_extension_s / dt)), hold))
            for k, i in enumerate(impact_idx):
                if i < 0:
                    continue
                j = np.arange(1, n_ext + 1)
                q_ref[i + 1 : i + n_ext + 1] = q_ref[i]
                q_ref[i + 1 : i + n_ext + 1, cols] = q_ref[i, cols] + v_imp[cols] * (j[:, None] * dt)
                write_swing_back(q_ref, sb, cols, int(i) + n_ext, q_ref[i + n_ext].copy(), int(end_idx[k]))
    return Schedule(
        q_ref=q_ref,
        dq_ref=np.gradient(q_ref, dt, axis=0),
        base_ref=x[:, nj:],
        blow_start_s=np.array(starts),
        blow_duration_s=np.array(durations),
        designed_impacts_s=np.array(designed),
        repeat_from_s=i_rep * dt,
        start_s=i_start * dt,
        blow_start_idx=start_idx,
        blow_end_idx=end_idx,
        transition_idx=trans_idx,
        impact_idx=impact_idx,
        swing_back=sb,
        impact_velocity=v_imp,
        impact_cols=cols,
        extension_steps=n_ext,
    )


def write_swing_back(
    q_ref: np.ndarray, sb: np.ndarray, cols: np.ndarray, i0: int, q_start: np.ndarray, end: int
) -> None:
    """Write the designed swing-back ``sb`` into ``q_ref`` from step ``i0`` on, starting from ``q_start``
    on the striking joints ``cols`` (blended into the designed segment by a quintic ramp over it), then
    hold the final posture up to step ``end`` (inclusive)."""
    n = min(sb.shape[0], q_ref.shape[0] - i0)
    if n <= 0:
        return
    seg = sb[:n].copy()
    fade = 1.0 - _smoothstep(sb.shape[0])[:n, None]
    seg[:, cols] += (q_start[cols] - sb[0, cols]) * fade
    q_ref[i0 : i0 + n] = seg
    if i0 + n <= end:
        q_ref[i0 + n : end + 1] = sb[-1]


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
    w, x, y, z = qpos_quat_wxyz.tolist()
    rx, ry, rz = zaxis_ref.tolist()
    dot = 2 * (x * z + w * y) * rx + 2 * (y * z - w * x) * ry + (1 - 2 * (x * x + y * y)) * rz
    return dot / max(math.sqrt(rx * rx + ry * ry + rz * rz), 1e-12)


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
    if sim is None:
        sim = build_model(robot, scene, timestep_s=options.timestep_s, self_collision=options.self_collision)
    if abs(sim.timestep_s - options.timestep_s) > 1e-12:
        raise SimulationError(f"the model's step is {sim.timestep_s} s, the options ask for {options.timestep_s} s")
    sched = build_schedule(robot, motion, options)
    run = _Run(robot, sim, scene, motion, options, sched)
    run.step_all()
    run.check_recorded()
    return _record(robot, sim, scene, options, sched, run)


class _Run:
    """The stepping loop and what it records (see ``simulate``)."""

    def __init__(
        self,
        robot: RobotModel,
        sim: SimModel,
        scene: NailScene,
        motion: Trial,
        options: SimulationOptions,
        sched: Schedule,
    ) -> None:
        self.robot, self.sim, self.scene, self.options, self.sched = robot, sim, scene, options, sched
        m = sim.model
        dt = options.timestep_s
        q0 = sched.q_ref[0]
        self.base0 = _initial_base(robot, motion, q0, sched.start_s)
        self.d = sim.make_data(q0, self.base0)
        g = sim.gains
        self.ratio = np.divide(g.kd, g.kp, out=np.zeros_like(g.kd), where=g.kp > 0)
        n = sched.q_ref.shape[0]
        self.shift = np.zeros_like(sched.q_ref)  # re-aiming at the driven nail (follow_nail)
        self.kc = options.steps_per_control
        self.k = options.steps_per_sample
        self.n_steps = (n - 1) // self.k * self.k
        n_ticks = self.n_steps // self.kc + 1
        # the reference on the control clock, for the stabilizer (world as the run's)
        ticks = np.arange(n_ticks) * self.kc
        q_c = sched.q_ref[ticks]
        self.base_c = _world_bases(robot, q_c, self.base0, q0)
        self.zmp_ref = _zmp_reference(robot, motion, sched, q_c, self.base_c, ticks * dt, options)
        self.st = None
        feet_sensed = any(s.sensor in sim.force_sensors for s in robot.soles.values() if s.sensor is not None)
        self.st_note = "on (TPCC + body posture + ankle damping control, 200 Hz)" if options.stabilizer else "off"
        if options.stabilizer and not feet_sensed:
            self.st_note = "off: the robot has no foot F/T sensors for it"
        if options.stabilizer and feet_sensed:
            self.st = Stabilizer(sim, q_c, self.base_c, self.zmp_ref, options.stabilizer_gains, self.kc * dt)
            self.st_state = np.zeros((n_ticks, self.st.state().shape[0]))
        self.st_offset = np.zeros(m.nu)
        self.zmp_act = np.zeros((n_ticks, 2))
        self.tick_zmp_ok = False
        self.events: list[tuple[float, str, float, float]] = []  # t, code, duration, value
        self.lookup = pair_lookup(m, sim.self_pairs) if sim.self_pairs and sim.self_collision == "contact" else None
        self.self_hits: list[tuple[int, int, float]] = []  # step, pair, penetration [m]
        self.nail_dof = sim.nail_dof
        self.hand = next((s for s in ("rhsensor",) if s in sim.force_sensors), None)
        self.strike = np.array([1.0, 0.0, 0.0])
        self.fired = np.zeros(sched.blow_start_s.size, dtype=bool)
        self.prev_push = None
        self.push_body = [int(m.body(p.link).id) for p in options.pushes]
        self.prev_force: float | None = None
        if self.nail_dof is not None:
            m.dof_frictionloss[self.nail_dof] = scene.resistance_at(0.0)

    # --- per control step ------------------------------------------------------------------------
    def control(self, i: int) -> None:
        """Control step at physics step ``i``: nail resistance, pushes, stabilizer, contact detector."""
        d, m, o, sched = self.d, self.sim.model, self.options, self.sched
        c = i // self.kc
        if self.nail_dof is not None and self.sim.nail_depth_adr is not None:
            m.dof_frictionloss[self.nail_dof] = self.scene.resistance_at(float(d.sensordata[self.sim.nail_depth_adr]))
        if self.st is not None:
            off = self.st.update(d, c)
            self.st_offset[self.sim.actuator] = off
            self.st_state[c] = self.st.state()
            self.zmp_act[c] = self.st.zmp
        # follow the nail: at the start of each transition to the next blow, re-aim by the depth so far
        if o.follow_nail and self.sim.nail_depth_adr is not None and sched.impact_cols.size:
            tr = sched.transition_idx[1:]
            for k in np.flatnonzero((tr >= i) & (tr < i + self.kc)) + 1:
                self._reaim(int(k), float(d.sensordata[self.sim.nail_depth_adr]))
        if o.swing_back == "on_contact" and self.hand is not None and sched.swing_back is not None:
            self._detect(i, self.hand, sched.swing_back)

    def _reaim(self, k: int, depth: float) -> None:
        from impactlog.kinematics import frame_jacobian

        sched, robot = self.sched, self.robot
        i_imp = int(sched.impact_idx[k])
        tool = robot.tools.get("hammer")
        if i_imp < 0 or tool is None:
            return
        q_imp = sched.q_ref[i_imp][None]
        base = _world_bases(robot, q_imp, self.base0, sched.q_ref[0])
        cols = sched.impact_cols
        jac = frame_jacobian(robot, tool.frame, q_imp, base)[0][:, 6 + cols]
        target = np.zeros(6)
        target[:3] = self.strike * depth
        dq = np.linalg.lstsq(jac, target, rcond=None)[0]
        i0, i1 = int(sched.transition_idx[k]), int(sched.blow_start_idx[k])
        new = self.shift[i0].copy()
        new[cols] = dq
        ramp = _smoothstep(i1 - i0 + 1)[:, None]
        self.shift[i0 : i1 + 1] = self.shift[i0] + ramp * (new - self.shift[i0])
        self.shift[i1 + 1 :] = new

    def _detect(self, i: int, hand: str, swing_back: np.ndarray) -> None:
        """The wrist F/T contact detector (``on_contact``): armed from the blow's start to the end of its
        impact extension; fires the swing-back at this control step when the force against the strike
        rose by more than the threshold since the previous control step."""
        sched, d = self.sched, self.d
        k = int(np.searchsorted(sched.blow_start_idx, i, side="right")) - 1
        if k < 0 or self.fired[k] or sched.impact_idx[k] < 0:
            self.prev_force = None
            return
        i_imp = int(sched.impact_idx[k])
        i_last = i_imp + sched.extension_steps
        if i > i_last:
            self.fired[k] = True
            self.events.append((i_last * self.options.timestep_s, "swing_back_start", 0.0, 2.0))
            self.prev_force = None
            return
        fa, _ = self.sim.force_sensors[hand]
        rot = d.site_xmat[self.sim.model.site(f"site_{hand}").id].reshape(3, 3)
        f_robot = -rot @ d.sensordata[fa : fa + 3]
        push = float(-f_robot @ self.strike)  # the nail pushing the hand side back
        prev, self.prev_force = self.prev_force, push
        if prev is None or push - prev <= self.options.contact_threshold_n:
            return
        self.fired[k] = True
        q_meas = d.qpos[self.sim.joint_qpos] - self.shift[i]
        write_swing_back(sched.q_ref, swing_back, sched.impact_cols, i, q_meas, int(sched.blow_end_idx[k]))
        lo = max(i - 2, 0)
        hi = min(int(sched.blow_end_idx[k]) + 2, sched.q_ref.shape[0])
        sched.dq_ref[lo:hi] = np.gradient(sched.q_ref[lo:hi], self.options.timestep_s, axis=0)
        self.events.append((i * self.options.timestep_s, "swing_back_start", 0.0, 1.0))

    def check_recorded(self) -> None:
        """``report`` mode: check every recorded sample's posture against the self-collision pairs with the
        kinematic copy of the model (``SimModel.checker``)."""
        chk = self.sim.checker
        if chk is None or not chk.self_pairs:
            return
        m = chk.model
        d = mujoco.MjData(m)
        lookup = pair_lookup(m, chk.self_pairs)
        src = self.sim
        for r in range(self.qpos.shape[0]):
            d.qpos[chk.base_qpos : chk.base_qpos + 7] = self.qpos[r, src.base_qpos : src.base_qpos + 7]
            d.qpos[chk.joint_qpos] = self.qpos[r, src.joint_qpos]
            mujoco.mj_kinematics(m, d)
            mujoco.mj_collision(m, d)
            if not d.ncon:
                continue
            g = d.contact.geom
            pk = lookup[g[:, 0], g[:, 1]]
            dist = d.contact.dist
            for c in np.flatnonzero((pk >= 0) & (dist < 0)):
                self.self_hits.append((r * self.k, int(pk[c]), float(-dist[c])))

    def _self_contacts(self, i: int, lookup: np.ndarray) -> None:
        """Record the self-collision contacts at step ``i`` (checked every control step, 5 ms); ``lookup``:
        the pair index of each geom pair (``pair_lookup``)."""
        d = self.d
        if not d.ncon:
            return
        g = d.contact.geom
        pk = lookup[g[:, 0], g[:, 1]]
        if pk.max() >= 0:
            dist = d.contact.dist
            for c in np.flatnonzero(pk >= 0):
                self.self_hits.append((i, int(pk[c]), float(-dist[c])))

    def _push_wrench(self, i: int) -> None:
        d, dt = self.d, self.options.timestep_s
        d.xfrc_applied[:] = 0.0
        t = i * dt
        for p, body in zip(self.options.pushes, self.push_body, strict=True):
            if p.t_s <= t < p.t_s + p.duration_s:
                d.xfrc_applied[body, :3] += p.force_n
                d.xfrc_applied[body, 3:] += p.torque_nm

    # --- the loop ----------------------------------------------------------------------------------
    def step_all(self) -> None:
        m, d, o, sched, sim = self.sim.model, self.d, self.options, self.sched, self.sim
        dt = o.timestep_s
        act = sim.actuator
        # pre-roll (not recorded): let the soles settle into the floor's soft contact
        d.ctrl[act] = sched.q_ref[0] + self.ratio * sched.dq_ref[0]
        mujoco.mj_step(m, d, nstep=max(1, int(round(PREROLL_S / dt))))
        d.time = 0.0
        k, kc = self.k, self.kc
        n_steps = self.n_steps
        n_rec = n_steps // k + 1
        self.sens = sens = np.empty((n_steps + 1, m.nsensordata))
        self.qpos = np.empty((n_rec, m.nq))
        self.qvel = np.empty((n_rec, m.nv))
        self.tau = np.empty((n_rec, m.nu))
        sens[0] = d.sensordata
        self.qpos[0], self.qvel[0], self.tau[0] = d.qpos, d.qvel, d.actuator_force
        b = sim.base_qpos
        bref = sched.base_ref
        cos_tilt = float(np.cos(np.radians(o.fall_tilt_deg)))
        bar = None
        if o.progress:
            from tqdm import tqdm

            bar = tqdm(
                total=round(n_steps * dt, 3),
                unit="sim s",
                desc="simulate",
                bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} sim s [{elapsed}<{remaining}]",
            )
        step = mujoco.mj_step
        lookup = self.lookup
        pushes = bool(o.pushes)
        update_every = max(1, int(round(0.1 / (k * dt))))
        ctrl = np.empty((kc, m.nu))
        q_ref, dq_ref, shift = sched.q_ref, sched.dq_ref, self.shift
        # MuJoCo's arrays as numpy views, taken once (each attribute access builds a new view)
        d_ctrl, d_sens, d_qpos, d_qvel, d_force = d.ctrl, d.sensordata, d.qpos, d.qvel, d.actuator_force
        qpos_rec, qvel_rec, tau_rec = self.qpos, self.qvel, self.tau
        try:
            i = 0
            r = 0
            while i < n_steps:
                self.control(i)
                if lookup is not None:
                    self._self_contacts(i, lookup)
                hi = min(i + kc, n_steps)
                nb = hi - i
                ctrl[:nb] = self.st_offset
                ctrl[:nb, act] += q_ref[i:hi] + shift[i:hi] + self.ratio * dq_ref[i:hi]
                for j in range(nb):
                    if pushes:
                        self._push_wrench(i)
                    d_ctrl[:] = ctrl[j]
                    step(m, d)
                    i += 1
                    sens[i] = d_sens
                    if i % k == 0:
                        r = i // k
                        qpos_rec[r], qvel_rec[r], tau_rec[r] = d_qpos, d_qvel, d_force
                        cos_now = _tilt_cos(d_qpos[b + 3 : b + 7], bref[i, 1:])
                        drop = bref[i, 0] - d_qpos[b + 2]
                        if drop > o.fall_drop_m or cos_now < cos_tilt:
                            tilt = np.degrees(np.arccos(np.clip(cos_now, -1.0, 1.0)))
                            raise SimulationError(
                                _fall_message(
                                    d.time,
                                    sched,
                                    f"the base is {drop:.3f} m below and {tilt:.0f} deg tilted from the designed "
                                    f"base (limits {o.fall_drop_m:g} m, {o.fall_tilt_deg:g} deg)",
                                )
                            )
                        if not np.all(np.isfinite(d.qacc)):
                            raise SimulationError(
                                _fall_message(d.time, sched, "the physics diverged (non-finite accelerations)")
                            )
                        if bar is not None and r % update_every == 0:
                            bar.update(round(update_every * k * dt, 6))
        finally:
            if bar is not None:
                bar.close()


def _world_bases(robot: RobotModel, q: np.ndarray, base0: np.ndarray, q0: np.ndarray) -> np.ndarray:
    """Base poses (n, 7) for joint references ``q`` with the right sole fixed where ``base0`` (the start
    pose, with ``q0``) puts it: the feet-flat base moved by the start's offset."""
    from impactlog.kinematics import base_from_feet

    flat = np.asarray(base_from_feet(robot, q, foot=next(iter(robot.soles))), dtype=np.float64)
    flat0 = np.asarray(base_from_feet(robot, q0[None], foot=next(iter(robot.soles))), dtype=np.float64)[0]
    flat[:, :3] += base0[:3] - flat0[:3]
    return flat


def _zmp_reference(
    robot: RobotModel,
    motion: Trial,
    sched: Schedule,
    q: np.ndarray,
    base: np.ndarray,
    t_s: np.ndarray,
    options: SimulationOptions,
) -> np.ndarray:
    """(n, 2) reference ZMP on the control clock: the multibody ZMP of the reference motion as scheduled
    (the designer's ``zmp_ref`` is the same quantity for the designed motion; computing it from the
    schedule follows the repetitions, transitions and the swing-back as run)."""
    from impactlog.dynamics import zmp_multibody

    if q.shape[0] < 3:
        return np.tile(base[0, :2], (q.shape[0], 1))
    # low-passed (10 Hz) before differentiation: a rest-start swing-back jumps the reference velocity
    z = np.asarray(zmp_multibody(robot, t_s, q, base, cutoff_hz=ZMP_REF_CUTOFF_HZ), dtype=np.float64)[:, :2]
    return z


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
