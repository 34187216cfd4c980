"""The motion of one robot copy: joints in the robot's order, velocities, base pose, scene samples."""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from impactlog import kinematics, names
from impactlog.contacts import trial_base
from impactlog.errors import ModelError, ViewerError
from impactlog.robot.trial_samples import joints_on_clock
from impactlog.store import Trial
from impactlog.stream.context import StreamContext

if TYPE_CHECKING:
    from impactlog.robot import RobotModel


@dataclass(frozen=True)
class Motion:
    """The motion of one robot copy on its clock (``prepare_motion``), at full rate or on the scene samples."""

    label: str
    t_ns: np.ndarray
    q: np.ndarray  # (n, nj) in robot.joint_names order
    base: np.ndarray  # (n, 7)
    dq: np.ndarray | None
    present: tuple[bool, ...]  # per robot joint: was it in the trial?
    signal: str = names.Q  # the trial's joint signal it was made from

    def take(self, sel: slice | np.ndarray) -> Motion:
        """The samples ``sel`` (a numpy index, e.g. ``scene_samples``': exact samples, no resampling)."""
        if isinstance(sel, slice) and sel == slice(None):
            return self
        return replace(
            self, t_ns=self.t_ns[sel], q=self.q[sel], base=self.base[sel], dq=None if self.dq is None else self.dq[sel]
        )


def joint_signal(trial: Trial) -> str:
    """``q``, or for a designed motion that only has the command, ``q_ref``."""
    return names.Q if names.Q in trial else names.Q_REF


def prepare_motion(
    ctx: StreamContext,
    trial: Trial,
    label: str,
    *,
    signal: str = names.Q,
    scene_rate_hz: float | None = None,
    velocities: bool = True,
) -> tuple[Motion, Motion]:
    """The joint motion of ``trial`` at full rate (no base) and its 3-D scene samples (with the base).

    Joints, velocities and the base pose follow the one adapter's rules
    (``impactlog.robot.trial_samples``): joints by name in the robot's order, a missing joint held at
    half-sitting (noted), the trial's ``dq`` on the joints' clock (missing joints at 0), the ``base``
    interpolated onto the scene samples with its ends held; without a ``base`` the base estimated
    from the soles' contacts (``impactlog.contacts``, its rule in the note). Without ``dq`` the
    velocities are the derivative of the joints (not computed with ``velocities=False``: a copy that
    only draws joints).
    """
    robot = ctx.robot
    sig = trial[signal]
    joint_names = list(robot.joint_names)
    unknown = [c for c in sig.columns if not _is_joint(robot, c)]
    if unknown:
        raise ViewerError(
            f"{label} '{signal}' has joints the robot '{robot.name}' does not have: "
            f"{', '.join(unknown[:8])}{'...' if len(unknown) > 8 else ''}; the model has: "
            f"{', '.join(joint_names[:6])}... ({len(joint_names)} joints); a log of another robot "
            f"needs its model: --robot MODEL (URDF or OpenHRP .wrl)"
        )
    have = set(robot.joint_index(list(sig.columns)).tolist())
    present = [i in have for i in range(len(joint_names))]
    if tuple(sig.columns) == tuple(joint_names):
        q = sig.values  # already in the robot's order, nothing missing: the adapter's result without its copy
    else:
        q = joints_on_clock(robot, sig, sig.t_ns, velocity=False)
    missing = [j for j, p in zip(joint_names, present, strict=True) if not p]
    if missing:
        ctx.notes.append(
            f"{label}: {len(missing)} joints not in '{signal}' held at half-sitting: {', '.join(missing[:6])}"
            f"{'...' if len(missing) > 6 else ''}"
        )
    dq = None
    if signal == names.Q and names.DQ in trial:
        dsig = trial[names.DQ]
        same_clock = dsig.rows == sig.rows and np.array_equal(dsig.t_ns, sig.t_ns)
        if same_clock and tuple(dsig.columns) == tuple(joint_names) and np.isfinite(dsig.values).all():
            dq = dsig.values  # the adapter's result without its copy
        else:  # non-finite velocities (a damaged log) are drawn as 0, not as a tool speed of NaN
            dq = np.nan_to_num(joints_on_clock(robot, dsig, sig.t_ns, velocity=True))
    elif velocities and sig.rows > 2:
        dq = kinematics.differentiate(sig.t_s, q)
    full = Motion(label, sig.t_ns, q, np.zeros((0, 7)), dq, tuple(present), signal)
    scene = replace(full.take(ctx.scene_samples(signal, sig.t_ns, scene_rate_hz)), base=np.zeros((0, 7)))
    if scene.t_ns.shape[0] < sig.rows:
        ctx.notes.append(
            f"{label}: 3-D scene and derived quantities at {scene.t_ns.shape[0]} of {sig.rows} samples, picked by "
            f"time (at most {scene_rate_hz:g} Hz); logged signals plotted at full rate"
        )
    # the base signal, else from the soles' contacts (continued from the previous window in a windowed one)
    tb = trial_base(robot, trial, scene.t_ns, scene.q, window=ctx.window, carry=ctx.contacts.get(label))
    if tb.carry is not None:
        ctx.contacts[label] = tb.carry
    if tb.note:
        ctx.notes.append(f"{label}: {tb.note}")
    return full, replace(scene, base=np.asarray(tb.base, dtype=np.float64))


def _is_joint(robot: RobotModel, name: str) -> bool:
    """True when ``name`` is one of the robot's joints (or a mapping alias of one)."""
    try:
        robot.joint_index([name])
    except ModelError:
        return False
    return True


def motion_at(robot: RobotModel, trial: Trial, m: Motion, t_ns: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Joint angles and base pose of motion ``m`` (of ``trial``) at the times ``t_ns``: its own samples
    where the clocks meet, else the trial's signals by the adapter's rule (linear, ends held)."""
    if t_ns.shape == m.t_ns.shape and np.array_equal(t_ns, m.t_ns):
        return m.q, m.base
    q = joints_on_clock(robot, trial[m.signal], t_ns, velocity=False)
    b = trial.get(names.BASE)
    if (b is not None and b.rows) or m.t_ns.shape[0] < 2:
        return q, trial_base(robot, trial, t_ns, q).base
    # estimated from the contacts: the motion's own base (its clock, its window's carry), interpolated
    poses = np.asarray(m.base, dtype=np.float64).copy()
    flip = np.sign(np.einsum("ij,ij->i", poses[1:, 3:], poses[:-1, 3:]))  # one quaternion hemisphere
    poses[1:, 3:] *= np.cumprod(np.where(flip == 0, 1.0, flip))[:, None]
    t = np.clip(np.asarray(t_ns, dtype=np.int64), m.t_ns[0], m.t_ns[-1]) - m.t_ns[0]
    base = np.column_stack([np.interp(t, m.t_ns - m.t_ns[0], poses[:, k]) for k in range(7)])
    base[:, 3:] /= np.linalg.norm(base[:, 3:], axis=1, keepdims=True)
    return q, base
