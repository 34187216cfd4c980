"""The reference a run plays, on the physics clock: the designed motion resampled, repeated for every blow
with the transitions between them (``build_schedule``), the swing-back written from where the arm is
(``write_swing_back``), the designed base and the reference ZMP the stabilizer tracks, and the run's start pose.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from impactlog import names
from impactlog.dynamics import zmp_multibody
from impactlog.errors import SimulationError
from impactlog.kinematics import base_from_feet
from impactlog.store import Signal, Trial

if TYPE_CHECKING:
    from impactlog.robot import RobotModel
    from impactlog.simulate.options import SimulationOptions


ZMP_REF_CUTOFF_HZ = 10.0  # low-pass of the reference motion before its ZMP is differentiated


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
        warning: what the run warns about its input (in the trial's notes and any fall message), e.g.
            ``follow_through_warning``.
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
    warning: str = ""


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


def event_times(motion: Trial, code: str) -> np.ndarray:
    """Times [s] from the motion's start of its events ``code`` (empty if none), e.g. ``impact_start``."""
    ev = motion.get(names.EVENTS)
    if ev is None or code not in list(ev.attrs.get("codes", [])):
        return np.zeros(0)
    k = float(list(ev.attrs["codes"]).index(code))
    return (ev.t_ns[ev.column("code") == k] - _motion_t0(motion)) / names.NS_PER_S


def _follow_through_s(motion: Trial, t_impact_s: float) -> float:
    """How long after the designed impact the design's swing-back proper starts [s]: its
    ``meta["swing_back_start_s"]`` (after a follow-through, ``start_velocity = "follow_through"``), measured
    from its ``meta["impact_time_s"]`` when it states one, else from ``t_impact_s``; 0 without it."""
    meta = motion.meta or {}
    start = meta.get("swing_back_start_s")
    if start is None:
        return 0.0
    ref = meta.get("impact_time_s", t_impact_s)
    ft = float(start) - float(ref)
    if not np.isfinite(ft) or ft < -1e-9:
        raise SimulationError(
            f"the motion's meta swing_back_start_s = {float(start):g} s is before its impact ({float(ref):g} s)"
        )
    return max(ft, 0.0)


def follow_through_warning(motion: Trial, options: SimulationOptions, nail: bool) -> str:
    """The warning for a designed follow-through played with the timed swing-back onto a nail ("" if none).

    The follow-through (``start_velocity = "follow_through"``) decelerates the arm through where the nail is,
    as when it meets none; timed, the arm keeps pressing into the nail for that long."""
    t_imp = event_times(motion, "impact")
    t_imp = t_imp[t_imp >= 0.0]
    if not nail or options.swing_back != "timed" or not t_imp.size:
        return ""
    ft = _follow_through_s(motion, float(t_imp[0]))
    if ft <= 0.0:
        return ""
    return (
        f'the design\'s {ft:.3f} s follow-through (start_velocity = "follow_through") is played into the nail by '
        "the timed swing-back: the arm keeps pressing the hammer on it; use --swing-back on-contact "
        '([swing_back] trigger = "on_contact") or start_velocity = "zero"'
    )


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
    t_imp = event_times(motion, "impact")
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
        # the swing-back proper: from the design's swing-back start (after a designed follow-through, which
        # decelerates the arm through where the nail is and must not be replayed once it has been hit)
        i_sb = min(i_m + int(round(_follow_through_s(motion, first_imp[0]) / dt)), n_motion - 1)
        settled = np.flatnonzero(np.abs(q_motion[i_sb:] - q_motion[-1]).max(axis=1) < 1e-6)
        i_final = i_sb + int(settled[0]) if settled.size else n_motion - 1
        sb = q_motion[i_sb : i_final + 1].copy()
        v_imp = (q_motion[i_m] - q_motion[max(i_m - 1, 0)]) / dt
        starts_imp = event_times(motion, "impact_start")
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
    starts = event_times(motion, "impact_start")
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

    return np.asarray(base_from_feet(robot, q0[None], foot="rsole"), dtype=np.float64).reshape(7)


def _world_bases(robot: RobotModel, q: np.ndarray, base0: np.ndarray, q0: np.ndarray) -> np.ndarray:
    """Base poses (n, 7) for joint references ``q`` with the right sole fixed where ``base0`` (the start
    pose, with ``q0``) puts it: the feet-flat base moved by the start's offset."""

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

    if q.shape[0] < 3:
        return np.tile(base[0, :2], (q.shape[0], 1))
    # low-passed (10 Hz) before differentiation: a rest-start swing-back jumps the reference velocity
    z = np.asarray(zmp_multibody(robot, t_s, q, base, cutoff_hz=ZMP_REF_CUTOFF_HZ), dtype=np.float64)[:, :2]
    return z


def _fall_message(t_s: float, sched: Schedule, what: str) -> str:
    blow = int(np.searchsorted(sched.blow_start_s, t_s, side="right"))
    where = "before the first blow" if blow == 0 else f"during blow {blow} of {sched.blow_start_s.size}"
    hint = f"; {sched.warning}" if sched.warning else ""
    return f"the robot fell at t = {t_s:.3f} s ({where}): {what}{hint}"
