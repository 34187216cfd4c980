"""Centre of mass, momentum, ZMP (multibody and from F/T), support polygon and stability margin.

Arrays as in :mod:`impactlog.kinematics`: ``q`` (n, nj) [rad] in the robot's canonical order,
``base`` (n, 7) ``x y z qx qy qz qw`` or None (feet-flat: the right sole, or ``foot=``, stays flat at its
half-sitting place). World frame Σb: x forward, y left, z up, floor at z = 0 unless ``floor_z``.

Wrench convention (hrpsys): a wrench ``fx fy fz tx ty tz`` [N, N m] is the force and moment that the
environment applies to the robot, at the sensor frame's origin, expressed in the sensor frame. A
standing robot's ankle sensors read fz > 0 (their frames are parallel to the sole, z up).

Momentum is ``[P, L]``: linear momentum and angular momentum about the CoM, world axes. The multibody
ZMP follows from the CoM acceleration and the rate of that angular momentum (computed analytically from
dq, ddq by a vectorised recursion equal to Pinocchio's centroidal dynamics, or from differentiated q).
The support polygon is the convex hull of the sole corners in contact; the margin is the signed distance
of a point to it (positive inside).

- ``centroidal``: ``com``, ``gcom``, ``momentum``, ``centroidal``, the multibody ZMP.
- ``contact``: each foot's centre of pressure and the ZMP from the foot F/T sensors.
- ``support``: the support polygon (``convex_hulls``, ``support_polygon``) and ``zmp_margin``.
- ``trial``: ``trial_dynamics``, the derived signals of a whole trial.
"""

from __future__ import annotations

from impactlog.dynamics.centroidal import (
    GRAVITY,
    CentroidalInputs,
    centroidal,
    com,
    gcom,
    momentum,
    zmp_from_centroidal,
    zmp_multibody,
)
from impactlog.dynamics.contact import CONTACT_FZ_N, CONTACT_HEIGHT_M, CopOptions, foot_cops, zmp_from_wrenches
from impactlog.dynamics.support import SupportPolygon, convex_hulls, support_polygon, zmp_margin
from impactlog.dynamics.trial import DERIVED_PREFIX, trial_dynamics

__all__ = [
    "CONTACT_FZ_N",
    "CONTACT_HEIGHT_M",
    "DERIVED_PREFIX",
    "GRAVITY",
    "CentroidalInputs",
    "CopOptions",
    "SupportPolygon",
    "centroidal",
    "com",
    "convex_hulls",
    "foot_cops",
    "gcom",
    "momentum",
    "support_polygon",
    "trial_dynamics",
    "zmp_from_centroidal",
    "zmp_from_wrenches",
    "zmp_margin",
    "zmp_multibody",
]
