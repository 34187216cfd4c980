"""World orientation of one robot frame at every sample of a long log: the rotation the analysis turns
the wrist force into the world with, at every sample (the detection reads the world force everywhere).

:func:`frame_rotations` equals ``kinematics.frame_pose(robot, frame, q, base)[:, :3, :3]`` (the same
chain, the same feet-flat base when ``base`` is None) without the positions, the base poses' quaternion
round trip and the (3, 3, n) temporaries: on a 600k-sample log the compiled loop over the samples
(``rotations`` of ``impactlog.contacts.compiled_loops()``, the chains walked over scalars) takes about 0.2 CPU-s where
``base_from_feet`` + ``frame_pose`` take 2.3 s (1.4 + 0.9 s at load 1.4, 2 cores).
The loop is C (built once into the cache) where a C compiler works, else numba's
(``impactlog.contacts.compiled_loops``); below ``COMPILED_MIN`` samples, or without either, the NumPy
kinematics are used.
"""

from __future__ import annotations

import numpy as np

from impactlog import kinematics
from impactlog.contacts import compiled_loops, map_blocks, sample_blocks
from impactlog.robot.model import RobotModel
from impactlog.spatial import quat_to_matrix

COMPILED_MIN = 50_000  # samples from which the compiled loop is used


def frame_rotations(
    robot: RobotModel,
    frame: str,
    q: np.ndarray,
    base: np.ndarray | None = None,
    *,
    foot: str = "rsole",
    apply_to: np.ndarray | None = None,
) -> np.ndarray:
    """World orientation (n, 3, 3) of ``frame`` at every sample (``base`` (n, 7) or None: feet flat on ``foot``);
    with ``apply_to`` (n, 3) vectors in the frame, those vectors in the world instead (n, 3), rotated block by
    block (no (n, 3, 3) array: 43 MB of fresh memory on a 10-min log), the bits of ``einsum`` with the whole.

    Raises:
        ModelError: unknown frame or sole (``kinematics``' errors).
    """
    q = np.asarray(q, dtype=np.float64)  # any memory order (a signal's Fortran-order block is not copied)
    n = q.shape[0]
    vec = None if apply_to is None else np.asarray(apply_to, dtype=np.float64)
    if vec is not None and vec.shape != (n, 3):
        raise ValueError(f"apply_to: expected ({n}, 3) vectors, found {vec.shape}")
    kernel = _kernel() if n >= COMPILED_MIN else None
    if kernel is None:
        rot = kinematics.frame_pose(robot, frame, q, base, foot=foot)[:, :3, :3]
        return rot if vec is None else np.einsum("nij,nj->ni", rot, vec)
    c = kinematics.chain_arrays(robot, frame)
    if base is None:
        robot.require_soles("the feet-flat base (no base signal)")
        if foot not in robot.soles:
            kinematics.base_from_feet(robot, q[:1], foot=foot)  # its error names the soles
        sole = robot.soles[foot].frame
        s = kinematics.chain_arrays(robot, sole)
        target = np.ascontiguousarray(kinematics._sole_home(robot, sole)[:3, :3])
        base_r = np.empty((0, 3, 3))
    else:
        b = np.asarray(base, dtype=np.float64)
        base_r = np.ascontiguousarray(quat_to_matrix(np.broadcast_to(b, (n, 7))[:, 3:7]))
        s = c
        target = np.eye(3)
    s_chain = tuple(s[:6])
    if vec is not None:
        turned = np.empty((n, 3))

        def turn(b0: int, b1: int) -> None:
            r = np.empty((b1 - b0, 3, 3))
            kernel(q[b0:b1], *c[:6], c.place_r, s_chain, s.place_r, target, base_r[b0:b1], r)
            turned[b0:b1] = np.einsum("nij,nj->ni", r, vec[b0:b1])

        map_blocks(turn, sample_blocks(0, n))
        return turned
    out = np.empty((n, 3, 3))

    def block(b0: int, b1: int) -> None:
        kernel(q[b0:b1], *c[:6], c.place_r, s_chain, s.place_r, target, base_r[b0:b1], out[b0:b1])

    map_blocks(block, sample_blocks(0, n))
    return out


def _kernel():  # noqa: ANN202 (a compiled loop)
    """The compiled loop (``rotations`` of ``impactlog.contacts.compiled_loops()``: C, else numba), or None."""
    loops = compiled_loops()
    return None if loops is None else loops.rotations
