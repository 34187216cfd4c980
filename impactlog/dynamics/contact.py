"""The feet's force/torque sensors: each foot's centre of pressure and the ZMP of the foot reactions.

Wrench convention (hrpsys): a wrench ``fx fy fz tx ty tz`` [N, N m] is the force and moment that the
environment applies to the robot, at the sensor frame's origin, expressed in the sensor frame. A
standing robot's ankle sensors read fz > 0 (their frames are parallel to the sole, z up).
"""

from __future__ import annotations

from typing import TypedDict, Unpack

import numpy as np

from impactlog.errors import ModelError
from impactlog.kinematics import (
    _inputs,
    link_poses,
)
from impactlog.robot.model import RobotModel
from impactlog.spatial import (
    matvec_rows,
)

# --- ZMP from force/torque sensors ------------------------------------------------------------------
CONTACT_FZ_N = 20.0  # [N] vertical force above which a foot counts as in contact
CONTACT_HEIGHT_M = 0.005  # [m] sole corner height below which it counts as touching the floor


def _wrench_array(robot: RobotModel, name: str, w, n: int) -> np.ndarray:
    arr = np.asarray(getattr(w, "values", w), dtype=float)
    if arr.ndim != 2 or arr.shape != (n, 6):
        raise ModelError(f"wrench {name!r}: expected shape ({n}, 6) (fx fy fz tx ty tz per sample), found {arr.shape}")
    return arr


def _sensor_frame(robot: RobotModel, sensor: str) -> str:
    """The frame of sensor ``sensor`` (its name when the robot does not list it: a frame name)."""
    return robot.sensors[sensor].frame if sensor in robot.sensors else sensor


def _world_poses(
    robot: RobotModel, frames: list[str], q2: np.ndarray, b2: np.ndarray, poses: dict[str, np.ndarray] | None
) -> dict[str, np.ndarray]:
    """World poses (n, 4, 4) of ``frames``: those in ``poses`` as given, the others from one recursion
    over their chains (:func:`kinematics.link_poses`)."""

    given = poses or {}
    out = {f: np.asarray(given[f]) for f in frames if f in given}
    todo = [f for f in dict.fromkeys(frames) if f not in out]
    if todo:
        out.update(link_poses(robot, q2, b2, links=todo))
    for f, a in out.items():
        if a.shape != (len(q2), 4, 4):
            raise ModelError(
                f"poses[{f!r}]: expected shape ({len(q2)}, 4, 4) (one world pose per sample), found {a.shape}"
            )
    return out


def foot_cops(
    robot: RobotModel,
    q: np.ndarray,
    base: np.ndarray | None,
    wrenches: dict[str, np.ndarray],
    *,
    fz_min: float = CONTACT_FZ_N,
    floor_z: float = 0.0,
    foot: str = "rsole",
    poses: dict[str, np.ndarray] | None = None,
) -> dict[str, np.ndarray]:
    """Centre of pressure (n, 3) of each foot with a sensor in ``wrenches``, on the plane z = ``floor_z``.

    Wrench convention (hrpsys): the force and moment the environment applies to the robot, at the sensor
    frame origin, in the sensor frame (a standing robot's ankle sensors read fz > 0). Rotated to the world
    (f, τ at the sensor origin o), the CoP on the plane z = h is
    ``p_x = o_x - (τ_y + (o_z - h) f_x) / f_z``, ``p_y = o_y + (τ_x - (o_z - h) f_y) / f_z``.
    NaN where the world vertical force is below ``fz_min`` [N] (foot in the air). ``poses``: world poses
    (n, 4, 4) of frames already computed for these samples (e.g. by :func:`kinematics.link_poses`), used
    for the sensor frames they contain.

    Returns:
        dict sole name -> (n, 3), plus the world vertical force under ``"<sole>/fz"`` (n,).

    Raises:
        ModelError: no wrench of a foot sensor given (lists the foot sensors), wrong shapes.
    """
    q2, b2, _ = _inputs(robot, q, base, foot)
    n = len(q2)
    feet = {s.name: s.sensor for s in robot.soles.values() if s.sensor is not None and s.sensor in wrenches}
    if not feet:
        have = [s.sensor for s in robot.soles.values() if s.sensor is not None]
        raise ModelError(
            f"no foot wrench among {sorted(wrenches)}; expected at least one of: {', '.join(have) or '(none)'}"
        )
    out: dict[str, np.ndarray] = {}
    frame = {sensor: _sensor_frame(robot, sensor) for sensor in feet.values()}
    world = _world_poses(robot, list(frame.values()), q2, b2, poses)
    for sole, sensor in feet.items():
        w = _wrench_array(robot, sensor, wrenches[sensor], n)
        pose = world[frame[sensor]]
        r, o = pose[:, :3, :3], pose[:, :3, 3]
        f = matvec_rows(r, w[:, :3])
        tau = matvec_rows(r, w[:, 3:])
        fz = f[:, 2]
        ok = fz > fz_min
        den = np.where(ok, fz, np.nan)
        dz = o[:, 2] - floor_z
        p = np.empty((n, 3))
        p[:, 0] = o[:, 0] - (tau[:, 1] + dz * f[:, 0]) / den
        p[:, 1] = o[:, 1] + (tau[:, 0] - dz * f[:, 1]) / den
        p[:, 2] = np.where(ok, floor_z, np.nan)
        out[sole] = p
        out[f"{sole}/fz"] = fz
    return out


class CopOptions(TypedDict, total=False):
    """The optional keywords of :func:`foot_cops` besides the floor height, which :func:`zmp_from_wrenches`
    passes on.

    Args:
        fz_min: vertical force [N] a foot in contact exceeds (default ``CONTACT_FZ_N``).
        foot: the sole that stays still when ``base`` is None (default ``"rsole"``).
        poses: world poses (n, 4, 4) of frames already computed for these samples (e.g. by
            :func:`kinematics.link_poses`), used for the sensor frames they contain.
    """

    fz_min: float
    foot: str
    poses: dict[str, np.ndarray] | None


def zmp_from_wrenches(
    robot: RobotModel,
    q: np.ndarray,
    base: np.ndarray | None,
    wrenches: dict[str, np.ndarray],
    *,
    floor_z: float = 0.0,
    **options: Unpack[CopOptions],
) -> np.ndarray:
    """ZMP (n, 3) [m] from the foot F/T sensors: per-foot CoP (:func:`foot_cops`), then their mean
    weighted by vertical force over the feet in contact (fz > ``fz_min`` [N]); NaN with no foot in contact.

    Args:
        robot: the model.
        q: (n, nj) joint angles [rad]; base: (n, 7) or None (feet-flat on ``foot``).
        wrenches: sensor name -> (n, 6) ``fx fy fz tx ty tz`` [N, N m] (arrays or Signals); hand sensors
            are ignored (the ZMP is that of the foot reactions).
        floor_z: floor height [m].
        options: ``fz_min``, ``foot``, ``poses``, passed to :func:`foot_cops` (:class:`CopOptions`).
    """
    cops = foot_cops(robot, q, base, wrenches, floor_z=floor_z, **options)
    soles = [k for k in cops if "/" not in k]
    num = np.zeros((len(cops[soles[0]]), 2))
    den = np.zeros(len(num))
    for s in soles:
        ok = np.isfinite(cops[s][:, 0])
        fz = np.where(ok, cops[s + "/fz"], 0.0)
        num += np.where(ok[:, None], cops[s][:, :2], 0.0) * fz[:, None]
        den += fz
    out = np.empty((len(num), 3))
    with np.errstate(invalid="ignore", divide="ignore"):
        out[:, :2] = num / np.where(den > 0, den, np.nan)[:, None]
    out[:, 2] = np.where(den > 0, floor_z, np.nan)
    return out
