"""Transforms of the OpenHRP VRML tree: joint motions, VRML rotations and Transform nodes, base poses."""

from __future__ import annotations

from typing import Any

import numpy as np

from impactlog.errors import ParseError
from impactlog.robot.vrml.parser import Node
from impactlog.spatial import axis_angle_to_matrix, quat_to_matrix


def _joint_motion(jtype: str, axis: np.ndarray, q: np.ndarray) -> np.ndarray:
    n = len(q)
    t = np.zeros((n, 4, 4))
    t[:, 3, 3] = 1.0
    if jtype == "rotate":
        t[:, :3, :3] = axis_angle_to_matrix(axis, q)
    else:
        t[:, :3, :3] = np.eye(3)
        t[:, :3, 3] = q[:, None] * axis
    return t


def _rotation(r: tuple[float, ...], what: str, where: str) -> np.ndarray:
    axis = np.asarray(r[:3], dtype=np.float64)
    norm = float(np.linalg.norm(axis))
    if norm == 0.0:
        if r[3] == 0.0:
            return np.eye(3)
        raise ParseError(f"malformed field {what}: rotation axis is 0 0 0 with angle {r[3]} at {where}")
    return axis_angle_to_matrix(axis / norm, np.array([r[3]]))[0]


def _homogeneous(rot: np.ndarray | None = None, trans: Any = None) -> np.ndarray:
    t = np.eye(4)
    if rot is not None:
        t[:3, :3] = rot
    if trans is not None:
        t[:3, 3] = trans
    return t


def _transform_node(node: Node) -> np.ndarray:
    """VRML Transform: T . C . R . SR . S . -SR . -C."""
    where = str(node.loc)
    t = node.opt("translation", (0.0, 0.0, 0.0))
    c = np.asarray(node.opt("center", (0.0, 0.0, 0.0)))
    r = _rotation(node.opt("rotation", (0.0, 0.0, 1.0, 0.0)), "rotation", where)
    sr = _rotation(node.opt("scaleOrientation", (0.0, 0.0, 1.0, 0.0)), "scaleOrientation", where)
    s = np.diag([*node.opt("scale", (1.0, 1.0, 1.0)), 1.0])
    return (
        _homogeneous(trans=np.asarray(t) + c)
        @ _homogeneous(r)
        @ _homogeneous(sr)
        @ s
        @ _homogeneous(sr.T)
        @ _homogeneous(trans=-c)
    )


def _pose_matrices(pose: np.ndarray) -> np.ndarray:
    """(n, 7) x y z qx qy qz qw -> (n, 4, 4)."""
    t = np.zeros((len(pose), 4, 4))
    t[:, :3, :3] = quat_to_matrix(pose[:, 3:7])
    t[:, :3, 3] = pose[:, :3]
    t[:, 3, 3] = 1.0
    return t


def _is_rigid(t: np.ndarray, tol: float = 1e-9) -> bool:
    r = t[:3, :3]
    return bool(np.allclose(r.T @ r, np.eye(3), atol=tol) and np.linalg.det(r) > 0)
