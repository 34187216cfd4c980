"""A trial's signals as robot samples on one clock: the one adapter that dynamics, the analysis and the
streamer use to turn named signals into the (n, nj) / (n, 7) arrays of :mod:`impactlog.kinematics`.

The rules, here and nowhere else:

- **Joints by name.** A joint signal's columns are mapped to the robot's canonical order by name (the
  mapping's aliases too); a column that names no joint of the robot is a :class:`ModelError` listing them.
- **Missing joints.** A joint the signal does not have is held at half-sitting for positions and at 0
  for velocities (``kind == names.KIND_JOINT_VELOCITY``, or ``velocity=True``).
- **Between and outside the samples.** On another clock, values are interpolated linearly between the
  two neighbouring samples; before a signal's first sample they hold the first, after its last sample
  they hold the last (a signal that ends keeps its final value: base z 0.6 -> 0.8 gives 0.8 after the
  end, never the first 0.6 again). Where the clocks meet, samples are kept bit for bit.
- **Base poses.** ``base`` (``x y z qx qy qz qw``) follows the same rule, then each quaternion is
  normalised; no ``base`` signal means None (the callers' feet-flat assumption).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from impactlog import names
from impactlog.robot.model import RobotModel

if TYPE_CHECKING:  # the store loads pandas/pyarrow; this module only calls a Signal's methods
    from impactlog.store import Signal, Trial


def hold_on_clock(sig: Signal, t_ns: np.ndarray) -> np.ndarray:
    """Values (n, k) of ``sig`` at ``t_ns``: linear between samples, first/last sample held outside its span."""
    v = sig.resample(t_ns, method="linear").values
    if sig.rows:
        v = np.where(np.isnan(v) & (t_ns < sig.t_ns[0])[:, None], sig.values[0], v)
        v = np.where(np.isnan(v) & (t_ns > sig.t_ns[-1])[:, None], sig.values[-1], v)
    return v


def joints_on_clock(robot: RobotModel, sig: Signal, t_ns: np.ndarray, *, velocity: bool | None = None) -> np.ndarray:
    """(n, nj) joint values of ``sig`` at ``t_ns`` in the robot's order; missing joints at half-sitting
    (positions) or 0 (velocities: ``velocity``, by default from the signal's kind).

    Raises:
        ModelError: a column is not a joint of the robot (lists the joints).
    """
    idx = np.asarray(robot.joint_index(list(sig.columns)), dtype=np.int64)
    if velocity is None:
        velocity = sig.kind == names.KIND_JOINT_VELOCITY
    t_ns = np.asarray(t_ns, dtype=np.int64)
    if sig.rows and idx.size == robot.nj and np.unique(idx).size == robot.nj:
        out = np.empty((t_ns.shape[0], robot.nj))  # every joint given: no default to fill first (0.5 s at 600k)
    elif velocity:
        out = np.zeros((t_ns.shape[0], robot.nj))
    else:
        out = np.tile(robot.half_sitting(), (t_ns.shape[0], 1))
    if sig.rows:
        out[:, idx] = sig.values if np.array_equal(t_ns, sig.t_ns) else hold_on_clock(sig, t_ns)
    return out


def base_on_clock(trial: Trial, t_ns: np.ndarray) -> np.ndarray | None:
    """(n, 7) base poses of ``trial`` at ``t_ns`` (held outside the base signal, quaternions normalised),
    or None when the trial has no (non-empty) ``base``."""
    b = trial.get(names.BASE)
    if b is None or b.rows == 0:
        return None
    v = hold_on_clock(b.select(names.POSE_COLUMNS), np.asarray(t_ns, dtype=np.int64))
    v[:, 3:] /= np.linalg.norm(v[:, 3:], axis=1, keepdims=True)
    return v


@dataclass(frozen=True)
class RobotSamples:
    """A trial's robot inputs on one clock (see the module's rules).

    Args:
        t_ns: (n,) the clock [ns].
        q: (n, nj) joint angles [rad], canonical order.
        dq: (n, nj) joint velocities [rad/s] when the trial logs ``dq`` on the joints' own clock, else None.
        base: (n, 7) base poses, or None (no ``base`` signal).
        wrenches: foot sensor name -> (n, 6) wrench ``fx fy fz tx ty tz`` [N, N m], for the soles'
            sensors the trial has.
        missing: the robot's joints the joint signal does not have (held at half-sitting).
    """

    t_ns: np.ndarray
    q: np.ndarray
    dq: np.ndarray | None
    base: np.ndarray | None
    wrenches: dict[str, np.ndarray]
    missing: tuple[str, ...]


def trial_on_robot_clock(robot: RobotModel, trial: Trial, *, joints: str = names.Q) -> RobotSamples:
    """Joint angles (by name), dq, base and foot wrenches of ``trial`` on the clock of its ``joints`` signal.

    Args:
        robot: the model whose joint names the joint signal's columns use (or its mapping's aliases).
        trial: the trial.
        joints: the joint signal to use (``q`` measured, ``q_ref`` commanded).

    Raises:
        UnknownSignalError: the trial has no ``joints`` signal (lists what it has).
        ModelError: a column is not a joint of the robot (lists the joints).
    """
    sig = trial[joints]
    t_ns = sig.t_ns
    q = joints_on_clock(robot, sig, t_ns, velocity=False)
    dq = None
    d = trial.get(names.DQ)
    if d is not None and joints == names.Q and np.array_equal(d.t_ns, t_ns) and set(d.columns) == set(sig.columns):
        dq = joints_on_clock(robot, d, t_ns, velocity=True)
    wrenches = {}
    for sole in robot.soles.values():
        if sole.sensor and names.wrench(sole.sensor) in trial:
            w = trial[names.wrench(sole.sensor)].select(names.WRENCH_COLUMNS)
            wrenches[sole.sensor] = hold_on_clock(w, t_ns)
    have = set(robot.joint_index(list(sig.columns)).tolist())
    missing = tuple(n for i, n in enumerate(robot.joint_names) if i not in have)
    return RobotSamples(t_ns, q, dq, base_on_clock(trial, t_ns), wrenches, missing)
