"""Centre of mass, momentum, ZMP (multibody and from F/T), support polygon and stability margin.

Arrays as in :mod:`impactlog.kinematics`: ``q`` (n, nj) [rad], ``base`` (n, 7) or None (feet-flat).
"""

from __future__ import annotations

import numpy as np

from impactlog.kinematics import _chunks, _inputs, _mv, motion
from impactlog.robot.model import RobotModel

GRAVITY = 9.80665  # [m/s^2]


def _body_com_world(robot: RobotModel, m) -> list[np.ndarray]:
    """World CoM (n, 3) of each body (base first) of a :class:`kinematics.Motion`."""
    tree = robot.tree
    return [m.p[i] + _mv(m.R[i], tree.lever[i]) for i in range(len(tree.mass))]


def com(robot: RobotModel, q: np.ndarray, base: np.ndarray | None = None, *, foot: str = "rsole") -> np.ndarray:
    """Centre of mass (n, 3) [m] in the world.

    Args:
        robot: the model.
        q: (n, nj) joint angles [rad].
        base: (n, 7) base poses, or None for the feet-flat assumption on ``foot``.
    """
    q2, b2, single = _inputs(robot, q, base, foot)
    tree = robot.tree
    total = tree.mass.sum()
    out = np.zeros((len(q2), 3))
    for sl in _chunks(len(q2)):
        m = motion(robot, q2[sl], b2[sl])
        acc = np.zeros((sl.stop - sl.start, 3))
        for i, c in enumerate(_body_com_world(robot, m)):
            if tree.mass[i] > 0:
                acc += tree.mass[i] * c
        out[sl] = acc / total
    return out[0] if single else out


def gcom(robot: RobotModel, q: np.ndarray, base: np.ndarray | None = None, *, foot: str = "rsole") -> np.ndarray:
    """Ground projection of the CoM (n, 3) [m]: CoM x, y and z = 0."""
    c = np.array(com(robot, q, base, foot=foot))
    c[..., 2] = 0.0
    return c
