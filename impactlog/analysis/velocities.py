"""World velocity of one robot frame at every sample of a long log, for several joint-velocity sets at once:
the tool velocity the analysis measures the impact speed with (causally and anti-causally filtered joint
velocities: two sets on the same joint angles).

:func:`frame_velocities` equals ``kinematics.frame_velocity(robot, frame, q, dq, base, twist)`` per set,
feet flat (the base that keeps the sole ``foot`` flat and still) or on given base poses and twists, to
rounding (~1e-15 relative; ``tests/test_analysis_velocities.py``, and against Pinocchio).
The compiled loop (``velocities`` of ``impactlog._contacts_c``: C, built once into the cache) walks the
tool's and the sole's chains once per sample for every set, where the NumPy kinematics run the whole
recursion four times (two sets, each the sole's twist and then the tool's) over (3, 3, n) temporaries:
100 000 samples of the shipped robot's hammer, two sets, feet flat: 0.10 CPU-s against 0.42 (about
0.6 us a sample, most of it the chains' sines and cosines). Without a C compiler (or with
``IMPACTLOG_KERNELS=numba``), and below ``COMPILED_MIN`` samples, the NumPy kinematics run.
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


class FrameVelocity:
    """The velocity loop of one frame, set up once (its chains packed, the joint columns it reads) for many
    calls on sample blocks (one thread each: the caller spreads the blocks).

    Args:
        robot: the model.
        frame: frame name (or a sensor/sole/tool name of the robot).
        feet_flat: the base is the feet-flat one on sole ``foot`` (its twist keeps the sole still); else
            given base poses (and twists) each call.
        foot: the sole kept flat and still.
        compact: the calls give only the joint columns :attr:`columns` (in that order) of ``q`` and of each
            ``dq``, not all the robot's joints (filter and copy a third to a half of the columns).

    Raises:
        ModelError: unknown frame or sole (``kinematics``' errors).
    """

    def __init__(
        self,
        robot: RobotModel,
        frame: str,
        *,
        feet_flat: bool,
        foot: str = "rsole",
        compact: bool = False,
    ) -> None:
        self.robot, self.frame, self.feet_flat, self.foot, self.compact = robot, frame, feet_flat, foot, compact
        chain = kinematics.chain_arrays(robot, frame)
        sole = None
        self.sole_frame = ""
        if feet_flat:
            robot.require_soles("the feet-flat base (no base signal)")
            if foot not in robot.soles:
                kinematics.base_from_feet(robot, robot.half_sitting()[None], foot=foot)  # its error names the soles
            self.sole_frame = robot.soles[foot].frame
            sole = kinematics.chain_arrays(robot, self.sole_frame)
        used = [chain.cols] + ([] if sole is None else [sole.cols])
        self.columns = np.unique(np.concatenate(used)).astype(np.int64)
        """The robot's joint columns the frame's (and, feet flat, the sole's) velocity depends on."""
        if compact:
            chain = chain._replace(cols=np.searchsorted(self.columns, chain.cols).astype(np.int64))
            if sole is not None:
                sole = sole._replace(cols=np.searchsorted(self.columns, sole.cols).astype(np.int64))
        self._chain = chain
        self._sole = None if sole is None else (sole, kinematics._sole_home(robot, self.sole_frame)[:3, :3].copy())
        self._loops = compiled()

    def __call__(
        self,
        q: np.ndarray,
        dqs: Sequence[np.ndarray],
        base: np.ndarray | None = None,
        base_twists: Sequence[np.ndarray] | None = None,
    ) -> list[np.ndarray]:
        """World velocity (n, 6) ``[v, w]`` of the frame at its origin for each joint-velocity set ``dqs``.

        Args:
            q: (n, nj) joint angles [rad] (any memory order; (n, len(columns)) when ``compact``).
            dqs: joint velocities [rad/s], each shaped like ``q``.
            base: (n, 7) base poses (not feet flat); ignored feet flat.
            base_twists: (not feet flat) one (n, 6) base twist [v, w] (world axes, at the base origin)
                per set; None: the base still.
        """
        q = np.asarray(q, dtype=np.float64)
        n = q.shape[0]
        width = len(self.columns) if self.compact else self.robot.nj
        if base_twists is not None and len(base_twists) != len(dqs):
            raise ValueError(f"{len(base_twists)} base twists for {len(dqs)} joint-velocity sets")
        if q.ndim != 2 or q.shape[1] != width:
            raise ModelError(f"q: expected (n, {width}) joint angles, got {q.shape}")
        d = [np.ascontiguousarray(x, dtype=np.float64) for x in dqs]  # one memory layout for every set
        for x in d:
            if x.shape != q.shape:
                raise ModelError(f"dq: expected {q.shape} like q, got {x.shape}")
        b = None if self.feet_flat else np.ascontiguousarray(as_poses(base, n), dtype=np.float64)  # type: ignore[arg-type]
        tw = None
        if base_twists is not None and not self.feet_flat:
            tw = [np.ascontiguousarray(as_samples(t, 6, "base_twist")[0], dtype=np.float64) for t in base_twists]
            if any(len(t) != n for t in tw):
                raise ModelError(f"base twists: expected {n} samples like q")
        if self._loops is None or n < COMPILED_MIN:
            return self._numpy(q, d, b, tw)
        outs = [np.empty((n, 6)) for _ in d]
        self._loops.velocities(q, self._chain, self._sole, b, d, tw, outs)
        return outs

    def _numpy(
        self,
        q: np.ndarray,
        d: list[np.ndarray],
        b: np.ndarray | None,
        tw: list[np.ndarray] | None,
    ) -> list[np.ndarray]:
        """The NumPy kinematics (``kinematics.frame_velocity``; compact columns placed in the robot's, the
        others at 0: the frame and the sole do not depend on them)."""
        if self.compact:

            def widen(x: np.ndarray) -> np.ndarray:
                out = np.zeros((x.shape[0], self.robot.nj))
                out[:, self.columns] = x
                return out

            q, d = widen(q), [widen(x) for x in d]
        twists: list[np.ndarray | None] = [None] * len(d) if tw is None else list(tw)
        return [
            kinematics.frame_velocity(self.robot, self.frame, q, dq, b, t, foot=self.foot)
            for dq, t in zip(d, twists, strict=True)
        ]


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
    (``kinematics.frame_velocity``'s for each), on two threads over sample blocks.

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
        ModelError: unknown frame or sole, wrong shapes.
    """
    if base_twists is not None and len(base_twists) != len(dqs):
        raise ValueError(f"{len(base_twists)} base twists for {len(dqs)} joint-velocity sets")
    fv = FrameVelocity(robot, frame, feet_flat=base is None, foot=foot)
    q = np.asarray(q, dtype=np.float64)
    n = q.shape[0]
    d = [as_samples(x, robot.nj, "dq")[0] for x in dqs]
    for x in d:
        if len(x) != n:
            raise ModelError(f"dq has {len(x)} samples but q has {n}")
    b = None if base is None else as_poses(base, n)
    if compiled() is None or n < COMPILED_MIN:
        return fv(q, d, b, base_twists)
    outs = [np.empty((n, 6)) for _ in d]

    def block(b0: int, b1: int) -> None:
        tw = None if base_twists is None else [t[b0:b1] for t in base_twists]
        for o, r in zip(outs, fv(q[b0:b1], [x[b0:b1] for x in d], None if b is None else b[b0:b1], tw), strict=True):
            o[b0:b1] = r

    map_blocks(block, sample_blocks(0, n, max(COMPILED_MIN, -(-n // 2))))
    return outs


def compiled() -> Any:
    """The compiled loop the calls use from ``COMPILED_MIN`` samples (``impactlog._contacts_c.kernel``), or
    None (the NumPy kinematics): no C compiler here, or ``IMPACTLOG_KERNELS=numba``."""
    return _contacts_c.kernel()
