"""World velocity of one robot frame at every sample of a long log, for several joint-velocity sets at once:
the tool velocity the analysis measures the impact speed with (causally and anti-causally filtered joint
velocities: two sets on the same joint angles).

:func:`frame_velocities` equals ``kinematics.frame_velocity(robot, frame, q, dq, base, twist)`` per set,
feet flat (the base that keeps the sole ``foot`` flat and still) or on given base poses and twists, to
rounding (~1e-15 relative; ``tests/test_analysis_velocities.py``, and against Pinocchio).
The compiled loop (``velocities`` of ``impactlog._contacts_c``: C, built once into the cache) walks the
tool's and the sole's chains once per sample for every set, where the NumPy kinematics run the whole
recursion four times (two sets, each the sole's twist and then the tool's) over (3, 3, n) temporaries:
on the 10-min benchmark set with 60 blows (about 1.2 M filtered samples) 0.3 CPU-s where the NumPy route
takes 2.7. Without a C compiler (or with ``IMPACTLOG_KERNELS=numba``), and below ``COMPILED_MIN``
samples, the NumPy kinematics run.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from impactlog import _contacts_c, kinematics
from impactlog.contacts import map_blocks, sample_blocks
from impactlog.errors import ModelError
from impactlog.robot.model import RobotModel
from impactlog.spatial import as_poses, as_samples

COMPILED_MIN = 256  # samples from which the compiled loop is used (below, the NumPy calls cost little)


def frame_velocities(
    robot: RobotModel,
    frame: str,
    q: np.ndarray,
    dqs: Sequence[np.ndarray],
    base: np.ndarray | None = None,
    base_twists: Sequence[np.ndarray] | None = None,
    *,
    foot: str = "rsole",
) -> list[np.ndarray]:
    """World velocity (n, 6) ``[v, w]`` of ``frame`` at its origin for each joint-velocity set of ``dqs``
    (``kinematics.frame_velocity``'s for each).

    Args:
        robot: the model.
        frame: frame name (or a sensor/sole/tool name of the robot).
        q: (n, nj) joint angles [rad] (any memory order).
        dqs: joint velocities (n, nj) [rad/s], one array per set.
        base: (n, 7) base poses, or None: feet flat (the base of ``kinematics.base_from_feet``, moving so
            that sole ``foot`` stays still, ``kinematics.base_twist_from_feet``).
        base_twists: with ``base``, one (n, 6) base twist [v, w] (world axes, at the base origin) per set;
            None: the base still.
        foot: the sole kept flat and still when ``base`` is None.

    Raises:
        ModelError: unknown frame or sole, wrong shapes (``kinematics``' errors).
    """
    q = np.asarray(q, dtype=np.float64)
    n = q.shape[0]
    if base_twists is not None and len(base_twists) != len(dqs):
        raise ValueError(f"{len(base_twists)} base twists for {len(dqs)} joint-velocity sets")
    loops = _kernel() if n >= COMPILED_MIN else None
    if loops is None or not dqs:
        twists = [None] * len(dqs) if base_twists is None else list(base_twists)
        pairs = zip(dqs, twists, strict=True)
        return [kinematics.frame_velocity(robot, frame, q, dq, base, tw, foot=foot) for dq, tw in pairs]
    chain = kinematics.chain_arrays(robot, frame)
    sole = b = tw = None
    if base is None:
        robot.require_soles("the feet-flat base (no base signal)")
        if foot not in robot.soles:
            kinematics.base_from_feet(robot, q[:1], foot=foot)  # its error names the soles
        sf = robot.soles[foot].frame
        sole = (kinematics.chain_arrays(robot, sf), kinematics._sole_home(robot, sf)[:3, :3])
    else:
        b = np.ascontiguousarray(as_poses(base, n), dtype=np.float64)
        if base_twists is not None:
            tw = [np.ascontiguousarray(as_samples(t, 6, "base_twist")[0], dtype=np.float64) for t in base_twists]
    # one memory layout for every set (the loop takes one pair of strides)
    d = [np.ascontiguousarray(as_samples(x, robot.nj, "dq")[0], dtype=np.float64) for x in dqs]
    for x in d:
        if len(x) != n:
            raise ModelError(f"dq has {len(x)} samples but q has {n}")
    outs = [np.empty((n, 6)) for _ in d]

    def block(b0: int, b1: int) -> None:
        loops.velocities(
            q[b0:b1],
            chain,
            sole,
            None if b is None else b[b0:b1],
            [x[b0:b1] for x in d],
            None if tw is None else [t[b0:b1] for t in tw],
            [o[b0:b1] for o in outs],
        )

    map_blocks(block, sample_blocks(0, n))
    return outs


def _kernel() -> Any:
    """The C loops (``impactlog._contacts_c.kernel``: None without a C compiler or with ``IMPACTLOG_KERNELS=numba``)."""
    return _contacts_c.kernel()
